#!/usr/bin/env python3
"""Per-category figures of a `vms eval --json` report on the real clips: the issue's target groups
(standing, walking, arm motions) and the rest, by a fixed rule on the clip names.
Usage: categories.py EVAL_JSON [LABEL]. Prints Markdown table rows."""
import json, sys

RULES = [  # first match wins
    ("standing", ["stance", "balance", "squat"]),
    ("walking", ["walk", "step_forward"]),
    ("arm", ["punch", "high5", "shoot", "CR7", "APT", "lebron"]),
]

def category(name):
    for cat, keys in RULES:
        if any(k in name for k in keys):
            return cat
    return "other (dance, kicks, jumps, sprint)"

def main():
    d = json.load(open(sys.argv[1]))
    label = sys.argv[2] if len(sys.argv) > 2 else sys.argv[1]
    groups = {}
    for c in d["clips"]:
        groups.setdefault(category(c["name"]), []).append(c)
    for cat in [r[0] for r in RULES] + ["other (dance, kicks, jumps, sprint)"]:
        cs = groups.get(cat, [])
        if not cs:
            continue
        n = len(cs)
        mean = lambda k: sum(c[k] for c in cs) / n
        frames = sum(c["scored_frames"] / max(c["rollouts"], 1) for c in cs) / n
        length = sum(c["frames"] for c in cs) / n
        print(f"| {label} | {cat} ({n}) | {100 * mean('success_rate'):.1f} | {mean('e_mpkpe_mm'):.1f} | "
              f"{mean('e_mpjpe_rad'):.3f} | {mean('e_pos_mm'):.1f} | {mean('e_vel_mps'):.3f} | {frames:.0f} / {length:.0f} |")

if __name__ == "__main__":
    main()
