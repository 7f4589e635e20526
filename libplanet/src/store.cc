// Tile stores: the manifest, the directory tree and the SQLite archive.
#include "planet/store.h"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>
#include <unordered_map>
#include <unordered_set>

#include "planet/image_io.h"
#include "planet/raster.h"

namespace planet {
namespace {

namespace fs = std::filesystem;
using ordered_json = nlohmann::ordered_json;

constexpr const char* kManifestName = "manifest.json";
constexpr const char* kRangesName = "tile_ranges.tsv";
constexpr const char* kStagingDbName = "tiles.sqlite";
constexpr const char* kConventions =
    "libplanet coordinate chain version 1 (docs/formats.md, 'Conventions'; coords.h): faces "
    "0..5 = +X,-X,+Y,-Y,+Z,-Z; tile x right, y down (y = 0 top row); stored pixel (i, j) "
    "covers [i, i+1) x [j, j+1), px = (s 2^L - x) N + B, py = (t 2^L - y) N + B";

double JsonNumberOrNaN(const nlohmann::json& j) {
  return j.is_null() ? std::numeric_limits<double>::quiet_NaN() : j.get<double>();
}

ordered_json NumberOrNull(double x) { return std::isfinite(x) ? ordered_json(x) : ordered_json(); }

std::string ReadWholeFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot read '" + path.string() + "'");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Signed view of a tile id, as the archive's INTEGER PRIMARY KEY holds it.
std::int64_t SqlId(std::uint64_t id) { return static_cast<std::int64_t>(id); }

std::string RangeLine(const TileKey& t, const TileValueRange& r) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "%s\t%.9g\t%.9g\n", t.ToString().c_str(), r.min, r.max);
  return buf;
}

// ---------------------------------------------------------------------------
// SQLite helpers.

// SQLite's message for the last error on `db`, with the operating system's
// reason where there is one ("disk I/O error (File too large)").
std::string SqliteError(sqlite3* db) {
  if (!db) return "out of memory";
  std::string why = sqlite3_errmsg(db);
  // The system error is kept from the last failed system call: only I/O
  // failures are explained by it.
  const int code = sqlite3_errcode(db) & 0xff, err = sqlite3_system_errno(db);
  if (err != 0 && (code == SQLITE_IOERR || code == SQLITE_FULL || code == SQLITE_CANTOPEN)) {
    why += std::string(" (") + std::strerror(err) + ")";
  }
  return why;
}

struct Db {
  sqlite3* db = nullptr;
  std::string path;
  Db(const std::string& p, int flags) : path(p) {
    if (sqlite3_open_v2(p.c_str(), &db, flags, nullptr) != SQLITE_OK) {
      const std::string why = SqliteError(db);
      sqlite3_close(db);
      db = nullptr;
      throw InputError("cannot open SQLite archive '" + p + "': " + why);
    }
    sqlite3_busy_timeout(db, 10000);
  }
  ~Db() { sqlite3_close(db); }
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;
  void Exec(const std::string& sql) const {
    char* err = nullptr;
    if (sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
      const std::string why = SqliteError(db);
      sqlite3_free(err);
      throw std::runtime_error("SQLite '" + path + "': " + why + " (in: " + sql + ")");
    }
  }
};

struct Stmt {
  sqlite3_stmt* s = nullptr;
  Stmt(const Db& db, const char* sql) {
    if (sqlite3_prepare_v2(db.db, sql, -1, &s, nullptr) != SQLITE_OK) {
      throw InputError("SQLite '" + db.path + "': " + SqliteError(db.db));
    }
  }
  ~Stmt() { sqlite3_finalize(s); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
};

// ---------------------------------------------------------------------------
// Readers.

std::map<std::uint64_t, TileValueRange> ParseRanges(const std::string& text,
                                                    const std::string& what) {
  std::map<std::uint64_t, TileValueRange> ranges;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream f(line);
    std::string key, lo, hi;
    if (!std::getline(f, key, '\t') || !std::getline(f, lo, '\t') || !std::getline(f, hi)) {
      throw InputError(what + ": malformed line '" + line + "'");
    }
    try {
      ranges[TileKey::Parse(key).id()] = {std::stof(lo), std::stof(hi)};
    } catch (const std::exception&) {
      // std::stof rejects "nan" only on some libraries: accept it explicitly.
      if (lo == "nan" && hi == "nan") {
        ranges[TileKey::Parse(key).id()] = {std::numeric_limits<float>::quiet_NaN(),
                                            std::numeric_limits<float>::quiet_NaN()};
      } else {
        throw InputError(what + ": malformed line '" + line + "'");
      }
    }
  }
  return ranges;
}

