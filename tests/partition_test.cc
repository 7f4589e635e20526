// Partitioned builds: the plan, byte identity of merged partitions with the
// single-process build (float32, int16, imagery; global and regional;
// directory and archive; 1, 2, 3, 5 partitions; the deepest subtrees the
// borders allow), restarts, refusals and status.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>

#include "planet/pyramid.h"
#include "temp_dir.h"
#include "test_geotiff.h"

namespace planet {
namespace {

namespace fs = std::filesystem;

TEST(PartitionPlan, SubtreesAreAsDeepAsBordersAllow) {
  EXPECT_EQ(MaxPartitionDepth({256, 1}), 8);
  EXPECT_EQ(MaxPartitionDepth({64, 4}), 4);   // 4 * 16 = 64
  EXPECT_EQ(MaxPartitionDepth({64, 3}), 4);   // 3 * 16 = 48 <= 64 < 96
  EXPECT_EQ(MaxPartitionDepth({1024, 1}), 10);
}

TEST(PartitionPlan, ParsesIndexOfCount) {
  const PyramidPartition p = ParsePartition("2/8");
  EXPECT_EQ(p.index, 2);
  EXPECT_EQ(p.count, 8);
  EXPECT_EQ(ParsePartition("1/1").count, 1);
  for (const char* bad : {"0/3", "4/3", "a/3", "3", "1/0", "1/70000", "1/ 2", "/2", "1/", "-1/2",
                          "1/2x", ""}) {
    EXPECT_THROW(ParsePartition(bad), std::invalid_argument) << bad;
  }
}

TEST(PartitionPlan, RunsAreContiguousBalancedAndDeterministic) {
  const auto global = PyramidTiles(Body(), Mapping(), Extent{}, true, 3);
  // Eight units per partition at the coarsest level that has them.
  EXPECT_EQ(PlanPartitions(global, {256, 1}, 1).unit_level, 1);  // 6 < 8 <= 24
  EXPECT_EQ(PlanPartitions(global, {256, 1}, 3).unit_level, 1);  // 24 units
  EXPECT_EQ(PlanPartitions(global, {256, 1}, 5).unit_level, 2);  // 40 > 24: 96 units
  EXPECT_EQ(PlanPartitions(global, {256, 1}, 100).unit_level, 3);  // none has 800: the deepest
  // No coarser than the border allows: 64-pixel tiles with 4-pixel borders
  // allow 4 levels, so level 5's units are at level 1 at least.
  const auto deep = PyramidTiles(Body(), Mapping(), Extent{}, true, 5);
  EXPECT_EQ(PlanPartitions(deep, {64, 4}, 1).unit_level, 1);
  EXPECT_EQ(PlanPartitions(deep, {64, 4}, 1, 5).unit_level, 5);
  EXPECT_THROW(PlanPartitions(deep, {64, 4}, 1, 0), std::invalid_argument);
  EXPECT_THROW(PlanPartitions(deep, {64, 4}, 1, 6), std::invalid_argument);
  EXPECT_THROW(PlanPartitions(deep, {64, 4}, 0), std::invalid_argument);

  const auto regional = PyramidTiles(Body(), Mapping(MappingMethod::kQsc),
                                     Extent{30, 20, 90, 60}, false, 4);
  for (int count : {1, 2, 3, 5, 7}) {
    const PartitionPlan plan = PlanPartitions(regional, {64, 1}, count);
    ASSERT_EQ(plan.first.size(), static_cast<std::size_t>(count) + 1);
    EXPECT_EQ(plan.first.front(), 0u);
    EXPECT_EQ(plan.first.back(), regional[plan.unit_level].size());
    std::uint64_t total = 0, heaviest_unit = 0;
    for (const TileKey& u : regional[plan.unit_level]) {
      std::uint64_t w = 0;
      for (const TileKey& t : regional[4]) w += u.Contains(t);
      heaviest_unit = std::max(heaviest_unit, w);
    }
    for (int p = 0; p < count; ++p) {
      EXPECT_LE(plan.first[p], plan.first[p + 1]);
      std::uint64_t w = 0;
      for (std::size_t u = plan.first[p]; u < plan.first[p + 1]; ++u) {
        for (const TileKey& t : regional[4]) w += regional[plan.unit_level][u].Contains(t);
      }
      EXPECT_EQ(w, plan.weight[p]) << count << " " << p;
      total += w;
    }
    EXPECT_EQ(total, regional[4].size());
    // Each run is within one unit of the even share.
    for (int p = 0; p < count; ++p) {
      EXPECT_LE(std::fabs(static_cast<double>(plan.weight[p]) -
                          static_cast<double>(total) / count),
                static_cast<double>(heaviest_unit))
          << count << " " << p;
    }
    const PartitionPlan again = PlanPartitions(regional, {64, 1}, count);
    EXPECT_EQ(again.first, plan.first);
    EXPECT_EQ(again.unit_level, plan.unit_level);
  }
}

// Every file under `root` (or the file itself) with its bytes.
std::map<std::string, std::string> Contents(const fs::path& root) {
  return testing::TreeContents(root);
}

PyramidPartition Part(int index, int count, std::optional<int> unit_level = std::nullopt) {
  PyramidPartition p;
  p.index = index;
  p.count = count;
  p.unit_level = unit_level;
  return p;
}

class PartitionedBuild : public testing::TempDirTest {
 protected:
  // A global float32 raster (1 degree) with a no-data hole across tile and
  // face edges.
  std::string GlobalElevation() {
    testing::TestTiff tif;
    tif.width = 360;
    tif.height = 180;
    tif.west = -180;
    tif.north = 90;
    tif.lon_step = tif.lat_step = 1;
    tif.nodata = "-9999";
    for (int j = 0; j < tif.height; ++j) {
      for (int i = 0; i < tif.width; ++i) {
        const bool hole = i >= 200 && i < 250 && j >= 50 && j < 80;
        tif.values.push_back(hole ? -9999 : 1000 * std::sin(i * 0.07) * std::cos(j * 0.05) + j);
      }
    }
    const std::string path = Path("global.tif");
    testing::WriteTestTiff(path, tif);
    return path;
  }
  // A regional raster, lon 30..90, lat 20..60: across faces 0, 2 and 4.
  std::string RegionalElevation() {
    testing::TestTiff tif;
    tif.width = 120;
    tif.height = 80;
    tif.west = 30;
    tif.north = 60;
    tif.lon_step = tif.lat_step = 0.5;
    for (int j = 0; j < tif.height; ++j) {
      for (int i = 0; i < tif.width; ++i) tif.values.push_back(50 * std::sin(i * 0.3) - j);
    }
    const std::string path = Path("regional.tif");
    testing::WriteTestTiff(path, tif);
    return path;
  }
  // Global RGBA imagery whose alpha varies (and is 0 in places).
  std::string GlobalImagery() {
    testing::TestTiff tif;
    tif.width = 256;
    tif.height = 128;
    tif.channels = 4;
    tif.bits = 8;
    tif.sample_format = SAMPLEFORMAT_UINT;
    tif.west = -180;
    tif.north = 90;
    tif.lon_step = tif.lat_step = 360.0 / 256;
    for (int j = 0; j < tif.height; ++j) {
      for (int i = 0; i < tif.width; ++i) {
        tif.values.push_back((i * 7) % 256);
        tif.values.push_back((j * 13) % 256);
        tif.values.push_back((i * j) % 256);
        tif.values.push_back(i % 50 < 5 ? 0 : (i + j) % 256);
      }
    }
    const std::string path = Path("rgba.tif");
    testing::WriteTestTiff(path, tif);
    return path;
  }

