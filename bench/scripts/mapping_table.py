#!/usr/bin/env python3
"""Turns mapping_bench's JSON (--benchmark_format=json) into the markdown table
of docs/performance.md: ns per point, per method, forward/inverse, float/double,
scalar/batched."""
import json
import sys

data = json.load(open(sys.argv[1]))
rows = {}
for b in data["benchmarks"]:
    kind, method, direction, precision = b["name"].split("/")
    ns = 1e9 / b["items_per_second"]
    rows.setdefault(method, {})[(direction, precision, kind)] = ns

cols = [(d, p, k) for d in ("forward", "inverse") for p in ("double", "float") for k in ("scalar", "batch")]
print("| method | " + " | ".join(f"{d} {p} {k}" for d, p, k in cols) + " |")
print("|---|" + "---:|" * len(cols))
for method, r in rows.items():
    print(f"| {method} | " + " | ".join(f"{r[c]:.1f}" for c in cols) + " |")
ctx = data["context"]
print(f"\n{ctx['num_cpus']} CPUs at {ctx['mhz_per_cpu']} MHz, library built {ctx['library_build_type']}, {ctx['date']}")
