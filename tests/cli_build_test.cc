// planet-tile build, info, verify, sample and query --pyramid, run as a user
// would: real data in (ETOPO5, Blue Marble), small pyramids out.
#include <gtest/gtest.h>
#include <zlib.h>
#include <sched.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "cli_test_util.h"
#include "temp_dir.h"
#include "planet/store.h"
#include <sqlite3.h>

namespace planet {
namespace {

namespace fs = std::filesystem;
using testing::RunPlanetTile;

const std::string kEtopo = PLANET_DATA_DIR "/etopo5.tif";
// EGM96 (1440 x 721 float32, a nodata value) keeps most builds quick.
const std::string kEgm = PLANET_DATA_DIR "/egm96_15.tif";

class CliBuild : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("planet_cli_build_" + std::to_string(getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& n) const { return (dir_ / n).string(); }
  // Every file under `root` (or the file itself) with its bytes.
  static std::map<std::string, std::string> Contents(const fs::path& root) {
    return testing::TreeContents(root);
  }
  std::vector<std::string> Build(const std::string& out, std::vector<std::string> extra = {},
                                 const std::string& input = kEgm) {
    // Small defaults (64-pixel tiles, levels 0..2) unless `extra` says otherwise.
    std::vector<std::string> args = {"build", input, "-o", Path(out)};
    for (const char* option : {"--tile-size", "--max-level"}) {
      if (std::find(extra.begin(), extra.end(), option) == extra.end()) {
        args.insert(args.end(), {option, option == std::string("--tile-size") ? "64" : "2"});
      }
    }
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  }
  fs::path dir_;
};

TEST_F(CliBuild, BuildsAPyramidThatVerifiesAndDescribesItself) {
  const auto r = RunPlanetTile(Build("p", {"-j", "2"}, kEtopo));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("wrote directory pyramid"), std::string::npos) << r.out;
  EXPECT_EQ(r.err, "");  // quiet when not on a terminal
  EXPECT_FALSE(fs::exists(Path("p.partial")));
  const auto v = RunPlanetTile({"verify", Path("p")});
  EXPECT_EQ(v.status, 0) << v.out << v.err;
  const auto info = RunPlanetTile({"info", Path("p")});
  ASSERT_EQ(info.status, 0) << info.err;
  EXPECT_NE(info.out.find("total     126 tiles"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("etopo5.tif"), std::string::npos);
  const auto j = nlohmann::json::parse(RunPlanetTile({"info", Path("p"), "--json"}).out);
  EXPECT_EQ(j["format_version"], 3);
  EXPECT_EQ(j["mapping"]["method"], "qsc");
  EXPECT_EQ(j["levels"][2]["tiles"], 96);
  EXPECT_EQ(j["data_type"], "float32");
  EXPECT_EQ(j["encoding"], "zstd");
  EXPECT_LT(j["value_range"][0].get<double>(), -8000);
  EXPECT_GT(j["value_range"][1].get<double>(), 5000);
  EXPECT_EQ(j["input"]["size"], fs::file_size(kEtopo));
}

TEST_F(CliBuild, ChoosesTheMaxLevelAndSaysSo) {
  const auto r = RunPlanetTile({"build", kEgm, "-o", Path("p"), "--method", "gnomonic",
                                "--format", "archive"});
  ASSERT_EQ(r.status, 0) << r.err;
  // 0.25 degrees = 4.36e-3 rad; gnomonic pixels are 2 / (256 2^L) at most:
  // 7.8e-3 at level 0, 3.9e-3 at level 1.
  EXPECT_EQ(r.out.rfind("max level 1 (chosen:", 0), 0u) << r.out;
  const auto j = nlohmann::json::parse(RunPlanetTile({"info", Path("p"), "--json"}).out);
  EXPECT_EQ(j["max_level"], 1);
  EXPECT_EQ(j["tile_size"], 256);
}

TEST_F(CliBuild, OutputIsTheSameWithAnyThreadCount) {
  for (const std::string format : {"directory", "archive"}) {
    ASSERT_EQ(RunPlanetTile(Build(format + "1", {"--format", format, "-j", "1"})).status, 0);
    ASSERT_EQ(RunPlanetTile(Build(format + "2", {"--format", format, "-j", "2"})).status, 0);
    const auto a = Contents(Path(format + "1")), b = Contents(Path(format + "2"));
    EXPECT_GT(a.size(), 0u);
    EXPECT_TRUE(a == b) << format;
  }
}

// Starts planet-tile, kills it with SIGKILL once `ready` holds, and returns
// whether it was still running then.
bool KillWhen(const std::vector<std::string>& args, const std::function<bool()>& ready) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int null = ::open("/dev/null", O_WRONLY);
    dup2(null, 1);
    dup2(null, 2);
    std::vector<char*> argv{const_cast<char*>(PLANET_TILE_PATH)};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(PLANET_TILE_PATH, argv.data());
    _exit(127);
  }
  bool running = true;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < deadline) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) {
      running = false;
      break;
    }
    if (ready()) break;
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  if (running) {
    kill(pid, SIGKILL);
    waitpid(pid, nullptr, 0);
  }
  return running;
}

