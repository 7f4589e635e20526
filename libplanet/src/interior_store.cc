// InteriorStore: the interiors of one level of a build, in memory or in a
// temporary file (pyramid_build.h).
#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <new>
#include <stdexcept>
#include <string>

#include "pyramid_build.h"

namespace planet {

namespace fs = std::filesystem;

namespace detail {

InteriorStore::InteriorStore(std::size_t count, std::size_t floats, std::size_t budget,
                             const fs::path& dir)
    : floats_(floats) {
  const std::size_t bytes = count * floats * sizeof(float);
  if (bytes <= budget) {
    if (bytes == 0) return;
    void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
    if (bytes >= (std::size_t{2} << 20)) madvise(p, bytes, MADV_HUGEPAGE);  // advice only
    memory_ = static_cast<float*>(p);
    mapped_bytes_ = bytes;
    return;
  }
  const std::string path = (dir / ("interiors.tmp-" + std::to_string(getpid()))).string();
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_TRUNC, 0600);
  if (fd_ < 0) throw std::runtime_error("cannot create temporary file '" + path + "'");
  ::unlink(path.c_str());
}

InteriorStore::~InteriorStore() {
  if (memory_) munmap(memory_, mapped_bytes_);
  if (fd_ >= 0) ::close(fd_);
}

void InteriorStore::Write(std::size_t slot, const float* data) {
  if (fd_ < 0) {
    std::memcpy(memory_ + slot * floats_, data, floats_ * sizeof(float));
    return;
  }
  const std::size_t n = floats_ * sizeof(float);
  const auto* p = reinterpret_cast<const char*>(data);
  for (std::size_t done = 0; done < n;) {
    const ssize_t w = ::pwrite(fd_, p + done, n - done, static_cast<off_t>(slot * n + done));
    if (w <= 0) throw std::runtime_error("cannot write the temporary interior file (disk full?)");
    done += static_cast<std::size_t>(w);
  }
}

const float* InteriorStore::View(std::size_t slot, std::vector<float>& buffer) const {
  if (fd_ < 0) return memory_ + slot * floats_;
  buffer.resize(floats_);
  Read(slot, buffer.data());
  return buffer.data();
}

void InteriorStore::Read(std::size_t slot, float* data) const {
  if (fd_ < 0) {
    std::memcpy(data, memory_ + slot * floats_, floats_ * sizeof(float));
    return;
  }
  const std::size_t n = floats_ * sizeof(float);
  auto* p = reinterpret_cast<char*>(data);
  for (std::size_t done = 0; done < n;) {
    const ssize_t r = ::pread(fd_, p + done, n - done, static_cast<off_t>(slot * n + done));
    if (r <= 0) throw std::runtime_error("cannot read the temporary interior file");
    done += static_cast<std::size_t>(r);
  }
}

}  // namespace detail

}  // namespace planet