class DirectoryStore final : public TileStore {
 public:
  DirectoryStore(const fs::path& root, PyramidManifest m) : TileStore(std::move(m)), root_(root) {
    if (manifest().kind == "elevation") {
      const fs::path rp = root_ / kRangesName;
      if (!fs::exists(rp)) throw InputError("'" + rp.string() + "' is missing");
      ranges_ = ParseRanges(ReadWholeFile(rp), rp.string());
    }
  }
  StoreFormat format() const override { return StoreFormat::kDirectory; }
  std::optional<std::vector<std::uint8_t>> ReadBytes(const TileKey& tile) const override {
    // POSIX calls, not a stream: this is the server's cold path.
    const fs::path p = root_ / DirectoryTilePath(tile, manifest().format);
    const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
      if (errno == ENOENT || errno == ENOTDIR) return std::nullopt;
      throw InputError("cannot read '" + p.string() + "': " + std::strerror(errno));
    }
    struct stat st {};
    std::vector<std::uint8_t> bytes;
    bool ok = ::fstat(fd, &st) == 0;
    if (ok) {
      bytes.resize(static_cast<std::size_t>(st.st_size));
      std::size_t done = 0;
      while (ok && done < bytes.size()) {
        const ssize_t n = ::read(fd, bytes.data() + done, bytes.size() - done);
        if (n < 0 && errno == EINTR) continue;
        if (n == 0) errno = EIO;  // the file shrank while being read
        ok = n > 0;
        if (ok) done += static_cast<std::size_t>(n);
      }
    }
    const int err = errno;
    ::close(fd);
    if (!ok) throw InputError("cannot read '" + p.string() + "': " + std::strerror(err));
    return bytes;
  }
  std::vector<std::uint64_t> TileIds(int level) const override {
    std::vector<std::uint64_t> ids;
    const std::string ext = std::string(".") + manifest().format.extension();
    for (int f = 0; f < kFaceCount; ++f) {
      const fs::path dir = root_ / "tiles" / std::to_string(f) / std::to_string(level);
      std::error_code ec;
      if (!fs::is_directory(dir, ec)) continue;
      for (const auto& xe : fs::directory_iterator(dir)) {
        for (const auto& ye : fs::directory_iterator(xe.path())) {
          const std::string name = ye.path().filename().string();
          if (name.size() <= ext.size() || name.compare(name.size() - ext.size(), ext.size(), ext))
            continue;
          const std::string key = std::to_string(f) + "/" + std::to_string(level) + "/" +
                                  xe.path().filename().string() + "/" +
                                  name.substr(0, name.size() - ext.size());
          try {
            ids.push_back(TileKey::Parse(key).id());
          } catch (const std::invalid_argument&) {
            // not a tile file: verify reports the count mismatch
          }
        }
      }
    }
    std::sort(ids.begin(), ids.end());
    return ids;
  }
  std::optional<TileValueRange> ValueRange(const TileKey& tile) const override {
    const auto it = ranges_.find(tile.id());
    if (it == ranges_.end()) return std::nullopt;
    return it->second;
  }

 private:
  fs::path root_;
  std::map<std::uint64_t, TileValueRange> ranges_;
};

