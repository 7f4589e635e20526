// Writes the seed corpus of the fuzz targets (fuzz/corpus/, committed) into
// the directory given as the only argument: small valid inputs of every kind
// each parser reads, so that fuzzing starts from the interesting paths. The
// GeoTIFF target also starts from tests/data/bad/ (see fuzz/CMakeLists.txt).
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "planet/store.h"
#include "planet/tile.h"
#include "test_geotiff.h"

namespace {

namespace fs = std::filesystem;
using planet::testing::TestTiff;

void Write(const fs::path& path, const std::vector<std::uint8_t>& bytes) {
  fs::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + path.string());
}
void WriteText(const fs::path& path, const std::string& text) {
  Write(path, std::vector<std::uint8_t>(text.begin(), text.end()));
}
std::vector<std::uint8_t> ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Made-up terrain for a tile of `f`'s samples.
std::vector<float> Terrain(const planet::TileFormat& f, int seed) {
  std::vector<float> v(f.sample_count());
  for (std::size_t i = 0; i < v.size(); ++i) {
    v[i] = static_cast<float>(500 * std::sin(0.05 * static_cast<double>(i) + seed));
  }
  v[3] = std::nanf("");  // one no-data pixel
  return v;
}

planet::PyramidManifest Manifest(const planet::TileFormat& f, const std::string& kind) {
  planet::PyramidManifest m;
  m.format = f;
  m.kind = kind;
  m.srgb = kind == "imagery";
  m.min_level = 0;
  m.max_level = 0;
  m.levels = {{0, 6}};
  m.value_min = -500;
  m.value_max = 500;
  m.input_name = "seed.tif";
  m.input_size = 1234;
  m.input_crc32 = "0badc0de";
  m.build_options = R"({"store":"archive","tile_size":64})";
  return m;
}

void GeoTiffSeeds(const fs::path& dir) {
  const fs::path tmp = dir / "tmp.tif";
  auto add = [&](const std::string& name, TestTiff t) {
    for (int y = 0; y < t.height; ++y) {
      for (int x = 0; x < t.width * t.channels; ++x) t.values.push_back((x * 7 + y * 3) % 200);
    }
    planet::testing::WriteTestTiff(tmp.string(), t);
    Write(dir / name, ReadFile(tmp));
    fs::remove(tmp);
  };
  TestTiff f32;
  f32.nodata = "12";
  f32.gdal_metadata =
      "<GDALMetadata><Item name=\"SCALE\" sample=\"0\">0.5</Item>"
      "<Item name=\"OFFSET\" sample=\"0\">10</Item></GDALMetadata>";
  add("float32_nodata_scale.tif", f32);
  TestTiff i16;
  i16.bits = 16;
  i16.sample_format = SAMPLEFORMAT_INT;
  i16.width = i16.height = 32;
  i16.lon_step = i16.lat_step = 360.0 / 32;
  i16.tile = 16;
  add("int16_tiled.tif", i16);
  TestTiff rgb;
  rgb.bits = 8;
  rgb.sample_format = SAMPLEFORMAT_UINT;
  rgb.channels = 4;
  rgb.pixel_is_point = true;
  add("rgba8_pixel_is_point.tif", rgb);
  TestTiff matrix;
  matrix.bits = 64;
  matrix.transformation = std::vector<double>{45, 0, 0, -180, 0, -45, 0, 90, 0, 0, 0, 0, 0, 0, 0, 1};
  add("float64_transformation.tif", matrix);
  TestTiff user;
  user.geographic_code = KvUserDefined;
  add("user_defined_geographic.tif", user);
}

void TileSeeds(const fs::path& dir) {
  using planet::TileDataType;
  using planet::TileEncoding;
  // The fuzz target's first byte: format index (0..4) + 5 * (border - 1);
  // the second: tile size - 1.
  const std::pair<TileDataType, TileEncoding> formats[] = {
      {TileDataType::kRgba8, TileEncoding::kPng},    {TileDataType::kInt16, TileEncoding::kPng},
      {TileDataType::kFloat32, TileEncoding::kRaw},  {TileDataType::kFloat32, TileEncoding::kDeflate},
      {TileDataType::kFloat32, TileEncoding::kZstd},
  };
  for (int k = 0; k < 5; ++k) {
    planet::TileFormat f;
    f.type = formats[k].first;
    f.encoding = formats[k].second;
    f.layout = {8, 1};
    f.scale = 0.5;
    f.offset = -10;
    planet::EncodedTile tile;
    if (f.type == TileDataType::kRgba8) {
      std::vector<std::uint8_t> rgba(f.sample_count());
      for (std::size_t i = 0; i < rgba.size(); ++i) rgba[i] = static_cast<std::uint8_t>(i * 13);
      tile = planet::EncodeImageryTile(f, rgba);
    } else {
      tile = planet::EncodeElevationTile(f, Terrain(f, k));
    }
    std::vector<std::uint8_t> seed = {static_cast<std::uint8_t>(k), 7};
    seed.insert(seed.end(), tile.bytes.begin(), tile.bytes.end());
    Write(dir / (std::string(planet::TileDataTypeName(f.type)) + "_" +
                 planet::TileEncodingName(f.encoding)),
          seed);
  }
}

