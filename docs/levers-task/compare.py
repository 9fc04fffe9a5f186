#!/usr/bin/env python3
"""One column of several runs' metrics.csv side by side against samples, for `vms plot --x samples`:
the mean over each window of W iterations (rows at any spacing: the committed CSVs keep every 10th
iteration), samples = iteration x SAMPLES_PER_ITERATION (128 envs x 24 steps).
Usage: compare.py COLUMN W OUT.csv NAME=metrics.csv ..."""
import csv
import sys

SAMPLES_PER_ITERATION = 128 * 24

col, w, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
runs = [a.split("=", 1) for a in sys.argv[4:]]
series = {}
for name, path in runs:
    bins = {}
    for r in csv.DictReader(open(path)):
        it = int(r["iteration"])
        bins.setdefault((it - 1) // w, []).append(float(r[col]))
    series[name] = {b: sum(v) / len(v) for b, v in bins.items()}
common = sorted(set.intersection(*(set(s) for s in series.values())))
with open(out, "w") as f:
    f.write("samples," + ",".join(series) + "\n")
    for b in common:
        f.write(f"{(b + 1) * w * SAMPLES_PER_ITERATION}," + ",".join(f"{series[k][b]:.4f}" for k in series) + "\n")
