// FileCrc32 (pyramid_build.h): a file's zlib CRC-32 and size, for the
// manifest's record of a build's inputs.
#include <fcntl.h>
#include <libdeflate.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "planet/error.h"
#include "pyramid_build.h"

namespace planet::detail {

// The zlib CRC-32 of a file's bytes, as 8 hex digits, and its size. Read
// in 4 MiB pieces and checksummed with libdeflate's CRC-32 (the same
// polynomial and value as zlib's crc32, several times faster: PCLMULQDQ).
std::string FileCrc32(const std::string& path, std::uint64_t* size) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError("cannot read '" + path + "'");
  std::vector<unsigned char> buf(std::size_t(4) << 20);
  std::uint32_t crc = 0;
  *size = 0;
  for (;;) {
    const ssize_t n = ::read(fd, buf.data(), buf.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      ::close(fd);
      throw InputError("cannot read '" + path + "': " + std::strerror(e));
    }
    if (n == 0) break;
    crc = libdeflate_crc32(crc, buf.data(), static_cast<std::size_t>(n));
    *size += static_cast<std::uint64_t>(n);
  }
  ::close(fd);
  char hex[16];
  std::snprintf(hex, sizeof hex, "%08x", static_cast<unsigned>(crc));
  return hex;
}

}  // namespace planet::detail