std::size_t CountFiles(const fs::path& root, const std::string& ext) {
  std::size_t n = 0;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(root, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().extension() == ext) ++n;
  }
  return n;
}

// Whether any file directly in `dir` has a name containing `part`.
bool HasFileNamed(const fs::path& dir, const std::string& part) {
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().filename().string().find(part) != std::string::npos) return true;
  }
  return false;
}

// Committed rows of the staging archive `db` (read as SQLite would).
int CommittedRows(const std::string& db_path) {
  if (!fs::exists(db_path)) return 0;
  sqlite3* db = nullptr;
  int rows = 0;
  if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db, "SELECT count(*) FROM tiles", -1, &st, nullptr) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW) {
      rows = sqlite3_column_int(st, 0);
    }
    sqlite3_finalize(st);
  }
  sqlite3_close(db);
  return rows;
}

// Every tile file under `root` that looks complete decodes at full size.
std::size_t ExpectWholeTiles(const fs::path& root, const TileFormat& f) {
  std::size_t whole = 0;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(root, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().extension() != std::string(".") + f.extension()) continue;
    std::ifstream in(it->path(), std::ios::binary);
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                          std::istreambuf_iterator<char>());
    EXPECT_NO_THROW(DecodeTile(f, bytes, it->path().string())) << it->path();
    ++whole;
  }
  return whole;
}

// A build killed with SIGKILL at several points (docs/reliability.md): as
// soon as its staging directory appears, with tiles half written, near the
// end, and (archives) while packing the final file. Each time nothing
// beside the staging directory appears, every tile that looks complete is,
// and --resume gives exactly the bytes of an uninterrupted build.
struct KillPoint {
  const char* name;
  std::function<bool(const fs::path& staging)> ready;
};

