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
#   bench/pyramid_vs_gdal2tiles.sh [BUILD_DIR] [THREADS] [GDAL_ZOOM] [RUNS]
#   (defaults: build, 2, 0-5, 3)
#
# Each command runs RUNS times, the tools taking turns (planet-tile, then
# gdal2tiles, on each input), so that both see the same phases of a shared
# machine; the table gives each command's median wall time (and the range),
# and the ratio of the medians.
#
# Needs gdal-bin (gdal2tiles.py, gdal_translate) and GNU time, only for this
# benchmark: apt-get install gdal-bin time
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:-$here/build}" && pwd)
threads=${2:-2}
zoom=${3:-0-5}
runs=${4:-3}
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

once() {  # outdir command...: one run; appends "wall rss" to $out.runs
  local out=$1
  shift
  rm -rf "$out" "$out.partial"
  /usr/bin/time -f "%e %M" -o time.txt "$@" > "$out.log" 2>&1
  cat time.txt >> "$out.runs"
  grep -h "^time" "$out.log" >> "$out.breakdown" || true
}
row() {  # name tool outdir pixels_per_tile command...
  local name=$1 toolname=$2 out=$3 ppt=$4
  shift 4
  local tiles mb mpx
  tiles=$(find "$out" -type f \( -name '*.png' -o -name '*.f32s' -o -name '*.f32z' -o -name '*.f32' \) | wc -l)
  mb=$(du -sm "$out" | cut -f1)
  mpx=$(awk -v t="$tiles" -v p="$ppt" 'BEGIN { printf "%.1f", t * p / 1e6 }')
  # Median wall, its range, the largest RSS.
  read -r wall lo hi rss < <(sort -n "$out.runs" | awk '{ w[NR] = $1; if ($2 > r) r = $2 }
    END { m = (NR % 2) ? w[(NR + 1) / 2] : (w[NR / 2] + w[NR / 2 + 1]) / 2; print m, w[1], w[NR], r }')
  local rate
  rate=$(awk -v m="$mpx" -v w="$wall" 'BEGIN { printf "%.2f", m / w }')
  echo "$rate" > "$out.rate"
  echo "| $name | $toolname | \`${*##*/}\` | $wall ($lo-$hi) | $mpx | $rate | $((rss / 1024)) | $tiles | $mb |"
}
stored=$(( (256 + 2) * (256 + 2) ))
dem_planet=("$tool" build "$dem" -o dem-planet -j "$threads")
dem_gdal=(gdal2tiles.py --processes="$threads" -r bilinear -z "$zoom" -w none "$dem" dem-gdal)
rgb_planet=("$tool" build rgb.tif -o rgb-planet -j "$threads")
rgb_gdal=(gdal2tiles.py --processes="$threads" -r bilinear -z "$zoom" -w none rgb.tif rgb-gdal)
rm -f ./*.runs ./*.breakdown
for ((k = 0; k < runs; ++k)); do
  once dem-planet "${dem_planet[@]}"
  once dem-gdal "${dem_gdal[@]}"
  once rgb-planet "${rgb_planet[@]}"
  once rgb-gdal "${rgb_gdal[@]}"
done
echo "$runs runs of each command, taking turns; wall: the median (and the range)."
echo
echo "| input | tool | command | wall s | output Mpixel | Mpixel/s | peak RSS MB | tiles | MB on disk |"
echo "|---|---|---|---|---|---|---|---|---|"
row "SRTM 10800x5400 uint8" planet-tile dem-planet $stored "${dem_planet[@]}"
row "SRTM 10800x5400 uint8" gdal2tiles dem-gdal 65536 "${dem_gdal[@]}"
row "Blue Marble 8192x4096 RGB" planet-tile rgb-planet $stored "${rgb_planet[@]}"
row "Blue Marble 8192x4096 RGB" gdal2tiles rgb-gdal 65536 "${rgb_gdal[@]}"
echo
awk -v a="$(cat dem-planet.rate)" -v b="$(cat dem-gdal.rate)" -v c="$(cat rgb-planet.rate)" -v d="$(cat rgb-gdal.rate)" \
  'BEGIN { printf "ratio of median Mpixel/s: SRTM %.1fx, Blue Marble %.1fx\n", a / b, c / d }'
echo
echo "planet-tile's breakdown (thread-seconds), every run (SRTM, then Blue Marble):"
cat dem-planet.breakdown rgb-planet.breakdown
