#!/usr/bin/env bash
# Mosaics and add (issue 10). Cuts a global raster into GRID x GRID regional
# GeoTIFFs with gdal_translate (pixel-aligned cuts: the pieces keep the
# raster's grid), builds the pyramid of the 64 pieces and of the raster as
# one file (ROUNDS times, interleaved, so that a busy machine slows both
# alike), compares them tile by tile (bench/pyramid_diff: byte-identical
# tiles, largest difference, pixels valid in one only) and prints the wall
# and CPU seconds of each. Then `add` of one small regional file (cut from
# the same raster, of three sizes) to the finished global pyramid: wall
# time and deepest tiles resampled against the file's area.
#
#   bench/mosaic.sh [BUILD_DIR] [ROUNDS] [MAX_LEVEL] [INPUT] [GRID]
#   (defaults: build, 2, 4, ../shared/data/marble_srtm_L3.tif, 8)
#
# Needs gdal-bin (gdal_translate) and GNU time, only for this benchmark.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:-$here/build}" && pwd)
rounds=${2:-2}
level=${3:-4}
input=${4:-$here/../shared/data/marble_srtm_L3.tif}
grid=${5:-8}
tool=$build/tools/planet-tile
diff_tool=$build/bench/pyramid_diff
work=${PLANET_BENCH_DIR:-/tmp/planet-mosaic-bench}
command -v gdal_translate >/dev/null || { echo "needs gdal-bin (gdal_translate)" >&2; exit 1; }
command -v /usr/bin/time >/dev/null || { echo "needs GNU time: apt-get install time" >&2; exit 1; }
[ -x "$tool" ] && [ -x "$diff_tool" ] || {
  echo "build first: cmake --build $build --target planet-tile pyramid_diff" >&2; exit 1; }
input=$(realpath "$input")
mkdir -p "$work"
cd "$work"
options=(--max-level "$level" -j 2)

# The pieces: GRID x GRID, each W/GRID x H/GRID pixels (the last ones take
# the remainder).
read -r width height < <(gdalinfo "$input" | awk '/^Size is/ { gsub(",", ""); print $3, $4 }')
pw=$((width / grid)) ph=$((height / grid))
rm -rf pieces && mkdir pieces
: > pieces.txt
for ((j = 0; j < grid; ++j)); do
  for ((i = 0; i < grid; ++i)); do
    w=$(( i == grid - 1 ? width - i * pw : pw )) h=$(( j == grid - 1 ? height - j * ph : ph ))
    gdal_translate -q -co TILED=YES -srcwin $((i * pw)) $((j * ph)) $w $h "$input" "pieces/p_${j}_${i}.tif"
    echo "$work/pieces/p_${j}_${i}.tif" >> pieces.txt
  done
done
echo "input $input: ${width} x ${height}, cut into $((grid * grid)) pieces of ${pw} x ${ph}; max level $level"

timed() {  # timed LABEL command...: prints "LABEL wall cpu"
  local label=$1
  shift
  /usr/bin/time -f "%e %U %S" -o time.txt "$@" > "$label.log" 2>&1
  awk -v l="$label" '{ printf "%-8s wall %6.2f s  cpu %6.2f s\n", l, $1, $2 + $3 }' time.txt
}
echo "| round | one file: wall s | cpu s | $((grid * grid)) pieces: wall s | cpu s |"
for ((r = 1; r <= rounds; ++r)); do
  rm -rf single mosaic
  one=$(timed single "$tool" build "$input" -o single "${options[@]}")
  many=$(timed mosaic "$tool" build --inputs pieces.txt -o mosaic "${options[@]}")
  echo "| $r | $(echo "$one" | awk '{print $3}') | $(echo "$one" | awk '{print $6}') |" \
       "$(echo "$many" | awk '{print $3}') | $(echo "$many" | awk '{print $6}') |"
done
"$tool" verify mosaic
echo "one file vs pieces, tile by tile:"
"$diff_tool" single mosaic || true

# add: small regional files into the finished global pyramid.
echo "| add | pixels | area (deg^2) | deepest tiles resampled | tiles written | kept | wall s | cpu s |"
for size in 1 4 16; do
  w=$((pw * size / 8)) h=$((ph * size / 8))
  x=$((width / 2 + pw / 3)) y=$((height / 3))
  gdal_translate -q -srcwin $x $y $w $h "$input" "add_$size.tif"
  for ((r = 1; r <= rounds; ++r)); do
    rm -rf added && cp -a single added
    t=$(timed add "$tool" add added "add_$size.tif" -j 2)
    line=$(grep "deepest tiles resampled" add.log)
    res=$(echo "$line" | sed -E 's/.*: ([0-9]+) deepest.*/\1/')
    wr=$(echo "$line" | sed -E 's/.*, ([0-9]+) tiles written.*/\1/')
    kept=$(echo "$line" | sed -E 's/.*, ([0-9]+) kept.*/\1/')
    area=$(awk -v w="$w" -v h="$h" -v W="$width" -v H="$height" 'BEGIN { printf "%.1f", w * 360 / W * h * 180 / H }')
    echo "| ${w}x${h} | $((w * h)) | $area | $res | $wr | $kept | $(echo "$t" | awk '{print $3}') | $(echo "$t" | awk '{print $6}') |"
  done
done