TEST_F(CliBuild, KilledDirectoryBuildsResumeToTheSameBytesFromEveryKillPoint) {
  const std::vector<std::string> opts = {"-j", "1", "--max-level", "3", "--filter", "nearest"};
  ASSERT_EQ(RunPlanetTile(Build("ref", opts)).status, 0);
  const auto ref = Contents(Path("ref"));
  TileFormat f;
  f.layout = {64, 1};
  const KillPoint points[] = {
      {"early", [](const fs::path& s) { return fs::exists(s); }},
      {"middle", [](const fs::path& s) { return CountFiles(s, ".f32s") >= 40; }},
      // Of 510: the deepest level's 384 come first, and the coarser 126 go by
      // too fast to catch (a poll scans the directory) now that the build is
      // quicker: late is in the deepest level's last sixth.
      {"late", [](const fs::path& s) { return CountFiles(s, ".f32s") >= 320; }},
  };
  for (const KillPoint& point : points) {
    SCOPED_TRACE(point.name);
    const fs::path staging = Path("p.partial");
    ASSERT_TRUE(KillWhen(Build("p", opts), [&] { return point.ready(staging); }))
        << "the build finished before it could be killed";
    EXPECT_FALSE(fs::exists(Path("p")));
    EXPECT_FALSE(HasFileNamed(dir_, ".tmp-"));
    ExpectWholeTiles(staging, f);
    // Without --resume or --force the interrupted build is not touched.
    const auto refused = RunPlanetTile(Build("p", opts));
    EXPECT_EQ(refused.status, 2);
    EXPECT_NE(refused.err.find("--resume"), std::string::npos) << refused.err;
    std::vector<std::string> resume = opts;
    resume.push_back("--resume");
    const auto r = RunPlanetTile(Build("p", resume));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("kept from the interrupted build"), std::string::npos);
    EXPECT_FALSE(fs::exists(staging));
    EXPECT_TRUE(Contents(Path("p")) == ref);
    if (std::string(point.name) == "middle") {
      // Resuming a finished build has nothing to do; other options are refused.
      const auto again = RunPlanetTile(Build("p", resume));
      EXPECT_EQ(again.status, 0) << again.err;
      EXPECT_NE(again.out.find("already complete"), std::string::npos);
      const auto other = RunPlanetTile(Build("p", {"--resume", "--border", "2"}));
      EXPECT_EQ(other.status, 2);
      EXPECT_NE(other.err.find("other options"), std::string::npos) << other.err;
    }
    fs::remove_all(Path("p"));
  }
}

TEST_F(CliBuild, KilledArchiveBuildsResumeToTheSameBytesFromEveryKillPoint) {
  const std::vector<std::string> opts = {"-j", "2", "--max-level", "3", "--format", "archive",
                                         "--filter", "nearest"};
  ASSERT_EQ(RunPlanetTile(Build("ref.sqlite", opts)).status, 0);
  const auto ref = Contents(Path("ref.sqlite"));
  const KillPoint points[] = {
      {"early", [](const fs::path& s) { return fs::exists(s); }},
      {"middle", [](const fs::path& s) { return CommittedRows((s / "tiles.sqlite").string()) > 0; }},
      // Packing the final file from the staging database (the commit).
      {"commit", [](const fs::path& s) { return HasFileNamed(s, "archive.sqlite.tmp-"); }},
  };
  for (const KillPoint& point : points) {
    SCOPED_TRACE(point.name);
    const fs::path staging = Path("p.sqlite.partial");
    ASSERT_TRUE(KillWhen(Build("p.sqlite", opts), [&] { return point.ready(staging); }))
        << "the build finished before it could be killed";
    EXPECT_FALSE(fs::exists(Path("p.sqlite")));
    EXPECT_FALSE(HasFileNamed(dir_, ".tmp-")) << "a half-packed archive beside the output";
    std::vector<std::string> resume = opts;
    resume.push_back("--resume");
    const auto r = RunPlanetTile(Build("p.sqlite", resume));
    ASSERT_EQ(r.status, 0) << r.err;
    if (std::string(point.name) == "commit") {
      EXPECT_NE(r.out.find(", 0 written, 510 kept"), std::string::npos) << r.out;
    }
    EXPECT_FALSE(fs::exists(staging));
    EXPECT_TRUE(Contents(Path("p.sqlite")) == ref);
    EXPECT_EQ(RunPlanetTile({"verify", Path("p.sqlite")}).status, 0);
    fs::remove(Path("p.sqlite"));
  }
  // Nothing is left over by any of the interrupted builds.
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir_)) names.insert(e.path().filename().string());
  EXPECT_EQ(names, std::set<std::string>{"ref.sqlite"});
}