  BuildResult Build(const std::string& input, PyramidBuildOptions o, const std::string& output,
                    std::optional<PyramidPartition> partition = std::nullopt) {
    auto source = RasterSource::Open(input);
    o.input_path = input;
    o.output = Path(output);
    o.partition = partition;
    o.imagery = source->spec().imagery;
    return BuildPyramid(*source, Body(), Mapping(MappingMethod::kQsc), o);
  }

  // The single build and, for each count, every partition then the merge:
  // the same files, byte for byte.
  void ExpectMergedEqualsSingle(const std::string& input, PyramidBuildOptions o,
                                const std::vector<int>& counts,
                                std::optional<int> unit_level = std::nullopt,
                                const std::string& prefix = "") {
    for (StoreFormat store : {StoreFormat::kDirectory, StoreFormat::kArchive}) {
      o.store = store;
      const std::string tag = prefix + StoreFormatName(store);
      Build(input, o, "single-" + tag);
      const auto want = Contents(Path("single-" + tag));
      ASSERT_GT(want.size(), 0u);
      for (int count : counts) {
        const std::string out = "merged-" + tag + "-" + std::to_string(count);
        std::uint64_t halo = 0;
        for (int i = 1; i <= count; ++i) {
          const BuildResult r = Build(input, o, out, Part(i, count, unit_level));
          ASSERT_TRUE(r.plan);
          if (unit_level) {
            EXPECT_EQ(r.plan->unit_level, *unit_level);
          }
          halo += r.halo_tiles;
        }
        if (count > 1) {
          EXPECT_GT(halo, 0u);
        }
        PyramidMergeOptions mo;
        mo.output = Path(out);
        mo.threads = 2;
        MergePyramidPartitions(mo);
        EXPECT_FALSE(fs::exists(StagingPath(Path(out))));
        EXPECT_FALSE(fs::exists(PartitionsPath(Path(out))));
        const auto got = Contents(Path(out));
        EXPECT_EQ(got.size(), want.size()) << tag << " " << count;
        std::size_t differ = 0;
        for (const auto& [name, bytes] : want) {
          const auto it = got.find(name);
          if (it == got.end() || it->second != bytes) {
            if (++differ <= 5) ADD_FAILURE() << tag << " " << count << ": " << name << " differs";
          }
        }
        EXPECT_EQ(differ, 0u) << tag << " " << count;
      }
    }
  }
};

PyramidBuildOptions Small(int tile_size = 64, int border = 1, int max_level = 3) {
  PyramidBuildOptions o;
  o.layout = {tile_size, border};
  o.max_level = max_level;
  o.threads = 2;
  return o;
}

TEST_F(PartitionedBuild, Float32GlobalMergesToTheSingleBuild) {
  ExpectMergedEqualsSingle(GlobalElevation(), Small(), {1, 2, 3, 5});
}

TEST_F(PartitionedBuild, Int16RegionalMergesToTheSingleBuild) {
  PyramidBuildOptions o = Small(64, 2, 4);
  o.elevation_type = TileDataType::kInt16;
  o.encoding = TileEncoding::kPng;
  o.scale = 0.25;
  o.memory_budget = 1;  // interiors in temporary files
  ExpectMergedEqualsSingle(RegionalElevation(), o, {1, 2, 3, 5});
}

TEST_F(PartitionedBuild, ImageryMergesToTheSingleBuild) {
  PyramidBuildOptions o = Small(64, 1, 2);
  o.encoding = TileEncoding::kPng;
  ExpectMergedEqualsSingle(GlobalImagery(), o, {2, 3, 5});
}

// Subtrees as deep as the border allows (4-pixel borders of 64-pixel tiles:
// 4 levels, the halo's needed strip a whole tile wide at the deepest level;
// the region's three level-0 tiles are the units), and units at the
// deepest level (the merge builds every level above).
TEST_F(PartitionedBuild, DeepestAndShallowestUnitsMergeToTheSingleBuild) {
  ExpectMergedEqualsSingle(RegionalElevation(), Small(64, 4, 4), {2, 3}, 0, "deepest-");
  ExpectMergedEqualsSingle(GlobalElevation(), Small(64, 4, 2), {3}, 2, "shallowest-");
}

TEST_F(PartitionedBuild, APartitionThatDiedIsRunAgainToTheSameBytes) {
  const std::string input = GlobalElevation();
  PyramidBuildOptions o = Small();
  Build(input, o, "single");
  // Partition 1 of 2 dies part-way (its progress callback throws).
  PyramidBuildOptions dying = o;
  dying.progress = [](const BuildProgress& p) {
    if (p.done > 40) throw std::runtime_error("killed");
  };
  EXPECT_THROW(Build(input, dying, "out", Part(1, 2)), std::runtime_error);
  PartitionedBuildStatus st = ReadPartitionedBuildStatus(Path("out"));
  ASSERT_EQ(st.sets.size(), 1u);
  EXPECT_EQ(st.sets[0].count, 2);
  EXPECT_EQ(st.sets[0].started, (std::vector<char>{1, 0}));
  EXPECT_EQ(st.sets[0].done, (std::vector<char>{0, 0}));
  EXPECT_FALSE(st.finished);
  EXPECT_TRUE(st.staged);
  // The merge names what is missing.
  PyramidMergeOptions mo;
  mo.output = Path("out");
  try {
    MergePyramidPartitions(mo);
    ADD_FAILURE() << "merged with partitions missing";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("2 of 2 partitions"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("(1, 2)"), std::string::npos) << e.what();
  }
  // Run again: the tiles it wrote are kept, the rest made.
  const BuildResult again = Build(input, o, "out", Part(1, 2));
  EXPECT_GT(again.tiles_skipped, 0u);
  EXPECT_GT(again.tiles_written, 0u);
  EXPECT_FALSE(again.already_complete);
  // Once done, running it again does nothing.
  const BuildResult done = Build(input, o, "out", Part(1, 2));
  EXPECT_TRUE(done.already_complete);
  EXPECT_EQ(done.tiles_written, 0u);
  st = ReadPartitionedBuildStatus(Path("out"));
  EXPECT_EQ(st.sets[0].done, (std::vector<char>{1, 0}));
  EXPECT_EQ(st.sets[0].done_count(), 1);
  Build(input, o, "out", Part(2, 2));
  EXPECT_EQ(ReadPartitionedBuildStatus(Path("out")).sets[0].done_count(), 2);
  const BuildResult merged = MergePyramidPartitions(mo);
  EXPECT_EQ(merged.manifest.total_tiles(), 6u + 24 + 96 + 384);
  EXPECT_TRUE(Contents(Path("single")) == Contents(Path("out")));
  st = ReadPartitionedBuildStatus(Path("out"));
  EXPECT_TRUE(st.finished);
  EXPECT_FALSE(st.staged);
  EXPECT_TRUE(st.sets.empty());
  // Merging again: already merged.
  EXPECT_TRUE(MergePyramidPartitions(mo).already_complete);
}

TEST_F(PartitionedBuild, RefusesMixedBuildsAndExistingOutputs) {
  const std::string input = GlobalElevation();
  PyramidBuildOptions o = Small(64, 1, 2);
  Build(input, o, "out", Part(1, 2));
  // Another option, same output: refused (it would mix tiles).
  PyramidBuildOptions other = o;
  other.layout.border = 2;
  EXPECT_THROW(Build(input, other, "out", Part(2, 2)), std::invalid_argument);
  // Partitions of two counts: the merge asks which.
  Build(input, o, "out", Part(2, 2));
  Build(input, o, "out", Part(1, 3));
  PyramidMergeOptions mo;
  mo.output = Path("out");
  EXPECT_THROW(MergePyramidPartitions(mo), std::invalid_argument);
  mo.partitions = 4;
  EXPECT_THROW(MergePyramidPartitions(mo), std::invalid_argument);
  mo.partitions = 2;
  MergePyramidPartitions(mo);
  // A finished pyramid is replaced only with force, by partitions and merge.
  EXPECT_THROW(Build(input, o, "out", Part(1, 1)), std::invalid_argument);
  o.force = true;
  Build(input, o, "out", Part(1, 1));
  mo.partitions.reset();
  EXPECT_THROW(MergePyramidPartitions(mo), std::invalid_argument);
  mo.force = true;
  MergePyramidPartitions(mo);
  o.force = false;
  Build(input, o, "single");
  EXPECT_TRUE(Contents(Path("single")) == Contents(Path("out")));
}

TEST_F(PartitionedBuild, TheMergeRefusesWhenStagedTilesAreGone) {
  const std::string input = GlobalElevation();
  PyramidBuildOptions o = Small(64, 1, 2);
  Build(input, o, "out", Part(1, 2));
  Build(input, o, "out", Part(2, 2));
  fs::remove_all(StagingPath(Path("out")));
  PyramidMergeOptions mo;
  mo.output = Path("out");
  EXPECT_THROW(MergePyramidPartitions(mo), std::invalid_argument);
  EXPECT_FALSE(fs::exists(Path("out")));
  // Running the partitions again is not enough (they are done); with their
  // state removed too, they build again and the merge succeeds.
  fs::remove_all(PartitionsPath(Path("out")));
  Build(input, o, "out", Part(1, 2));
  Build(input, o, "out", Part(2, 2));
  MergePyramidPartitions(mo);
  Build(input, o, "single");
  EXPECT_TRUE(Contents(Path("single")) == Contents(Path("out")));
}

TEST_F(PartitionedBuild, MorePartitionsThanUnitsLeaveSomeEmpty) {
  const std::string input = RegionalElevation();
  PyramidBuildOptions o = Small(64, 1, 1);
  Build(input, o, "single");
  const int count = 40;
  int empty = 0;
  for (int i = 1; i <= count; ++i) {
    const BuildResult r = Build(input, o, "out", Part(i, count));
    empty += r.plan->first[i - 1] == r.plan->first[i];
  }
  EXPECT_GT(empty, 0);
  PyramidMergeOptions mo;
  mo.output = Path("out");
  MergePyramidPartitions(mo);
  EXPECT_TRUE(Contents(Path("single")) == Contents(Path("out")));
}

}  // namespace
}  // namespace planet