class ArchiveStore final : public TileStore {
 public:
  ArchiveStore(std::unique_ptr<Db> db, PyramidManifest m)
      : TileStore(std::move(m)), db_(std::move(db)) {}
  StoreFormat format() const override { return StoreFormat::kArchive; }
  std::optional<std::vector<std::uint8_t>> ReadBytes(const TileKey& tile) const override {
    std::lock_guard lock(mutex_);
    // One statement prepared once and reset after each read (a served
    // archive reads tiles all day).
    if (!read_) read_ = std::make_unique<Stmt>(*db_, "SELECT data FROM tiles WHERE id = ?");
    sqlite3_stmt* st = read_->s;
    struct Reset {
      sqlite3_stmt* s;
      ~Reset() { sqlite3_reset(s); }
    } reset{st};
    sqlite3_bind_int64(st, 1, SqlId(tile.id()));
    const int rc = sqlite3_step(st);
    if (rc == SQLITE_DONE) return std::nullopt;
    if (rc != SQLITE_ROW) {
      throw InputError("cannot read '" + db_->path + "': " + SqliteError(db_->db));
    }
    const auto* p = static_cast<const std::uint8_t*>(sqlite3_column_blob(st, 0));
    const int n = sqlite3_column_bytes(st, 0);
    return std::vector<std::uint8_t>(p, p + n);
  }
  std::vector<std::uint64_t> TileIds(int level) const override {
    std::lock_guard lock(mutex_);
    Stmt st(*db_, "SELECT id FROM tiles WHERE level = ?");
    sqlite3_bind_int(st.s, 1, level);
    std::vector<std::uint64_t> ids;
    int rc;
    while ((rc = sqlite3_step(st.s)) == SQLITE_ROW) {
      // Rows whose id is no tile of this level are not tiles (verify
      // reports the count mismatch), as stray files in a directory.
      const auto id = static_cast<std::uint64_t>(sqlite3_column_int64(st.s, 0));
      if (TileKey::IsValidId(id) && TileKey::FromId(id).level() == level) ids.push_back(id);
    }
    if (rc != SQLITE_DONE) throw InputError("cannot read '" + db_->path + "'");
    std::sort(ids.begin(), ids.end());
    return ids;
  }
  std::optional<TileValueRange> ValueRange(const TileKey& tile) const override {
    if (manifest().kind != "elevation") return std::nullopt;
    std::lock_guard lock(mutex_);
    Stmt st(*db_, "SELECT min, max FROM tiles WHERE id = ?");
    sqlite3_bind_int64(st.s, 1, SqlId(tile.id()));
    if (sqlite3_step(st.s) != SQLITE_ROW) return std::nullopt;
    auto col = [&](int c) {
      return sqlite3_column_type(st.s, c) == SQLITE_NULL
                 ? std::numeric_limits<float>::quiet_NaN()
                 : static_cast<float>(sqlite3_column_double(st.s, c));
    };
    return TileValueRange{col(0), col(1)};
  }

 private:
  std::unique_ptr<Db> db_;
  mutable std::mutex mutex_;
  mutable std::unique_ptr<Stmt> read_;  // finalized before db_ closes (declared after it)
};

// ---------------------------------------------------------------------------
// Writers.

void RemoveTemporaries(const fs::path& dir) {
  std::vector<fs::path> stale;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file() && e.path().filename().string().find(".tmp-") != std::string::npos) {
      stale.push_back(e.path());
    }
  }
  for (const auto& p : stale) fs::remove(p);
}

void WriteText(const fs::path& path, const std::string& text) {
  WriteFileAtomically(path.string(), std::span<const std::uint8_t>(
                                         reinterpret_cast<const std::uint8_t*>(text.data()),
                                         text.size()));
}

