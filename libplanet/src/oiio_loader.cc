// Finds and loads planet_oiio.so (see oiio_module.h).
#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "oiio_module.h"

namespace planet::detail {
namespace {

// Where the module was built and where it is installed (set by
// libplanet/CMakeLists.txt), and the installed module's path relative to
// the installed executables' directory.
constexpr const char* kBuildPath = PLANET_OIIO_BUILD_PATH;
constexpr const char* kInstallPath = PLANET_OIIO_INSTALL_PATH;
constexpr const char* kFromBinDir = PLANET_OIIO_FROM_BINDIR;

// The places to try, in order: $PLANET_OIIO_MODULE alone when set; else the
// module installed beside the shared libplanet that holds this code
// (<libdir>/libplanet/, wherever the package was installed), the build
// tree's, the one relative to the executable, and the configured install
// path.
std::vector<std::string> Candidates() {
  if (const char* env = std::getenv("PLANET_OIIO_MODULE"); env && *env) return {env};
  std::vector<std::string> places;
  Dl_info self{};
  if (dladdr(reinterpret_cast<const void*>(&Candidates), &self) != 0 && self.dli_fname) {
    const std::filesystem::path object(self.dli_fname);
    if (object.filename().string().find(".so") != std::string::npos) {
      places.push_back((object.parent_path() / "libplanet" / "planet_oiio.so").string());
    }
  }
  places.emplace_back(kBuildPath);
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) places.push_back((exe.parent_path() / kFromBinDir).lexically_normal().string());
  places.emplace_back(kInstallPath);
  return places;
}

const OiioApi* Load() {
#ifdef PLANET_WITHOUT_OIIO
  throw std::runtime_error(
      "cannot read or write images other than TIFF: this libplanet was built without "
      "OpenImageIO (PLANET_WITH_OPENIMAGEIO=OFF); GeoTIFF inputs and pyramids work");
#endif
  std::string tried;
  for (const std::string& place : Candidates()) {
    std::string why;
    if (access(place.c_str(), F_OK) != 0) {
      why = "no such file";
    } else if (void* module = dlopen(place.c_str(), RTLD_NOW | RTLD_LOCAL)) {
      using Entry = const OiioApi* (*)();
      auto entry = reinterpret_cast<Entry>(dlsym(module, kOiioApiSymbol));
      const OiioApi* api = entry ? entry() : nullptr;
      if (api && api->abi == kOiioAbi) return api;  // kept loaded for the process's life
      why = !entry ? std::string("no symbol ") + kOiioApiSymbol
                   : "built from another version of libplanet";
      dlclose(module);
    } else {
      const char* error = dlerror();
      why = error ? error : "dlopen failed";
    }
    tried += "\n  " + place + ": " + why;
  }
  throw std::runtime_error(
      "cannot read or write images: libplanet's OpenImageIO module planet_oiio.so was not found "
      "(install libplanet, or set PLANET_OIIO_MODULE to its path); tried:" +
      tried);
}

}  // namespace

const OiioApi& Oiio() {
  // A throwing initialiser leaves `api` uninitialised: the next call tries again.
  static const OiioApi* const api = Load();
  return *api;
}

}  // namespace planet::detail
