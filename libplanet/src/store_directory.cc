// The directory store (docs/formats.md, "Directory"): a tree of tile files
// with manifest.json and tile_index.tsv, read beneath the tree's open
// descriptor, and its writer.
#include <dirent.h>
#include <fcntl.h>
#include <libdeflate.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <mutex>
#include <unordered_map>

#include "beneath.h"
#include "atomic_file.h"
#include "publish.h"
#include "store_internal.h"
#include "tile_index.h"

namespace planet::detail {
namespace {

namespace fs = std::filesystem;

// 'path/name', quoted for a message (built by append: GCC 12 warns falsely
// of overlapping copies in "'" + std::string temporaries).
std::string QuotedPath(const std::string& root, const std::string& name) {
  std::string q(1, '\'');
  q.append((fs::path(root) / name).string()).push_back('\'');
  return q;
}

std::uint32_t Crc32(std::span<const std::uint8_t> bytes) {
  return static_cast<std::uint32_t>(libdeflate_crc32(0, bytes.data(), bytes.size()));
}

// The names in an open directory, with whether each is a directory (never
// following a symbolic link: links are reported as neither).
std::vector<std::pair<std::string, bool>> ListDirectory(UniqueFd dir) {
  std::vector<std::pair<std::string, bool>> names;
  DIR* d = ::fdopendir(dir.get());
  if (!d) return names;
  dir.release();  // owned by `d` now
  while (const dirent* e = ::readdir(d)) {
    const std::string name = e->d_name;
    if (name == "." || name == "..") continue;
    bool is_dir = e->d_type == DT_DIR;
    if (e->d_type == DT_UNKNOWN) {
      struct stat st {};
      is_dir = ::fstatat(::dirfd(d), e->d_name, &st, AT_SYMLINK_NOFOLLOW) == 0 &&
               S_ISDIR(st.st_mode);
    }
    names.emplace_back(name, is_dir);
  }
  ::closedir(d);
  return names;
}

class DirectoryStore final : public TileStore {
 public:
  DirectoryStore(UniqueFd root, const std::string& path, PyramidManifest m,
                 std::string generation, std::pair<std::uint64_t, std::uint64_t> identity,
                 TileIndex index, bool has_index)
      : TileStore(std::move(m), path, std::move(generation), identity),
        root_(std::move(root)),
        index_(std::move(index)),
        has_index_(has_index),
        max_bytes_(MaxTileBytes(manifest().format)) {}

  StoreFormat format() const override { return StoreFormat::kDirectory; }

  std::optional<StoredBytes> Read(const TileKey& tile) const override {
    const PyramidManifest& m = manifest();
    if (tile.level() < m.min_level || tile.level() > m.max_level) return std::nullopt;
    const TileIndexEntry* entry = index_.Find(tile.id());
    // Whether the tile must exist: the index lists it, or (versions 1 and 2
    // of imagery, which have no index) the pyramid is global.
    bool listed = entry != nullptr;
    if (!listed) {
      if (has_index_) return std::nullopt;
      listed = m.global;
    }
    const std::string rel = DirectoryTilePath(tile, m.format);
    BeneathRead r = ReadFileBeneath(root_.get(), rel, max_bytes_);
    const std::string where = QuotedPath(path(), rel);
    switch (r.status) {
      case BeneathStatus::kRead:
        break;
      case BeneathStatus::kAbsent:
        if (!listed) return std::nullopt;
        throw TileReadError(TileReadError::Kind::kUnavailable,
                            "tile " + tile.ToString() + " of pyramid '" + path() +
                                "' is in its index but its file " + where + " is missing");
      case BeneathStatus::kRefused:
        throw TileReadError(TileReadError::Kind::kRefused,
                            "refusing to read " + where + ": " + r.why);
      case BeneathStatus::kFailed:
        throw TileReadError(TileReadError::Kind::kUnavailable,
                            "cannot read " + where + ": " + r.why);
    }
    const std::uint32_t crc = Crc32(r.bytes);
    if (entry && index_.checked() && (r.bytes.size() != entry->size || crc != entry->crc32)) {
      throw CorruptTile(path(), tile, r.bytes.size(), crc, entry->size, entry->crc32);
    }
    return StoredBytes{std::move(r.bytes), crc};
  }

