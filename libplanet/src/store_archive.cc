// The archive store (docs/formats.md, "Archive"): one SQLite file whose
// tiles table is the index (a tile is there or absent; format version 3
// adds each tile's CRC-32), and its writer.
#include <fcntl.h>
#include <libdeflate.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <limits>
#include <mutex>
#include <unordered_map>
#include <unordered_set>

#include "beneath.h"
#include "publish.h"
#include "sqlite_db.h"
#include "store_internal.h"

namespace planet::detail {
namespace {

namespace fs = std::filesystem;

// Signed view of a tile id, as the archive's INTEGER PRIMARY KEY holds it.
std::int64_t SqlId(std::uint64_t id) { return static_cast<std::int64_t>(id); }

std::uint32_t Crc32(const void* data, std::size_t n) {
  return static_cast<std::uint32_t>(libdeflate_crc32(0, data, n));
}

class ArchiveStore final : public TileStore {
 public:
  ArchiveStore(std::unique_ptr<Db> db, const std::string& path, PyramidManifest m,
               std::string generation, std::pair<std::uint64_t, std::uint64_t> identity)
      : TileStore(std::move(m), path, std::move(generation), identity),
        db_(std::move(db)),
        checked_(manifest().format_version >= 3),
        max_bytes_(MaxTileBytes(manifest().format)) {
    // Prepared at once: a file that lacks the table or (version 3) the
    // crc32 column is refused when opened, not at its first tile.
    read_ = std::make_unique<Stmt>(*db_, checked_ ? "SELECT data, crc32 FROM tiles WHERE id = ?"
                                                  : "SELECT data FROM tiles WHERE id = ?");
  }
  StoreFormat format() const override { return StoreFormat::kArchive; }
  std::optional<StoredBytes> Read(const TileKey& tile) const override {
    std::lock_guard lock(mutex_);
    // One statement prepared once and reset after each read (a served
    // archive reads tiles all day).
    sqlite3_stmt* st = read_->s;
    struct Reset {
      sqlite3_stmt* s;
      ~Reset() { sqlite3_reset(s); }
    } reset{st};
    sqlite3_bind_int64(st, 1, SqlId(tile.id()));
    const int rc = sqlite3_step(st);
    if (rc == SQLITE_DONE) return std::nullopt;
    if (rc != SQLITE_ROW) {
      const std::string why = SqliteError(db_->db);
      const int code = rc & 0xff;
      // A damaged file is corrupt; a busy or failing disk may pass.
      const auto kind = code == SQLITE_CORRUPT || code == SQLITE_NOTADB
                            ? TileReadError::Kind::kCorrupt
                            : TileReadError::Kind::kUnavailable;
      throw TileReadError(kind, "cannot read tile " + tile.ToString() + " of '" + path() +
                                    "': " + why);
    }
    const auto* p = static_cast<const std::uint8_t*>(sqlite3_column_blob(st, 0));
    const int n = sqlite3_column_bytes(st, 0);
    if (static_cast<std::uint64_t>(n) > max_bytes_) {
      throw TileReadError(TileReadError::Kind::kRefused,
                          "refusing tile " + tile.ToString() + " of '" + path() + "': " +
                              std::to_string(n) + " bytes exceed the limit of " +
                              std::to_string(max_bytes_));
    }
    StoredBytes out{std::vector<std::uint8_t>(p, p + n), Crc32(p, static_cast<std::size_t>(n))};
    if (checked_) {
      const auto want = static_cast<std::uint32_t>(sqlite3_column_int64(st, 1));
      if (out.crc32 != want) throw CorruptTile(path(), tile, out.bytes.size(), out.crc32, n, want);
    }
    return out;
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
  bool checked_;
  std::uint64_t max_bytes_;
  mutable std::mutex mutex_;
  std::unique_ptr<Stmt> read_;  // finalized before db_ closes (declared after it)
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
  void PutFrom(const TileKey& tile, const TileStore& source,
               const TileValueRange& range) override {
    std::optional<StoredBytes> b = source.Read(tile);
    if (!b) throw InputError("'" + source.path() + "' lacks tile " + tile.ToString());
    Put(tile, EncodedTile{std::move(b->bytes), range});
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
          "NULL, min REAL, max REAL, crc32 INTEGER NOT NULL)");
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
        Stmt write(out,
                   "INSERT INTO tiles (id, level, data, min, max, crc32) VALUES (?, ?, ?, ?, ?, ?)");
        const bool elevation = manifest.kind == "elevation";
        while (sqlite3_step(read.s) == SQLITE_ROW) {
          const std::int64_t id = sqlite3_column_int64(read.s, 0);
          const void* data = sqlite3_column_blob(read.s, 2);
          const int n = sqlite3_column_bytes(read.s, 2);
          sqlite3_bind_int64(write.s, 1, id);
          sqlite3_bind_int(write.s, 2, sqlite3_column_int(read.s, 1));
          sqlite3_bind_blob(write.s, 3, data, n, SQLITE_TRANSIENT);
          const auto it = by_id.find(static_cast<std::uint64_t>(id));
          if (elevation && it != by_id.end() && it->second.min == it->second.min) {
            sqlite3_bind_double(write.s, 4, it->second.min);
            sqlite3_bind_double(write.s, 5, it->second.max);
          } else {
            sqlite3_bind_null(write.s, 4);
            sqlite3_bind_null(write.s, 5);
          }
          sqlite3_bind_int64(write.s, 6, Crc32(data, static_cast<std::size_t>(n)));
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
    PublishPyramid(tmp, final_path);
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

std::unique_ptr<TileStore> OpenArchiveStore(const std::string& path) {
  for (int attempt = 0;; ++attempt) {
    std::pair<std::uint64_t, std::uint64_t> identity{0, 0};
    {
      UniqueFd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK));
      if (!fd) throw InputError("cannot open pyramid '" + path + "': " + std::strerror(errno));
      struct stat st {};
      char magic[16] = {};
      if (::fstat(fd.get(), &st) != 0 || !S_ISREG(st.st_mode) ||
          ::pread(fd.get(), magic, sizeof magic, 0) != static_cast<ssize_t>(sizeof magic) ||
          std::string(magic, 15) != "SQLite format 3") {
        throw InputError("'" + path + "' is neither a pyramid directory nor a SQLite archive");
      }
      identity = {st.st_dev, st.st_ino};
    }
    auto db = std::make_unique<Db>(path, SQLITE_OPEN_READONLY);
    // A publication between the check and SQLite's open: read the new file.
    if (PathIdentity(path) != identity && attempt < 3) continue;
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
    return std::make_unique<ArchiveStore>(std::move(db), path, std::move(m), GenerationName(json),
                                          identity);
  }
}

std::unique_ptr<TileWriter> MakeArchiveWriter(const TileFormat& format, const fs::path& staging,
                                              bool resume) {
  return std::make_unique<ArchiveWriter>(format, staging, resume);
}

}  // namespace planet::detail
