#include "tile_source.h"

#include <httplib.h>

#include <mutex>
#include <tuple>
#include <nlohmann/json.hpp>
#include <utility>

#include "planet/raster.h"

namespace planet::view {
namespace {

class LocalTileSource final : public TileSource {
 public:
  LocalTileSource(std::string path, std::unique_ptr<TileStore> store)
      : path_(std::move(path)), store_(std::move(store)) {}
  const PyramidManifest& manifest() const override { return store_->manifest(); }
  std::optional<std::vector<std::uint8_t>> ReadBytes(const TileKey& tile) const override {
    return store_->ReadBytes(tile);
  }
  std::string name() const override { return path_; }

 private:
  std::string path_;
  std::unique_ptr<TileStore> store_;
};

// http://host:port/path -> ("http://host:port", "/path"), no trailing slash.
std::pair<std::string, std::string> SplitUrl(const std::string& url) {
  const std::string scheme = "http://";
  if (url.rfind(scheme, 0) != 0) throw InputError(url + ": not an http:// URL");
  std::string origin = url, path;
  const std::size_t slash = url.find('/', scheme.size());
  if (slash != std::string::npos) {
    origin = url.substr(0, slash);
    path = url.substr(slash);
  }
  if (origin.size() == scheme.size()) throw InputError(url + ": no host in the URL");
  return {origin, path};
}

// An httplib::Client serves one request at a time: the source keeps one per
// concurrent caller, reusing them (and their keep-alive connections).
class HttpTileSource final : public TileSource {
 public:
  explicit HttpTileSource(std::string url) : url_(std::move(url)) {
    auto [origin, prefix] = SplitUrl(url_);
    while (!prefix.empty() && prefix.back() == '/') prefix.pop_back();
    const std::string what = url_ + "/metadata";
    httplib::Client client(origin);
    client.set_connection_timeout(5);
    const httplib::Result r = client.Get(prefix + "/metadata");
    if (!r) {
      throw InputError(url_ + ": cannot reach the server (" + httplib::to_string(r.error()) + ")");
    }
    if (r->status != 200) throw InputError(what + ": HTTP status " + std::to_string(r->status));
    const nlohmann::json metadata = nlohmann::json::parse(r->body, nullptr, false);
    // "tiles": a URL template, or TileJSON's list of them (the first is used);
    // absolute (http://...) or a path under the server's URL.
    std::string tiles;
    if (metadata.is_object() && metadata.contains("tiles")) {
      const nlohmann::json& t = metadata["tiles"];
      if (t.is_string()) tiles = t.get<std::string>();
      if (t.is_array() && !t.empty() && t[0].is_string()) tiles = t[0].get<std::string>();
    }
    if (tiles.empty() || !metadata.contains("manifest") || !metadata["manifest"].is_object()) {
      throw InputError(what + ": not a planet-tile serve metadata object (want a \"manifest\" "
                       "object and a \"tiles\" URL template)");
    }
    manifest_ = PyramidManifest::FromJson(metadata["manifest"].dump(), what);
    if (tiles.rfind("http://", 0) == 0) {
      std::tie(tile_origin_, tile_template_) = SplitUrl(tiles);
    } else {
      tile_origin_ = origin;
      tile_template_ = prefix + (tiles.front() == '/' ? "" : "/") + tiles;
    }
  }

  const PyramidManifest& manifest() const override { return manifest_; }
  std::string name() const override { return url_; }

  std::optional<std::vector<std::uint8_t>> ReadBytes(const TileKey& tile) const override {
    std::unique_ptr<httplib::Client> client = Borrow();
    const std::string path = ExpandTileUrlTemplate(tile_template_, tile);
    const httplib::Result r = client->Get(path);
    if (!r) throw InputError(tile_origin_ + path + ": " + httplib::to_string(r.error()));
    std::optional<std::vector<std::uint8_t>> bytes;
    if (r->status == 200) {
      bytes.emplace(r->body.begin(), r->body.end());
    } else if (r->status != 404) {
      throw InputError(tile_origin_ + path + ": HTTP status " + std::to_string(r->status));
    }
    Return(std::move(client));
    return bytes;
  }

 private:
  std::unique_ptr<httplib::Client> Borrow() const {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!idle_.empty()) {
        std::unique_ptr<httplib::Client> c = std::move(idle_.back());
        idle_.pop_back();
        return c;
      }
    }
    auto client = std::make_unique<httplib::Client>(tile_origin_);
    client->set_keep_alive(true);
    client->set_connection_timeout(5);
    client->set_read_timeout(30);
    return client;
  }
  void Return(std::unique_ptr<httplib::Client> client) const {
    std::lock_guard<std::mutex> lock(mutex_);
    idle_.push_back(std::move(client));
  }

  std::string url_;
  PyramidManifest manifest_;
  std::string tile_origin_, tile_template_;  // where tiles are: origin + expanded template
  mutable std::mutex mutex_;
  mutable std::vector<std::unique_ptr<httplib::Client>> idle_;
};

}  // namespace

std::unique_ptr<TileSource> OpenLocalTileSource(const std::string& path) {
  return std::make_unique<LocalTileSource>(path, TileStore::Open(path));
}

std::unique_ptr<TileSource> OpenHttpTileSource(const std::string& url) {
  return std::make_unique<HttpTileSource>(url);
}

std::unique_ptr<TileSource> OpenTileSource(const std::string& path_or_url) {
  if (path_or_url.rfind("http://", 0) == 0) return OpenHttpTileSource(path_or_url);
  return OpenLocalTileSource(path_or_url);
}

std::string ExpandTileUrlTemplate(const std::string& url_template, const TileKey& tile) {
  const std::pair<const char*, std::string> fields[] = {
      {"{face}", std::to_string(tile.face())},
      {"{level}", std::to_string(tile.level())},
      {"{x}", std::to_string(tile.x())},
      {"{y}", std::to_string(tile.y())},
  };
  std::string out;
  for (std::size_t i = 0; i < url_template.size();) {
    bool replaced = false;
    for (const auto& [field, value] : fields) {
      if (url_template.compare(i, std::char_traits<char>::length(field), field) == 0) {
        out += value;
        i += std::char_traits<char>::length(field);
        replaced = true;
        break;
      }
    }
    if (!replaced) out += url_template[i++];
  }
  return out;
}

}  // namespace planet::view
