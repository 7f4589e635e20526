// Tile keys in text form: TileKey::Parse (tile.h), and the 64-bit id of the
// first eight bytes through TileKey::IsValidId / FromId. An accepted key
// must print and parse back to itself and round-trip through its id.
#include <cstdint>
#include <cstring>
#include <stdexcept>

#include "fuzz_util.h"
#include "planet/tile.h"

using planet::TileKey;
using planet::fuzz::Fail;

namespace {

void CheckKey(const TileKey& key) {
  if (TileKey::Parse(key.ToString()) != key) Fail("Parse(ToString()) differs for " + key.ToString());
  if (!TileKey::IsValidId(key.id())) Fail("the id of " + key.ToString() + " is not valid");
  if (TileKey::FromId(key.id()) != key) Fail("FromId(id()) differs for " + key.ToString());
  if (key.level() > 0 && !key.parent().Contains(key)) Fail("parent does not contain " + key.ToString());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    CheckKey(TileKey::Parse(planet::fuzz::AsText(data, size)));
  } catch (const std::invalid_argument&) {
    // refused: the documented outcome
  }
  if (size >= 8) {
    std::uint64_t id = 0;
    std::memcpy(&id, data, 8);
    bool valid = TileKey::IsValidId(id), parsed = false;
    try {
      const TileKey key = TileKey::FromId(id);
      parsed = true;
      if (key.id() != id) Fail("FromId(id).id() differs");
      CheckKey(key);
    } catch (const std::invalid_argument&) {
    }
    if (valid != parsed) Fail("IsValidId and FromId disagree");
  }
  return 0;
}
