#include "publish.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <system_error>

#include "beneath.h"

namespace planet::detail {
namespace {

namespace fs = std::filesystem;

constexpr const char* kRetiredTag = ".retired-";

std::int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

fs::path RetiredName(const fs::path& final_path) {
  static std::atomic<unsigned> counter{0};
  return fs::path(final_path.string() + kRetiredTag + std::to_string(NowMs()) + "-" +
                  std::to_string(::getpid()) + "-" + std::to_string(counter.fetch_add(1)));
}

[[noreturn]] void Fail(const fs::path& from, const fs::path& to, int err) {
  throw std::runtime_error("cannot publish '" + from.string() + "' as '" + to.string() +
                           "': " + std::strerror(err));
}

// Moves a retired generation out of the way: a directory to its retired
// name (removed later by the sweep), a file (an archive) unlinked.
void Retire(const fs::path& old_path, const fs::path& final_path) {
  struct stat st {};
  if (::lstat(old_path.c_str(), &st) != 0) return;
  if (!S_ISDIR(st.st_mode)) {
    ::unlink(old_path.c_str());
    return;
  }
  const fs::path retired = RetiredName(final_path);
  if (::rename(old_path.c_str(), retired.c_str()) != 0) Fail(old_path, retired, errno);
}

}  // namespace

void PublishPyramid(const fs::path& staged, const fs::path& final_path) {
  struct stat st {};
  if (::lstat(final_path.c_str(), &st) != 0) {
    if (errno != ENOENT) Fail(staged, final_path, errno);
    if (::rename(staged.c_str(), final_path.c_str()) != 0) Fail(staged, final_path, errno);
    SweepRetiredGenerations(final_path);
    return;
  }
  if (::renameat2(AT_FDCWD, staged.c_str(), AT_FDCWD, final_path.c_str(), RENAME_EXCHANGE) == 0) {
    Retire(staged, final_path);  // `staged` now names the old generation
  } else if (errno == EINVAL || errno == ENOSYS || errno == ENOTSUP) {
    // No exchange on this file system: rename the old away, then the new in.
    const fs::path retired = RetiredName(final_path);
    if (::rename(final_path.c_str(), retired.c_str()) != 0) Fail(final_path, retired, errno);
    if (::rename(staged.c_str(), final_path.c_str()) != 0) {
      const int err = errno;
      ::rename(retired.c_str(), final_path.c_str());  // put the old one back
      Fail(staged, final_path, err);
    }
    Retire(retired, final_path);
  } else {
    Fail(staged, final_path, errno);
  }
  SweepRetiredGenerations(final_path);
}

int SweepRetiredGenerations(const fs::path& final_path, std::chrono::seconds grace) noexcept {
  int removed = 0;
  try {
    const fs::path parent = final_path.has_parent_path() ? final_path.parent_path() : ".";
    const std::string prefix = final_path.filename().string() + kRetiredTag;
    DIR* d = ::opendir(parent.c_str());
    if (!d) return 0;
    std::vector<std::string> candidates;
    while (const dirent* e = ::readdir(d)) {
      const std::string name = e->d_name;
      if (name.compare(0, prefix.size(), prefix) == 0) candidates.push_back(name);
    }
    ::closedir(d);
    const std::int64_t now = NowMs();
    for (const std::string& name : candidates) {
      // <prefix><ms>-<pid>-<n>
      const std::int64_t when = std::strtoll(name.c_str() + prefix.size(), nullptr, 10);
      if (when <= 0 || now - when < std::chrono::milliseconds(grace).count()) continue;
      const fs::path p = parent / name;
      UniqueFd fd(::open(p.c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC));
      if (!fd) {
        // A file (an archive retired without exchange support): no reader
        // locks those, their open files outlive the name.
        if (errno == ENOTDIR && ::unlink(p.c_str()) == 0) ++removed;
        continue;
      }
      // Held while removing: a reader that opened it just now waits on its
      // shared lock and then sees a removed directory (and reopens).
      if (::flock(fd.get(), LOCK_EX | LOCK_NB) != 0) continue;  // a reader holds it
      std::error_code ec;
      fs::remove_all(p, ec);
      if (!ec) ++removed;
    }
  } catch (...) {
  }
  return removed;
}

bool LockGenerationShared(int directory_fd) {
  while (::flock(directory_fd, LOCK_SH) != 0) {
    if (errno != EINTR) return true;  // no locking here (some network file systems): read on
  }
  struct stat st {};
  return ::fstat(directory_fd, &st) == 0 && st.st_nlink > 0;
}

}  // namespace planet::detail
