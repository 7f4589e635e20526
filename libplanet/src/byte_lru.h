// libplanet (private): the one least-recently-used cache of the library: a
// byte budget over shared, immutable values by key, with
// pinning and one load per key under concurrency. TileCache (the server's
// and the samplers' cache) and TileStreamer (the engine's) are built on it.
//
// Accounting: every entry is charged what the caller says it costs (payload
// plus bookkeeping); after each insertion the least recently used unpinned
// entries are dropped until the total is within the budget. Pinned entries
// are never dropped: their bytes count against the budget, so the total can
// pass it only while the pins alone hold more than the budget. A value
// charged more than the whole budget is handed out but not kept.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <optional>
#include <unordered_map>
#include <utility>

namespace planet::internal {

/// Counters of a ByteLru. Every Find/GetOrLoad call counts once: as a hit
/// (held), a join (waited for another caller's load) or a miss (loaded).
struct ByteLruStats {
  std::uint64_t hits = 0, joins = 0, misses = 0, evictions = 0;
  std::size_t entries = 0, bytes = 0, pinned_entries = 0, pinned_bytes = 0, budget = 0;
};

template <class Key, class Value, class Hash = std::hash<Key>>
class ByteLru {
 public:
  using Ptr = std::shared_ptr<const Value>;

  explicit ByteLru(std::size_t budget) : budget_(budget) {}
  ByteLru(const ByteLru&) = delete;
  ByteLru& operator=(const ByteLru&) = delete;

  std::size_t budget() const { return budget_; }

  /// The value held for `key` (it may be null: a remembered absence), made
  /// the most recently used; nullopt when nothing is held. Counts a hit
  /// when `count` (a caller that then loads counts through Insert's `miss`).
  std::optional<Ptr> Find(const Key& key, bool count = true) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = index_.find(key);
    if (it == index_.end()) return std::nullopt;
    lru_.splice(lru_.begin(), lru_, it->second);
    if (count) ++hits_;
    return it->second->value;
  }

  /// Holds `value` for `key` at `charge` bytes (replacing what was held,
  /// pins kept) and evicts down to the budget. `miss`: count a miss.
  void Insert(const Key& key, Ptr value, std::size_t charge, bool miss = true) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (miss) ++misses_;
    InsertLocked(key, std::move(value), charge);
  }

  /// The value for `key`: held, or loaded by `load()` (returning
  /// std::pair<Ptr, std::size_t charge>) outside the lock, once however many
  /// threads ask at the same time (the others wait for it and share it). An
  /// exception from `load` reaches every caller waiting for that load and
  /// nothing is held. `*how` (optional): 0 hit, 1 joined, 2 loaded.
  template <class Load>
  Ptr GetOrLoad(const Key& key, Load&& load, int* how = nullptr) {
    std::shared_ptr<Flight> flight;
    bool leader = false;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      auto it = index_.find(key);
      if (it != index_.end()) {
        lru_.splice(lru_.begin(), lru_, it->second);
        ++hits_;
        if (how) *how = 0;
        return it->second->value;
      }
      auto f = flights_.find(key);
      if (f != flights_.end()) {
        flight = f->second;
        ++joins_;
      } else {
        flight = std::make_shared<Flight>();
        flights_.emplace(key, flight);
        ++misses_;
        leader = true;
      }
    }
    if (!leader) {
      if (how) *how = 1;
      std::unique_lock<std::mutex> lock(mutex_);
      flight->done_cv.wait(lock, [&] { return flight->done; });
      if (flight->error) std::rethrow_exception(flight->error);
      return flight->value;
    }
    if (how) *how = 2;
    Ptr value;
    std::size_t charge = 0;
    try {
      std::tie(value, charge) = load();
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      flight->error = std::current_exception();
      flight->done = true;
      flights_.erase(key);
      flight->done_cv.notify_all();
      throw;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    InsertLocked(key, value, charge);
    flight->value = value;
    flight->done = true;
    flights_.erase(key);
    flight->done_cv.notify_all();
    return value;
  }

  /// Pins `key`'s entry (counted: as many Unpins as Pins); false when
  /// nothing is held for it.
  bool Pin(const Key& key) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = index_.find(key);
    if (it == index_.end()) return false;
    if (it->second->pins++ == 0) {
      ++pinned_entries_;
      pinned_bytes_ += it->second->charge;
    }
    return true;
  }
  /// Undoes one Pin of `key` and evicts down to the budget.
  void Unpin(const Key& key) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = index_.find(key);
    if (it == index_.end() || it->second->pins == 0) return;
    if (--it->second->pins == 0) {
      --pinned_entries_;
      pinned_bytes_ -= it->second->charge;
    }
    EvictLocked();
  }

  /// Drops every entry for which `drop(key, value)` is true and that no pin
  /// holds; returns how many were dropped.
  template <class Pred>
  std::size_t DropIf(Pred&& drop) {
    std::lock_guard<std::mutex> lock(mutex_);
    std::size_t n = 0;
    for (auto it = lru_.begin(); it != lru_.end();) {
      if (it->pins == 0 && drop(it->key, it->value)) {
        bytes_ -= it->charge;
        index_.erase(it->key);
        it = lru_.erase(it);
        ++n;
      } else {
        ++it;
      }
    }
    return n;
  }

  ByteLruStats stats() const {
    std::lock_guard<std::mutex> lock(mutex_);
    ByteLruStats s;
    s.hits = hits_;
    s.joins = joins_;
    s.misses = misses_;
    s.evictions = evictions_;
    s.entries = index_.size();
    s.bytes = bytes_;
    s.pinned_entries = pinned_entries_;
    s.pinned_bytes = pinned_bytes_;
    s.budget = budget_;
    return s;
  }

 private:
  struct Entry {
    Key key;
    Ptr value;
    std::size_t charge;
    int pins = 0;
  };
  struct Flight {
    bool done = false;
    Ptr value;
    std::exception_ptr error;
    std::condition_variable done_cv;
  };
  using List = std::list<Entry>;  // most recently used first

  void InsertLocked(const Key& key, Ptr value, std::size_t charge) {
    auto it = index_.find(key);
    if (it != index_.end()) {
      Entry& e = *it->second;
      bytes_ -= e.charge;
      if (e.pins > 0) pinned_bytes_ += charge - e.charge;
      e.value = std::move(value);
      e.charge = charge;
      bytes_ += charge;
      lru_.splice(lru_.begin(), lru_, it->second);
    } else {
      if (charge > budget_) return;  // handed out, not kept
      lru_.push_front(Entry{key, std::move(value), charge});
      index_.emplace(key, lru_.begin());
      bytes_ += charge;
    }
    EvictLocked();
  }

  void EvictLocked() {
    // Oldest first, skipping pinned entries.
    for (auto it = lru_.end(); bytes_ > budget_ && it != lru_.begin();) {
      --it;
      if (it->pins > 0) continue;
      bytes_ -= it->charge;
      index_.erase(it->key);
      it = lru_.erase(it);
      ++evictions_;
    }
  }

  const std::size_t budget_;
  mutable std::mutex mutex_;
  List lru_;
  std::unordered_map<Key, typename List::iterator, Hash> index_;
  std::unordered_map<Key, std::shared_ptr<Flight>, Hash> flights_;
  std::size_t bytes_ = 0, pinned_entries_ = 0, pinned_bytes_ = 0;
  std::uint64_t hits_ = 0, joins_ = 0, misses_ = 0, evictions_ = 0;
};

}  // namespace planet::internal