// A build that runs out of space (a file-size limit, RLIMIT_FSIZE, with
// SIGXFSZ ignored so that writes fail with EFBIG as on a full disk) stops
// with one clear message and exit status 1, leaves only whole tiles, and a
// resume once there is room gives exactly the uninterrupted build's bytes.
TEST_F(CliBuild, FileSizeLimitStopsTheBuildCleanlyAndResumeFinishesIt) {
  for (const std::string format : {"directory", "archive"}) {
    SCOPED_TRACE(format);
    const std::string out = format == "archive" ? "p.sqlite" : "p";
    const std::vector<std::string> opts = {"-j", "2", "--max-level", "2", "--format", format};
    ASSERT_EQ(RunPlanetTile(Build("ref_" + out, opts)).status, 0);
    // Directory: tiles are ~5 KB, build.json ~0.6 KB. Archive: the staging
    // database outgrows 64 KB after its first commits.
    const rlim_t limit = format == "archive" ? 64 << 10 : 2 << 10;
    const auto r = testing::RunProgram(PLANET_TILE_PATH, Build(out, opts), "", [limit] {
      signal(SIGXFSZ, SIG_IGN);
      const rlimit l{limit, limit};
      setrlimit(RLIMIT_FSIZE, &l);
    });
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    // SQLite gives the system's reason where it keeps one.
    EXPECT_NE(r.err.find(format == "archive" ? "disk I/O error" : "File too large"),
              std::string::npos)
        << r.err;
    EXPECT_FALSE(fs::exists(Path(out)));
    EXPECT_FALSE(HasFileNamed(dir_, ".tmp-"));
    if (format == "directory") {
      TileFormat f;
      f.layout = {64, 1};
      ExpectWholeTiles(Path(out + ".partial"), f);
      EXPECT_FALSE(HasFileNamed(Path(out + ".partial"), ".tmp-"));
    }
    std::vector<std::string> resume = opts;
    resume.push_back("--resume");
    const auto again = RunPlanetTile(Build(out, resume));
    ASSERT_EQ(again.status, 0) << again.err;
    EXPECT_TRUE(Contents(Path(out)) == Contents(Path("ref_" + out)));
  }
}

// The same on a disk that really fills up: a 256 KiB tmpfs mounted in a
// mount namespace of this test's own (it needs CAP_SYS_ADMIN, as root in a
// container has; without it the test is skipped and the file-size limit
// test above still runs). Writes fail with ENOSPC; after a remount with
// room, --resume finishes the build.
TEST_F(CliBuild, FullDiskStopsTheBuildCleanlyAndResumeFinishesIt) {
  if (unshare(CLONE_NEWNS) != 0) {
    GTEST_SKIP() << "no mount namespace of its own (" << std::strerror(errno)
                 << "): needs CAP_SYS_ADMIN";
  }
  // Keep the mounts out of the parent namespace. In a chroot "/" is no
  // mount point (EINVAL), and a mount could leak into the host's namespace.
  if (mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0) {
    ASSERT_EQ(errno, EINVAL) << std::strerror(errno);
    GTEST_SKIP() << "cannot make the mounts private: / is not a mount point (a chroot)";
  }
  const fs::path disk = dir_ / "disk";
  fs::create_directories(disk);
  if (mount("tmpfs", disk.c_str(), "tmpfs", 0, "size=256k") != 0) {
    GTEST_SKIP() << "cannot mount a tmpfs (" << std::strerror(errno) << ")";
  }
  struct Unmount {
    fs::path at;
    ~Unmount() { umount2(at.c_str(), MNT_DETACH); }
  } unmount{disk};
  for (const std::string format : {"directory", "archive"}) {
    SCOPED_TRACE(format);
    const std::string out = format == "archive" ? "p.sqlite" : "p";
    const std::vector<std::string> opts = {"-j", "2", "--max-level", "2", "--format", format};
    ASSERT_EQ(RunPlanetTile(Build("ref_" + out, opts)).status, 0);
    const std::string target = "disk/" + out;
    const auto r = RunPlanetTile(Build(target, opts));
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find(format == "archive" ? "database or disk is full" : "No space left on device"),
              std::string::npos)
        << r.err;
    EXPECT_FALSE(fs::exists(Path(target)));
    EXPECT_FALSE(HasFileNamed(disk, ".tmp-"));
    if (format == "directory") {
      TileFormat f;
      f.layout = {64, 1};
      ExpectWholeTiles(Path(target + ".partial"), f);
    }
    ASSERT_EQ(mount(nullptr, disk.c_str(), nullptr, MS_REMOUNT, "size=64m"), 0) << std::strerror(errno);
    std::vector<std::string> resume = opts;
    resume.push_back("--resume");
    const auto again = RunPlanetTile(Build(target, resume));
    ASSERT_EQ(again.status, 0) << again.err;
    EXPECT_TRUE(Contents(Path(target)) == Contents(Path("ref_" + out)));
    fs::remove_all(Path(target));
    ASSERT_EQ(mount(nullptr, disk.c_str(), nullptr, MS_REMOUNT, "size=256k"), 0) << std::strerror(errno);
  }
}

