// Tile codecs, manifests and both store formats.
#include "planet/store.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include "planet/raster.h"
#include <OpenImageIO/imageio.h>
#include <sqlite3.h>

namespace planet {
namespace {

namespace fs = std::filesystem;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

TileFormat Format(TileDataType type, TileEncoding enc, int n = 64, int b = 1) {
  TileFormat f;
  f.layout = {n, b};
  f.type = type;
  f.encoding = enc;
  return f;
}

std::vector<float> Ramp(const TileFormat& f) {
  std::vector<float> v(f.sample_count());
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = std::sin(i * 0.01f) * 3000.0f + 0.25f;
  v[7] = kNaN;
  return v;
}

fs::path TempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() /
                     ("planet_store_" + std::to_string(getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string FileBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

TEST(TileCodec, Float32RawAndDeflateAreExact) {
  for (TileEncoding e : {TileEncoding::kRaw, TileEncoding::kDeflate, TileEncoding::kZstd}) {
    const TileFormat f = Format(TileDataType::kFloat32, e);
    const std::vector<float> v = Ramp(f);
    const EncodedTile t = EncodeElevationTile(f, v);
    if (e == TileEncoding::kRaw) {
      EXPECT_EQ(t.bytes.size(), v.size() * 4);
    }
    const TileImage img = DecodeTile(f, t.bytes, "test");
    ASSERT_EQ(img.values.size(), v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (std::isnan(v[i])) {
        EXPECT_TRUE(std::isnan(img.values[i]));
      } else {
        EXPECT_EQ(img.values[i], v[i]);
      }
    }
    float lo = std::numeric_limits<float>::infinity(), hi = -lo;
    for (float x : v) {
      if (!std::isnan(x)) lo = std::min(lo, x), hi = std::max(hi, x);
    }
    EXPECT_EQ(t.range.min, lo);
    EXPECT_EQ(t.range.max, hi);
  }
}

TEST(TileCodec, Int16QuantisesWithScaleOffsetAndKeepsNodata) {
  TileFormat f = Format(TileDataType::kInt16, TileEncoding::kPng);
  f.scale = 0.5;
  f.offset = -100;
  std::vector<float> v(f.sample_count(), 0.0f);
  v[0] = kNaN;
  v[1] = -100.0f;     // code 0
  v[2] = 1000.26f;    // 2200.52 -> code 2201 -> 1000.5
  v[3] = 1e9f;        // clamped to 32767 -> 16283.5
  const EncodedTile t = EncodeElevationTile(f, v);
  ASSERT_EQ(std::string(t.bytes.begin() + 1, t.bytes.begin() + 4), "PNG");
  const TileImage img = DecodeTile(f, t.bytes, "test");
  EXPECT_TRUE(std::isnan(img.values[0]));
  EXPECT_EQ(img.values[1], -100.0f);
  EXPECT_EQ(img.values[2], 1000.5f);
  EXPECT_EQ(img.values[3], 16283.5f);
  EXPECT_EQ(img.values[4], 0.0f);
  EXPECT_EQ(t.range.min, -100.0f);
  EXPECT_EQ(t.range.max, 16283.5f);
}

TEST(TileCodec, Rgba8PngRoundTripsAndIsDeterministic) {
  const TileFormat f = Format(TileDataType::kRgba8, TileEncoding::kPng);
  std::vector<std::uint8_t> px(f.sample_count());
  for (std::size_t i = 0; i < px.size(); ++i) px[i] = static_cast<std::uint8_t>(i * 7 + i / 97);
  const EncodedTile a = EncodeImageryTile(f, px), b = EncodeImageryTile(f, px);
  EXPECT_EQ(a.bytes, b.bytes);
  const TileImage img = DecodeTile(f, a.bytes, "test");
  ASSERT_EQ(img.channels, 4);
  for (std::size_t i = 0; i < px.size(); ++i) ASSERT_EQ(img.values[i], px[i]) << i;
}

// An imagery tile whose pixels are all opaque is an RGB PNG (colour type
// 2, format version 2); one transparent pixel makes it RGBA (colour type
// 6). Both decode to the RGBA pixels encoded.
TEST(TileCodec, OpaqueImageryTilesAreRgbPngs) {
  const TileFormat f = Format(TileDataType::kRgba8, TileEncoding::kPng);
  std::vector<std::uint8_t> px(f.sample_count());
  for (std::size_t i = 0; i < px.size(); ++i) {
    px[i] = i % 4 == 3 ? 255 : static_cast<std::uint8_t>(i * 13 + i / 301);
  }
  // The colour type is byte 25 of a PNG (8 signature + 8 chunk head + 9 of IHDR).
  const EncodedTile opaque = EncodeImageryTile(f, px);
  ASSERT_GT(opaque.bytes.size(), 26u);
  EXPECT_EQ(opaque.bytes[25], 2);
  EXPECT_EQ(DecodeTile(f, opaque.bytes, "test").values,
            std::vector<float>(px.begin(), px.end()));
  px[4 * 1000 + 3] = 0;  // one transparent pixel (no data)
  px[4 * 1000] = px[4 * 1000 + 1] = px[4 * 1000 + 2] = 0;
  const EncodedTile mixed = EncodeImageryTile(f, px);
  EXPECT_EQ(mixed.bytes[25], 6);
  EXPECT_EQ(DecodeTile(f, mixed.bytes, "test").values, std::vector<float>(px.begin(), px.end()));
  EXPECT_LT(opaque.bytes.size(), mixed.bytes.size());
}

// PNG tiles are written by libplanet's own writer: another decoder
// (OpenImageIO's, through libpng) reads the same pixels.
TEST(TileCodec, PngTilesDecodeElsewhereToTheSamePixels) {
  const fs::path d = TempDir("png");
  const TileFormat rgba = Format(TileDataType::kRgba8, TileEncoding::kPng, 64, 3);
  std::vector<std::uint8_t> px(rgba.sample_count());
  for (std::size_t i = 0; i < px.size(); ++i) px[i] = static_cast<std::uint8_t>((i * 31) ^ (i >> 7));
  TileFormat grey = Format(TileDataType::kInt16, TileEncoding::kPng, 64, 3);
  std::vector<float> heights(grey.sample_count());
  for (std::size_t i = 0; i < heights.size(); ++i) heights[i] = static_cast<float>(i % 9000) - 4500;
  const std::pair<std::string, std::vector<std::uint8_t>> files[] = {
      {"rgba.png", EncodeImageryTile(rgba, px).bytes},
      {"grey.png", EncodeElevationTile(grey, heights).bytes}};
  for (const auto& [name, bytes] : files) {
    std::ofstream((d / name).string(), std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  }
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);  // PNG alpha is straight: keep it so
  auto in = OIIO::ImageInput::open((d / "rgba.png").string(), &config);
  ASSERT_TRUE(in);
  ASSERT_EQ(in->spec().width, 70);
  ASSERT_EQ(in->spec().nchannels, 4);
  std::vector<std::uint8_t> got(px.size());
  ASSERT_TRUE(in->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, got.data()));
  EXPECT_EQ(got, px);
  in = OIIO::ImageInput::open((d / "grey.png").string());
  ASSERT_TRUE(in);
  ASSERT_EQ(in->spec().format, OIIO::TypeDesc::UINT16);
  std::vector<std::uint16_t> codes(heights.size());
  ASSERT_TRUE(in->read_image(0, 0, 0, 1, OIIO::TypeDesc::UINT16, codes.data()));
  for (std::size_t i = 0; i < codes.size(); ++i) {
    ASSERT_EQ(static_cast<int>(codes[i]) - 32768, static_cast<int>(heights[i])) << i;
  }
  fs::remove_all(d);
}

TEST(TileCodec, RejectsWrongSizesAndCorruptBytes) {
  for (TileEncoding e : {TileEncoding::kRaw, TileEncoding::kDeflate, TileEncoding::kZstd}) {
    const TileFormat f = Format(TileDataType::kFloat32, e);
    EXPECT_THROW(EncodeElevationTile(f, std::vector<float>(10)), std::invalid_argument);
    EncodedTile t = EncodeElevationTile(f, Ramp(f));
    t.bytes.resize(t.bytes.size() / 2);
    EXPECT_THROW(DecodeTile(f, t.bytes, "half"), InputError);
  }
  const TileFormat p = Format(TileDataType::kRgba8, TileEncoding::kPng);
  const std::vector<std::uint8_t> junk(100, 42);
  EXPECT_THROW(DecodeTile(p, junk, "junk"), InputError);
  // A PNG of the wrong size for the manifest.
  const TileFormat small = Format(TileDataType::kRgba8, TileEncoding::kPng, 64, 2);
  const EncodedTile other = EncodeImageryTile(small, std::vector<std::uint8_t>(small.sample_count()));
  EXPECT_THROW(DecodeTile(p, other.bytes, "size"), InputError);
  EXPECT_FALSE(Format(TileDataType::kFloat32, TileEncoding::kPng).valid());
  EXPECT_FALSE(Format(TileDataType::kRgba8, TileEncoding::kRaw).valid());
}

PyramidManifest SampleManifest() {
  PyramidManifest m;
  m.body = "moon";
  m.mapping = "tangent";
  m.mapping_param = 0.8;
  m.format = Format(TileDataType::kInt16, TileEncoding::kPng, 128, 2);
  m.format.scale = 0.25;
  m.format.offset = -3;
  m.max_level = 1;
  m.value_min = -5;
  m.value_max = 12.5;
  m.global = false;
  m.west = 10;
  m.east = 20;
  m.south = -5;
  m.north = 5;
  m.levels = {{0, 1}, {1, 2}};
  m.input_name = "in.tif";
  m.input_size = 1234;
  m.input_crc32 = "0badf00d";
  m.build_options = R"({"filter":"bilinear"})";
  return m;
}

// The message FromJson gives for `json`, or "accepted" (below).
std::string ManifestError(const std::string& json);

TEST(Manifest, JsonRoundTripsAndRejectsOtherVersions) {
  const PyramidManifest m = SampleManifest();
  const std::string json = m.ToJson();
  EXPECT_EQ(json.find("time"), std::string::npos);  // no timestamps
  const PyramidManifest r = PyramidManifest::FromJson(json, "m");
  EXPECT_EQ(r.ToJson(), json);
  EXPECT_EQ(r.GetMapping().ToString(), "tangent(0.8)");
  EXPECT_EQ(r.GetBody(), Body::Moon());
  EXPECT_EQ(r.total_tiles(), 3u);
  // Versions 1 and 2 (the same but for RGB imagery tiles and checksums)
  // are read, and written back as version 3; version 4 is refused.
  for (const char* old : {"\"format_version\": 1", "\"format_version\": 2"}) {
    std::string v = json;
    v.replace(v.find("\"format_version\": 3"), 19, old);
    EXPECT_EQ(PyramidManifest::FromJson(v, "m").format_version, old[18] - '0');
    EXPECT_EQ(PyramidManifest::FromJson(v, "m").ToJson(), json);
  }
  std::string v4 = json;
  v4.replace(v4.find("\"format_version\": 3"), 19, "\"format_version\": 4");
  EXPECT_EQ(ManifestError(v4), "m: format version 4 is not supported (this library reads versions 1 to 3)");
  EXPECT_THROW(PyramidManifest::FromJson("{", "m"), InputError);
  EXPECT_THROW(PyramidManifest::FromJson(R"({"format":"planet-pyramid"})", "m"), InputError);
}

// The message FromJson gives for `json`, or "accepted".
std::string ManifestError(const std::string& json) {
  try {
    PyramidManifest::FromJson(json, "m");
  } catch (const InputError& e) {
    return e.what();
  }
  return "accepted";
}

// SampleManifest's JSON with the text `from` (once) replaced by `to`.
std::string EditedManifest(const std::string& from, const std::string& to) {
  std::string json = SampleManifest().ToJson();
  const std::size_t at = json.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return at == std::string::npos ? json : json.replace(at, from.size(), to);
}

// Regression: integers were read with get<int>(), which
// converts a float such as 1e300 with undefined behaviour, and tile sizes
// were not bounded, so a reader sized its buffers by whatever a file said.
TEST(Manifest, RefusesIntegersOutsideTheirRangesNamingTheField) {
  EXPECT_EQ(ManifestError(EditedManifest("\"tile_size\": 128", "\"tile_size\": 1e300")),
            "m: tile_size must be an integer in 64..1024, got 1e+300");
  EXPECT_EQ(ManifestError(EditedManifest("\"tile_size\": 128", "\"tile_size\": 2048")),
            "m: tile_size must be an integer in 64..1024, got 2048");
  EXPECT_EQ(ManifestError(EditedManifest("\"tile_size\": 128", "\"tile_size\": 100")),
            "m: tile_size must be a power of two in 64..1024, got 100");
  EXPECT_EQ(ManifestError(EditedManifest("\"border\": 2", "\"border\": 0")),
            "m: border must be an integer in 1..4, got 0");
  EXPECT_EQ(ManifestError(EditedManifest("\"format_version\": 3", "\"format_version\": 3.0")),
            "m: format_version must be an integer in 0..1073741824, got 3.0");
  EXPECT_EQ(ManifestError(EditedManifest("\"max_level\": 1", "\"max_level\": -1")),
            "m: max_level must be an integer in 0..30, got -1");
  EXPECT_EQ(ManifestError(EditedManifest("\"tiles\": 2", "\"tiles\": 25")),
            "m: a level's tiles must be an integer in 0..24, got 25");
  EXPECT_EQ(ManifestError(EditedManifest("\"level\": 1", "\"level\": 7")),
            "m: a level's level must be an integer in 0..1, got 7");
  EXPECT_EQ(ManifestError(EditedManifest("\"size\": 1234", "\"size\": -1")),
            "m: input size must be an integer in 0..9223372036854775807, got -1");
  EXPECT_EQ(ManifestError(SampleManifest().ToJson()), "accepted");
}

// Writes three tiles (in the given order) and finishes the store.
void WriteStore(StoreFormat store, const fs::path& staging, const fs::path& out,
                const std::vector<TileKey>& order) {
  const PyramidManifest m = [] {
    PyramidManifest x = SampleManifest();
    x.format = Format(TileDataType::kFloat32, TileEncoding::kDeflate);
    x.global = true;
    x.levels = {{0, 6}};
    x.max_level = 0;
    return x;
  }();
  auto w = TileWriter::Create(store, m.format, staging.string(), false);
  std::vector<std::pair<TileKey, TileValueRange>> ranges;
  for (const TileKey& k : order) {
    std::vector<float> v(m.format.sample_count(), static_cast<float>(k.face()));
    const EncodedTile t = EncodeElevationTile(m.format, v);
    w->Put(k, t);
    ranges.emplace_back(k, t.range);
  }
  w->Flush();  // the archive commits in batches: Has sees committed tiles
  EXPECT_TRUE(w->Has(order.front()));
  w->Finish(m, ranges, out.string());
}

TEST(Stores, BothFormatsReadBackTheSameTilesAndArchivesIgnoreInsertionOrder) {
  const fs::path d = TempDir("formats");
  std::vector<TileKey> keys;
  for (Face f = 0; f < 6; ++f) keys.emplace_back(f, 0, 0, 0);
  std::vector<TileKey> reversed(keys.rbegin(), keys.rend());
  WriteStore(StoreFormat::kDirectory, d / "dir.partial", d / "dir", keys);
  WriteStore(StoreFormat::kArchive, d / "a.partial", d / "a.sqlite", keys);
  WriteStore(StoreFormat::kArchive, d / "b.partial", d / "b.sqlite", reversed);
  EXPECT_FALSE(fs::exists(d / "dir.partial"));
  EXPECT_FALSE(fs::exists(d / "a.partial"));
  EXPECT_EQ(FileBytes(d / "a.sqlite"), FileBytes(d / "b.sqlite"));
  for (const std::string name : {"dir", "a.sqlite"}) {
    auto s = TileStore::Open((d / name).string());
    EXPECT_EQ(s->format(), name == "dir" ? StoreFormat::kDirectory : StoreFormat::kArchive);
    const auto ids = s->TileIds(0);
    ASSERT_EQ(ids.size(), 6u);
    EXPECT_TRUE(std::is_sorted(ids.begin(), ids.end()));
    for (const TileKey& k : keys) {
      const auto img = s->ReadTile(k);
      ASSERT_TRUE(img) << name << " " << k.ToString();
      EXPECT_EQ(img->at(3, 5), static_cast<float>(k.face()));
      const auto r = s->ValueRange(k);
      ASSERT_TRUE(r);
      EXPECT_EQ(r->min, static_cast<float>(k.face()));
    }
    EXPECT_FALSE(s->ReadTile(TileKey(0, 1, 0, 0)));
    EXPECT_TRUE(s->TileIds(1).empty());
  }
  EXPECT_THROW(TileStore::Open((d / "missing").string()), InputError);
  std::ofstream((d / "junk.bin").string()) << "not a pyramid";
  EXPECT_THROW(TileStore::Open((d / "junk.bin").string()), InputError);
  fs::remove_all(d);
}

// Runs `sql` on the SQLite file at `path`.
void ExecSql(const fs::path& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err), SQLITE_OK) << (err ? err : "");
  sqlite3_free(err);
  sqlite3_close(db);
}

// Regression: rows whose id is no tile (or a tile of another
// level than the row says) were listed by TileIds, and a reader turning ids
// into keys threw std::invalid_argument; a NULL manifest value was read
// through a null pointer.
TEST(Stores, ArchiveReaderSkipsRowsThatAreNoTileAndRefusesANullManifest) {
  const fs::path d = TempDir("hostile");
  std::vector<TileKey> keys;
  for (Face f = 0; f < 6; ++f) keys.emplace_back(f, 0, 0, 0);
  WriteStore(StoreFormat::kArchive, d / "a.partial", d / "a.sqlite", keys);
  ExecSql(d / "a.sqlite",
          "INSERT INTO tiles (id, level, data, crc32) VALUES (0, 0, x'00', 0), (" +
              std::to_string(static_cast<std::int64_t>(TileKey(1, 1, 0, 0).id())) +
              ", 0, x'00', 0)");
  {
    auto s = TileStore::Open((d / "a.sqlite").string());
    const auto ids = s->TileIds(0);
    EXPECT_EQ(ids.size(), 6u);
    for (std::uint64_t id : ids) EXPECT_EQ(TileKey::FromId(id).level(), 0);
  }
  // A file with the archive's tables but a NULL manifest (no NOT NULL).
  ExecSql(d / "null.sqlite",
          "CREATE TABLE metadata (name TEXT, value TEXT); INSERT INTO metadata VALUES "
          "('manifest', NULL); CREATE TABLE tiles (id INTEGER PRIMARY KEY, level INTEGER, data "
          "BLOB, min REAL, max REAL)");
  try {
    TileStore::Open((d / "null.sqlite").string());
    ADD_FAILURE() << "a NULL manifest was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "'" + (d / "null.sqlite").string() + "': the archive has no manifest");
  }
  fs::remove_all(d);
}

TEST(Stores, ArchiveResumeKeepsCommittedTiles) {
  const fs::path d = TempDir("resume");
  const TileFormat f = Format(TileDataType::kFloat32, TileEncoding::kRaw);
  {
    auto w = TileWriter::Create(StoreFormat::kArchive, f, (d / "s").string(), false);
    w->Put(TileKey(2, 0, 0, 0), EncodeElevationTile(f, std::vector<float>(f.sample_count(), 1)));
    w->Flush();
    w->Put(TileKey(3, 0, 0, 0), EncodeElevationTile(f, std::vector<float>(f.sample_count(), 1)));
    // destroyed without Flush: tile 3 was never committed
  }
  auto w = TileWriter::Create(StoreFormat::kArchive, f, (d / "s").string(), true);
  EXPECT_TRUE(w->Has(TileKey(2, 0, 0, 0)));
  EXPECT_FALSE(w->Has(TileKey(3, 0, 0, 0)));
  fs::remove_all(d);
}

// A partition's writer: its staged tiles are taken over by the merge's.
TEST(Stores, WritersImportTilesAnotherWriterStaged) {
  const fs::path d = TempDir("import");
  const TileFormat f = Format(TileDataType::kFloat32, TileEncoding::kRaw);
  const EncodedTile one = EncodeElevationTile(f, std::vector<float>(f.sample_count(), 1));
  const EncodedTile two = EncodeElevationTile(f, std::vector<float>(f.sample_count(), 2));
  for (StoreFormat store : {StoreFormat::kDirectory, StoreFormat::kArchive}) {
    const fs::path part = d / (std::string(StoreFormatName(store)) + "-part");
    const fs::path main = d / (std::string(StoreFormatName(store)) + "-main");
    {
      auto w = TileWriter::Create(store, f, part.string(), false);
      w->Put(TileKey(1, 1, 0, 1), two);
      w->Put(TileKey(2, 0, 0, 0), two);
      w->Flush();
    }
    // A leftover of an interrupted write there is not a tile.
    if (store == StoreFormat::kDirectory) {
      std::ofstream(part / "tiles/1/1/0/1.f32.tmp-123") << "half";
    }
    auto w = TileWriter::Create(store, f, main.string(), false);
    w->Put(TileKey(2, 0, 0, 0), one);
    w->Flush();
    w->Import(part.string());
    w->Import((d / "nothing-staged").string());
    EXPECT_TRUE(w->Has(TileKey(1, 1, 0, 1))) << StoreFormatName(store);
    EXPECT_EQ(w->ReadStaged(TileKey(2, 0, 0, 0)), two.bytes) << StoreFormatName(store);
    PyramidManifest m;
    m.format = f;
    m.max_level = 1;
    m.levels = {{0, 1}, {1, 1}};
    m.global = false;
    w->Finish(m, {}, (d / StoreFormatName(store)).string());
    const auto read = TileStore::Open((d / StoreFormatName(store)).string());
    EXPECT_EQ(read->ReadBytes(TileKey(1, 1, 0, 1)), two.bytes);
    EXPECT_EQ(read->TileIds(1).size(), 1u);
  }
  // Without resume a directory writer still sees the tiles staged there and
  // leaves other files (another partition's writes in flight) alone.
  const fs::path shared = d / "shared";
  TileWriter::Create(StoreFormat::kDirectory, f, shared.string(), false)
      ->Put(TileKey(0, 0, 0, 0), one);
  std::ofstream(shared / "tiles/0/0/0/1.f32.tmp-456") << "in flight";
  auto again = TileWriter::Create(StoreFormat::kDirectory, f, shared.string(), false);
  EXPECT_TRUE(again->Has(TileKey(0, 0, 0, 0)));
  EXPECT_TRUE(fs::exists(shared / "tiles/0/0/0/1.f32.tmp-456"));
  fs::remove_all(d);
}

TEST(Stores, DirectoryPathsFollowTheKey) {
  EXPECT_EQ(DirectoryTilePath(TileKey(4, 3, 5, 2), Format(TileDataType::kFloat32, TileEncoding::kDeflate)),
            "tiles/4/3/5/2.f32z");
  EXPECT_EQ(DirectoryTilePath(TileKey(0, 0, 0, 0), Format(TileDataType::kRgba8, TileEncoding::kPng)),
            "tiles/0/0/0/0.png");
}

}  // namespace
}  // namespace planet