std::string RangesText(std::vector<std::pair<TileKey, TileValueRange>> ranges) {
  std::sort(ranges.begin(), ranges.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  std::string text;
  for (const auto& [t, r] : ranges) text += RangeLine(t, r);
  return text;
}

void ReplaceWith(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  if (fs::exists(fs::symlink_status(to))) fs::remove_all(to);
  fs::rename(from, to, ec);
  if (ec) throw std::runtime_error("cannot move '" + from.string() + "' to '" + to.string() + "': " + ec.message());
}

class DirectoryWriter final : public TileWriter {
 public:
  DirectoryWriter(const TileFormat& format, const fs::path& staging)
      : format_(format), staging_(staging) {}
  bool Has(const TileKey& tile) const override {
    return fs::exists(staging_ / DirectoryTilePath(tile, format_));
  }
  std::optional<std::vector<std::uint8_t>> ReadStaged(const TileKey& tile) const override {
    std::ifstream in(staging_ / DirectoryTilePath(tile, format_), std::ios::binary);
    if (!in) return std::nullopt;
    return std::vector<std::uint8_t>((std::istreambuf_iterator<char>(in)),
                                     std::istreambuf_iterator<char>());
  }
  void Put(const TileKey& tile, const EncodedTile& encoded) override {
    const fs::path p = staging_ / DirectoryTilePath(tile, format_);
    fs::create_directories(p.parent_path());
    WriteFileAtomically(p.string(), encoded.bytes);
  }
  void Flush() override {}
  void Import(const std::string& other_staging) override {
    const fs::path from_root = fs::path(other_staging) / "tiles";
    std::error_code ec;
    if (fs::equivalent(other_staging, staging_, ec) || !fs::is_directory(from_root, ec)) return;
    std::vector<fs::path> files;
    for (const auto& e : fs::recursive_directory_iterator(from_root)) {
      if (e.is_regular_file() && e.path().filename().string().find(".tmp-") == std::string::npos) {
        files.push_back(e.path());
      }
    }
    for (const fs::path& p : files) {
      const fs::path to = staging_ / "tiles" / fs::relative(p, from_root);
      fs::create_directories(to.parent_path());
      fs::rename(p, to, ec);
      if (ec) {
        throw std::runtime_error("cannot move '" + p.string() + "' to '" + to.string() +
                                 "': " + ec.message());
      }
    }
  }
  void Finish(const PyramidManifest& manifest,
              const std::vector<std::pair<TileKey, TileValueRange>>& ranges,
              const std::string& final_path) override {
    if (manifest.kind == "elevation") WriteText(staging_ / kRangesName, RangesText(ranges));
    WriteText(staging_ / kManifestName, manifest.ToJson());
    ReplaceWith(staging_, final_path);
  }

 private:
  TileFormat format_;
  fs::path staging_;
};

class ArchiveWriter final : public TileWriter {
 public:
  ArchiveWriter(const TileFormat& format, const fs::path& staging, bool resume)
      : format_(format), staging_(staging) {
    const fs::path dbp = staging_ / kStagingDbName;
    if (!resume) fs::remove(dbp);
    db_ = std::make_unique<Db>(dbp.string(), SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
    // WAL: a commit is atomic and a crash keeps every committed tile; NORMAL
    // may lose the last commits on power loss, which only costs their redo.
    db_->Exec("PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL;");
    db_->Exec(
        "CREATE TABLE IF NOT EXISTS tiles (id INTEGER PRIMARY KEY, level INTEGER NOT NULL, "
        "data BLOB NOT NULL, min REAL, max REAL)");
    Stmt st(*db_, "SELECT id FROM tiles");
    while (sqlite3_step(st.s) == SQLITE_ROW) {
      done_.insert(static_cast<std::uint64_t>(sqlite3_column_int64(st.s, 0)));
    }
  }
  bool Has(const TileKey& tile) const override {
    std::lock_guard lock(mutex_);
    return done_.count(tile.id()) != 0;
  }
  std::optional<std::vector<std::uint8_t>> ReadStaged(const TileKey& tile) const override {
    std::lock_guard lock(mutex_);
    if (done_.count(tile.id()) == 0) return std::nullopt;
    Stmt st(*db_, "SELECT data FROM tiles WHERE id = ?");
    sqlite3_bind_int64(st.s, 1, SqlId(tile.id()));
    if (sqlite3_step(st.s) != SQLITE_ROW) return std::nullopt;
    const auto* p = static_cast<const std::uint8_t*>(sqlite3_column_blob(st.s, 0));
    return std::vector<std::uint8_t>(p, p + sqlite3_column_bytes(st.s, 0));
  }
  void Put(const TileKey& tile, const EncodedTile& encoded) override {
    std::lock_guard lock(mutex_);
    pending_.push_back({tile, encoded});
    pending_bytes_ += encoded.bytes.size();
    if (pending_.size() >= 256 || pending_bytes_ >= (std::size_t(32) << 20)) CommitPending();
  }
  void Flush() override {
    std::lock_guard lock(mutex_);
    CommitPending();
  }
  void Import(const std::string& other_staging) override {
    const fs::path other = fs::path(other_staging) / kStagingDbName;
    std::error_code ec;
    if (fs::equivalent(other_staging, staging_, ec) || !fs::exists(other)) return;
    std::lock_guard lock(mutex_);
    CommitPending();
    // A parameter binds the path: no quoting of file names in SQL text.
    {
      Stmt attach(*db_, "ATTACH DATABASE ? AS other");
      const std::string path = other.string();
      sqlite3_bind_text(attach.s, 1, path.c_str(), -1, SQLITE_TRANSIENT);
      if (sqlite3_step(attach.s) != SQLITE_DONE) {
        throw std::runtime_error("cannot open staged tiles '" + path + "': " +
                                 sqlite3_errmsg(db_->db));
      }
    }
    try {
      db_->Exec(
          "BEGIN; INSERT OR REPLACE INTO tiles (id, level, data) SELECT id, level, data FROM "
          "other.tiles; COMMIT");
    } catch (...) {
      sqlite3_exec(db_->db, "ROLLBACK", nullptr, nullptr, nullptr);
      sqlite3_exec(db_->db, "DETACH DATABASE other", nullptr, nullptr, nullptr);
      throw;
    }
    {
      Stmt st(*db_, "SELECT id FROM other.tiles");
      while (sqlite3_step(st.s) == SQLITE_ROW) {
        done_.insert(static_cast<std::uint64_t>(sqlite3_column_int64(st.s, 0)));
      }
    }
    db_->Exec("DETACH DATABASE other");
  }
  void Finish(const PyramidManifest& manifest,
              const std::vector<std::pair<TileKey, TileValueRange>>& ranges,
              const std::string& final_path) override {
    Flush();
    db_.reset();  // checkpoints the WAL into the staging file
    // Packed inside the staging directory (the same file system as the
    // output), so that a build killed while packing leaves nothing beside
    // the output, and a resume removes the half-packed file.
    const std::string tmp =
        (staging_ / ("archive.sqlite.tmp-" + std::to_string(getpid()))).string();
    fs::remove(tmp);
    {
      Db out(tmp, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
      // Fixed page size and no journal file; the file is renamed into place
      // only when complete.
      out.Exec("PRAGMA page_size=4096; PRAGMA journal_mode=OFF; PRAGMA synchronous=OFF;");
      out.Exec("BEGIN");
      out.Exec("CREATE TABLE metadata (name TEXT PRIMARY KEY, value TEXT NOT NULL)");
      out.Exec(
          "CREATE TABLE tiles (id INTEGER PRIMARY KEY, level INTEGER NOT NULL, data BLOB NOT "
          "NULL, min REAL, max REAL)");
      out.Exec("CREATE INDEX tiles_level ON tiles (level, id)");
      {
        Stmt st(out, "INSERT INTO metadata (name, value) VALUES (?, ?)");
        const std::string json = manifest.ToJson();
        const std::pair<std::string, std::string> rows[] = {
            {"format", "planet-pyramid"},
            {"manifest", json},
            {"version", std::to_string(kPyramidFormatVersion)},
        };
        for (const auto& [k, v] : rows) {
          sqlite3_bind_text(st.s, 1, k.c_str(), -1, SQLITE_TRANSIENT);
          sqlite3_bind_text(st.s, 2, v.c_str(), -1, SQLITE_TRANSIENT);
          if (sqlite3_step(st.s) != SQLITE_DONE) {
            throw std::runtime_error("SQLite '" + tmp + "': " + SqliteError(out.db));
          }
          sqlite3_reset(st.s);
        }
      }
      // Ranges are recomputed by the build (also for tiles a resume kept),
      // so the packed table takes them from `ranges`, not from staging.
      std::unordered_map<std::uint64_t, TileValueRange> by_id;
      for (const auto& [t, r] : ranges) by_id[t.id()] = r;
      {
        // Bound, not spliced into the SQL: the path may hold quotes.
        Stmt attach(out, "ATTACH DATABASE ? AS staging");
        const std::string staging_db = (staging_ / kStagingDbName).string();
        sqlite3_bind_text(attach.s, 1, staging_db.c_str(), -1, SQLITE_TRANSIENT);
        if (sqlite3_step(attach.s) != SQLITE_DONE) {
          throw std::runtime_error("SQLite: cannot attach '" + staging_db + "': " +
                                   SqliteError(out.db));
        }
      }
      {
        Stmt read(out, "SELECT id, level, data FROM staging.tiles ORDER BY id");
        Stmt write(out, "INSERT INTO tiles (id, level, data, min, max) VALUES (?, ?, ?, ?, ?)");
        const bool elevation = manifest.kind == "elevation";
        while (sqlite3_step(read.s) == SQLITE_ROW) {
          const std::int64_t id = sqlite3_column_int64(read.s, 0);
          sqlite3_bind_int64(write.s, 1, id);
          sqlite3_bind_int(write.s, 2, sqlite3_column_int(read.s, 1));
          sqlite3_bind_blob(write.s, 3, sqlite3_column_blob(read.s, 2),
                            sqlite3_column_bytes(read.s, 2), SQLITE_TRANSIENT);
          const auto it = by_id.find(static_cast<std::uint64_t>(id));
          if (elevation && it != by_id.end() && it->second.min == it->second.min) {
            sqlite3_bind_double(write.s, 4, it->second.min);
            sqlite3_bind_double(write.s, 5, it->second.max);
          } else {
            sqlite3_bind_null(write.s, 4);
            sqlite3_bind_null(write.s, 5);
          }
          if (sqlite3_step(write.s) != SQLITE_DONE) {
            throw std::runtime_error("SQLite '" + tmp + "': " + SqliteError(out.db));
          }
          sqlite3_reset(write.s);
        }
      }
      out.Exec("COMMIT");
      out.Exec("DETACH DATABASE staging");
    }
    {
      // Make the archive durable before it takes the final name.
      std::FILE* f = std::fopen(tmp.c_str(), "rb+");
      if (f) {
        fsync(fileno(f));
        std::fclose(f);
      }
    }
    ReplaceWith(tmp, final_path);
    fs::remove_all(staging_);
  }

 private:
  void CommitPending() {
    if (pending_.empty()) return;
    db_->Exec("BEGIN");
    Stmt st(*db_, "INSERT OR REPLACE INTO tiles (id, level, data) VALUES (?, ?, ?)");
    for (const auto& [tile, enc] : pending_) {
      sqlite3_bind_int64(st.s, 1, SqlId(tile.id()));
      sqlite3_bind_int(st.s, 2, tile.level());
      sqlite3_bind_blob(st.s, 3, enc.bytes.data(), static_cast<int>(enc.bytes.size()),
                        SQLITE_STATIC);
      if (sqlite3_step(st.s) != SQLITE_DONE) {
        const std::string why = SqliteError(db_->db);
        // SQLite rolls back by itself on some errors (SQLITE_FULL, I/O
        // errors); a second ROLLBACK would fail and hide `why`.
        if (!sqlite3_get_autocommit(db_->db)) {
          sqlite3_exec(db_->db, "ROLLBACK", nullptr, nullptr, nullptr);
        }
        throw std::runtime_error("SQLite '" + db_->path + "': " + why);
      }
      sqlite3_reset(st.s);
    }
    db_->Exec("COMMIT");
    for (const auto& p : pending_) done_.insert(p.first.id());
    pending_.clear();
    pending_bytes_ = 0;
  }

  TileFormat format_;
  fs::path staging_;
  std::unique_ptr<Db> db_;
  mutable std::mutex mutex_;
  std::vector<std::pair<TileKey, EncodedTile>> pending_;
  std::size_t pending_bytes_ = 0;
  std::unordered_set<std::uint64_t> done_;
};

}  // namespace

// ---------------------------------------------------------------------------
// Manifest.

Body PyramidManifest::GetBody() const {
  try {
    return Body::Parse(body);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("manifest: body: ") + e.what());
  }
}

Mapping PyramidManifest::GetMapping() const {
  try {
    return Mapping::FromName(mapping, mapping_param);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("manifest: mapping: ") + e.what());
  }
}

