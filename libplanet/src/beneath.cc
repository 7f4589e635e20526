#include "beneath.h"

#include <fcntl.h>
#include <linux/openat2.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>

namespace planet::detail {

UniqueFd::~UniqueFd() {
  if (fd_ >= 0) ::close(fd_);
}

UniqueFd& UniqueFd::operator=(UniqueFd&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = other.release();
  }
  return *this;
}

namespace {

// Whether the kernel has openat2 (Linux 5.6): learned on the first call.
std::atomic<int> g_openat2{-1};  // -1 unknown, 0 no, 1 yes

bool ValidRelative(std::string_view rel) {
  if (rel.empty() || rel.front() == '/') return false;
  std::size_t start = 0;
  while (start <= rel.size()) {
    const std::size_t end = std::min(rel.find('/', start), rel.size());
    const std::string_view part = rel.substr(start, end - start);
    if (part.empty() || part == "." || part == "..") return false;
    start = end + 1;
  }
  return true;
}

// The component-by-component walk for kernels without openat2: every
// directory on the way opened with O_NOFOLLOW, the last component with
// `flags | O_NOFOLLOW`. Sets errno to ELOOP where a component is a link.
int WalkBeneath(int dir, std::string_view rel, int flags) {
  UniqueFd current;
  int at = dir;
  std::size_t start = 0;
  for (;;) {
    const std::size_t slash = rel.find('/', start);
    const std::string part(rel.substr(start, slash == std::string_view::npos ? rel.npos
                                                                              : slash - start));
    const bool last = slash == std::string_view::npos;
    const int f = last ? (flags | O_NOFOLLOW | O_CLOEXEC)
                       : (O_PATH | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    const int fd = ::openat(at, part.c_str(), f);
    if (fd < 0) {
      const int err = errno;
      struct stat st {};
      if (::fstatat(at, part.c_str(), &st, AT_SYMLINK_NOFOLLOW) == 0 && S_ISLNK(st.st_mode)) {
        errno = ELOOP;
      } else {
        errno = err;
      }
      return -1;
    }
    if (last) return fd;
    current = UniqueFd(fd);
    at = current.get();
    start = slash + 1;
  }
}

int OpenBeneath(int dir, std::string_view rel, int flags) {
  if (!ValidRelative(rel)) {
    errno = EINVAL;
    return -1;
  }
  const std::string path(rel);
  if (g_openat2.load(std::memory_order_relaxed) != 0) {
    open_how how{};
    how.flags = static_cast<std::uint64_t>(flags | O_CLOEXEC);
    how.resolve = RESOLVE_BENEATH | RESOLVE_NO_SYMLINKS | RESOLVE_NO_MAGICLINKS;
    const long fd = ::syscall(SYS_openat2, dir, path.c_str(), &how, sizeof how);
    if (fd >= 0 || errno != ENOSYS) {
      g_openat2.store(1, std::memory_order_relaxed);
      return static_cast<int>(fd);
    }
    g_openat2.store(0, std::memory_order_relaxed);
  }
  return WalkBeneath(dir, rel, flags);
}

BeneathRead Failure(BeneathStatus status, std::string why) {
  BeneathRead r;
  r.status = status;
  r.why = std::move(why);
  return r;
}

BeneathRead FromErrno(int err) {
  if (err == ENOENT || err == ENOTDIR) return Failure(BeneathStatus::kAbsent, "");
  if (err == ELOOP) return Failure(BeneathStatus::kRefused, "a symbolic link is on its path");
  if (err == EXDEV) return Failure(BeneathStatus::kRefused, "its path leaves the pyramid");
  return Failure(BeneathStatus::kFailed, std::strerror(err));
}

const char* FileKind(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISLNK(mode)) return "a symbolic link";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode) || S_ISBLK(mode)) return "a device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

}  // namespace

BeneathRead ReadFileBeneath(int dir, std::string_view relative, std::uint64_t max_bytes) {
  // First as a path only: nothing is opened for reading before it is known
  // to be a regular file of a sane size.
  UniqueFd path_fd(OpenBeneath(dir, relative, O_PATH));
  if (!path_fd) return FromErrno(errno);
  struct stat st {};
  if (::fstat(path_fd.get(), &st) != 0) return FromErrno(errno);
  if (!S_ISREG(st.st_mode)) {
    return Failure(BeneathStatus::kRefused, std::string("it is ") + FileKind(st.st_mode));
  }
  if (static_cast<std::uint64_t>(st.st_size) > max_bytes) {
    return Failure(BeneathStatus::kRefused, std::to_string(st.st_size) +
                                                " bytes exceed the limit of " +
                                                std::to_string(max_bytes));
  }
  UniqueFd fd(OpenBeneath(dir, relative, O_RDONLY | O_NONBLOCK | O_NOCTTY));
  if (!fd) return FromErrno(errno);
  struct stat again {};
  if (::fstat(fd.get(), &again) != 0) return FromErrno(errno);
  if (again.st_dev != st.st_dev || again.st_ino != st.st_ino || !S_ISREG(again.st_mode) ||
      static_cast<std::uint64_t>(again.st_size) > max_bytes) {
    return Failure(BeneathStatus::kFailed, "it was replaced while being opened");
  }
  BeneathRead r;
  r.bytes.resize(static_cast<std::size_t>(again.st_size));
  std::size_t done = 0;
  while (done < r.bytes.size()) {
    const ssize_t n = ::read(fd.get(), r.bytes.data() + done, r.bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return FromErrno(errno);
    if (n == 0) return Failure(BeneathStatus::kFailed, "it shrank while being read");
    done += static_cast<std::size_t>(n);
  }
  r.status = BeneathStatus::kRead;
  return r;
}

UniqueFd OpenDirectoryBeneath(int dir, std::string_view relative) {
  return UniqueFd(OpenBeneath(dir, relative, O_RDONLY | O_DIRECTORY));
}

}  // namespace planet::detail
