// Links against an installed libplanet, maps one point through it and, given
// a raster's path, reads its size (through the installed OpenImageIO module,
// planet_oiio.so, which the library loads on first use).
#include <planet/mapping.h>
#include <planet/raster.h>

#include <cmath>
#include <cstdio>
#include <exception>

int main(int argc, char** argv) {
  const planet::Mapping m = planet::Mapping::FromName("algebraic");
  const planet::UV<double> a = m.Forward(0.5, -0.25);
  const planet::UV<double> b = m.Inverse(a.u, a.v);
  if (std::fabs(b.u - 0.5) > 1e-12 || std::fabs(b.v + 0.25) > 1e-12) return 1;
  std::printf("%s %.17g %.17g\n", m.ToString().c_str(), a.u, a.v);
  if (argc > 1) {
    try {
      const auto raster = planet::RasterSource::Open(argv[1]);
      std::printf("raster %d x %d\n", raster->spec().width, raster->spec().height);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s\n", e.what());
      return 1;
    }
  }
  return 0;
}
