// What a TileStore reader may rely on (docs/formats.md, "Publication" and
// "Integrity"; docs/server.md, "Safety"): one generation per open store
// whatever is published meanwhile, retired generations removed only when
// no reader holds them, every tile checked against the index, nothing read
// through a symbolic link or from a file that is not a regular one, and
// version 1 and 2 pyramids still read.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "planet/store.h"
#include "publish.h"

namespace planet {
namespace {

namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() /
                     ("planet_safety_" + std::to_string(getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

PyramidManifest LevelZeroManifest() {
  PyramidManifest m;
  m.body = "sphere";
  m.format.layout = {64, 1};
  m.format.type = TileDataType::kFloat32;
  m.format.encoding = TileEncoding::kRaw;
  m.global = true;
  m.min_level = m.max_level = 0;
  m.levels = {{0, 6}};
  m.input_name = "test";
  m.input_crc32 = "00000000";
  return m;
}

// Publishes the six level-0 tiles, every sample `value` (plus the face), as
// the pyramid at `out` through a writer staging in `out`.partial.
void Publish(StoreFormat store, const fs::path& out, float value) {
  PyramidManifest m = LevelZeroManifest();
  m.value_min = value;
  m.value_max = value + 5;
  auto w = TileWriter::Create(store, m.format, out.string() + ".partial", false);
  std::vector<std::pair<TileKey, TileValueRange>> ranges;
  for (Face f = 0; f < kFaceCount; ++f) {
    const TileKey k(f, 0, 0, 0);
    const EncodedTile t =
        EncodeElevationTile(m.format, std::vector<float>(m.format.sample_count(), value + f));
    w->Put(k, t);
    ranges.emplace_back(k, t.range);
  }
  w->Finish(m, ranges, out.string());
}

float FirstSample(const TileStore& s, Face f) { return s.ReadTile(TileKey(f, 0, 0, 0))->values[0]; }

TileReadError::Kind ReadErrorKind(const TileStore& s, const TileKey& k, std::string* what) {
  try {
    s.Read(k);
  } catch (const TileReadError& e) {
    *what = e.what();
    return e.kind();
  }
  ADD_FAILURE() << "tile " << k.ToString() << " was read";
  return TileReadError::Kind::kUnavailable;
}

std::vector<std::string> Retired(const fs::path& p) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(p.parent_path())) {
    const std::string n = e.path().filename().string();
    if (n.rfind(p.filename().string() + ".retired-", 0) == 0) names.push_back(n);
  }
  return names;
}

class Publication : public ::testing::TestWithParam<StoreFormat> {};

TEST_P(Publication, AnOpenStoreKeepsReadingItsGenerationAcrossAPublication) {
  const fs::path d = TempDir(std::string("publish_") + StoreFormatName(GetParam()));
  const fs::path p = d / "pyr";
  Publish(GetParam(), p, 100);
  auto old_store = TileStore::Open(p.string());
  EXPECT_FALSE(old_store->Superseded());
  const std::string old_generation = old_store->generation();
  ASSERT_EQ(old_generation.size(), 8u);
  Publish(GetParam(), p, 200);  // the path now holds the next generation
  EXPECT_TRUE(old_store->Superseded());
  for (Face f = 0; f < kFaceCount; ++f) EXPECT_EQ(FirstSample(*old_store, f), 100 + f);
  const auto new_store = TileStore::Open(p.string());
  EXPECT_NE(new_store->generation(), old_generation);
  EXPECT_FALSE(new_store->Superseded());
  for (Face f = 0; f < kFaceCount; ++f) EXPECT_EQ(FirstSample(*new_store, f), 200 + f);
  EXPECT_FALSE(fs::exists(p.string() + ".partial"));
  if (GetParam() == StoreFormat::kDirectory) {
    // The old tree is retired beside the path, and kept while it is read
    // (even past its grace period), then removed.
    ASSERT_EQ(Retired(p).size(), 1u);
    EXPECT_EQ(detail::SweepRetiredGenerations(p, std::chrono::seconds(0)), 0);
    EXPECT_EQ(Retired(p).size(), 1u);
    EXPECT_EQ(FirstSample(*old_store, 3), 103);
    // Not before its grace period, even with no reader.
    old_store.reset();
    EXPECT_EQ(detail::SweepRetiredGenerations(p), 0);
    EXPECT_EQ(detail::SweepRetiredGenerations(p, std::chrono::seconds(0)), 1);
    EXPECT_TRUE(Retired(p).empty());
  } else {
    // An archive is one file: the old one is unlinked at once and lives on
    // for its open readers.
    EXPECT_TRUE(Retired(p).empty());
  }
  fs::remove_all(d);
}

TEST_P(Publication, RepeatedPublicationsNeverLeaveThePathMissing) {
  const fs::path d = TempDir(std::string("repeat_") + StoreFormatName(GetParam()));
  const fs::path p = d / "pyr";
  Publish(GetParam(), p, 0);
  std::atomic<bool> done{false};
  std::atomic<int> opened{0}, missing{0}, mixed{0};
  std::thread reader([&] {
    while (!done) {
      try {
        const auto s = TileStore::Open(p.string());
        // One generation: every face holds the same base value.
        const float base = FirstSample(*s, 0);
        for (Face f = 1; f < kFaceCount; ++f) {
          if (FirstSample(*s, f) != base + f) ++mixed;
        }
        ++opened;
      } catch (const InputError&) {
        ++missing;
      }
    }
  });
  for (int k = 1; k <= 20; ++k) Publish(GetParam(), p, static_cast<float>(k * 10));
  done = true;
  reader.join();
  EXPECT_GT(opened.load(), 0);
  EXPECT_EQ(missing.load(), 0);
  EXPECT_EQ(mixed.load(), 0);
  fs::remove_all(d);
}

INSTANTIATE_TEST_SUITE_P(BothStores, Publication,
                         ::testing::Values(StoreFormat::kDirectory, StoreFormat::kArchive),
                         [](const auto& param) { return std::string(StoreFormatName(param.param)); });

TEST(Integrity, TilesThatDisagreeWithTheIndexAreCorrupt) {
  const fs::path d = TempDir("integrity");
  const fs::path dir = d / "dir", archive = d / "a.sqlite";
  Publish(StoreFormat::kDirectory, dir, 5);
  Publish(StoreFormat::kArchive, archive, 5);
  const TileKey key(2, 0, 0, 0);
  const fs::path tile = dir / DirectoryTilePath(key, LevelZeroManifest().format);
  {
    std::fstream f(tile, std::ios::binary | std::ios::in | std::ios::out);
    f.seekp(1000);
    f.put('\x7f');
  }
  std::string what;
  {
    const auto s = TileStore::Open(dir.string());
    EXPECT_EQ(ReadErrorKind(*s, key, &what), TileReadError::Kind::kCorrupt);
    EXPECT_EQ(what.rfind("tile 2/0/0/0 of '" + dir.string() + "' is corrupt: 17424 bytes with CRC-32 ", 0),
              0u)
        << what;
    EXPECT_TRUE(s->Read(TileKey(1, 0, 0, 0)));  // the others are fine
  }
  fs::resize_file(tile, 100);
  {
    const auto s = TileStore::Open(dir.string());
    EXPECT_EQ(ReadErrorKind(*s, key, &what), TileReadError::Kind::kCorrupt);
    EXPECT_NE(what.find("100 bytes with CRC-32"), std::string::npos) << what;
  }
  fs::remove(tile);
  {
    const auto s = TileStore::Open(dir.string());
    EXPECT_EQ(ReadErrorKind(*s, key, &what), TileReadError::Kind::kUnavailable);
    EXPECT_EQ(what, "tile 2/0/0/0 of pyramid '" + dir.string() + "' is in its index but its file '" +
                        tile.string() + "' is missing");
  }
  // An archive row whose bytes changed.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(archive.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db,
                         ("UPDATE tiles SET data = zeroblob(17424) WHERE id = " +
                          std::to_string(static_cast<std::int64_t>(key.id())))
                             .c_str(),
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  {
    const auto s = TileStore::Open(archive.string());
    EXPECT_EQ(ReadErrorKind(*s, key, &what), TileReadError::Kind::kCorrupt);
    EXPECT_NE(what.find("is corrupt: 17424 bytes with CRC-32"), std::string::npos) << what;
  }
  fs::remove_all(d);
}

// Every way a directory's file could lead elsewhere or block: each is
// refused, promptly, and none is read.
TEST(Beneath, SymlinksAndFilesThatAreNotRegularAreRefused) {
  const fs::path d = TempDir("beneath");
  const fs::path p = d / "pyr";
  Publish(StoreFormat::kDirectory, p, 1);
  const TileFormat f = LevelZeroManifest().format;
  auto tile_path = [&](Face face) { return p / DirectoryTilePath(TileKey(face, 0, 0, 0), f); };
  fs::remove(tile_path(0));
  fs::create_symlink("/etc/passwd", tile_path(0));
  fs::remove(tile_path(1));
  ASSERT_EQ(mkfifo(tile_path(1).c_str(), 0644), 0);
  fs::remove(tile_path(2));
  fs::create_symlink("/dev/zero", tile_path(2));
  {
    // Larger than MaxTileBytes (sparse: no disk used).
    fs::remove(tile_path(3));
    std::ofstream(tile_path(3)).close();
    fs::resize_file(tile_path(3), MaxTileBytes(f) + 1);
  }
  fs::remove(tile_path(4));
  fs::create_directories(tile_path(4));
  fs::remove(tile_path(5));
  fs::create_symlink(d / "nothing-here", tile_path(5));
  const auto s = TileStore::Open(p.string());
  const auto start = std::chrono::steady_clock::now();
  const std::pair<Face, std::string> cases[] = {
      {0, "a symbolic link is on its path"}, {1, "it is a FIFO"},
      {2, "a symbolic link is on its path"}, {3, std::to_string(MaxTileBytes(f) + 1) + " bytes exceed"},
      {4, "it is a directory"},             {5, "a symbolic link is on its path"},
  };
  for (const auto& [face, why] : cases) {
    std::string what;
    EXPECT_EQ(ReadErrorKind(*s, TileKey(face, 0, 0, 0), &what), TileReadError::Kind::kRefused)
        << "face " << int(face);
    EXPECT_EQ(what.rfind("refusing to read '" + tile_path(face).string() + "': " + why, 0), 0u)
        << what;
  }
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(1));  // no wait on the FIFO
  // A symbolic link as a directory on the way (tiles/3 -> a copy elsewhere).
  const fs::path elsewhere = d / "elsewhere";
  fs::copy(p / "tiles" / "3", elsewhere, fs::copy_options::recursive);
  fs::remove_all(p / "tiles" / "3");
  fs::create_directory_symlink(elsewhere, p / "tiles" / "3");
  std::string what;
  const auto again = TileStore::Open(p.string());
  EXPECT_EQ(ReadErrorKind(*again, TileKey(3, 0, 0, 0), &what), TileReadError::Kind::kRefused);
  EXPECT_NE(what.find("a symbolic link is on its path"), std::string::npos) << what;
  // The manifest itself through a link: the pyramid does not open.
  fs::rename(p / "manifest.json", d / "manifest.json");
  fs::create_symlink(d / "manifest.json", p / "manifest.json");
  try {
    TileStore::Open(p.string());
    ADD_FAILURE() << "a linked manifest was read";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "cannot read '" + (p / "manifest.json").string() +
                                         "': a symbolic link is on its path");
  }
  fs::remove_all(d);
}