void ArchiveSeeds(const fs::path& dir) {
  using planet::TileDataType;
  using planet::TileEncoding;
  const std::pair<TileDataType, TileEncoding> formats[] = {
      {TileDataType::kFloat32, TileEncoding::kZstd}, {TileDataType::kInt16, TileEncoding::kPng}};
  for (const auto& [type, encoding] : formats) {
    planet::TileFormat f;
    f.type = type;
    f.encoding = encoding;
    f.layout = {64, 1};
    const fs::path staging = dir / "staging.partial", out = dir / "out.sqlite";
    auto writer = planet::TileWriter::Create(planet::StoreFormat::kArchive, f, staging.string(), false);
    std::vector<std::pair<planet::TileKey, planet::TileValueRange>> ranges;
    for (int face = 0; face < 6; ++face) {
      const planet::TileKey key(face, 0, 0, 0);
      // Constant tiles compress to a few bytes: a small file to mutate.
      std::vector<float> values(f.sample_count(), static_cast<float>(100 * face));
      values[0] = std::nanf("");
      const planet::EncodedTile tile = planet::EncodeElevationTile(f, values);
      writer->Put(key, tile);
      ranges.emplace_back(key, tile.range);
    }
    writer->Finish(Manifest(f, "elevation"), ranges, out.string());
    writer.reset();
    Write(dir / (std::string("elevation_") + planet::TileDataTypeName(type) + ".sqlite"),
          ReadFile(out));
    fs::remove(out);
  }
}

void ManifestSeeds(const fs::path& dir) {
  planet::TileFormat f;
  f.layout = {256, 1};
  WriteText(dir / "elevation_float32.json", Manifest(f, "elevation").ToJson());
  f.type = planet::TileDataType::kInt16;
  f.encoding = planet::TileEncoding::kPng;
  f.scale = 0.25;
  f.offset = -1000;
  planet::PyramidManifest i16 = Manifest(f, "elevation");
  i16.mapping = "everitt";
  i16.mapping_param = 1.4511;
  i16.body = "sphere:1737400";
  i16.global = false;
  i16.west = 5;
  i16.east = 12;
  i16.south = 44;
  i16.north = 48;
  WriteText(dir / "regional_int16.json", i16.ToJson());
  f.type = planet::TileDataType::kRgba8;
  f.scale = 1;
  f.offset = 0;
  WriteText(dir / "imagery.json", Manifest(f, "imagery").ToJson());
}

void TileKeySeeds(const fs::path& dir) {
  const char* keys[] = {"0/0/0/0", "4/12/2319/3982", "5/30/1073741823/0", "3/1/1/1",
                        "6/0/0/0", "1/2/4/0", "01/002/3/3", "2/31/0/0", "1/1/1"};
  int k = 0;
  for (const char* key : keys) WriteText(dir / ("key" + std::to_string(k++)), key);
  for (std::uint64_t id : {planet::TileKey(4, 12, 2319, 3982).id(), planet::TileKey(0, 0, 0, 0).id(),
                           planet::TileKey(5, 30, 5, 7).id()}) {
    std::vector<std::uint8_t> bytes(8);
    for (int b = 0; b < 8; ++b) bytes[b] = static_cast<std::uint8_t>(id >> (8 * b));
    Write(dir / ("id" + std::to_string(k++)), bytes);
  }
}

void HttpSeeds(const fs::path& dir) {
  // Two bytes of representation size (little-endian), then the text.
  const char* texts[] = {
      "/tiles/0/1/0/1.f32s?v=1becd671",
      "/sample?lat=27.988&lon=86.925&level=2",
      "/profile?from=0,-30&to=0,30&n=3",
      "/sample?points=1,2;3,4;-90,360",
      "/tiles/%2e%2e/%2F/a%00b?x=%zz&y=+1",
      "bytes=0-99",
      "bytes=100-",
      "bytes=-50",
      "bytes=1-2,5-6",
      "W/\"1f2-0badc0de\", \"other\"",
      "*",
      "+1e3",
      "-0.5,180",
      "-2147483648",
  };
  int k = 0;
  for (const char* text : texts) {
    std::vector<std::uint8_t> seed = {0xe8, 0x03};  // 1000 bytes
    seed.insert(seed.end(), text, text + std::string(text).size());
    Write(dir / ("http" + std::to_string(k++)), seed);
  }
}

void ServiceSeeds(const fs::path& dir) {
  // Lines: method, target, Host, If-None-Match, Range, If-Range.
  const char* requests[] = {
      "GET\n/\n",
      "GET\n/metadata\nlocalhost:8080\n",
      "GET\n/health\n",
      "GET\n/tiles/0/1/0/1.f32s\n\n\nbytes=0-99\n",
      "HEAD\n/tiles/4/2/3/3?v=x\n\n*\n",
      "GET\n/tiles/1/0/0/0\n\n\"0-0\"\nbytes=-10\n\"0-0\"",
      "OPTIONS\n/tiles/0/0/0/0\n",
      "GET\n/sample?lat=10&lon=20\n",
      "GET\n/sample?points=0,0;10,10;-89.9,359&level=1\n",
      "GET\n/profile?from=0,-30&to=0,30&n=7&level=2\n",
      "DELETE\n/tiles/0/0/0/0\n",
      "GET\n/tiles/../../etc/passwd\n",
      "GET\n/tiles/9/99/-1/x.png\n",
  };
  int k = 0;
  for (const char* r : requests) WriteText(dir / ("request" + std::to_string(k++)), r);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_make_seeds DIR (e.g. fuzz/corpus)\n");
    return 2;
  }
  const fs::path root(argv[1]);
  for (const char* d : {"fuzz_geotiff", "fuzz_manifest", "fuzz_tile_key", "fuzz_tile_decode",
                        "fuzz_archive", "fuzz_http", "fuzz_tile_service"}) {
    fs::create_directories(root / d);
  }
  GeoTiffSeeds(root / "fuzz_geotiff");
  ManifestSeeds(root / "fuzz_manifest");
  TileKeySeeds(root / "fuzz_tile_key");
  TileSeeds(root / "fuzz_tile_decode");
  ArchiveSeeds(root / "fuzz_archive");
  HttpSeeds(root / "fuzz_http");
  ServiceSeeds(root / "fuzz_tile_service");
  return 0;
}