std::uint64_t PyramidManifest::total_tiles() const {
  std::uint64_t n = 0;
  for (const LevelInfo& l : levels) n += l.tiles;
  return n;
}

std::string PyramidManifest::ToJson() const {
  ordered_json j;
  j["format"] = "planet-pyramid";
  // Written as the version this library writes: a pyramid it adds tiles to
  // may hold tiles that only the current version allows.
  j["format_version"] = kPyramidFormatVersion;
  j["conventions"] = kConventions;
  j["body"] = body;
  j["mapping"] = {{"method", mapping},
                  {"param", mapping_param ? ordered_json(*mapping_param) : ordered_json()}};
  j["tile_size"] = format.layout.tile_size;
  j["border"] = format.layout.border;
  j["min_level"] = min_level;
  j["max_level"] = max_level;
  j["kind"] = kind;
  j["data_type"] = TileDataTypeName(format.type);
  j["encoding"] = TileEncodingName(format.encoding);
  j["tile_extension"] = format.extension();
  j["scale"] = format.scale;
  j["offset"] = format.offset;
  j["srgb"] = srgb;
  j["nodata"] = format.type == TileDataType::kRgba8   ? "alpha 0"
                : format.type == TileDataType::kInt16 ? "code -32768"
                                                      : "NaN";
  j["value_range"] = kind == "elevation"
                         ? ordered_json::array({NumberOrNull(value_min), NumberOrNull(value_max)})
                         : ordered_json();
  j["coverage"] = {{"global", global},
                   {"west", west},
                   {"south", south},
                   {"east", east},
                   {"north", north}};
  ordered_json lv = ordered_json::array();
  for (const LevelInfo& l : levels) lv.push_back({{"level", l.level}, {"tiles", l.tiles}});
  j["levels"] = lv;
  j["tile_count"] = total_tiles();
  j["input"] = {{"name", input_name}, {"size", input_size}, {"crc32", input_crc32}};
  if (!inputs.empty()) {
    ordered_json in = ordered_json::array();
    for (const ManifestInput& i : inputs) {
      in.push_back({{"order", i.order},
                    {"path", i.path},
                    {"size", i.size},
                    {"crc32", i.crc32},
                    {"vertical", i.vertical},
                    {"coverage",
                     {{"global", i.global},
                      {"west", i.west},
                      {"south", i.south},
                      {"east", i.east},
                      {"north", i.north}}}});
    }
    j["inputs"] = in;
    j["vertical"] = {{"datum", vertical},
                     {"geoid", geoid_path.empty()
                                   ? ordered_json()
                                   : ordered_json{{"path", geoid_path},
                                                  {"size", geoid_size},
                                                  {"crc32", geoid_crc32}}}};
  }
  j["build"] = ordered_json::parse(build_options);
  return j.dump(2) + "\n";
}

