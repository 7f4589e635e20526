#!/usr/bin/env bash
# Tile serving: `planet-tile serve` against nginx serving the same directory
# pyramid statically, in one run, with wrk on loopback (all three share the
# machine's cores). The pyramid is the shipped Blue Marble image as RGBA PNG
# tiles, levels 0..4 (2046 tiles, ~100 KB each). Each request picks a tile:
# 80% from 32 hot tiles, 20% from all 2046 (a mix of hot and cold), the same
# sequence for both servers (seeded). planet-tile runs with a 32 MiB tile
# cache, so cold tiles miss it and are read from the store.
#
# Prints a markdown table (requests/s, latency p50/p90/p99, errors) at each
# concurrency, then planet-tile's resident memory sampled every 5 s during a
# long run at the highest concurrency.
#
#   bench/serve_vs_nginx.sh [BUILD_DIR] [SECONDS] [SOAK_SECONDS] [THREADS]
#   (defaults: build, 10, 60, 2)
#
# Needs wrk and nginx, only for this benchmark: apt-get install wrk nginx
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:-$here/build}" && pwd)
seconds=${2:-10}
soak=${3:-60}
threads=${4:-2}
work=${PLANET_BENCH_DIR:-/tmp/planet-serve-bench}
tool=$build/tools/planet-tile
for t in wrk nginx; do
  command -v "$t" >/dev/null || { echo "needs $t: apt-get install wrk nginx" >&2; exit 1; }
done
[ -x "$tool" ] || { echo "build first: cmake --build $build" >&2; exit 1; }
mkdir -p "$work"
cd "$work"
if [ ! -f pyramid/manifest.json ]; then
  "$tool" build "$here/data/marble_bluemarble.jpg" --global --max-level 4 -o pyramid --force \
    >/dev/null 2>&1
fi
(cd pyramid && find tiles -name '*.png' | sort) > tiles.txt
ntiles=$(wc -l < tiles.txt)

