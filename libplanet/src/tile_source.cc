// TileSource over a local pyramid (TileStore), and the helpers every source
// shares. The HTTP source is in tile_source_http.cc.
#include "planet/tile_source.h"

#include <mutex>
#include <utility>

namespace planet {
namespace {

class StoreGeneration final : public PyramidGeneration {
 public:
  explicit StoreGeneration(std::shared_ptr<const TileStore> store)
      : PyramidGeneration(store->manifest(), store->generation()), store_(std::move(store)) {}
  std::optional<StoredBytes> Read(const TileKey& tile) const override { return store_->Read(tile); }
  const TileStore& store() const { return *store_; }

 private:
  std::shared_ptr<const TileStore> store_;
};

class StoreSource final : public TileSource {
 public:
  explicit StoreSource(std::string path)
      : path_(std::move(path)),
        current_(std::make_shared<StoreGeneration>(TileStore::Open(path_))) {}

  const std::string& name() const override { return path_; }

  std::shared_ptr<const PyramidGeneration> current() const override {
    std::lock_guard<std::mutex> lock(mutex_);
    return current_;
  }

  bool Refresh() override {
    std::shared_ptr<const StoreGeneration> now;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      now = current_;
    }
    if (!now->store().Superseded()) return false;
    auto next = std::make_shared<StoreGeneration>(TileStore::Open(path_));
    std::lock_guard<std::mutex> lock(mutex_);
    if (current_ != now) return false;  // another thread switched meanwhile
    current_ = std::move(next);
    return true;
  }

 private:
  std::string path_;
  mutable std::mutex mutex_;
  std::shared_ptr<const StoreGeneration> current_;
};

}  // namespace

std::shared_ptr<TileSource> OpenStoreSource(const std::string& path) {
  return std::make_shared<StoreSource>(path);
}

std::shared_ptr<TileSource> OpenTileSource(const std::string& path_or_url) {
  if (path_or_url.rfind("http://", 0) == 0) return OpenHttpSource(path_or_url);
  return OpenStoreSource(path_or_url);
}

std::string ExpandTileUrlTemplate(const std::string& url_template, const TileKey& tile) {
  const std::pair<std::string_view, std::string> fields[] = {
      {"{face}", std::to_string(tile.face())},
      {"{level}", std::to_string(tile.level())},
      {"{x}", std::to_string(tile.x())},
      {"{y}", std::to_string(tile.y())},
  };
  std::string out;
  for (std::size_t i = 0; i < url_template.size();) {
    bool replaced = false;
    for (const auto& [field, value] : fields) {
      if (url_template.compare(i, field.size(), field) == 0) {
        out += value;
        i += field.size();
        replaced = true;
        break;
      }
    }
    if (!replaced) out += url_template[i++];
  }
  return out;
}

}  // namespace planet
