#!/usr/bin/env bash
# Plain images against the same pixels in a TIFF (issue 21): six qsc faces
# from an 8192 x 4096 RGB image (the shipped Blue Marble resampled with
# gdal_translate -outsize), written as an uncompressed GeoTIFF, a JPEG
# (quality 90) and a PNG. planet-tile faces from each (ROUNDS rounds, the
# three formats taking turns) and gdalwarp (PROJ's qsc, -et 0.125, -multi,
# 2 threads) from each; prints per format the median wall and CPU seconds,
# peak RSS and the ratios to the TIFF.
#
#   bench/plain_images.sh [BUILD_DIR] [FACE_SIZE] [ROUNDS]   (defaults: build 4096 5)
#
# Needs gdal-bin and GNU time, only for this benchmark: apt-get install gdal-bin time
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:-$here/build}" && pwd)
size=${2:-4096}
rounds=${3:-5}
work=${PLANET_BENCH_DIR:-/tmp/planet-plain-bench}
tool=$build/tools/planet-tile
for t in gdalwarp gdal_translate /usr/bin/time; do
  command -v "$t" >/dev/null || { echo "needs $t: apt-get install gdal-bin time" >&2; exit 1; }
done
[ -x "$tool" ] || { echo "build first: cmake --build $build --target planet-tile" >&2; exit 1; }
mkdir -p "$work"
cd "$work"
R=6371008.8
sphere="+proj=longlat +R=$R +no_defs"

if [ ! -f image.tif ]; then
  gdal_translate -q -outsize 8192 4096 -r bilinear -a_srs "$sphere" -a_ullr -180 90 180 -90 \
    "$here/data/marble_bluemarble.jpg" image.tif
  gdal_translate -q -of JPEG -co QUALITY=90 image.tif image.jpg
  gdal_translate -q -of PNG image.tif image.png
  # GDAL keeps the georeferencing of the JPEG and PNG in .aux.xml files,
  # which gdalwarp reads; planet-tile is told --global.
fi
ls -l image.tif image.jpg image.png | awk '{ printf "%s %d bytes\n", $9, $5 }'

faces=("0 0 0" "1 0 180" "2 0 90" "3 0 -90" "4 90 0" "5 -90 0")
gdal_faces() {  # input -> "wall cpu rss" (six runs summed; rss: max)
  local in=$1 total="0 0 0"
  mkdir -p gdal
  for f in "${faces[@]}"; do
    set -- $f
    /usr/bin/time -f "%e %U %S %M" -o t.txt gdalwarp -q -overwrite -s_srs "$sphere" \
      -t_srs "+proj=qsc +R=$R +lat_0=$2 +lon_0=$3 +no_defs" -te -$R -$R $R $R \
      -ts "$size" "$size" -r bilinear -et 0.125 -multi -wo NUM_THREADS=2 "$in" "gdal/face-$1.tif"
    total=$(python3 -c "a='$total'.split(); b=open('t.txt').read().split(); print(float(a[0])+float(b[0]), float(a[1])+float(b[1])+float(b[2]), max(float(a[2]), float(b[3])))")
  done
  echo "$total"
}
ours() {  # input -> "wall cpu rss"
  /usr/bin/time -f "%e %U %S %M" -o t.txt "$tool" faces "$1" --global -o ours --size "$size" \
    --method qsc --body sphere -j 2 --force > /dev/null 2>&1
  python3 -c "b=open('t.txt').read().split(); print(b[0], float(b[1])+float(b[2]), b[3])"
}

: > runs.txt
for ((r = 1; r <= rounds; ++r)); do
  for fmt in tif jpg png; do
    echo "ours $fmt $(ours image.$fmt)" >> runs.txt
  done
done
for fmt in tif jpg png; do
  echo "gdalwarp $fmt $(gdal_faces image.$fmt)" >> runs.txt
done
python3 - "$size" "$rounds" <<'PY'
import statistics, sys
size, rounds = int(sys.argv[1]), int(sys.argv[2])
rows = {}
for line in open("runs.txt"):
    tool, fmt, wall, cpu, rss = line.split()
    rows.setdefault((tool, fmt), []).append((float(wall), float(cpu), float(rss) / 1024))
med = {k: tuple(statistics.median(x[i] for x in v) for i in range(3)) for k, v in rows.items()}
print(f"\nsix {size} x {size} qsc faces; planet-tile: medians of {rounds} rounds; gdalwarp: one run of six\n")
print("| tool | input | wall s | CPU s | peak RSS MiB | wall / TIFF's | RSS / TIFF's |")
print("|---|---|---:|---:|---:|---:|---:|")
for tool in ("ours", "gdalwarp"):
    base = med[(tool, "tif")]
    for fmt in ("tif", "jpg", "png"):
        w, c, m = med[(tool, fmt)]
        name = "planet-tile faces" if tool == "ours" else "gdalwarp -et 0.125"
        print(f"| {name} | {fmt} | {w:.2f} | {c:.2f} | {m:.0f} | {w / base[0]:.2f} | {m / base[2]:.2f} |")
print("\n| input | gdalwarp wall / planet-tile wall |")
print("|---|---:|")
for fmt in ("tif", "jpg", "png"):
    print(f"| {fmt} | {med[('gdalwarp', fmt)][0] / med[('ours', fmt)][0]:.1f} |")
PY
