#!/usr/bin/env bash
# Installs every Debian 12 package libplanet needs to build, test and
# benchmark. Run as root on a fresh Debian 12 machine; it is idempotent.
set -euo pipefail
packages=(
  cmake g++ make pkg-config git
  dpkg-dev file               # Debian packages: cpack -G DEB, dpkg-shlibdeps (docs/packaging.md)
  libgeographiclib-dev        # geodesy
  libopenimageio-dev          # pixels in and out (found by pkg-config: not openimageio-tools, see cmake/PlanetOpenImageIO.cmake)
  libgeotiff-dev libtiff-dev  # GeoTIFF georeferencing
  libjpeg-dev                 # JPEG inputs decoded row by row (libjpeg-turbo; PNG: libpng-dev below)
  libgdal-dev gdal-bin        # rasters of every format GDAL reads (a module); gdal-bin: tests and benchmarks
  libpng-dev zlib1g-dev libdeflate-dev libzstd-dev libsqlite3-dev  # pyramid tiles and archives
  libcli11-dev nlohmann-json3-dev   # planet-tile CLI and JSON output
  libboost-dev                # Boost.Beast/Asio: the library's HTTP tile source, planet-tile serve
  libgtest-dev libgmock-dev   # tests
  libbenchmark-dev libs2-dev  # benchmarks (S2 only as a comparison)
  clang libclang-rt-14-dev llvm  # sanitizer and libFuzzer build, readable reports (docs/reliability.md)
  wrk                         # the server soak test
  slurm-wlm munge             # tests: partitioned builds on a one-node Slurm cluster
  # planet-view, the renderer sample: OpenGL 4.5 through EGL (Mesa's llvmpipe
  # without a GPU; libgl1-mesa-dri holds it and must be named), GLM, and
  # GLFW with Xvfb for the windowed mode and its test.
  libegl-dev libopengl-dev libgl-dev libegl-mesa0 libgl1-mesa-dri libglm-dev
  libglfw3-dev xvfb xauth
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q
  apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
