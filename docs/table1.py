#!/usr/bin/env python3
"""Table-I-shaped Markdown rows from `vms eval --json` reports.
Usage: table1.py LABEL=EVAL_JSON ... (success, E_mpkpe ± std, E_mpjpe ± std, E_pos ± std, E_vel ± std,
frames per rollout / clip frames)."""
import json, sys

print("| | Succ. (%) ↑ | E_mpkpe (mm) ↓ | E_mpjpe (rad) ↓ | E_pos (mm) ↓ | E_vel (m/s) ↓ | frames per rollout |")
print("|---|---:|---:|---:|---:|---:|---:|")
for arg in sys.argv[1:]:
    label, path = arg.split("=", 1)
    d = json.load(open(path))
    f = lambda k, p: f"{d[k]:.{p}f} ± {d[k + '_std']:.{p}f}"
    frames = d["scored_frames"] / max(d["rollouts"], 1)
    total = sum(c["frames"] for c in d["clips"]) / max(len(d["clips"]), 1)
    print(f"| {label} | {100 * d['success_rate']:.1f} | {f('e_mpkpe_mm', 1)} | {f('e_mpjpe_rad', 3)} | "
          f"{f('e_pos_mm', 1)} | {f('e_vel_mps', 3)} | {frames:.0f} / {total:.0f} |")
