#!/usr/bin/env python3
"""The lever rows of docs/levers-real: per run, the evaluation (success, E_mpkpe, frames per
rollout, on each clip and in all) and the training's last 100 iterations (episode length,
E_mpkpe of the training episodes). Usage: table.py NAME... (eval/NAME.json and
runs/NAME/metrics.csv beside this file: every 10th iteration of the run's metrics; the training
columns average the run's last 307,200 samples). Prints Markdown rows."""
import csv, json, os, sys

HERE = os.path.dirname(os.path.abspath(__file__))
RUNS = os.path.join(HERE, "runs")
SHORT = {"Horse-stance_pose": "stance", "Hooks_punch": "punch"}

def short(name):
    return SHORT.get(name, "walk" if "walk" in name else name)

def main(names):
    print("| run | samples | success | E_mpkpe (mm) | frames per rollout | stance: frames, mm | walk: frames, mm | punch: frames, mm | train: ep. len, E_mpkpe (last 307 k samples) |")
    print("|---|---:|---:|---:|---:|---|---|---|---|")
    for n in names:
        e = json.load(open(f"{HERE}/eval/{n}.json"))
        clips = {short(c["name"]): c for c in e["clips"]}
        frames = sum(c["scored_frames"] / max(c["rollouts"], 1) for c in e["clips"]) / len(e["clips"])
        length = sum(c["frames"] for c in e["clips"]) / len(e["clips"])
        cells = [f"{clips[k]['scored_frames'] / max(clips[k]['rollouts'], 1):.0f} / {clips[k]['frames']}, {clips[k]['e_mpkpe_mm']:.1f}"
                 for k in ("stance", "walk", "punch")]
        train = ""
        m = f"{RUNS}/{n}/metrics.csv"
        if os.path.exists(m):
            rows = list(csv.DictReader(open(m)))
            end = int(rows[-1]["iteration"])
            # The last 307,200 samples (100 iterations of 128 envs × 24 steps), whatever the batch.
            cfg = open(f"{HERE}/{n}.toml").read()
            batch = int(cfg.split("num_envs = ")[1].split()[0]) * 24
            last = [r for r in rows if int(r["iteration"]) > end - 307200 // batch]
            ep = sum(float(r["mean_episode_length"]) for r in last) / len(last)
            mp = sum(float(r["error_mpkpe_mm"]) for r in last) / len(last)
            train = f"{ep:.1f}, {mp:.1f}"
        cfg = open(f"{HERE}/{n}.toml").read()
        val = lambda k: int([l for l in cfg.splitlines() if l.startswith(k + " =")][0].split("=")[1])
        samples = val("num_envs") * val("steps_per_env") * val("iterations")
        print(f"| {n} | {samples / 1e6:.2f} M | {100 * e['success_rate']:.0f} % | {e['e_mpkpe_mm']:.1f} | "
              f"{frames:.0f} / {length:.0f} | " + " | ".join(cells) + f" | {train} |")

if __name__ == "__main__":
    main(sys.argv[1:])