// Pyramids written before version 3 (no sizes and checksums in the index)
// still read: a directory's tile_ranges.tsv, an archive without crc32.
TEST(OldVersions, Version2PyramidsStillRead) {
  const fs::path d = TempDir("v2");
  const fs::path dir = d / "dir", archive = d / "a.sqlite";
  Publish(StoreFormat::kDirectory, dir, 7);
  Publish(StoreFormat::kArchive, archive, 7);
  auto v2_manifest = [](std::string json) {
    json.replace(json.find("\"format_version\": 3"), 19, "\"format_version\": 2");
    return json;
  };
  {
    std::ifstream in(dir / "manifest.json");
    const std::string json((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(dir / "manifest.json") << v2_manifest(json);
    std::ofstream ranges(dir / "tile_ranges.tsv");
    for (Face f = 0; f < kFaceCount; ++f) {
      ranges << TileKey(f, 0, 0, 0).ToString() << "\t" << 7 + f << "\t" << 7 + f << "\n";
    }
    fs::remove(dir / "tile_index.tsv");
  }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(archive.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "SELECT value FROM metadata WHERE name = 'manifest'", -1, &st,
                               nullptr),
            SQLITE_OK);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  const std::string json = v2_manifest(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)));
  sqlite3_finalize(st);
  ASSERT_EQ(sqlite3_prepare_v2(db, "UPDATE metadata SET value = ? WHERE name = 'manifest'", -1,
                               &st, nullptr),
            SQLITE_OK);
  sqlite3_bind_text(st, 1, json.c_str(), -1, SQLITE_TRANSIENT);
  ASSERT_EQ(sqlite3_step(st), SQLITE_DONE);
  sqlite3_finalize(st);
  ASSERT_EQ(sqlite3_exec(db, "ALTER TABLE tiles DROP COLUMN crc32; UPDATE metadata SET value = '2' "
                             "WHERE name = 'version'",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  for (const fs::path& p : {dir, archive}) {
    const auto s = TileStore::Open(p.string());
    EXPECT_EQ(s->manifest().format_version, 2) << p;
    EXPECT_EQ(s->TileIds(0).size(), 6u) << p;
    for (Face f = 0; f < kFaceCount; ++f) EXPECT_EQ(FirstSample(*s, f), 7 + f) << p;
    EXPECT_EQ(s->ValueRange(TileKey(4, 0, 0, 0))->max, 11.0f) << p;
    EXPECT_FALSE(s->Read(TileKey(0, 1, 0, 0))) << p;  // a level it lacks
  }
  fs::remove_all(d);
}

}  // namespace
}  // namespace planet
