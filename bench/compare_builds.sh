#!/usr/bin/env bash
# Before/after check of a change: the libplanet side of the faces and
# pyramid benchmarks (bench/faces_vs_gdalwarp.sh, bench/pyramid_vs_gdal2tiles.sh)
# with two builds of planet-tile, interleaved round by round so that a busy
# machine slows both alike, on the shipped data; then the same rows of
# tile_bench from both. Prints one line per job and build: median wall and
# CPU seconds and peak RSS over ROUNDS, and whether the outputs of the two
# builds are byte-identical; then a dozen reference builds (stores, data
# types, partitions, mosaics, add, datums) made by both and compared file by
# file.
#
#   bench/compare_builds.sh BEFORE_BUILD AFTER_BUILD [ROUNDS] [DATA_DIR]
#   (defaults: 3 rounds, ../shared/data)
#
# Needs GNU time (apt-get install time), only for this benchmark.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
before=$(cd "$1" && pwd)
after=$(cd "$2" && pwd)
rounds=${3:-3}
data=$(cd "${4:-$here/../shared/data}" && pwd)
work=${PLANET_BENCH_DIR:-/tmp/planet-compare-bench}
command -v /usr/bin/time >/dev/null || { echo "needs GNU time: apt-get install time" >&2; exit 1; }
rm -rf "$work" && mkdir -p "$work"
cd "$work"

jobs=(
  "faces-dem|faces $data/etopo5.tif -o OUT --size 2048 --method qsc --body sphere -j 2"
  "faces-jpeg|faces $data/marble_bluemarble.jpg --global -o OUT --size 2048 --method qsc --body sphere -j 2"
  "build-etopo5|build $data/etopo5.tif -o OUT -j 2"
  "build-srtm-L5|build $data/marble_srtm_L3.tif -o OUT --max-level 5 -j 2"
  "build-marble-L4|build $data/marble_bluemarble.jpg --global -o OUT --max-level 4 -j 2"
)
for job in "${jobs[@]}"; do
  name=${job%%|*} args=${job#*|}
  for r in $(seq "$rounds"); do
    for which in before after; do
      tool=$([ $which = before ] && echo "$before" || echo "$after")/tools/planet-tile
      out=$work/$name-$which
      rm -rf "$out"
      # shellcheck disable=SC2086
      /usr/bin/time -f "%e %U %S %M" -o "$work/t" "$tool" ${args//OUT/$out} >/dev/null
      echo "$(cat "$work/t")" >> "$work/$name-$which.times"
    done
  done
  for which in before after; do
    sort -n "$work/$name-$which.times" | awk -v n="$name" -v w="$which" -v r="$rounds" '
      { wall[NR] = $1; cpu[NR] = $2 + $3; rss[NR] = $4 }
      END { m = int((r + 1) / 2); printf "%-16s %-6s wall %6.2f s  cpu %6.2f s  peak RSS %5.0f MB\n", n, w, wall[m], cpu[m], rss[m] / 1024 }'
  done
  a=$(cd "$work/$name-before" && find . -type f ! -path "*.retired-*" -print0 | sort -z | xargs -0 sha256sum | sha256sum)
  b=$(cd "$work/$name-after" && find . -type f ! -path "*.retired-*" -print0 | sort -z | xargs -0 sha256sum | sha256sum)
  [ "$a" = "$b" ] && echo "$name: outputs byte-identical" || echo "$name: OUTPUTS DIFFER"
done

# Byte identity beyond the timed jobs: every file of the reference builds
# (ETOPO5 as a directory, an archive, int16 and three partitions merged;
# SRTM to level 4; Blue Marble as a directory and an archive on one
# thread; a two-input mosaic; add; a geoid -> ellipsoid conversion), all
# their manifests included, by SHA-256.
reference_builds() {  # TOOL OUT
  local T=$1 O=$2 D=$data
  rm -rf "$O" && mkdir -p "$O" && cd "$O"
  "$T" build $D/etopo5.tif -o e5dir -j 2
  "$T" build $D/etopo5.tif -o e5.planet --format archive -j 2
  "$T" build $D/etopo5.tif -o e5i16 --data-type int16 --max-level 3 -j 2
  "$T" build $D/marble_srtm_L3.tif -o srtm --max-level 4 -j 2
  "$T" build $D/marble_bluemarble.jpg --global -o marble --max-level 3 -j 2
  "$T" build $D/marble_bluemarble.jpg --global -o marble.planet --format archive --max-level 2 -j 1
  for i in 1 2 3; do "$T" build $D/etopo5.tif -o e5part --partition $i/3 -j 2; done
  "$T" merge -o e5part -j 2
  "$T" build $D/etopo5.tif $D/marble_srtm_L3.tif -o mosaic --max-level 3 -j 2
  "$T" build $D/etopo5.tif -o added --max-level 3 -j 2
  "$T" add added $D/marble_srtm_L3.tif -j 2
  "$T" build $D/etopo5.tif --vertical geoid --output-vertical ellipsoid --geoid $D/egm96_15.tif \
    -o ell --max-level 2 -j 2
  # `add` keeps the replaced pyramid beside it under a timestamped name.
  find . -type f ! -path "*.retired-*" -print0 | sort -z | xargs -0 sha256sum > "$work/$(basename "$O").sums"
  cd "$work"
}
reference_builds "$before/tools/planet-tile" "$work/reference-before" > /dev/null
reference_builds "$after/tools/planet-tile" "$work/reference-after" > /dev/null
files=$(wc -l < "$work/reference-before.sums")
if cmp -s "$work/reference-before.sums" "$work/reference-after.sums"; then
  echo "reference builds: all $files files byte-identical"
else
  echo "reference builds: FILES DIFFER (diff $work/reference-before.sums $work/reference-after.sums)"
fi

filter='LocatePixel|LocateTile.*qsc|S2CellId'
for which in before after; do
  bench=$([ $which = before ] && echo "$before" || echo "$after")/bench/tile_bench
  [ -x "$bench" ] || { echo "no $bench: skipping tile_bench ($which)"; continue; }
  echo "tile_bench ($which)"
  "$bench" --benchmark_min_time=0.2 --benchmark_filter="$filter" 2>/dev/null | grep -E '^(Locate|S2)' || true
done
