#include "planet/version.h"

namespace planet {

const char* LibraryVersion() noexcept { return kVersion; }

}  // namespace planet
