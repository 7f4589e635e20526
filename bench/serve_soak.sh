#!/usr/bin/env bash
# The long server soak of docs/reliability.md: 60 s (by default) of mixed
# valid, invalid and malicious requests from concurrent scripted clients,
# trickling clients and wrk, against `planet-tile serve`; prints the summary
# (requests by kind, wrong statuses, wrk's totals, resident memory) and
# exits non-zero when a check fails. CTest's serve.soak is the same program
# for 12 s.
#
#   bench/serve_soak.sh [BUILD_DIR] [SECONDS] [CLIENTS] [JSON_OUT]
#   (defaults: build, 60, 4, none)
#
# A sanitizer build works too (build-asan): export the test preset's
# ASAN_OPTIONS/LSAN_OPTIONS first (CMakePresets.json).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:-$here/build}" && pwd)
seconds=${2:-60}
clients=${3:-4}
json=${4:-}
soak=$build/tests/serve_soak
[ -x "$soak" ] || { echo "build first: cmake --build $build --target serve_soak" >&2; exit 1; }
command -v wrk >/dev/null || { echo "needs wrk: apt-get install wrk" >&2; exit 1; }
args=(--seconds "$seconds" --clients "$clients" --wrk "$(command -v wrk)")
[ -n "$json" ] && args+=(--json "$json")
exec "$soak" "${args[@]}"