TEST_F(CliBuild, RefusesAnExistingOutputUnlessForced) {
  fs::create_directories(Path("p"));
  const auto r = RunPlanetTile(Build("p"));
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "planet-tile: error: output '" + Path("p") +
                       "' exists: choose another output, or add --force to replace it or "
                       "--resume to finish it\n");
  EXPECT_EQ(RunPlanetTile(Build("p", {"--force"})).status, 0);
  EXPECT_EQ(RunPlanetTile({"verify", Path("p")}).status, 0);
}

TEST_F(CliBuild, UsageErrorsExitTwoWithOneMessage) {
  const std::pair<std::vector<std::string>, std::string> cases[] = {
      {{"--tile-size", "100"}, "--tile-size must be a power of two in [64, 1024], got 100"},
      {{"--border", "5"}, "--border must lie in [1, 4], got 5"},
      {{"--format", "zip"}, "--format must be directory or archive, got 'zip'"},
      {{"--data-type", "uint8"}, "--data-type must be float32 or int16, got 'uint8'"},
      {{"--tile-format", "png"},
       "--tile-format png cannot hold float32 tiles (rgba8 and int16: png; float32: zstd, "
       "deflate or raw)"},
      {{"--data-type", "int16", "--scale", "0"}, "--scale must be a positive number"},
      {{"--force", "--resume"}, "give --force or --resume, not both"},
  };
  for (const auto& [extra, message] : cases) {
    const auto r = RunPlanetTile(Build("p", extra));
    EXPECT_EQ(r.status, 2) << message;
    EXPECT_EQ(r.err, "planet-tile: error: " + message + "\n");
    EXPECT_FALSE(fs::exists(Path("p")));
    EXPECT_FALSE(fs::exists(Path("p.partial")));
  }
}

TEST_F(CliBuild, BadInputNamesTheFileAndLeavesNothing) {
  std::ofstream(Path("bad.tif")) << "this is not a TIFF";
  const auto r = RunPlanetTile({"build", Path("bad.tif"), "-o", Path("p")});
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find(Path("bad.tif")), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(fs::exists(Path("p")));
  EXPECT_FALSE(fs::exists(Path("p.partial")));
  const auto missing = RunPlanetTile({"info", Path("nothing")});
  EXPECT_EQ(missing.status, 1);
  EXPECT_NE(missing.err.find("does not exist"), std::string::npos);
}

