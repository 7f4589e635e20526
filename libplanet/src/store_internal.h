// What the two stores (store_directory.cc, store_archive.cc) and the common
// part (store.cc) share. Not part of the library's interface.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "planet/store.h"

namespace planet::detail {

inline constexpr const char* kManifestName = "manifest.json";
/// Format version 3: every tile's size, CRC-32 and value range.
inline constexpr const char* kIndexName = "tile_index.tsv";
/// Versions 1 and 2: elevation tiles' value ranges only.
inline constexpr const char* kRangesName = "tile_ranges.tsv";
inline constexpr const char* kStagingDbName = "tiles.sqlite";
/// The largest manifest and index files read, bytes.
inline constexpr std::uint64_t kMaxManifestBytes = std::uint64_t{64} << 20;
inline constexpr std::uint64_t kMaxIndexBytes = std::uint64_t{16} << 30;

/// A generation's name: the CRC-32 of its manifest text, 8 hex digits.
std::string GenerationName(std::string_view manifest_text);

/// (st_dev, st_ino) of what `path` names now (following symbolic links);
/// {0, 0} when it names nothing.
std::pair<std::uint64_t, std::uint64_t> PathIdentity(const std::string& path);

/// The message and error for a tile whose bytes disagree with the index.
TileReadError CorruptTile(const std::string& store_path, const TileKey& tile, std::size_t size,
                          std::uint32_t crc, std::uint64_t want_size, std::uint32_t want_crc);

std::unique_ptr<TileStore> OpenDirectoryStore(const std::string& path);
std::unique_ptr<TileStore> OpenArchiveStore(const std::string& path);
/// The open root directory of a directory store, or -1 for another store.
int DirectoryStoreRoot(const TileStore& store);

std::unique_ptr<TileWriter> MakeDirectoryWriter(const TileFormat& format,
                                                const std::filesystem::path& staging);
std::unique_ptr<TileWriter> MakeArchiveWriter(const TileFormat& format,
                                              const std::filesystem::path& staging, bool resume);

/// Removes leftovers of interrupted atomic writes (".tmp-" files) below `dir`.
void RemoveTemporaries(const std::filesystem::path& dir);
/// Writes `text` to `path` atomically (internal::WriteAtomically).
void WriteText(const std::filesystem::path& path, const std::string& text);

}  // namespace planet::detail
