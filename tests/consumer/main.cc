// A terrain engine's view of an installed libplanet: maps one point, prints
// the version it was compiled with and runs with, and reads each raster it is
// given (a GeoTIFF through libtiff; a JPEG, taken as a global image, through
// the installed OpenImageIO module, planet_oiio.so, which the library loads
// on first use).
#include <planet/mapping.h>
#include <planet/raster.h>
#include <planet/version.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

int main(int argc, char** argv) {
  const planet::Mapping m = planet::Mapping::FromName("algebraic");
  const planet::UV<double> a = m.Forward(0.5, -0.25);
  const planet::UV<double> b = m.Inverse(a.u, a.v);
  if (std::fabs(b.u - 0.5) > 1e-12 || std::fabs(b.v + 0.25) > 1e-12) return 1;
  std::printf("%s %.17g %.17g\n", m.ToString().c_str(), a.u, a.v);
  if (std::strcmp(planet::LibraryVersion(), planet::kVersion) != 0) return 1;
  std::printf("libplanet %s\n", planet::LibraryVersion());
  for (int i = 1; i < argc; ++i) {
    try {
      const std::string path = argv[i];
      planet::RasterOpenOptions options;
      if (path.ends_with(".jpg")) options.extent = planet::Extent{};
      const auto raster = planet::RasterSource::Open(path, options);
      std::printf("raster %d x %d\n", raster->spec().width, raster->spec().height);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s\n", e.what());
      return 1;
    }
  }
  return 0;
}
