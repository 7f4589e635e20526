// planet-tile faces, run as a user would: real data in, six faces out, and
// one clear error (and nothing written) for bad input.
#include <gtest/gtest.h>
#include <unistd.h>

#include <OpenImageIO/imageio.h>
#include <filesystem>
#include <fstream>

#include "cli_test_util.h"
#include "temp_dir.h"

namespace planet {
namespace {

namespace fs = std::filesystem;
using testing::RunPlanetTile;

class CliFaces : public testing::TempDirTest {
 protected:
  // Nothing but what the test made itself is left in the directory.
  std::vector<std::string> Entries() const {
    std::vector<std::string> e;
    for (const auto& p : fs::directory_iterator(dir_)) e.push_back(p.path().filename().string());
    std::sort(e.begin(), e.end());
    return e;
  }
};

TEST_F(CliFaces, WritesSixElevationFaces) {
  const auto r = RunPlanetTile({"faces", PLANET_DATA_DIR "/etopo5.tif", "-o", Path("out"), "--size",
                                "64", "--method", "algebraic"});
  ASSERT_EQ(r.status, 0) << r.err;
  for (int f = 0; f < 6; ++f) {
    const std::string file = Path("out/face-" + std::to_string(f) + ".tif");
    auto in = OIIO::ImageInput::open(file);
    ASSERT_TRUE(in) << file;
    EXPECT_EQ(in->spec().width, 64);
    EXPECT_EQ(in->spec().format, OIIO::TypeDesc::FLOAT);
    std::vector<float> v(64 * 64);
    ASSERT_TRUE(in->read_image(0, 0, 0, 1, OIIO::TypeDesc::FLOAT, v.data()));
    for (float x : v) {
      ASSERT_GE(x, -10376);  // ETOPO5's range
      ASSERT_LE(x, 7833);
    }
  }
  EXPECT_NE(r.out.find("wrote 6 faces of 64 x 64 (algebraic(0.87), bilinear, float32 TIFF)"),
            std::string::npos)
      << r.out;
}

TEST_F(CliFaces, WritesImageryFromAnImageWithoutGeoreferencing) {
  const auto r = RunPlanetTile({"faces", PLANET_DATA_DIR "/marble_bluemarble.jpg", "--global", "-o",
                                Path("bm"), "--size", "32", "--format", "png"});
  ASSERT_EQ(r.status, 0) << r.err;
  // A global image without alpha leaves no face pixel transparent: RGB.
  auto in = OIIO::ImageInput::open(Path("bm/face-0.png"));
  ASSERT_TRUE(in);
  EXPECT_EQ(in->spec().nchannels, 3);
  EXPECT_NE(r.out.find("RGB PNG"), std::string::npos) << r.out;
  // A regional one leaves the faces outside it transparent: RGBA, alpha 0
  // there and 255 inside (face 0 is centred on (0, 0), face 2 on the north pole).
  const auto regional = RunPlanetTile({"faces", PLANET_DATA_DIR "/marble_bluemarble.jpg", "--extent",
                                       "-30,-30,30,30", "-o", Path("reg"), "--size", "32"});
  ASSERT_EQ(regional.status, 0) << regional.err;
  EXPECT_NE(regional.out.find("RGBA TIFF"), std::string::npos) << regional.out;
  for (const auto& [face, alpha] : {std::pair{0, 255}, std::pair{2, 0}}) {
    auto tif = OIIO::ImageInput::open(Path("reg/face-" + std::to_string(face) + ".tif"));
    ASSERT_TRUE(tif);
    ASSERT_EQ(tif->spec().nchannels, 4);
    std::vector<std::uint8_t> px(32 * 32 * 4);
    ASSERT_TRUE(tif->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, px.data()));
    EXPECT_EQ(px[(16 * 32 + 16) * 4 + 3], alpha) << "face " << face;
  }
}

TEST_F(CliFaces, BadInputGetsOneMessageAndWritesNothing) {
  std::ofstream(Path("notimage.tif")) << "hello";
  const std::string out = Path("o");
  struct Case {
    std::vector<std::string> args;
    int status;
    std::string err;
  };
  const std::string missing = Path("missing.tif");
  const std::string jpg = PLANET_DATA_DIR "/marble_bluemarble.jpg";
  const Case cases[] = {
      {{"faces", missing, "-o", out}, 1,
       "planet-tile: error: cannot open '" + missing + "': No such file or directory\n"},
      {{"faces", jpg, "-o", out}, 1,
       "planet-tile: error: '" + jpg +
           "' has no georeferencing: add --extent W,S,E,N (degrees), or --global if it covers "
           "the whole planet\n"},
      {{"faces", PLANET_DATA_DIR "/etopo5.tif", "-o", out, "--filter", "lanczos"}, 2,
       "planet-tile: error: unknown filter 'lanczos' (known: nearest, bilinear, bicubic)\n"},
      {{"faces", PLANET_DATA_DIR "/etopo5.tif", "-o", out, "--size", "0"}, 2,
       "planet-tile: error: --size must lie in [1, 32768], got 0\n"},
      {{"faces", PLANET_DATA_DIR "/etopo5.tif", "-o", out, "--body", "1,2,3"}, 2, ""},
      {{"faces", jpg, "-o", out, "--extent", "0,0,10"}, 2,
       "planet-tile: error: --extent: extent '0,0,10' is not four numbers W,S,E,N\n"},
      {{"faces", jpg, "-o", out, "--global", "--extent", "0,0,10,10"}, 2,
       "planet-tile: error: give --extent or --global, not both\n"},
      {{"faces", PLANET_DATA_DIR "/etopo5.tif", "-o", out, "--cache-mb", "0"}, 2,
       "planet-tile: error: --cache-mb must lie in [1, 1048576], got 0\n"},
  };
  for (const Case& c : cases) {
    const auto r = RunPlanetTile(c.args);
    EXPECT_EQ(r.status, c.status) << r.err;
    if (!c.err.empty()) {
      EXPECT_EQ(r.err, c.err);
    }
    EXPECT_EQ(r.out, "");
    EXPECT_EQ(Entries(), std::vector<std::string>{"notimage.tif"});
  }
  const auto r = RunPlanetTile({"faces", Path("notimage.tif"), "-o", out});
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.err.rfind("planet-tile: error: '" + Path("notimage.tif") + "': not an image that can be read (", 0), 0u) << r.err;
  EXPECT_EQ(Entries(), std::vector<std::string>{"notimage.tif"});
}

TEST_F(CliFaces, RefusesAnExistingOutputUnlessForced) {
  fs::create_directories(Path("taken"));
  auto r = RunPlanetTile({"faces", PLANET_DATA_DIR "/etopo5.tif", "-o", Path("taken"), "--size", "8"});
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "planet-tile: error: output '" + Path("taken") +
                       "' exists: choose another -o or add --force\n");
  r = RunPlanetTile({"faces", PLANET_DATA_DIR "/etopo5.tif", "-o", Path("taken"), "--size", "8", "--force"});
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::exists(Path("taken/face-5.tif")));
}

}  // namespace
}  // namespace planet
