// planet-tile build on the corpus of broken inputs in tests/data/bad/
// (docs/reliability.md; tests/make_bad_inputs.cc writes it): each refused
// input gets its exact message and exit status, and leaves nothing behind;
// each accepted one gets exactly the pyramid it should.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <utility>

#include "cli_test_util.h"
#include "temp_dir.h"

namespace planet {
namespace {

namespace fs = std::filesystem;
using testing::CommandResult;
using testing::RunPlanetTile;

const std::string kBad = PLANET_BAD_DATA_DIR;

class CliBadInput : public testing::TempDirTest {
 protected:
  // planet-tile build of the corpus file `name` into the test's directory.
  CommandResult Build(const std::string& name) {
    return RunPlanetTile({"build", kBad + "/" + name, "-o", Path("p"), "--tile-size", "64"});
  }
  // The names in the test's directory.
  std::set<std::string> Left() const {
    std::set<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_)) names.insert(e.path().filename().string());
    return names;
  }
  // Builds `name`, expects exit status 1 and exactly `message` (after
  // "planet-tile: error: '<path>'") and `out`, and no output files at all.
  void ExpectRefused(const std::string& name, const std::string& message,
                     const std::string& out = "") {
    const CommandResult r = Build(name);
    EXPECT_EQ(r.status, 1) << name << ": " << r.err;
    EXPECT_EQ(r.err, "planet-tile: error: '" + kBad + "/" + name + "'" + message + "\n") << name;
    EXPECT_EQ(r.out, out) << name;
    EXPECT_TRUE(Left().empty()) << name << " left output behind";
  }
};

TEST_F(CliBadInput, TruncatedTiff) {
  ExpectRefused("truncated.tif", ": truncated file: strip 0 ends at byte 798 but the file has 598 bytes");
}

TEST_F(CliBadInput, WrongTagTypes) {
  ExpectRefused("wrong_tag_types.tif",
                ": TIFF tag ModelPixelScale (33550) has type ASCII; the specification requires DOUBLE");
}

TEST_F(CliBadInput, ZeroWidth) {
  ExpectRefused("zero_width.tif",
                ": unusable size 0 x 8 pixels (each side must be 1..4194304, at most "
                "2199023255552 pixels in all)");
}

TEST_F(CliBadInput, HeaderOf2To31By2To31Pixels) {
  ExpectRefused("huge_2g_x_2g.tif",
                ": unusable size 2147483648 x 2147483648 pixels (each side must be 1..4194304, at "
                "most 2199023255552 pixels in all)");
}

TEST_F(CliBadInput, NodataEverywhere) {
  ExpectRefused("all_nodata.tif",
                ": every pixel is no data (the nodata value -9999, NaN or infinite): the pyramid "
                "would hold nothing",
                "max level 0 (chosen: input pixels 2.5e+03 km, level 0 pixels at most 178 km; "
                "--max-level overrides)\n");
}

TEST_F(CliBadInput, ProjectedCrs) {
  ExpectRefused("projected.tif",
                ": projected CRS EPSG:32632 is not supported: libplanet reads latitude/longitude "
                "(geographic) rasters; reproject it to EPSG:4326 first (e.g. gdalwarp -t_srs "
                "EPSG:4326)");
}

TEST_F(CliBadInput, RotatedTransform) {
  ExpectRefused("rotated.tif",
                ": rotated or sheared ModelTransformation (terms -2.246252, 2.246252) is not "
                "supported: libplanet reads north-up latitude/longitude grids");
}

TEST_F(CliBadInput, NotAnImage) {
  ExpectRefused("not_an_image.tif",
                ": not an image that can be read (Could not open file: Not a TIFF or MDI file, "
                "bad magic number 26708 (0x6854))");
}

TEST_F(CliBadInput, EmptyFile) { ExpectRefused("empty.tif", ": empty file, not an image"); }