namespace {

// An integer field in [lo, hi]. nlohmann's get<int>() would convert a float
// (1e300: undefined behaviour) or wrap a large integer; a manifest's
// integers are checked instead.
std::int64_t IntegerIn(const nlohmann::json& j, const std::string& what, const char* name,
                       std::int64_t lo, std::int64_t hi) {
  bool ok = false;
  std::int64_t v = 0;
  if (j.is_number_unsigned()) {
    const std::uint64_t u = j.get<std::uint64_t>();
    ok = hi >= 0 && u <= static_cast<std::uint64_t>(hi);
    v = ok ? static_cast<std::int64_t>(u) : 0;
  } else if (j.is_number_integer()) {
    v = j.get<std::int64_t>();
    ok = v <= hi;
  }
  if (!ok || v < lo) {
    throw InputError(what + ": " + name + " must be an integer in " + std::to_string(lo) + ".." +
                     std::to_string(hi) + ", got " + j.dump().substr(0, 40));
  }
  return v;
}

}  // namespace

PyramidManifest PyramidManifest::FromJson(std::string_view text, const std::string& what) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(what + ": not valid JSON (" + e.what() + ")");
  }
  PyramidManifest m;
  try {
    if (j.value("format", "") != "planet-pyramid") {
      throw InputError(what + ": not a planet-pyramid manifest");
    }
    m.format_version = static_cast<int>(
        IntegerIn(j.at("format_version"), what, "format_version", 0, 1 << 30));
    if (m.format_version < kOldestPyramidFormatVersion || m.format_version > kPyramidFormatVersion) {
      throw InputError(what + ": format version " + std::to_string(m.format_version) +
                       " is not supported (this library reads versions " +
                       std::to_string(kOldestPyramidFormatVersion) + " to " +
                       std::to_string(kPyramidFormatVersion) + ")");
    }
    m.body = j.at("body").get<std::string>();
    m.mapping = j.at("mapping").at("method").get<std::string>();
    if (!j.at("mapping").at("param").is_null()) m.mapping_param = j["mapping"]["param"].get<double>();
    // The sizes libplanet writes (PyramidBuildOptions::Validate); anything
    // else is refused before a reader sizes buffers by it.
    m.format.layout.tile_size =
        static_cast<int>(IntegerIn(j.at("tile_size"), what, "tile_size", 64, 1024));
    if ((m.format.layout.tile_size & (m.format.layout.tile_size - 1)) != 0) {
      throw InputError(what + ": tile_size must be a power of two in 64..1024, got " +
                       std::to_string(m.format.layout.tile_size));
    }
    m.format.layout.border = static_cast<int>(IntegerIn(j.at("border"), what, "border", 1, 4));
    m.min_level = static_cast<int>(
        IntegerIn(j.at("min_level"), what, "min_level", 0, TileKey::kMaxLevel));
    m.max_level = static_cast<int>(
        IntegerIn(j.at("max_level"), what, "max_level", 0, TileKey::kMaxLevel));
    m.kind = j.at("kind").get<std::string>();
    const auto type = ParseTileDataType(j.at("data_type").get<std::string>());
    const auto enc = ParseTileEncoding(j.at("encoding").get<std::string>());
    if (!type || !enc) throw InputError(what + ": unknown data_type or encoding");
    m.format.type = *type;
    m.format.encoding = *enc;
    m.format.scale = j.at("scale").get<double>();
    m.format.offset = j.at("offset").get<double>();
    if (!m.format.valid()) throw InputError(what + ": invalid tile format");
    if (m.kind != "elevation" && m.kind != "imagery") throw InputError(what + ": unknown kind");
    if ((m.kind == "imagery") != (m.format.type == TileDataType::kRgba8)) {
      throw InputError(what + ": kind and data_type disagree");
    }
    if (m.min_level < 0 || m.max_level < m.min_level || m.max_level > TileKey::kMaxLevel) {
      throw InputError(what + ": invalid levels");
    }
    m.srgb = j.at("srgb").get<bool>();
    if (m.kind == "elevation") {
      m.value_min = JsonNumberOrNaN(j.at("value_range").at(0));
      m.value_max = JsonNumberOrNaN(j.at("value_range").at(1));
    }
    const auto& c = j.at("coverage");
    m.global = c.at("global").get<bool>();
    m.west = c.at("west").get<double>();
    m.south = c.at("south").get<double>();
    m.east = c.at("east").get<double>();
    m.north = c.at("north").get<double>();
    for (const auto& l : j.at("levels")) {
      const int level = static_cast<int>(
          IntegerIn(l.at("level"), what, "a level's level", m.min_level, m.max_level));
      // At most every tile of the level: 6 * 4^level.
      const auto tiles = static_cast<std::uint64_t>(IntegerIn(
          l.at("tiles"), what, "a level's tiles", 0, std::int64_t{6} << (2 * level)));
      m.levels.push_back({level, tiles});
    }
    m.input_name = j.at("input").at("name").get<std::string>();
    m.input_size = static_cast<std::uint64_t>(IntegerIn(
        j.at("input").at("size"), what, "input size", 0, std::numeric_limits<std::int64_t>::max()));
    m.input_crc32 = j.at("input").at("crc32").get<std::string>();
    m.build_options = j.at("build").dump();
    if (j.contains("inputs")) {
      for (const auto& i : j.at("inputs")) {
        ManifestInput in;
        in.order = i.at("order").get<int>();
        in.path = i.at("path").get<std::string>();
        in.size = i.at("size").get<std::uint64_t>();
        in.crc32 = i.at("crc32").get<std::string>();
        in.vertical = i.at("vertical").get<std::string>();
        const auto& ic = i.at("coverage");
        in.global = ic.at("global").get<bool>();
        in.west = ic.at("west").get<double>();
        in.south = ic.at("south").get<double>();
        in.east = ic.at("east").get<double>();
        in.north = ic.at("north").get<double>();
        m.inputs.push_back(std::move(in));
      }
      const auto& v = j.at("vertical");
      m.vertical = v.at("datum").get<std::string>();
      if (!v.at("geoid").is_null()) {
        m.geoid_path = v["geoid"].at("path").get<std::string>();
        m.geoid_size = v["geoid"].at("size").get<std::uint64_t>();
        m.geoid_crc32 = v["geoid"].at("crc32").get<std::string>();
      }
    }
  } catch (const nlohmann::json::exception& e) {
    throw InputError(what + ": missing or invalid field (" + e.what() + ")");
  }
  return m;
}

