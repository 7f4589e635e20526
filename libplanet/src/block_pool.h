// libplanet, private: memory for a RasterSource's decoded blocks (raster.cc).
#pragma once

#include <sys/mman.h>

#include <algorithm>
#include <cstddef>
#include <memory>
#include <mutex>
#include <new>
#include <utility>
#include <vector>

namespace planet::internal {

// Memory for decoded blocks: slots of one size (a whole block's bytes) cut
// from chunks of 2 MiB or more that the kernel may back with huge pages,
// and reused once a block is dropped. A 4 KiB page's first touch costs
// ~10 us on a virtual machine (a 58 MB input decoded into fresh vectors
// took 14,000 faults and a zero-fill pass); a slot costs neither twice.
// Slots stay with the pool (at most the cache's peak) until it goes, which
// is when the source and its last block have.
class BlockPool : public std::enable_shared_from_this<BlockPool> {
 public:
  explicit BlockPool(std::size_t slot_bytes) : slot_(std::max<std::size_t>(64, (slot_bytes + 63) / 64 * 64)) {}
  ~BlockPool() {
    for (const auto& [p, n] : chunks_) munmap(p, n);
  }
  BlockPool(const BlockPool&) = delete;
  BlockPool& operator=(const BlockPool&) = delete;

  std::size_t slot_bytes() const { return slot_; }

  // A slot of slot_bytes() uninitialised bytes, given back to the pool when
  // the last copy of the pointer goes.
  std::shared_ptr<unsigned char> Take() {
    unsigned char* slot = nullptr;
    {
      std::lock_guard lock(mutex_);
      if (free_.empty()) Grow();
      slot = free_.back();
      free_.pop_back();
    }
    return std::shared_ptr<unsigned char>(slot, [pool = shared_from_this()](unsigned char* p) {
      std::lock_guard lock(pool->mutex_);
      pool->free_.push_back(p);
    });
  }

 private:
  void Grow() {
    constexpr std::size_t kHuge = std::size_t{2} << 20;
    const std::size_t bytes = std::max(kHuge, (slot_ + kHuge - 1) / kHuge * kHuge);
    void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
    madvise(p, bytes, MADV_HUGEPAGE);  // advice only
    chunks_.emplace_back(p, bytes);
    for (std::size_t k = bytes / slot_; k-- > 0;) free_.push_back(static_cast<unsigned char*>(p) + k * slot_);
  }

  const std::size_t slot_;
  std::mutex mutex_;
  std::vector<unsigned char*> free_;
  std::vector<std::pair<void*, std::size_t>> chunks_;
};

}  // namespace planet::internal
