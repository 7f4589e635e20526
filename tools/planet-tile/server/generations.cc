#include "generations.h"


namespace planet::server {

std::shared_ptr<const Generation> ServedPyramid::Make(std::shared_ptr<const TileStore> store,
                                                      std::size_t cache_bytes) {
  auto g = std::make_shared<Generation>();
  g->store = std::move(store);
  g->cache = std::make_shared<const TileCache>(g->store, cache_bytes);
  g->version = g->store->generation();
  g->manifest_json = g->store->manifest().ToJson();
  return g;
}

ServedPyramid::ServedPyramid(std::shared_ptr<const TileStore> store, std::size_t cache_bytes,
                             int keep_seconds)
    : cache_bytes_(cache_bytes),
      keep_(keep_seconds),
      current_(Make(std::move(store), cache_bytes)) {}

std::shared_ptr<const Generation> ServedPyramid::current() const {
  std::lock_guard lock(mutex_);
  return current_;
}

std::shared_ptr<const Generation> ServedPyramid::Find(std::string_view version) const {
  std::lock_guard lock(mutex_);
  if (current_->version == version) return current_;
  for (const auto& [g, since] : old_) {
    if (g->version == version) return g;
  }
  return nullptr;
}

bool ServedPyramid::Refresh() {
  const auto now = std::chrono::steady_clock::now();
  std::shared_ptr<const Generation> cur = current();
  std::shared_ptr<const Generation> next;
  std::string error;
  if (!cur->store->path().empty() && cur->store->Superseded()) {
    try {
      next = Make(TileStore::Open(cur->store->path()), cache_bytes_);
    } catch (const std::exception& e) {
      error = e.what();
    }
  }
  std::vector<std::shared_ptr<const Generation>> dropped;  // released outside the lock
  {
    std::lock_guard lock(mutex_);
    if (next && current_ == cur) {
      old_.emplace_back(current_, now);
      current_ = next;
      ++switches_;
    }
    if (!cur->store->path().empty()) refresh_error_ = error;
    for (auto it = old_.begin(); it != old_.end();) {
      if (now - it->second >= keep_) {
        dropped.push_back(std::move(it->first));
        it = old_.erase(it);
      } else {
        ++it;
      }
    }
  }
  const bool swept_any = !dropped.empty();
  dropped.clear();  // closes the stores: their locks go, the sweep may remove them
  if (!cur->store->path().empty() && (next || swept_any)) {
    RemoveRetiredGenerations(cur->store->path());
  }
  return next != nullptr;
}

std::vector<std::string> ServedPyramid::kept_versions() const {
  std::lock_guard lock(mutex_);
  std::vector<std::string> v;
  for (const auto& [g, since] : old_) v.push_back(g->version);
  return v;
}

std::string ServedPyramid::refresh_error() const {
  std::lock_guard lock(mutex_);
  return refresh_error_;
}

std::uint64_t ServedPyramid::switches() const {
  std::lock_guard lock(mutex_);
  return switches_;
}

}  // namespace planet::server
