#!/usr/bin/env bash
# planet-view's frame times, triangles per frame and tiles loaded per second
# over scripted fly-throughs of the shipped data (docs/performance.md, "The
# renderer"). Builds the two pyramids (planet-tile's defaults) if missing.
#
#   bench/planet_view_flight.sh BUILD_DIR [WORK_DIR] [FRAMES]
set -euo pipefail
build=${1:?usage: $0 BUILD_DIR [WORK_DIR] [FRAMES]}
work=${2:-/tmp/planet-view-bench}
frames=${3:-300}
root=$(cd "$(dirname "$0")/.." && pwd)
tile=$build/tools/planet-tile
view=$build/samples/planet-view/planet-view
mkdir -p "$work"
[ -d "$work/etopo5" ] || "$tile" build "$root/data/etopo5.tif" -o "$work/etopo5" -j 2 > /dev/null
[ -d "$work/marble" ] || "$tile" build "$root/data/marble_bluemarble.jpg" --global -o "$work/marble" -j 2 > /dev/null

run() {  # name, then planet-view options
  local name=$1
  shift
  echo "== $name: planet-view etopo5 --imagery marble --headless --size 1280x720 $*"
  "$view" "$work/etopo5" --imagery "$work/marble" --headless --size 1280x720 "$@" 2>&1 |
    grep -E '^(frames|gpu ms|triangles|tiles loaded|frame:|planet-view:)'
}

# A cold frame: every tile the view wants, loaded as fast as the loaders go.
run "cold frame" --out "$work/cold.png" --camera 8,78,3000000,-10,-58 --exaggeration 40
# Orbit: 2000 km up, 40 degrees down, a quarter of the way round the planet
# from Africa over Arabia and the Himalaya to China.
run "orbit flight, grid 32" --frames "$frames" --camera 10,20,2000000,60,-40 --fly 90 --exaggeration 20
run "orbit flight, grid 16" --frames "$frames" --camera 10,20,2000000,60,-40 --fly 90 --exaggeration 20 --grid 16
# Low: 400 km up, looking 20 degrees down along the Himalaya, descending to 150 km.
run "low flight, grid 32" --frames "$frames" --camera 27,75,400000,100,-20 --fly 25 --fly-altitude 150000 --exaggeration 20