cat > mix.lua <<'LUA'
-- 80% of requests from the first 32 tiles of a shuffled list, 20% from all.
local paths = {}
for line in io.lines("tiles.txt") do paths[#paths + 1] = "/" .. line end
math.randomseed(42)
for i = #paths, 2, -1 do
  local j = math.random(i)
  paths[i], paths[j] = paths[j], paths[i]
end
local counter = 0
request = function()
  counter = counter + 1
  local r = math.random()
  local p
  if r < 0.8 then p = paths[math.random(32)] else p = paths[math.random(#paths)] end
  return wrk.format("GET", p)
end
LUA

nginx_port=18081
planet_port=18082
mkdir -p nginx
cat > nginx/nginx.conf <<NGINX
worker_processes $threads;
pid $work/nginx/nginx.pid;
error_log $work/nginx/error.log;
events { worker_connections 4096; }
http {
  access_log off;
  sendfile on;
  tcp_nopush on;
  tcp_nodelay on;
  keepalive_requests 100000;
  open_file_cache max=10000 inactive=60s;
  types { image/png png; }
  client_body_temp_path $work/nginx/body;
  proxy_temp_path $work/nginx/proxy;
  fastcgi_temp_path $work/nginx/fastcgi;
  uwsgi_temp_path $work/nginx/uwsgi;
  scgi_temp_path $work/nginx/scgi;
  server {
    listen 127.0.0.1:$nginx_port;
    root $work/pyramid;
  }
}
NGINX
nginx -c "$work/nginx/nginx.conf" -p "$work/nginx"
"$tool" serve pyramid --port $planet_port --threads "$threads" --cache-mb 32 > serve.log &
planet_pid=$!
cleanup() {
  kill "$planet_pid" 2>/dev/null || true
  nginx -c "$work/nginx/nginx.conf" -p "$work/nginx" -s stop 2>/dev/null || true
}
trap cleanup EXIT
for i in $(seq 50); do
  curl -sf "http://127.0.0.1:$planet_port/health" >/dev/null && break
  sleep 0.1
done
# Both must serve identical bytes.
first=$(head -1 tiles.txt)
cmp <(curl -sf "http://127.0.0.1:$nginx_port/$first") <(curl -sf "http://127.0.0.1:$planet_port/$first")

echo "pyramid: $ntiles PNG tiles, $(du -sm pyramid | cut -f1) MB; wrk -t2 -d${seconds}s, $threads server threads/workers"
echo
echo "| connections | server | requests/s | p50 ms | p90 ms | p99 ms | errors | MB/s | planet-tile / nginx |"
echo "|---:|---|---:|---:|---:|---:|---:|---:|---:|"
to_ms() {  # wrk latency text (e.g. 512.00us, 1.20ms, 2.00s) -> ms
  awk -v v="$1" 'BEGIN { n = v + 0; if (v ~ /us$/) n /= 1000; else if (v ~ /ms$/) n *= 1; else if (v ~ /s$/) n *= 1000; printf "%.2f", n }'
}
run_wrk() {  # port connections seconds -> "rps p50 p90 p99 errors MB/s"
  local out
  out=$(wrk -t2 -c"$2" -d"$3"s --latency -s mix.lua "http://127.0.0.1:$1/")
  local rps p50 p90 p99 errors mbs
  rps=$(echo "$out" | awk '/Requests\/sec/ { print $2 }')
  p50=$(to_ms "$(echo "$out" | awk '$1 == "50%" { print $2 }')")
  p90=$(to_ms "$(echo "$out" | awk '$1 == "90%" { print $2 }')")
  p99=$(to_ms "$(echo "$out" | awk '$1 == "99%" { print $2 }')")
  errors=$(echo "$out" | awk '/Non-2xx/ { n += $NF } /Socket errors/ { gsub(",", ""); n += $4 + $6 + $8 + $10 } END { print n + 0 }')
  mbs=$(echo "$out" | awk '/Transfer\/sec/ { v = $2 + 0; if ($2 ~ /GB/) v *= 1024; if ($2 ~ /KB/) v /= 1024; printf "%.0f", v }')
  echo "$rps $p50 $p90 $p99 $errors $mbs"
}
for c in 4 16 64; do
  read -r n_rps n_p50 n_p90 n_p99 n_err n_mbs < <(run_wrk $nginx_port "$c" "$seconds")
  read -r p_rps p_p50 p_p90 p_p99 p_err p_mbs < <(run_wrk $planet_port "$c" "$seconds")
  ratio=$(awk -v a="$p_rps" -v b="$n_rps" 'BEGIN { printf "%.2f", a / b }')
  echo "| $c | nginx | $n_rps | $n_p50 | $n_p90 | $n_p99 | $n_err | $n_mbs | |"
  echo "| $c | planet-tile | $p_rps | $p_p50 | $p_p90 | $p_p99 | $p_err | $p_mbs | $ratio |"
done

# Two processes behind one port (SO_REUSEPORT), one thread each, against
# one process with two threads (issue 9: the server is stateless).
reuse_port=18083
"$tool" serve pyramid --port $reuse_port --reuse-port --threads 1 --cache-mb 32 > reuse1.log &
reuse1=$!
"$tool" serve pyramid --port $reuse_port --reuse-port --threads 1 --cache-mb 32 > reuse2.log &
reuse2=$!
sleep 1
for i in $(seq 50); do
  curl -sf "http://127.0.0.1:$reuse_port/health" >/dev/null && break
  sleep 0.1
done
for c in 16 64; do
  read -r r_rps r_p50 r_p90 r_p99 r_err r_mbs < <(run_wrk $reuse_port "$c" "$seconds")
  echo "| $c | planet-tile, 2 processes x 1 thread (--reuse-port) | $r_rps | $r_p50 | $r_p90 | $r_p99 | $r_err | $r_mbs | |"
done
kill $reuse1 $reuse2
wait $reuse1 $reuse2 2>/dev/null || true

echo
echo "memory of planet-tile serve during ${soak}s at 64 connections (RSS MB, every 5 s):"
rss() { awk '/VmRSS/ { printf "%.1f", $2 / 1024 }' "/proc/$planet_pid/status"; }
samples="$(rss)"
wrk -t2 -c64 -d"${soak}"s -s mix.lua "http://127.0.0.1:$planet_port/" > soak.txt &
wrk_pid=$!
while kill -0 "$wrk_pid" 2>/dev/null; do
  sleep 5
  samples="$samples $(rss)"
done
echo "$samples"
awk '/Requests\/sec|Non-2xx|Socket errors|requests in/' soak.txt
curl -sf "http://127.0.0.1:$planet_port/health"
echo
