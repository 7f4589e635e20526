// libplanet (private): the library's one way to run work on many threads.
//
// ParallelFor hands the indexes [0, n) out to `threads` workers, one at a
// time in increasing order, and returns when all are done; what each index
// computes must not depend on which worker runs it, so results are the same
// for any thread count (the builds' byte-identical outputs rely on it). The
// workers are started for the call and joined at its end: the work of one
// call (a level of a pyramid, the rows of a face) is long against the cost
// of starting a thread (~20 us).
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace planet::internal {

/// The worker count `threads` asks for: itself when > 0, else every core
/// (at least 1).
inline int WorkerThreads(int threads) {
  return threads > 0 ? threads
                     : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

/// Runs f(index, worker) for index in [0, n) on min(WorkerThreads(threads),
/// n) workers numbered 0..; on the calling thread alone when that is 1. The
/// first exception stops the workers from taking more indexes and is
/// rethrown once all have stopped.
template <typename F>
void ParallelFor(std::size_t n, int threads, F&& f) {
  std::atomic<std::size_t> next{0};
  std::atomic<bool> stop{false};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto work = [&](int worker) {
    try {
      for (std::size_t i; !stop && (i = next.fetch_add(1)) < n;) f(i, worker);
    } catch (...) {
      std::lock_guard lock(error_mutex);
      if (!error) error = std::current_exception();
      stop = true;
    }
  };
  const int workers = static_cast<int>(
      std::min<std::size_t>(static_cast<std::size_t>(WorkerThreads(threads)), std::max<std::size_t>(n, 1)));
  if (workers <= 1) {
    work(0);
  } else {
    std::vector<std::thread> pool;
    pool.reserve(static_cast<std::size_t>(workers));
    for (int t = 0; t < workers; ++t) pool.emplace_back(work, t);
    for (auto& t : pool) t.join();
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace planet::internal
