// Finds and loads libplanet's modules: planet_oiio.so (oiio_module.h) and
// planet_gdal.so (gdal_module.h), each the first time it is needed.
#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "gdal_module.h"
#include "oiio_module.h"

namespace planet::detail {
namespace {

// Where one module is looked for and what it must export (paths set by
// libplanet/CMakeLists.txt; `from_bindir`: the installed module's path
// relative to the installed executables' directory).
struct ModuleSpec {
  const char* file_name;  // "planet_oiio.so"
  const char* env;        // the variable that names it alone
  const char* build_path;
  const char* install_path;
  const char* from_bindir;
  const char* symbol;
  unsigned long long abi;
};

// The places to try, in order: $env alone when set; else the module
// installed beside the shared libplanet that holds this code
// (<libdir>/libplanet/, wherever the package was installed), the build
// tree's, the one relative to the executable, and the configured install
// path.
std::vector<std::string> Candidates(const ModuleSpec& m) {
  if (const char* env = std::getenv(m.env); env && *env) return {env};
  std::vector<std::string> places;
  Dl_info self{};
  if (dladdr(reinterpret_cast<const void*>(&Candidates), &self) != 0 && self.dli_fname) {
    const std::filesystem::path object(self.dli_fname);
    if (object.filename().string().find(".so") != std::string::npos) {
      places.push_back((object.parent_path() / "libplanet" / m.file_name).string());
    }
  }
  if (*m.build_path) places.emplace_back(m.build_path);
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec && *m.from_bindir) {
    places.push_back((exe.parent_path() / m.from_bindir).lexically_normal().string());
  }
  if (*m.install_path) places.emplace_back(m.install_path);
  return places;
}

// The module's table, kept loaded for the process's life; null with
// `*tried` listing each place and why not. The entry is called through its
// own type (`const Api* ()`): a call through another is undefined.
template <class Api>
const Api* LoadModule(const ModuleSpec& m, std::string* tried) {
  for (const std::string& place : Candidates(m)) {
    std::string why;
    if (access(place.c_str(), F_OK) != 0) {
      why = "no such file";
    } else if (void* module = dlopen(place.c_str(), RTLD_NOW | RTLD_LOCAL)) {
      using Entry = const Api* (*)();
      auto entry = reinterpret_cast<Entry>(dlsym(module, m.symbol));
      const Api* api = entry ? entry() : nullptr;
      if (api && api->abi == m.abi) return api;
      why = !entry ? std::string("no symbol ") + m.symbol : "built from another version of libplanet";
      dlclose(module);
    } else {
      const char* error = dlerror();
      why = error ? error : "dlopen failed";
    }
    *tried += "\n  " + place + ": " + why;
  }
  return nullptr;
}

const OiioApi* LoadOiio() {
#ifdef PLANET_WITHOUT_OIIO
  throw std::runtime_error(
      "cannot read or write images other than TIFF, JPEG and PNG: this libplanet was built "
      "without OpenImageIO (PLANET_WITH_OPENIMAGEIO=OFF); GeoTIFF inputs and pyramids work");
#endif
  const ModuleSpec m{"planet_oiio.so",        "PLANET_OIIO_MODULE",   PLANET_OIIO_BUILD_PATH,
                     PLANET_OIIO_INSTALL_PATH, PLANET_OIIO_FROM_BINDIR, kOiioApiSymbol, kOiioAbi};
  std::string tried;
  if (const OiioApi* api = LoadModule<OiioApi>(m, &tried)) return api;
  throw std::runtime_error(
      "cannot read or write images: libplanet's OpenImageIO module planet_oiio.so was not found "
      "(install libplanet, or set PLANET_OIIO_MODULE to its path); tried:" +
      tried);
}

const GdalApi* LoadGdal() {
#ifdef PLANET_WITHOUT_GDAL
  throw std::runtime_error("this libplanet was built without GDAL (PLANET_WITH_GDAL=OFF)");
#endif
  const ModuleSpec m{"planet_gdal.so",        "PLANET_GDAL_MODULE",   PLANET_GDAL_BUILD_PATH,
                     PLANET_GDAL_INSTALL_PATH, PLANET_GDAL_FROM_BINDIR, kGdalApiSymbol, kGdalAbi};
  std::string tried;
  if (const GdalApi* api = LoadModule<GdalApi>(m, &tried)) return api;
  throw std::runtime_error(
      "cannot read rasters through GDAL: libplanet's GDAL module planet_gdal.so was not found "
      "(install libplanet, or set PLANET_GDAL_MODULE to its path); tried:" +
      tried);
}

}  // namespace

const OiioApi& Oiio() {
  // A throwing initialiser leaves `api` uninitialised: the next call tries again.
  static const OiioApi* const api = LoadOiio();
  return *api;
}

const GdalApi& Gdal() {
  static const GdalApi* const api = LoadGdal();
  return *api;
}

}  // namespace planet::detail
