#!/usr/bin/env python3
"""Training curves of lever runs against cumulative samples (runs with different batch sizes
compared at equal samples): for each metric, a CSV with a `samples` column and one column per
run, each the mean over the iterations of one sample bin. Plot it with
`vms plot --csv FILE --out PNG --x samples`.

Usage: by_samples.py OUT_PREFIX BIN_SAMPLES RUN_DIR... (each RUN_DIR holds the run's metrics.csv
and config.toml; the column is the directory's name). Writes OUT_PREFIX_METRIC.csv for
mean_episode_length and error_mpkpe_mm."""
import csv
import os
import sys
import tomllib

METRICS = ["mean_episode_length", "error_mpkpe_mm"]


def per_iteration(run):
    cfg = tomllib.load(open(os.path.join(run, "config.toml"), "rb"))
    batch = cfg["num_envs"] * cfg["runner"]["steps_per_env"]
    rows = list(csv.DictReader(open(os.path.join(run, "metrics.csv"))))
    return batch, rows


def main(prefix, bin_samples, runs):
    bin_samples = int(float(bin_samples))
    data = {os.path.basename(r.rstrip("/")): per_iteration(r) for r in runs}
    for metric in METRICS:
        bins = {}
        for name, (batch, rows) in data.items():
            for r in rows:
                s = int(r["iteration"]) * batch
                bins.setdefault(s // bin_samples, {}).setdefault(name, []).append(float(r[metric]))
        with open(f"{prefix}_{metric}.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["samples"] + list(data))
            for b in sorted(bins):
                vals = bins[b]
                if len(vals) < len(data):
                    continue  # a bin past the end of a shorter run
                w.writerow([(b + 1) * bin_samples] + [f"{sum(vals[n]) / len(vals[n]):.4f}" for n in data])


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3:])
