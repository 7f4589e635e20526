// The server's request handling: TileService::Handle (tools/planet-tile/
// server/tile_service.h) on requests made of the fuzzer's bytes, against a
// small pyramid held in memory. Handle must never throw; every response must
// carry a status of docs/server.md's table (500 only for an unreadable store,
// which this one never is), a JSON body for text, a tile slice inside the
// tile, and a Content-Range that agrees with the slice.
#include <libdeflate.h>

#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <set>

#include "fuzz_util.h"
#include "planet/store.h"
#include "planet/tile_cache.h"
#include "tile_service.h"

using planet::fuzz::Fail;

namespace {

// A global float32 pyramid of levels 0..2, 64 + 2 x 1 pixels per tile,
// held in memory; every tile holds its own made-up values.
class MemoryStore final : public planet::TileStore {
 public:
  static planet::PyramidManifest Manifest() {
    planet::PyramidManifest m;
    m.format.layout = {64, 1};
    m.format.type = planet::TileDataType::kFloat32;
    m.format.encoding = planet::TileEncoding::kZstd;
    m.min_level = 0;
    m.max_level = 2;
    for (int l = 0; l <= 2; ++l) m.levels.push_back({l, std::uint64_t{6} << (2 * l)});
    m.value_min = -100;
    m.value_max = 100;
    m.input_name = "memory";
    m.input_crc32 = "00000000";
    return m;
  }
  MemoryStore() : TileStore(Manifest()) {
    const planet::TileFormat& f = manifest().format;
    std::vector<float> values(f.sample_count());
    for (int face = 0; face < 6; ++face) {
      for (int level = 0; level <= 2; ++level) {
        for (std::uint32_t y = 0; y < (1u << level); ++y) {
          for (std::uint32_t x = 0; x < (1u << level); ++x) {
            for (std::size_t i = 0; i < values.size(); ++i) {
              values[i] = static_cast<float>(std::sin(0.01 * static_cast<double>(i) + face) * 100);
            }
            const planet::TileKey key(face, level, x, y);
            tiles_[key.id()] = planet::EncodeElevationTile(f, values);
          }
        }
      }
    }
  }
  planet::StoreFormat format() const override { return planet::StoreFormat::kDirectory; }
  std::optional<planet::StoredBytes> Read(const planet::TileKey& t) const override {
    const auto it = tiles_.find(t.id());
    if (it == tiles_.end()) return std::nullopt;
    return planet::StoredBytes{it->second.bytes, 0};
  }
  std::vector<std::uint64_t> TileIds(int level) const override {
    std::vector<std::uint64_t> ids;
    for (const auto& [id, tile] : tiles_) {
      if (planet::TileKey::FromId(id).level() == level) ids.push_back(id);
    }
    return ids;
  }
  std::optional<planet::TileValueRange> ValueRange(const planet::TileKey& t) const override {
    const auto it = tiles_.find(t.id());
    if (it == tiles_.end()) return std::nullopt;
    return it->second.range;
  }

 private:
  std::map<std::uint64_t, planet::EncodedTile> tiles_;
};

const planet::server::TileService& Service() {
  static const auto* service = [] {
    planet::server::ServiceOptions o;
    o.cache_bytes = std::size_t(8) << 20;
    return new planet::server::TileService(std::make_shared<const MemoryStore>(), "memory", o);
  }();
  return *service;
}

// The next line of `text` (without its '\n'), consumed.
std::string_view NextLine(std::string_view& text) {
  const std::size_t nl = text.find('\n');
  const std::string_view line = text.substr(0, nl);
  text = nl == std::string_view::npos ? std::string_view() : text.substr(nl + 1);
  return line;
}

const std::set<int> kStatuses = {200, 204, 206, 304, 400, 404, 405, 414, 416};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // Lines: method, target, Accept-Encoding, If-None-Match, Range, If-Range.
  std::string_view text = planet::fuzz::AsText(data, size);
  planet::server::Request request;
  request.method = NextLine(text);
  request.target = NextLine(text);
  request.accept_encoding = NextLine(text);
  request.if_none_match = NextLine(text);
  request.range = NextLine(text);
  request.if_range = NextLine(text);

  const planet::server::Response r = Service().Handle(request);
  if (!kStatuses.count(r.status)) {
    Fail("status " + std::to_string(r.status) + ": " + r.text);
  }
  if (r.tile) {
    if (r.slice.first + r.slice.length > r.tile->bytes.size() || r.slice.length == 0) {
      Fail("tile slice outside the tile");
    }
    for (const auto& [name, value] : r.headers) {
      if (name != "Content-Range") continue;
      const std::string want = "bytes " + std::to_string(r.slice.first) + "-" +
                               std::to_string(r.slice.first + r.slice.length - 1) + "/" +
                               std::to_string(r.tile->bytes.size());
      if (value != want) Fail("Content-Range " + value + ", slice says " + want);
    }
  } else if (!r.text.empty()) {
    std::string text = r.text;
    for (const auto& [name, value] : r.headers) {
      if (name != "Content-Encoding") continue;
      if (value != "gzip") Fail("Content-Encoding " + value);
      std::vector<char> out(std::size_t(64) << 20);
      std::size_t n = 0;
      libdeflate_decompressor* d = libdeflate_alloc_decompressor();
      const auto rc = libdeflate_gzip_decompress(d, r.text.data(), r.text.size(), out.data(),
                                                 out.size(), &n);
      libdeflate_free_decompressor(d);
      if (rc != LIBDEFLATE_SUCCESS) Fail("a gzip body that does not decompress");
      text.assign(out.data(), n);
    }
    if (!nlohmann::json::accept(text)) Fail("a text body that is not JSON: " + text);
  }
  for (const auto& [name, value] : r.headers) {
    if (value.find_first_of("\r\n") != std::string::npos) Fail("header " + name + " holds CR/LF");
  }
  return 0;
}
