// The archive reader: TileStore::Open (store.h) on the fuzzer's bytes as a
// SQLite file, then what readers do with it: list each level's tiles, read
// and decode them, sample, and (for pyramids small enough to list) verify.
// Only InputError (and std::invalid_argument from sampling a level or
// place the pyramid lacks) may come out.
#include <cstdint>
#include <stdexcept>

#include "fuzz_util.h"
#include "planet/pyramid.h"
#include "planet/raster.h"
#include "planet/store.h"

using planet::fuzz::Fail;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = planet::fuzz::WriteScratchFile("archive.sqlite", data, size);
  try {
    const auto store = planet::TileStore::Open(path);
    const planet::PyramidManifest& m = store->manifest();
    if (store->format() != planet::StoreFormat::kArchive) Fail("not opened as an archive");
    for (int level = m.min_level; level <= m.max_level && level <= 4; ++level) {
      const std::vector<std::uint64_t> ids = store->TileIds(level);
      for (std::size_t k = 0; k < ids.size() && k < 8; ++k) {
        const planet::TileKey key = planet::TileKey::FromId(ids[k]);
        if (key.level() != level) Fail("TileIds returned a tile of another level");
        // A corrupt file's index may list rows its table lacks
        // (regressions/fuzz_archive): then the tile is absent.
        const auto image = store->ReadTile(key);
        if (image && image->values.size() != m.format.sample_count()) {
          Fail("decoded tile has the wrong size");
        }
        (void)store->ValueRange(key);
      }
    }
    try {
      (void)planet::SamplePyramid(*store, 27.988, 86.925);
    } catch (const std::invalid_argument&) {
    }
    // Verify lists every tile the coverage calls for: only small pyramids.
    if (m.max_level <= 3) (void)planet::VerifyPyramid(*store, 20);
  } catch (const planet::InputError&) {
    // refused or unreadable: the documented outcome
  }
  return 0;
}
