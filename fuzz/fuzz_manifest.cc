// The manifest: PyramidManifest::FromJson (store.h) on the fuzzer's bytes.
// An accepted manifest must describe a valid tile format and levels, and
// survive ToJson -> FromJson -> ToJson unchanged.
#include <cstdint>

#include "fuzz_util.h"
#include "planet/raster.h"
#include "planet/store.h"

using planet::fuzz::Fail;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  planet::PyramidManifest m;
  try {
    m = planet::PyramidManifest::FromJson(planet::fuzz::AsText(data, size), "manifest");
  } catch (const planet::InputError&) {
    return 0;  // refused: the documented outcome
  }
  if (!m.format.valid()) Fail("FromJson accepted an invalid tile format");
  if (m.min_level < 0 || m.max_level < m.min_level || m.max_level > planet::TileKey::kMaxLevel) {
    Fail("FromJson accepted levels " + std::to_string(m.min_level) + ".." +
         std::to_string(m.max_level));
  }
  const std::string json = m.ToJson();
  planet::PyramidManifest again;
  try {
    again = planet::PyramidManifest::FromJson(json, "round trip");
  } catch (const planet::InputError& e) {
    Fail(std::string("ToJson wrote a manifest FromJson refuses: ") + e.what());
  }
  if (again.ToJson() != json) Fail("ToJson -> FromJson -> ToJson changed the manifest");
  // The body and mapping are checked on use: only InputError may come out.
  try {
    (void)m.GetBody();
    (void)m.GetMapping();
  } catch (const planet::InputError&) {
  }
  return 0;
}
