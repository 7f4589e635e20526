#!/usr/bin/env bash
# Partitioned builds (docs/cluster.md) on one machine: the single-process
# build against the same build as N = 1 and N = 2 partitions plus the merge,
# the two partitions run one after the other (-j THREADS each) and at once
# (-j 1 each), repeated ROUNDS times, interleaved (one of each per round, so
# that a busy machine slows all alike). Every merged pyramid is compared
# with the single build (diff -r). Prints one markdown row per run: the wall
# seconds of each step, the run's wall seconds, its CPU seconds (user + sys
# of all its processes: what a cluster pays, and less disturbed by other
# load than wall time) and peak RSS; then the partitions' own lines (halo
# tiles, thread-seconds per phase).
#
#   bench/partitioned_build.sh [BUILD_DIR] [ROUNDS] [THREADS] [INPUT] [build options...]
#   (defaults: build, 3, 2, ../shared/data/marble_srtm_L3.tif)
#
# Needs GNU time (apt-get install time) only for this benchmark.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:-$here/build}" && pwd)
rounds=${2:-3}
threads=${3:-2}
input=${4:-$here/../shared/data/marble_srtm_L3.tif}
shift $(( $# < 4 ? $# : 4 ))
options=("$@")
tool=$build/tools/planet-tile
work=${PLANET_BENCH_DIR:-/tmp/planet-partition-bench}
command -v /usr/bin/time >/dev/null || { echo "needs GNU time: apt-get install time" >&2; exit 1; }
[ -x "$tool" ] || { echo "build first: cmake --build $build --target planet-tile" >&2; exit 1; }
[ -f "$input" ] || { echo "needs $input" >&2; exit 1; }
input=$(realpath "$input")
mkdir -p "$work"
cd "$work"
trap 'echo "failed: see $work/log.txt" >&2' ERR

clean() { rm -rf "$1" "$1.partial" "$1.partitions"; }
# `timed FILE command...`: GNU time's "wall rss_kb user sys" into FILE.
timed() {
  local file=$1
  shift
  /usr/bin/time -f "%e %M %U %S" -o "$file" "$@" >> "$file.log" 2>&1
}
build() { timed "$1" "$tool" build "$input" "${options[@]}" "${@:2}"; }
# Sums the time files given: "steps(wall, ...) cpu rss_mb".
summary() {
  awk '{ steps = steps (NR > 1 ? ", " : "") $1; cpu += $3 + $4; if ($2 > rss) rss = $2 }
       END { printf "%s|%.2f|%d\n", steps, cpu, rss / 1024 }' "$@"
}

echo "| round | run | steps: wall s | run wall s | CPU s | peak RSS MB | identical |"
echo "|---|---|---|---|---|---|---|"
rm -f ./*.t ./*.t.log
for round in $(seq 1 "$rounds"); do
  for mode in single n1 n2-sequential n2-concurrent; do
    clean "$mode"
    rm -f ./*.t
    start=$(date +%s.%N)
    case $mode in
      single)
        build 1.t -o single -j "$threads" ;;
      n1)
        build 1.t -o "$mode" -j "$threads" --partition 1/1 ;;
      n2-sequential)
        build 1.t -o "$mode" -j "$threads" --partition 1/2
        build 2.t -o "$mode" -j "$threads" --partition 2/2 ;;
      n2-concurrent)
        build 1.t -o "$mode" -j 1 --partition 1/2 &
        a=$!
        build 2.t -o "$mode" -j 1 --partition 2/2 &
        b=$!
        wait $a
        wait $b ;;
    esac
    [ "$mode" = single ] || timed 9.t "$tool" merge -o "$mode" -j "$threads"
    end=$(date +%s.%N)
    wall=$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.2f", b - a }')
    IFS='|' read -r steps cpu rss <<< "$(summary ./*.t)"
    same=-
    [ "$mode" = single ] || same=$(diff -r single "$mode" > /dev/null && echo yes || echo NO)
    echo "| $round | $mode | $steps | $wall | $cpu | $rss | $same |"
  done
done
echo
echo "planet-tile's own lines of the last round:"
cat ./*.t.log | grep -E '^(wrote|partition|time|merged)' | tail -n 16