TEST_F(CliBuild, VerifyFindsMissingCorruptAndSeamBrokenTiles) {
  ASSERT_EQ(RunPlanetTile(Build("p", {"--tile-format", "raw"})).status, 0);
  ASSERT_EQ(RunPlanetTile({"verify", Path("p")}).status, 0);
  // A manifest that disagrees with its tiles (then put back).
  const std::string saved = [&] {
    std::ifstream in(Path("p/manifest.json"));
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }();
  nlohmann::json m = nlohmann::json::parse(saved);
  m["value_range"][1] = m["value_range"][1].get<double>() + 1;
  std::ofstream(Path("p/manifest.json")) << m.dump(2);
  auto r = RunPlanetTile({"verify", Path("p")});
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("manifest: value_range does not match the tiles"), std::string::npos)
      << r.out;
  std::ofstream(Path("p/manifest.json")) << saved;
  ASSERT_EQ(RunPlanetTile({"verify", Path("p")}).status, 0);
  // A border value changed: the seam no longer matches.
  const fs::path tile = Path("p/tiles/0/2/1/1.f32");
  {
    std::fstream f(tile, std::ios::binary | std::ios::in | std::ios::out);
    f.seekp(4 * 5);  // pixel (5, 0): top border
    const float v = 12345.5f;
    f.write(reinterpret_cast<const char*>(&v), 4);
  }
  // Its bytes no longer match the index's CRC-32: corrupt, said once.
  r = RunPlanetTile({"verify", Path("p")});
  EXPECT_EQ(r.status, 1);
  const std::string corrupt = "fault: tile 0/2/1/1 of '" + Path("p") + "' is corrupt: 17424 bytes";
  EXPECT_NE(r.out.find(corrupt), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("does not decode"), std::string::npos) << r.out;
  // The same bytes with an index that agrees (a writer's bug, not damage):
  // the seam no longer matches.
  {
    std::ifstream in(tile, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto crc = crc32(0, reinterpret_cast<const Bytef*>(bytes.data()),
                           static_cast<uInt>(bytes.size()));
    std::ifstream idx(Path("p/tile_index.tsv"));
    std::string text, line;
    char hex[16];
    std::snprintf(hex, sizeof hex, "%08lx", static_cast<unsigned long>(crc));
    while (std::getline(idx, line)) {
      if (line.rfind("0/2/1/1\t", 0) == 0) line.replace(line.find('\t', 8) + 1, 8, hex);
      text += line + "\n";
    }
    idx.close();
    std::ofstream(Path("p/tile_index.tsv")) << text;
  }
  r = RunPlanetTile({"verify", Path("p")});
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("tile 0/2/1/1: border pixel (5, 0) differs from 0/2/1/0"),
            std::string::npos)
      << r.out;
  // Truncated and missing tiles.
  fs::resize_file(tile, 100);
  fs::remove(Path("p/tiles/3/2/0/0.f32"));
  r = RunPlanetTile({"verify", Path("p")});
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find(corrupt.substr(0, corrupt.size() - 11) + "100 bytes"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("tile 3/2/0/0 of pyramid '" + Path("p") + "' is in its index but its file '" +
                       Path("p/tiles/3/2/0/0.f32") + "' is missing"),
            std::string::npos)
      << r.out;
}

TEST_F(CliBuild, SampleIsContinuousAcrossTileAndFaceEdges) {
  ASSERT_EQ(RunPlanetTile(Build("p.sqlite", {"--format", "archive", "--data-type", "int16"})).status, 0);
  // Along the equator across the face 0 / face 2 edge at 45 E, and across a
  // tile edge at 0 E, in small steps: neighbouring samples differ little.
  std::string input;
  for (int k = 0; k <= 200; ++k) input += "0 " + std::to_string(44.0 + k * 0.01) + "\n";
  for (int k = 0; k <= 200; ++k) input += "0.5, " + std::to_string(-1.0 + k * 0.01) + "\n";
  const auto r = RunPlanetTile({"sample", "--pyramid", Path("p.sqlite"), "--json"}, input);
  ASSERT_EQ(r.status, 0) << r.err;
  std::vector<double> values;
  std::set<std::string> tiles;
  std::istringstream lines(r.out);
  for (std::string line; std::getline(lines, line);) {
    const auto j = nlohmann::json::parse(line);
    values.push_back(j["value"].get<double>());
    tiles.insert(j["tile"].get<std::string>());
  }
  ASSERT_EQ(values.size(), 402u);
  EXPECT_GE(tiles.size(), 4u);
  for (std::size_t i = 1; i < values.size(); ++i) {
    if (i == 201) continue;  // the jump between the two lines
    EXPECT_LT(std::fabs(values[i] - values[i - 1]), 1.0) << i;  // geoid metres
  }
  const auto one = RunPlanetTile({"sample", "--pyramid", Path("p.sqlite"), "--lat", "27.988",
                                  "--lon", "86.925", "--level", "1"});
  ASSERT_EQ(one.status, 0) << one.err;
  EXPECT_EQ(one.out.rfind("27.988 86.92", 0), 0u) << one.out;
  const auto bad = RunPlanetTile({"sample", "--pyramid", Path("p.sqlite"), "--lat", "95",
                                  "--lon", "0"});
  EXPECT_EQ(bad.status, 2);
  EXPECT_EQ(bad.err, "planet-tile: error: latitude 95 is outside [-90, 90] degrees\n");
  const auto level = RunPlanetTile({"sample", "--pyramid", Path("p.sqlite"), "--lat", "0",
                                    "--lon", "0", "--level", "3"});
  EXPECT_EQ(level.status, 2);
  EXPECT_EQ(level.err, "planet-tile: error: level 3 is outside the pyramid's 0..2\n");
  const auto line = RunPlanetTile({"sample", "--pyramid", Path("p.sqlite")}, "1 2 3\n");
  EXPECT_EQ(line.status, 2);
  EXPECT_EQ(line.err, "planet-tile: error: line 1: expected 'lat lon', got '1 2 3'\n");
}

