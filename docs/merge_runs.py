#!/usr/bin/env python3
"""Merges one column of several metrics.csv into one CSV (iteration, one column per run), smoothed
by a running mean over W iterations, for `vms plot`. Usage: merge_runs.py COLUMN W OUT.csv NAME=CSV..."""
import csv, sys

col, w, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
runs = [a.split("=", 1) for a in sys.argv[4:]]
series = {}
for name, path in runs:
    vals = [float(r[col]) for r in csv.DictReader(open(path))]
    series[name] = [sum(vals[max(0, i - w + 1):i + 1]) / len(vals[max(0, i - w + 1):i + 1]) for i in range(len(vals))]
n = min(len(v) for v in series.values())
with open(out, "w") as f:
    f.write("iteration," + ",".join(series) + "\n")
    for i in range(n):
        f.write(f"{i + 1}," + ",".join(f"{series[k][i]:.4f}" for k in series) + "\n")
