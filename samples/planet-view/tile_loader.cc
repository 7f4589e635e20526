#include "tile_loader.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>

namespace planet::view {

TileLoader::TileLoader(const TileSource& source, int threads) : source_(source) {
  if (threads < 1) threads = 1;
  for (int i = 0; i < threads; ++i) workers_.emplace_back([this] { Work(); });
}

TileLoader::~TileLoader() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
    queue_.clear();
  }
  work_ready_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void TileLoader::SetWanted(const std::vector<TileKey>& wanted) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    queue_.clear();
    for (const TileKey& key : wanted) {
      if (busy_.count(key.id()) == 0) queue_.push_back(key);
    }
  }
  work_ready_.notify_all();
}

std::vector<LoadedTile> TileLoader::TakeFinished(std::size_t max) {
  std::lock_guard<std::mutex> lock(mutex_);
  const std::size_t n = std::min(max, finished_.size());
  std::vector<LoadedTile> out(std::make_move_iterator(finished_.begin()),
                              std::make_move_iterator(finished_.begin() + static_cast<std::ptrdiff_t>(n)));
  finished_.erase(finished_.begin(), finished_.begin() + static_cast<std::ptrdiff_t>(n));
  for (const LoadedTile& t : out) busy_.erase(t.key.id());
  return out;
}

void TileLoader::WaitForFinished() {
  std::unique_lock<std::mutex> lock(mutex_);
  tile_finished_.wait(lock, [this] {
    return !finished_.empty() || (queue_.empty() && reading_ == 0);
  });
}

std::size_t TileLoader::pending() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return queue_.size() + reading_;
}

LoaderStats TileLoader::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

void TileLoader::Work() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    work_ready_.wait(lock, [this] { return stop_ || !queue_.empty(); });
    if (stop_) return;
    const TileKey key = queue_.front();
    queue_.pop_front();
    busy_.insert(key.id());
    ++reading_;
    lock.unlock();
    const auto start = std::chrono::steady_clock::now();
    LoadedTile tile = Load(key);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    lock.lock();
    --reading_;
    stats_.busy_seconds += seconds;
    stats_.bytes += tile.stored_bytes;
    if (!tile.error.empty()) {
      ++stats_.failed;
    } else if (tile.present) {
      ++stats_.loaded;
    } else {
      ++stats_.absent;
    }
    finished_.push_back(std::move(tile));
    tile_finished_.notify_all();
  }
}

LoadedTile TileLoader::Load(const TileKey& key) const {
  LoadedTile out;
  out.key = key;
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  out.range = {kNaN, kNaN};
  try {
    const std::optional<std::vector<std::uint8_t>> bytes = source_.ReadBytes(key);
    if (!bytes) return out;
    out.stored_bytes = bytes->size();
    const TileFormat& format = source_.manifest().format;
    TileImage image = DecodeTile(format, *bytes, source_.name() + " tile " + key.ToString());
    if (format.type == TileDataType::kRgba8) {
      out.rgba.resize(image.values.size());
      for (std::size_t i = 0; i < image.values.size(); ++i) {
        out.rgba[i] = static_cast<std::uint8_t>(image.values[i]);  // exact codes 0..255
      }
    } else {
      // Where values are missing the renderer draws height 0: the range of
      // what is drawn includes it.
      out.range = ElevationTileRange(format, image.values);
      if (std::any_of(image.values.begin(), image.values.end(), [](float v) { return std::isnan(v); })) {
        out.range = std::isnan(out.range.min) ? TileValueRange{0, 0}
                                              : TileValueRange{std::min(out.range.min, 0.0f),
                                                               std::max(out.range.max, 0.0f)};
      }
      out.elevation = std::move(image.values);
    }
    out.present = true;
  } catch (const std::exception& e) {
    out.error = e.what();
  }
  return out;
}

}  // namespace planet::view
