#!/usr/bin/env python3
"""Summarizes training runs: means of metrics.csv columns over the last N iterations, and the
`vms eval --json` figures beside them. Usage: summarize.py [--last N] NAME=RUN_DIR[:EVAL_JSON] ...
Prints a Markdown table."""
import csv, json, sys

def main(argv):
    last = 50
    if argv[:1] == ["--last"]:
        last, argv = int(argv[1]), argv[2:]
    cols = [("mean_episode_length", "ep. len"), ("term_tracking_reward", "tracking reward"),
            ("learning_rate", "actor lr"), ("kl", "KL"), ("mean_std", "σ"), ("timeout_fraction", "time-out frac.")]
    print("| run | " + " | ".join(c[1] + f" (last {last})" for c in cols)
          + " | success | E_mpkpe [mm] | E_mpjpe [rad] | E_vel [m/s] | s per iteration |")
    print("|---" * (len(cols) + 6) + "|")
    for arg in argv:
        name, rest = arg.split("=", 1)
        run, _, ev = rest.partition(":")
        rows = list(csv.DictReader(open(f"{run}/metrics.csv")))[-last:]
        def mean(c):
            vals = [float(r[c]) for r in rows if r.get(c) not in (None, "")]
            return sum(vals) / len(vals) if vals else float("nan")
        cells = [f"{mean(c):.4g}" for c, _ in cols]
        secs = mean("collect_s") + mean("learn_s") if "collect_s" in rows[0] else float("nan")
        if ev:
            o = json.load(open(ev))
            cells += [f"{100 * o['success_rate']:.1f} %", f"{o['e_mpkpe_mm']:.1f}",
                      f"{o['e_mpjpe_rad']:.3f}", f"{o['e_vel_mps']:.3f}"]
        else:
            cells += ["–"] * 4
        cells.append(f"{secs:.2f}")
        print(f"| {name} | " + " | ".join(cells) + " |")

main(sys.argv[1:])