TEST_F(CliBuild, QueryLocatesAPlaceInThePyramid) {
  ASSERT_EQ(RunPlanetTile(Build("p", {"--border", "2"})).status, 0);
  const auto r =
      RunPlanetTile({"query", "--pyramid", Path("p"), "--lat", "10", "--lon", "20", "--json"});
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["level"], 2);  // the deepest by default
  EXPECT_EQ(j["method"], "qsc");
  const auto& p = j["pyramid"];
  EXPECT_EQ(p["format"], "directory");
  EXPECT_TRUE(p["present"].get<bool>());
  const std::string path = p["path"].get<std::string>();
  EXPECT_EQ(path, "tiles/" + j["key"].get<std::string>() + ".f32s");
  EXPECT_TRUE(fs::exists(Path("p/" + path)));
  EXPECT_EQ(p["stored_size"], 68);
  EXPECT_GE(p["pixel"][0].get<double>(), 2.0);
  EXPECT_LE(p["pixel"][0].get<double>(), 66.0);
  const auto bad = RunPlanetTile({"query", "--pyramid", Path("p"), "--lat", "1", "--lon", "2",
                                  "--level", "3"});
  EXPECT_EQ(bad.status, 2);
  EXPECT_EQ(bad.err, "planet-tile: error: --level 3 is out of range 0..2\n");
}

TEST_F(CliBuild, ImageryBecomesRgbaPngTilesInLinearLight) {
  const auto r = RunPlanetTile({"build", PLANET_DATA_DIR "/marble_bluemarble.jpg", "--global",
                                "-o", Path("img"), "--tile-size", "64", "--max-level", "1"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(RunPlanetTile({"verify", Path("img")}).status, 0);
  const auto j = nlohmann::json::parse(RunPlanetTile({"info", Path("img"), "--json"}).out);
  EXPECT_EQ(j["kind"], "imagery");
  EXPECT_EQ(j["data_type"], "rgba8");
  EXPECT_TRUE(j["srgb"].get<bool>());
  EXPECT_TRUE(fs::exists(Path("img/tiles/0/1/0/0.png")));
  const auto s = RunPlanetTile({"sample", "--pyramid", Path("img"), "--lat", "0", "--lon",
                                "-30", "--json"});  // mid-Atlantic: blue
  ASSERT_EQ(s.status, 0) << s.err;
  const auto rgba = nlohmann::json::parse(s.out)["rgba"];
  EXPECT_GT(rgba[2].get<double>(), rgba[0].get<double>());
  EXPECT_EQ(rgba[3].get<double>(), 255.0);
  const auto bad = RunPlanetTile({"build", PLANET_DATA_DIR "/marble_bluemarble.jpg", "--global",
                                  "-o", Path("img2"), "--data-type", "int16"});
  EXPECT_EQ(bad.status, 2);
}

}  // namespace
}  // namespace planet
