#!/usr/bin/env python3
"""Instructions per call of what a tile_bench benchmark times, by callgrind.

Instruction counts repeat exactly on a loaded machine, where timings do not:
use them for A/B comparisons next to interleaved timing runs.

    python3 bench/scripts/callgrind_per_call.py build/bench/tile_bench \
        'LocateTile.id/tanh/wgs84/24' 'S2CellId.S2LatLng..parent/24'

For each filter it runs the benchmark under valgrind's callgrind and prints,
for every function the benchmark loop calls (LocateTile, TileKey::id,
S2CellId's constructor ...), its inclusive instruction count divided by its
number of calls, and their sum: the instructions of one timed iteration, less
the loop's own few.
"""
import os
import re
import subprocess
import sys
import tempfile


def per_call(binary, benchmark_filter):
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "callgrind.out")
        subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=" + out, binary,
                        "--benchmark_min_time=0.05", "--benchmark_filter=" + benchmark_filter],
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        tree = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--tree=caller", out],
                              capture_output=True, text=True, check=True).stdout
    costs = {}
    callers = []  # the "<" lines above a "*" line: who calls it, how often
    for line in tree.splitlines():
        m = re.match(r"\s*([\d,]+) \(.*?\)\s+<\s+(.*)\((\d[\d,]*)x\)", line)
        if m:
            callers.append((int(m.group(1).replace(",", "")), m.group(2),
                            int(m.group(3).replace(",", ""))))
            continue
        m = re.match(r"\s*[\d,]+ \(.*?\)\s+\*\s+(?:\?\?\?:)?(.*)", line)
        if m:
            callee = re.sub(r"\(.*", "", m.group(1))
            for ir, caller, calls in callers:
                if "BM_" in caller and "BM_" not in callee:
                    costs[callee] = (ir, calls)
        if not line.strip() or m:
            callers = []
    # The loop's calls happen once per iteration; one-off ones (the places'
    # asin, the dynamic linker's first-call resolution) far fewer times.
    most = max(calls for _, calls in costs.values())
    return {name: ir / calls for name, (ir, calls) in costs.items() if calls >= most // 2}


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    for benchmark_filter in sys.argv[2:]:
        costs = per_call(sys.argv[1], benchmark_filter)
        parts = "  ".join("%s %.1f" % (name.split("::")[-1], ir) for name, ir in costs.items())
        print("%-40s %s  total %.1f Ir/call" % (benchmark_filter, parts, sum(costs.values())))


if __name__ == "__main__":
    main()
