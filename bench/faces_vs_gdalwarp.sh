#!/usr/bin/env bash
# Six cube faces from an equirectangular raster: libplanet's `planet-tile
# faces` against gdalwarp with PROJ's qsc (exact -et 0 and GDAL's default
# approximate -et 0.125, both -multi -wo NUM_THREADS=2), in one run, on the
# same inputs: an 8192 x 4096 RGB image and a float32 DEM. Prints one table
# row per tool (wall, CPU, output Mpixel/s, peak RSS) and the pixel agreement.
#
#   bench/faces_vs_gdalwarp.sh [BUILD_DIR] [FACE_SIZE]      (defaults: build 4096)
#
# Needs gdal-bin (gdalwarp, gdal_translate) and GNU time, only for this
# benchmark: apt-get install gdal-bin time
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:-$here/build}" && pwd)
size=${2:-4096}
work=${PLANET_BENCH_DIR:-/tmp/planet-bench}
tool=$build/tools/planet-tile
diff=$build/bench/face_diff
for t in gdalwarp gdal_translate /usr/bin/time; do
  command -v "$t" >/dev/null || { echo "needs $t: apt-get install gdal-bin time" >&2; exit 1; }
done
[ -x "$tool" ] && [ -x "$diff" ] || { echo "build first: cmake --build $build" >&2; exit 1; }
mkdir -p "$work"
cd "$work"
R=6371008.8
sphere="+proj=longlat +R=$R +no_defs"

# Inputs. RGB: NASA Blue Marble (shipped), resampled to 8192 x 4096, tiled.
if [ ! -f rgb.tif ]; then
  gdal_translate -q -outsize 8192 4096 -r cubic -a_srs "$sphere" -a_ullr -180 90 180 -90 \
    -co TILED=YES "$here/data/marble_bluemarble.jpg" rgb.tif
fi
# DEM: the 10800 x 5400 Marble SRTM relief as float32 where ../shared has it,
# else the shipped ETOPO5.
if [ ! -f dem.tif ]; then
  src="$here/../shared/data/marble_srtm_L3.tif"
  [ -f "$src" ] || src="$here/data/etopo5.tif"
  gdal_translate -q -ot Float32 -a_srs "$sphere" -co TILED=YES "$src" dem.tif
fi

# face: number, lat_0, lon_0 of PROJ's qsc for libplanet's face numbering
faces=("0 0 0" "1 0 180" "2 0 90" "3 0 -90" "4 90 0" "5 -90 0")
mpix=$(python3 -c "print(6 * $size * $size / 1e6)")

row() {  # name, time output file
  read -r wall user sys rss < "$2"
  python3 - "$1" "$wall" "$user" "$sys" "$rss" "$mpix" <<'PY'
import sys
name, wall, user, sys_, rss, mpix = sys.argv[1], *map(float, sys.argv[2:])
print(f"| {name} | {wall:.2f} | {user + sys_:.2f} | {mpix / wall:.1f} | {rss / 1024:.0f} |")
PY
}

gdal_faces() {  # input, et, out dir -> "wall user sys maxrss" summed (rss: max)
  local in=$1 et=$2 out=$3 total="0 0 0 0"
  mkdir -p "$out"
  for f in "${faces[@]}"; do
    set -- $f
    /usr/bin/time -f "%e %U %S %M" -o t.txt gdalwarp -q -overwrite -s_srs "$sphere" \
      -t_srs "+proj=qsc +R=$R +lat_0=$2 +lon_0=$3 +no_defs" -te -$R -$R $R $R \
      -ts "$size" "$size" -r bilinear -et "$et" -wo XSCALE=1 -wo YSCALE=1 \
      -multi -wo NUM_THREADS=2 "$in" "$out/face-$1.tif"
    total=$(python3 -c "a='$total'.split(); b=open('t.txt').read().split(); print(float(a[0])+float(b[0]), float(a[1])+float(b[1]), float(a[2])+float(b[2]), max(float(a[3]), float(b[3])))")
  done
  echo "$total" > "$out.time"
}

ours() {  # input, out dir, extra options...
  local in=$1 out=$2
  shift 2
  /usr/bin/time -f "%e %U %S %M" -o "$out.time" "$tool" faces "$in" -o "$out" --size "$size" \
    --method qsc --body sphere -j 2 --force "$@" > /dev/null
}

for kind in rgb dem; do
  extra=()
  [ $kind = rgb ] && extra=(--kind imagery)
  echo
  echo "### $kind input ($(gdalinfo $kind.tif | sed -n 's/^Size is //p')), six $size x $size faces"
  echo
  echo "| tool | wall s | CPU s | output Mpixel/s | peak RSS MiB |"
  echo "|---|---:|---:|---:|---:|"
  ours $kind.tif ours-$kind "${extra[@]}"
  row "planet-tile faces (qsc, bilinear, max coordinate error 0.01 px)" ours-$kind.time
  ours $kind.tif ours-small-$kind --cache-mb 64 "${extra[@]}"
  row "planet-tile faces --cache-mb 64 (smaller input cache)" ours-small-$kind.time
  ours $kind.tif ours-exact-$kind --max-error 0 "${extra[@]}"
  row "planet-tile faces --max-error 0 (exact chain at every pixel)" ours-exact-$kind.time
  gdal_faces $kind.tif 0 gdal-exact-$kind
  row "gdalwarp -et 0 (exact), 6 runs" gdal-exact-$kind.time
  gdal_faces $kind.tif 0.125 gdal-approx-$kind
  row "gdalwarp -et 0.125 (default approximation), 6 runs" gdal-approx-$kind.time
done

echo
echo "### Agreement with gdalwarp -et 0 (8-bit: levels; DEM: input units)"
echo
# Like for like: gdalwarp filters 8-bit codes as they are and never averages
# footprints, so compare with --no-linear-light --supersample 1.
ours rgb.tif ours-like-rgb --kind imagery --no-linear-light --supersample 1 --max-error 0
ours dem.tif ours-like-dem --supersample 1 --max-error 0
for f in 0 1 2 3 4 5; do
  echo "- rgb face $f (exact chain): $("$diff" ours-like-rgb/face-$f.tif gdal-exact-rgb/face-$f.tif --channels 3)"
done
for f in 0 4; do
  echo "- dem face $f (exact chain): $("$diff" ours-like-dem/face-$f.tif gdal-exact-dem/face-$f.tif)"
done
ours rgb.tif ours-like-approx-rgb --kind imagery --no-linear-light --supersample 1
for f in 0 4; do
  echo "- rgb face $f, planet-tile default 0.01 px vs gdalwarp -et 0: $("$diff" ours-like-approx-rgb/face-$f.tif gdal-exact-rgb/face-$f.tif --channels 3)"
  echo "- rgb face $f, gdalwarp -et 0.125 vs gdalwarp -et 0: $("$diff" gdal-approx-rgb/face-$f.tif gdal-exact-rgb/face-$f.tif --channels 3)"
done
