#include "atomic_file.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace planet::internal {
namespace {

const std::string& HostName() {
  static const std::string host = [] {
    char name[256] = {};
    if (gethostname(name, sizeof name - 1) != 0 || !name[0]) return std::string("host");
    return std::string(name);
  }();
  return host;
}

[[noreturn]] void Fail(const std::string& path, int error) {
  throw std::runtime_error("cannot write '" + path + "': " + std::strerror(error));
}

}  // namespace

std::string TempPathBeside(const std::string& path) {
  static std::atomic<std::uint64_t> counter{0};
  return path + ".tmp-" + HostName() + "-" + std::to_string(getpid()) + "-" +
         std::to_string(counter.fetch_add(1, std::memory_order_relaxed));
}

void RenameIntoPlace(const std::string& tmp, const std::string& path) {
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int error = errno;
    std::remove(tmp.c_str());
    Fail(path, error);
  }
}

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)), tmp_(TempPathBeside(path_)) {
  file_ = std::fopen(tmp_.c_str(), "wbe");
  if (!file_) Fail(path_, errno);
}

AtomicFile::~AtomicFile() {
  if (file_) {
    std::fclose(file_);
    std::remove(tmp_.c_str());
  }
}

void AtomicFile::Write(const void* data, std::size_t n) {
  if (!error_ && n > 0 && std::fwrite(data, 1, n, file_) != n) error_ = errno ? errno : EIO;
}

void AtomicFile::Commit() {
  if (!file_) throw std::logic_error("AtomicFile::Commit called twice");
  int error = error_;
  if (std::fclose(file_) != 0 && !error) error = errno;
  file_ = nullptr;
  if (error) {
    std::remove(tmp_.c_str());
    Fail(path_, error);
  }
  RenameIntoPlace(tmp_, path_);
}

void WriteAtomically(const std::string& path, std::span<const std::uint8_t> bytes) {
  AtomicFile f(path);
  f.Write(bytes.data(), bytes.size());
  f.Commit();
}

void WriteAtomically(const std::string& path, std::string_view text) {
  AtomicFile f(path);
  f.Write(text.data(), text.size());
  f.Commit();
}

}  // namespace planet::internal
