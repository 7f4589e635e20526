// Tile stores: what both formats share (store_directory.cc and
// store_archive.cc hold each format; manifest.cc the manifest).
#include "planet/store.h"

#include <libdeflate.h>
#include <sys/stat.h>

#include <cinttypes>
#include <cstdio>
#include <filesystem>

#include "atomic_file.h"
#include "publish.h"
#include "store_internal.h"

namespace planet {

namespace fs = std::filesystem;

namespace detail {

std::string GenerationName(std::string_view manifest_text) {
  char text[16];
  std::snprintf(text, sizeof text, "%08" PRIx32,
                static_cast<std::uint32_t>(
                    libdeflate_crc32(0, manifest_text.data(), manifest_text.size())));
  return text;
}

std::pair<std::uint64_t, std::uint64_t> PathIdentity(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return {0, 0};
  return {st.st_dev, st.st_ino};
}

TileReadError CorruptTile(const std::string& store_path, const TileKey& tile, std::size_t size,
                          std::uint32_t crc, std::uint64_t want_size, std::uint32_t want_crc) {
  char text[160];
  std::snprintf(text, sizeof text,
                ": %zu bytes with CRC-32 %08" PRIx32 ", the index records %" PRIu64
                " bytes with CRC-32 %08" PRIx32,
                size, crc, want_size, want_crc);
  return TileReadError(TileReadError::Kind::kCorrupt,
                       "tile " + tile.ToString() + " of '" + store_path + "' is corrupt" + text);
}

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
  internal::WriteAtomically(path.string(), text);
}

}  // namespace detail

std::uint64_t MaxTileBytes(const TileFormat& format) {
  return 2 * static_cast<std::uint64_t>(format.sample_count()) * 4 + (std::uint64_t{1} << 20);
}

const char* StoreFormatName(StoreFormat format) {
  return format == StoreFormat::kDirectory ? "directory" : "archive";
}

std::string DirectoryTilePath(const TileKey& tile, const TileFormat& format) {
  return "tiles/" + tile.ToString() + "." + format.extension();
}

std::unique_ptr<TileStore> TileStore::Open(const std::string& path) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw InputError("pyramid '" + path + "' does not exist");
  if (fs::is_directory(st)) return detail::OpenDirectoryStore(path);
  return detail::OpenArchiveStore(path);
}

bool TileStore::Superseded() const {
  if (identity_ == std::pair<std::uint64_t, std::uint64_t>{0, 0}) return false;
  const auto now = detail::PathIdentity(path_);
  return now != std::pair<std::uint64_t, std::uint64_t>{0, 0} && now != identity_;
}

std::optional<std::vector<std::uint8_t>> TileStore::ReadBytes(const TileKey& tile) const {
  std::optional<StoredBytes> b = Read(tile);
  if (!b) return std::nullopt;
  return std::move(b->bytes);
}

std::optional<TileImage> TileStore::ReadTile(const TileKey& tile) const {
  const auto bytes = ReadBytes(tile);
  if (!bytes) return std::nullopt;
  return DecodeTile(manifest().format, *bytes, "tile " + tile.ToString());
}

int RemoveRetiredGenerations(const std::string& path) {
  return detail::SweepRetiredGenerations(fs::path(path));
}

std::unique_ptr<TileWriter> TileWriter::Create(StoreFormat store, const TileFormat& format,
                                               const std::string& staging, bool resume) {
  const fs::path dir(staging);
  fs::create_directories(dir);
  if (resume) detail::RemoveTemporaries(dir);
  if (store == StoreFormat::kDirectory) return detail::MakeDirectoryWriter(format, dir);
  return detail::MakeArchiveWriter(format, dir, resume);
}

}  // namespace planet
