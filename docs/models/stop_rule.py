#!/usr/bin/env python3
"""The campaign's curves for issue 30's stop rule (stdlib only).

Reads every continuation's training metrics of a campaign model (docs/models/NAME/metrics-K.csv,
every 10th iteration as models/bank.sh keeps them) and writes, per bin of BIN iterations, the
cumulative samples and the means of the training figures that say why the teacher does or does
not learn further: episode length, time-out fraction, the tracking error of the training
rollouts, the policy's sigma, the actor's learning rate and the share of iterations at its floor,
the KL of the update, the penalty scale. Then one row per window of WINDOW million samples as a
Markdown table on stdout.

Usage: docs/models/stop_rule.py NAME OUT.csv [--bin 500] [--window 20] [--samples-per-it 3072]
Plot: vms plot --csv OUT.csv --x samples_m --columns ... --out OUT.png
"""
import argparse
import csv
import glob
import os
import re

FLOOR = 1.01e-5  # the adaptive schedule's lower bound on the actor's rate (1e-5), with slack


def rows_of(name):
    files = glob.glob(f"docs/models/{name}/metrics-*.csv")
    files.sort(key=lambda f: int(re.search(r"metrics-(\d+)\.csv$", f).group(1)))
    seen = {}
    for f in files:
        with open(f) as fh:
            for r in csv.DictReader(fh):
                seen[int(r["iteration"])] = r  # a later continuation's row wins
    return [seen[k] for k in sorted(seen)]


def num(r, key):
    try:
        return float(r[key])
    except (KeyError, TypeError, ValueError):
        return float("nan")


def mean(xs):
    xs = [x for x in xs if x == x]
    return sum(xs) / len(xs) if xs else float("nan")


COLUMNS = [
    ("mean_episode_length", "ep_len"),
    ("timeout_fraction", "timeout_fraction"),
    ("error_mpkpe_mm", "train_mpkpe_mm"),
    ("mean_std", "sigma"),
    ("learning_rate", "learning_rate"),
    ("kl", "kl"),
    ("penalty_scale", "penalty_scale"),
]


def summary(rs):
    """The means of COLUMNS over rows rs, and the share of them with the rate at its floor."""
    out = {col: mean([num(r, key) for r in rs]) for key, col in COLUMNS}
    out["lr_at_floor"] = mean([1.0 if num(r, "learning_rate") <= FLOOR else 0.0 for r in rs])
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("name")
    ap.add_argument("out")
    ap.add_argument("--bin", type=int, default=500)
    ap.add_argument("--window", type=float, default=20.0)
    ap.add_argument("--samples-per-it", type=int, default=3072)
    a = ap.parse_args()
    rows = rows_of(a.name)
    if not rows:
        raise SystemExit(f"stop_rule.py: no docs/models/{a.name}/metrics-*.csv")
    bins = {}
    for r in rows:
        bins.setdefault(int(r["iteration"]) // a.bin, []).append(r)
    os.makedirs(os.path.dirname(a.out) or ".", exist_ok=True)
    out = []
    for b in sorted(bins):
        rs = bins[b]
        it = mean([num(r, "iteration") for r in rs])
        row = {"iteration": round(it), "samples_m": it * a.samples_per_it / 1e6}
        row.update(summary(rs))
        out.append(row)
    cols = list(out[0].keys())
    with open(a.out, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for row in out:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    # The table: one row per window of samples.
    print(f"| {a.name}: samples (M) | training episode length | time-out fraction | "
          "training E_mpkpe (mm) | σ | actor rate at its 1e-5 floor | KL per update |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    win = {}
    for r in rows:
        s = int(r["iteration"]) * a.samples_per_it / 1e6
        win.setdefault(int(s // a.window), []).append(r)
    for k in sorted(win):
        rs = win[k]
        lo, hi = k * a.window, (k + 1) * a.window
        last = max(int(r["iteration"]) for r in rs) * a.samples_per_it / 1e6
        m = summary(rs)
        print(f"| {lo:.0f}–{min(hi, last):.1f} | {m['ep_len']:.1f} | {m['timeout_fraction']:.3f} | "
              f"{m['train_mpkpe_mm']:.1f} | {m['sigma']:.3f} | {100 * m['lr_at_floor']:.0f} % | "
              f"{m['kl']:.4f} |")


if __name__ == "__main__":
    main()
