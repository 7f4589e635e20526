#!/usr/bin/env bash
# Builds libplanet's Debian packages (docs/packaging.md): a shared build
# installed under /usr, packaged by CPack into build-deb/packages/:
#   libplanet_<v>_<arch>.deb      the shared library and its OpenImageIO module
#   libplanet-dev_<v>_<arch>.deb  headers, CMake and pkg-config files
#   planet-tile_<v>_<arch>.deb    the command line tool
#   planet-view_<v>_<arch>.deb    the renderer sample (when OpenGL/EGL are found)
# Depends are computed from the binaries by dpkg-shlibdeps.
# Usage: scripts/make-debs.sh [BUILD_DIR]   (default build-deb)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-deb}
cmake -S . -B "$build" -DBUILD_SHARED_LIBS=ON -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_INSTALL_PREFIX=/usr -DPLANET_BUILD_TESTS=OFF -DPLANET_BUILD_BENCH=OFF
cmake --build "$build" -j"$(nproc)"
(cd "$build" && cpack -G DEB -B "$PWD/packages")
ls -1 "$build"/packages/*.deb