const char* StoreFormatName(StoreFormat format) {
  return format == StoreFormat::kDirectory ? "directory" : "archive";
}

std::string DirectoryTilePath(const TileKey& tile, const TileFormat& format) {
  return "tiles/" + tile.ToString() + "." + format.extension();
}

// ---------------------------------------------------------------------------
// TileStore.

std::unique_ptr<TileStore> TileStore::Open(const std::string& path) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw InputError("pyramid '" + path + "' does not exist");
  if (fs::is_directory(st)) {
    const fs::path mp = fs::path(path) / kManifestName;
    if (!fs::exists(mp)) {
      throw InputError("'" + path + "' is not a pyramid (no " + kManifestName + ")");
    }
    PyramidManifest m = PyramidManifest::FromJson(ReadWholeFile(mp), mp.string());
    return std::make_unique<DirectoryStore>(fs::path(path), std::move(m));
  }
  {
    std::ifstream in(path, std::ios::binary);
    char magic[16] = {};
    in.read(magic, sizeof magic);
    if (std::string(magic, 15) != "SQLite format 3") {
      throw InputError("'" + path + "' is neither a pyramid directory nor a SQLite archive");
    }
  }
  auto db = std::make_unique<Db>(path, SQLITE_OPEN_READONLY);
  std::string json;
  {
    Stmt q(*db, "SELECT value FROM metadata WHERE name = 'manifest'");
    const int rc = sqlite3_step(q.s);
    if (rc != SQLITE_ROW && rc != SQLITE_DONE) {
      throw InputError("cannot read SQLite archive '" + path + "': " + SqliteError(db->db));
    }
    const unsigned char* text = rc == SQLITE_ROW ? sqlite3_column_text(q.s, 0) : nullptr;
    if (!text) throw InputError("'" + path + "': the archive has no manifest");
    json.assign(reinterpret_cast<const char*>(text),
                static_cast<std::size_t>(sqlite3_column_bytes(q.s, 0)));
  }
  PyramidManifest m = PyramidManifest::FromJson(json, path + " (manifest)");
  return std::make_unique<ArchiveStore>(std::move(db), std::move(m));
}

std::optional<TileImage> TileStore::ReadTile(const TileKey& tile) const {
  const auto bytes = ReadBytes(tile);
  if (!bytes) return std::nullopt;
  return DecodeTile(manifest().format, *bytes, "tile " + tile.ToString());
}

std::unique_ptr<TileWriter> TileWriter::Create(StoreFormat store, const TileFormat& format,
                                               const std::string& staging, bool resume) {
  const fs::path dir(staging);
  fs::create_directories(dir);
  if (resume) RemoveTemporaries(dir);
  if (store == StoreFormat::kDirectory) return std::make_unique<DirectoryWriter>(format, dir);
  return std::make_unique<ArchiveWriter>(format, dir, resume);
}

}  // namespace planet
