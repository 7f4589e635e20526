#!/usr/bin/env bash
# Full pyramids: libplanet's `planet-tile build` against gdal2tiles.py, in one
# run, on the same inputs, both on all cores (-j / --processes): the
# 10800 x 5400 Marble SRTM relief (uint8, elevation) and an 8192 x 4096 RGB
# image (NASA Blue Marble resampled). Output pixels count every stored pixel
# (libplanet: (N + 2B)^2 per tile, all levels; gdal2tiles: 256^2 per PNG
# tile written, all levels). Prints a markdown table (wall, output Mpixel/s,
# peak RSS of the main process, tiles, bytes) and planet-tile's own
# breakdown of where the time went.
#
#   bench/pyramid_vs_gdal2tiles.sh [BUILD_DIR] [THREADS] [GDAL_ZOOM]
#   (defaults: build, 2, 0-5)
#
# Needs gdal-bin (gdal2tiles.py, gdal_translate) and GNU time, only for this
# benchmark: apt-get install gdal-bin time
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:-$here/build}" && pwd)
threads=${2:-2}
zoom=${3:-0-5}
work=${PLANET_BENCH_DIR:-/tmp/planet-pyramid-bench}
tool=$build/tools/planet-tile
for t in gdal2tiles.py gdal_translate /usr/bin/time; do
  command -v "$t" >/dev/null || { echo "needs $t: apt-get install gdal-bin time" >&2; exit 1; }
done
[ -x "$tool" ] || { echo "build first: cmake --build $build" >&2; exit 1; }
dem="$here/../shared/data/marble_srtm_L3.tif"
[ -f "$dem" ] || { echo "needs $dem" >&2; exit 1; }
mkdir -p "$work"
cd "$work"
if [ ! -f rgb.tif ]; then
  gdal_translate -q -outsize 8192 4096 -r cubic -a_srs EPSG:4326 -a_ullr -180 90 180 -90 \
    -co TILED=YES "$here/data/marble_bluemarble.jpg" rgb.tif
fi

echo "| input | tool | command | wall s | output Mpixel | Mpixel/s | peak RSS MB | tiles | MB on disk |"
echo "|---|---|---|---|---|---|---|---|---|"
run() {  # name tool outdir pixels_per_tile command...
  local name=$1 toolname=$2 out=$3 ppt=$4
  shift 4
  rm -rf "$out" "$out.partial"
  /usr/bin/time -f "%e %M" -o time.txt "$@" > "$out.log" 2>&1
  read -r wall rss < time.txt
  local tiles
  tiles=$(find "$out" -type f \( -name '*.png' -o -name '*.f32s' -o -name '*.f32z' -o -name '*.f32' \) | wc -l)
  local mb
  mb=$(du -sm "$out" | cut -f1)
  local mpx
  mpx=$(awk -v t="$tiles" -v p="$ppt" 'BEGIN { printf "%.1f", t * p / 1e6 }')
  local rate
  rate=$(awk -v m="$mpx" -v w="$wall" 'BEGIN { printf "%.2f", m / w }')
  echo "| $name | $toolname | \`${*##*/}\` | $wall | $mpx | $rate | $((rss / 1024)) | $tiles | $mb |"
}
stored=$(( (256 + 2) * (256 + 2) ))
run "SRTM 10800x5400 uint8" planet-tile dem-planet $stored \
  "$tool" build "$dem" -o dem-planet -j "$threads"
run "SRTM 10800x5400 uint8" gdal2tiles dem-gdal 65536 \
  gdal2tiles.py --processes="$threads" -r bilinear -z "$zoom" -w none "$dem" dem-gdal
run "Blue Marble 8192x4096 RGB" planet-tile rgb-planet $stored \
  "$tool" build rgb.tif -o rgb-planet -j "$threads"
run "Blue Marble 8192x4096 RGB" gdal2tiles rgb-gdal 65536 \
  gdal2tiles.py --processes="$threads" -r bilinear -z "$zoom" -w none rgb.tif rgb-gdal
echo
echo "planet-tile's breakdown (thread-seconds):"
grep -h "^time" dem-planet.log rgb-planet.log
