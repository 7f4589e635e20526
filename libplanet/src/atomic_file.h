// libplanet (private): the one way the library writes a file atomically.
//
// Every file is written under a temporary name beside its final one and
// renamed into place once complete, so a reader (another process, a server,
// a later --resume) sees the old file or the whole new one, never a part.
// The temporary name holds the host and process, so writers on several
// machines sharing a directory (partitioned builds on a cluster) never
// collide, and it contains ".tmp-", which the stores skip and clean up.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <span>
#include <string>
#include <string_view>

namespace planet::internal {

/// "<path>.tmp-<host>-<pid>-<n>": a temporary name beside `path`, unique
/// to this process and call.
std::string TempPathBeside(const std::string& path);

/// Renames the complete temporary file `tmp` to `path`; on failure removes
/// `tmp` and throws std::runtime_error "cannot write '<path>': <why>".
void RenameIntoPlace(const std::string& tmp, const std::string& path);

/// A file being written atomically: Write, then Commit. Destroyed without
/// Commit (an exception, an abandoned write), it leaves nothing behind.
class AtomicFile {
 public:
  /// Starts writing `path` (through TempPathBeside(path)). Throws
  /// std::runtime_error naming `path` when the temporary file cannot be made.
  explicit AtomicFile(std::string path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  /// Appends `n` bytes (buffered; errors surface at Commit).
  void Write(const void* data, std::size_t n);
  /// Appends the bytes of a trivially copyable value.
  template <typename T>
  void Put(const T& value) {
    Write(&value, sizeof value);
  }
  /// Flushes, closes and renames the file into place. Throws
  /// std::runtime_error "cannot write '<path>': <why>" (a full disk, ...).
  void Commit();

 private:
  std::string path_, tmp_;
  std::FILE* file_ = nullptr;
  int error_ = 0;  // errno of the first failed write
};

/// The whole of `bytes` written to `path` through an AtomicFile.
void WriteAtomically(const std::string& path, std::span<const std::uint8_t> bytes);
/// The whole of `text` written to `path` through an AtomicFile.
void WriteAtomically(const std::string& path, std::string_view text);

}  // namespace planet::internal
