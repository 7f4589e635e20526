#!/usr/bin/env bash
# The server's own CPU time per request: `planet-tile serve` on the pyramid
# of bench/serve_vs_nginx.sh (run that first), wrk at CONNECTIONS for
# SECONDS after a 3 s warm-up, utime + stime of the server from /proc.
# Steadier than requests/s on a shared machine (wrk and the server share the
# cores): compare two builds by running this with each, taking turns.
#
#   bench/serve_cpu_per_request.sh PLANET_TILE [BENCH_DIR] [CONNECTIONS] [SECONDS]
#   (defaults: /tmp/planet-serve-bench, 64, 8)
set -euo pipefail
tool=$(readlink -f "$1")
dir=${2:-/tmp/planet-serve-bench}
c=${3:-64}
secs=${4:-8}
port=18095
cd "$dir"
"$tool" serve pyramid --port $port --threads 2 --cache-mb 32 > /dev/null &
pid=$!
trap 'kill $pid 2>/dev/null || true' EXIT
for i in $(seq 50); do curl -sf "http://127.0.0.1:$port/health" > /dev/null && break; sleep 0.1; done
wrk -t2 -c"$c" -d3s -s mix.lua "http://127.0.0.1:$port/" > /dev/null
t0=$(awk '{print $14 + $15}' "/proc/$pid/stat")
out=$(wrk -t2 -c"$c" -d"${secs}"s -s mix.lua "http://127.0.0.1:$port/")
t1=$(awk '{print $14 + $15}' "/proc/$pid/stat")
n=$(echo "$out" | awk '/requests in/ {print $1}')
rps=$(echo "$out" | awk '/Requests\/sec/ {print $2}')
ticks=$(getconf CLK_TCK)
awk -v a="$t0" -v b="$t1" -v n="$n" -v r="$rps" -v hz="$ticks" \
  'BEGIN { printf "requests/s %s, server CPU %.2f us per request\n", r, (b - a) * 1e6 / hz / n }'