TEST_F(CliBadInput, UnreadableFile) {
  // Git keeps no mode 000: the test makes good.tif's copy unreadable. Root
  // reads any file, so as root planet-tile runs as nobody (and the test's
  // directory is opened to it). A checkout under /root (mode 700, as on a
  // fresh machine) is out of nobody's reach: it runs a copy of planet-tile
  // in the test's directory.
  const std::string input = Path("unreadable.tif");
  fs::copy_file(kBad + "/good.tif", input);
  ASSERT_EQ(chmod(input.c_str(), 0), 0);
  ASSERT_EQ(chmod(dir_.c_str(), 0777), 0);
  const std::string tool = Path("planet-tile");
  fs::copy_file(PLANET_TILE_PATH, tool);
  ASSERT_EQ(chmod(tool.c_str(), 0755), 0);
  const bool root = geteuid() == 0;
  const pid_t pid = fork();
  if (pid == 0) {
    if (root && (setgid(65534) != 0 || setuid(65534) != 0)) _exit(126);
    const int null = ::open("/dev/null", O_WRONLY);
    dup2(null, 1);
    const std::string err = Path("stderr.txt");
    const int fd = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0666);
    dup2(fd, 2);
    const std::string out = Path("p");
    execl(tool.c_str(), tool.c_str(), "build", input.c_str(), "-o", out.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1);
  std::ifstream in(Path("stderr.txt"));
  const std::string err((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(err, "planet-tile: error: cannot open '" + input + "': Permission denied\n");
  EXPECT_EQ(Left(), (std::set<std::string>{"planet-tile", "stderr.txt", "unreadable.tif"}));
}

// NaN and +-Inf pixels are no data: the pyramid holds finite values only
// (an Inf would poison every mip above it), and the rows and columns around
// them still have data.
TEST_F(CliBadInput, NanAndInfPixelsAreNoData) {
  const CommandResult r = Build("nan_inf.tif");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err, "");
  EXPECT_EQ(Left(), std::set<std::string>{"p"});
  EXPECT_EQ(RunPlanetTile({"verify", Path("p")}).status, 0);
  const auto j = nlohmann::json::parse(RunPlanetTile({"info", Path("p"), "--json"}).out);
  ASSERT_TRUE(j["value_range"][0].is_number()) << j["value_range"];
  EXPECT_TRUE(std::isfinite(j["value_range"][0].get<double>()));
  EXPECT_TRUE(std::isfinite(j["value_range"][1].get<double>()));
  // The input is 1000 sin(0.4 x) + 50 y: nothing beyond [-1000, 1350].
  EXPECT_GE(j["value_range"][0].get<double>(), -1000);
  EXPECT_LE(j["value_range"][1].get<double>(), 1350);
  // Sampled where the input is NaN (pixel column 5: -180 + 5.5 * 22.5 =
  // -56.25 degrees), +Inf (row 3, column 1: 11.25, -146.25) or valid.
  auto value = [&](const std::string& place) {
    const auto s = RunPlanetTile({"sample", "--pyramid", Path("p"), "--json"}, place + "\n");
    EXPECT_EQ(s.status, 0) << s.err;
    return nlohmann::json::parse(s.out)["value"];
  };
  EXPECT_TRUE(value("-30 -56.25").is_null());
  EXPECT_TRUE(value("11.25 -146.25").is_null());
  EXPECT_TRUE(value("-30 -101.25").is_number());
}

// One pixel covering the globe: a level-0 pyramid of that one value.
TEST_F(CliBadInput, OnePixelRaster) {
  const CommandResult r = Build("one_pixel.tif");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out.rfind("max level 0 (chosen:", 0), 0u) << r.out;
  EXPECT_EQ(RunPlanetTile({"verify", Path("p")}).status, 0);
  const auto j = nlohmann::json::parse(RunPlanetTile({"info", Path("p"), "--json"}).out);
  EXPECT_EQ(j["value_range"], nlohmann::json::parse("[1234.5, 1234.5]"));
  for (const char* place : {"0 0", "89.9 170", "-45 -179.9"}) {
    const auto s = RunPlanetTile({"sample", "--pyramid", Path("p"), "--json"}, std::string(place) + "\n");
    ASSERT_EQ(s.status, 0) << s.err;
    EXPECT_EQ(nlohmann::json::parse(s.out)["value"], 1234.5) << place;
  }
}

// OpenImageIO is loaded from libplanet's module on first use
// (libplanet/src/oiio_module.h): without it, reading an image is one clear
// error naming the input and each place tried, and nothing is written.
TEST_F(CliBadInput, MissingImageModuleIsOneClearError) {
  const std::string text = Path("not_a_module.so");
  std::ofstream(text) << std::string(256, '#') << "\nnot a shared library\n";
  // A binary PGM (PNM): OpenImageIO reads it (and GDAL, whose module is
  // kept away here).
  const std::string input = Path("image.pgm");
  {
    std::ofstream pgm(input, std::ios::binary);
    pgm << "P5\n4 4\n255\n" << std::string(16, '\x40');
  }
  const std::string intro =
      "planet-tile: error: '" + input + "': cannot read or write images: libplanet's "
      "OpenImageIO module "
      "planet_oiio.so was not found (install libplanet, or set PLANET_OIIO_MODULE to its path); "
      "tried:\n  ";
  for (const auto& [place, why] :
       {std::pair<std::string, std::string>{Path("missing.so"), "no such file"},
        {text, text + ": invalid ELF header"}}) {
    const std::string module = place;
    const CommandResult r = testing::RunProgram(
        PLANET_TILE_PATH, {"build", input, "--global", "-o", Path("p")}, "",
        [&] {
          setenv("PLANET_OIIO_MODULE", module.c_str(), 1);
          setenv("PLANET_GDAL_MODULE", Path("missing.so").c_str(), 1);
        });
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_EQ(r.err, intro + module + ": " + why + "\n");
    EXPECT_FALSE(fs::exists(Path("p")));
  }
  // TIFFs are read through libtiff alone, JPEGs through libjpeg: no module
  // needed, uncompressed (read in place) or compressed (etopo5.tif:
  // deflate, decoded by libtiff).
  const std::string jpg = std::string(PLANET_DATA_DIR) + "/marble_bluemarble.jpg";
  for (const std::string& file : {kBad + "/good.tif", std::string(PLANET_DATA_DIR) + "/etopo5.tif", jpg}) {
    std::vector<std::string> args = {"build", file, "-o", Path("g"), "--tile-size", "64", "--max-level", "1", "--force"};
    if (file == jpg) args.push_back("--global");
    const CommandResult g = testing::RunProgram(
        PLANET_TILE_PATH, args,
        "", [&] { setenv("PLANET_OIIO_MODULE", Path("missing.so").c_str(), 1); });
    EXPECT_EQ(g.status, 0) << file << ": " << g.err;
    EXPECT_TRUE(fs::exists(Path("g") + "/manifest.json"));
  }
  // Commands that read no image do not need the module.
  const CommandResult q = testing::RunProgram(
      PLANET_TILE_PATH, {"query", "--lat", "46.55", "--lon", "7.98", "--level", "12"}, "",
      [&] { setenv("PLANET_OIIO_MODULE", Path("missing.so").c_str(), 1); });
  EXPECT_EQ(q.status, 0) << q.err;
}

}  // namespace
}  // namespace planet
