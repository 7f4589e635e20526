// Reading the files of a pyramid without ever leaving it (docs/server.md,
// "Safety"): every path is resolved beneath an open directory with no
// symbolic link followed in any component (openat2 with RESOLVE_BENEATH |
// RESOLVE_NO_SYMLINKS; a component-by-component walk with O_NOFOLLOW where
// the kernel lacks openat2), a file is first opened as a path only
// (O_PATH: no open that can block on a FIFO or touch a device), refused
// unless it is a regular file no larger than the caller's cap, and only then
// opened for reading.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace planet::detail {

/// An open file descriptor, closed on destruction. Move-only.
class UniqueFd {
 public:
  UniqueFd() = default;
  explicit UniqueFd(int fd) : fd_(fd) {}
  ~UniqueFd();
  UniqueFd(UniqueFd&& other) noexcept : fd_(other.release()) {}
  UniqueFd& operator=(UniqueFd&& other) noexcept;
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;
  int get() const { return fd_; }
  explicit operator bool() const { return fd_ >= 0; }
  int release() {
    const int fd = fd_;
    fd_ = -1;
    return fd;
  }

 private:
  int fd_ = -1;
};

/// What ReadFileBeneath found.
enum class BeneathStatus {
  kRead,     ///< `bytes` holds the whole file
  kAbsent,   ///< no such file (ENOENT, or a component is not a directory)
  kRefused,  ///< a symbolic link on the way, not a regular file, or over the cap
  kFailed,   ///< an I/O error (or any other error the system reported)
};

struct BeneathRead {
  BeneathStatus status = BeneathStatus::kFailed;
  std::vector<std::uint8_t> bytes;
  std::string why;  ///< for kRefused and kFailed: the reason, one phrase
};

/// Reads the regular file `relative` ("a/b/c", no leading '/', no "..")
/// beneath the open directory `dir`, as the header describes. A file larger
/// than `max_bytes` is refused before any byte is read. Never throws for
/// what it finds on disk (only std::bad_alloc).
BeneathRead ReadFileBeneath(int dir, std::string_view relative, std::uint64_t max_bytes);

/// Opens the directory `relative` beneath `dir` the same way (no symbolic
/// link followed), for reading its entries; an invalid fd with errno set
/// when it cannot.
UniqueFd OpenDirectoryBeneath(int dir, std::string_view relative);

}  // namespace planet::detail
