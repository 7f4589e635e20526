#!/usr/bin/env bash
# Installs the Debian packages of scripts/make-debs.sh on a fresh, minimal
# Debian 12 root (a copy of ../shared/tools/fresh-machine-check's base, made
# with debootstrap's minbase variant and Debian's own apt sources only) and
# builds a pyramid of the shipped ETOPO5 file there with the installed
# planet-tile: nothing else is installed first (docs/packaging.md).
# Needs root. Usage: scripts/check-debs-fresh-root.sh [PACKAGE_DIR]
#   (default build-deb/packages); FRESH_BASE (default /tmp/fresh-base),
#   FRESH_DEB_ROOT (default /tmp/fresh-deb-root).
set -euo pipefail
cd "$(dirname "$0")/.."
debs=$(cd "${1:-build-deb/packages}" && pwd)
base=${FRESH_BASE:-/tmp/fresh-base}
root=${FRESH_DEB_ROOT:-/tmp/fresh-deb-root}
[ -x "$base/bin/bash" ] || { echo "no fresh Debian 12 root in $base: run ../shared/tools/fresh-machine-check once, or debootstrap --variant=minbase bookworm $base"; exit 1; }
cleanup() { for m in dev/pts dev proc sys; do umount "$root/$m" 2>/dev/null || true; done; }
trap cleanup EXIT
cleanup; rm -rf "$root"; cp -a "$base" "$root"
for m in proc sys dev dev/pts; do mount --bind "/$m" "$root/$m"; done
cp /etc/resolv.conf "$root/etc/resolv.conf"
if [ -f /etc/apt/sources.list.d/debian.sources ]; then
  rm -f "$root/etc/apt/sources.list"; cp /etc/apt/sources.list.d/debian.sources "$root/etc/apt/sources.list.d/"
fi
mkdir -p "$root/root/debs" "$root/root/data"
cp "$debs"/libplanet_*.deb "$debs"/planet-tile_*.deb "$root/root/debs/"
cp data/etopo5.tif data/marble_bluemarble.jpg "$root/root/data/"
chroot "$root" /usr/bin/env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin HOME=/root LANG=C.UTF-8 bash -euxc '
  cd /root
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q
  apt-get install -y -q --no-install-recommends ./debs/libplanet_*.deb ./debs/planet-tile_*.deb
  planet-tile --version
  planet-tile build data/etopo5.tif -o etopo5-pyramid
  planet-tile verify etopo5-pyramid
  planet-tile sample --pyramid etopo5-pyramid --lat 27.988 --lon 86.925
  # a JPEG: read through the OpenImageIO module installed beside libplanet.so
  planet-tile build data/marble_bluemarble.jpg --global --max-level 1 -o marble-pyramid
'
echo "the packages install and build a pyramid on a fresh Debian 12 root"