  std::vector<std::uint64_t> TileIds(int level) const override {
    if (has_index_) return index_.Ids(level);
    // Versions 1 and 2 of imagery: the tiles are the files there.
    std::vector<std::uint64_t> ids;
    const std::string ext = std::string(".") + manifest().format.extension();
    for (int f = 0; f < kFaceCount; ++f) {
      const std::string dir = "tiles/" + std::to_string(f) + "/" + std::to_string(level);
      for (const auto& [x, x_is_dir] : ListDirectory(OpenDirectoryBeneath(root_.get(), dir))) {
        if (!x_is_dir) continue;
        for (const auto& [name, is_dir] :
             ListDirectory(OpenDirectoryBeneath(root_.get(), dir + "/" + x))) {
          if (is_dir || name.size() <= ext.size() ||
              name.compare(name.size() - ext.size(), ext.size(), ext) != 0) {
            continue;
          }
          try {
            ids.push_back(TileKey::Parse(std::to_string(f) + "/" + std::to_string(level) + "/" +
                                         x + "/" + name.substr(0, name.size() - ext.size()))
                              .id());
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
    if (manifest().kind != "elevation") return std::nullopt;
    const TileIndexEntry* e = index_.Find(tile.id());
    if (!e) return std::nullopt;
    return e->range;
  }

  int root() const { return root_.get(); }

 private:
  UniqueFd root_;  // the generation's tree, locked shared while open
  TileIndex index_;
  bool has_index_;
  std::uint64_t max_bytes_;
};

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
    internal::WriteAtomically(p.string(), encoded.bytes);
    Remember(tile, encoded.bytes.size(), Crc32(encoded.bytes));
  }
  void PutFrom(const TileKey& tile, const TileStore& source,
               const TileValueRange& /*range: Finish takes every range*/) override {
    const std::optional<StoredBytes> b = source.Read(tile);
    if (!b) throw InputError("'" + source.path() + "' lacks tile " + tile.ToString());
    const std::string rel = DirectoryTilePath(tile, format_);
    const fs::path to = staging_ / rel;
    fs::create_directories(to.parent_path());
    const int root = DirectoryStoreRoot(source);
    // The same bytes under a second name (read and checked just now); a
    // copy where links are not possible (another file system).
    if (root < 0 || ::linkat(root, rel.c_str(), AT_FDCWD, to.c_str(), 0) != 0) {
      internal::WriteAtomically(to.string(), b->bytes);
    }
    Remember(tile, b->bytes.size(), b->crc32);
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
    // The index: every tile file staged, with its size and CRC-32 (read
    // back for tiles this process did not write: kept by a resume, moved
    // in from partitions) and its value range.
    std::unordered_map<std::uint64_t, TileValueRange> range_of;
    for (const auto& [t, r] : ranges) range_of[t.id()] = r;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const std::string ext = std::string(".") + format_.extension();
    std::vector<TileIndexEntry> entries;
    const fs::path tiles = staging_ / "tiles";
    std::error_code ec;
    if (fs::is_directory(tiles, ec)) {
      for (const auto& e : fs::recursive_directory_iterator(tiles)) {
        const std::string name = e.path().filename().string();
        if (!e.is_regular_file() || name.find(".tmp-") != std::string::npos ||
            name.size() <= ext.size() || name.compare(name.size() - ext.size(), ext.size(), ext)) {
          continue;
        }
        const fs::path rel = fs::relative(e.path(), tiles);
        TileKey key;
        try {
          const std::string text = rel.generic_string();
          key = TileKey::Parse(text.substr(0, text.size() - ext.size()));
        } catch (const std::invalid_argument&) {
          continue;
        }
        TileIndexEntry entry;
        entry.id = key.id();
        const auto known = known_.find(key.id());
        if (known != known_.end()) {
          entry.size = known->second.first;
          entry.crc32 = known->second.second;
        } else {
          std::ifstream in(e.path(), std::ios::binary);
          const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                                std::istreambuf_iterator<char>());
          if (!in.good() && !in.eof()) {
            throw std::runtime_error("cannot read staged tile '" + e.path().string() + "'");
          }
          entry.size = bytes.size();
          entry.crc32 = Crc32(bytes);
        }
        const auto r = range_of.find(key.id());
        entry.range = r != range_of.end() && manifest.kind == "elevation" ? r->second
                                                                           : TileValueRange{nan, nan};
        entries.push_back(entry);
      }
    }
    WriteText(staging_ / kIndexName, TileIndex::Format(std::move(entries)));
    fs::remove(staging_ / kRangesName, ec);
    WriteText(staging_ / kManifestName, manifest.ToJson());
    PublishPyramid(staging_, final_path);
  }

 private:
  void Remember(const TileKey& tile, std::size_t size, std::uint32_t crc) {
    std::lock_guard lock(mutex_);
    known_[tile.id()] = {size, crc};
  }

  TileFormat format_;
  fs::path staging_;
  std::mutex mutex_;
  std::unordered_map<std::uint64_t, std::pair<std::uint64_t, std::uint32_t>> known_;
};

// Reads a small file of the tree (manifest, index) beneath its descriptor.
std::string ReadTreeFile(int root, const std::string& path, const char* name,
                         std::uint64_t max_bytes) {
  BeneathRead r = ReadFileBeneath(root, name, max_bytes);
  const std::string where = QuotedPath(path, name);
  if (r.status == BeneathStatus::kAbsent) throw InputError(where + " is missing");
  if (r.status != BeneathStatus::kRead) throw InputError("cannot read " + where + ": " + r.why);
  return std::string(r.bytes.begin(), r.bytes.end());
}

}  // namespace

std::unique_ptr<TileStore> OpenDirectoryStore(const std::string& path) {
  for (int attempt = 0;; ++attempt) {
    // The path as the user named it (a symbolic link to the pyramid is the
    // user's choice); everything inside is read beneath this descriptor.
    UniqueFd root(::open(path.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
    if (!root) {
      throw InputError("cannot open pyramid '" + path + "': " + std::strerror(errno));
    }
    if (!LockGenerationShared(root.get())) {
      // Removed between open and lock (a retired generation swept): the
      // path names a newer one now.
      if (attempt < 3) continue;
      throw InputError("pyramid '" + path + "' keeps being replaced while it is opened");
    }
    struct stat st {};
    ::fstat(root.get(), &st);
    const BeneathRead probe = ReadFileBeneath(root.get(), kManifestName, kMaxManifestBytes);
    if (probe.status == BeneathStatus::kAbsent) {
      throw InputError("'" + path + "' is not a pyramid (no " + kManifestName + ")");
    }
    const std::string text = ReadTreeFile(root.get(), path, kManifestName, kMaxManifestBytes);
    PyramidManifest m =
        PyramidManifest::FromJson(text, (fs::path(path) / kManifestName).string());
    TileIndex index;
    bool has_index = false;
    if (m.format_version >= 3) {
      index = TileIndex::ParseChecked(ReadTreeFile(root.get(), path, kIndexName, kMaxIndexBytes),
                                      m, (fs::path(path) / kIndexName).string());
      has_index = true;
    } else if (m.kind == "elevation") {
      index = TileIndex::ParseRanges(ReadTreeFile(root.get(), path, kRangesName, kMaxIndexBytes),
                                     (fs::path(path) / kRangesName).string());
      has_index = true;
    }
    return std::make_unique<DirectoryStore>(
        std::move(root), path, std::move(m), GenerationName(text),
        std::pair<std::uint64_t, std::uint64_t>{st.st_dev, st.st_ino}, std::move(index),
        has_index);
  }
}

int DirectoryStoreRoot(const TileStore& store) {
  const auto* d = dynamic_cast<const DirectoryStore*>(&store);
  return d ? d->root() : -1;
}

std::unique_ptr<TileWriter> MakeDirectoryWriter(const TileFormat& format,
                                                const fs::path& staging) {
  return std::make_unique<DirectoryWriter>(format, staging);
}

}  // namespace planet::detail
