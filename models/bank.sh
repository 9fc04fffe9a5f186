#!/usr/bin/env bash
# Banks one continuation of a campaign model: evaluates the run's latest checkpoint on the
# model's target clips (nominal physics, deterministic), replaces the model's state in
# models/NAME with that checkpoint (weights, normalizers, Adam moments, trainer state: what
# `vms train --resume models/NAME` continues from), appends a row to models/NAME/history.csv and
# keeps the continuation's report and metrics under docs/models/NAME/ with the curve of the
# history (history.png). Commit both folders after.
#
# Usage: models/bank.sh NAME RUN_DIR WALL_SECONDS [VMS_BINARY]
#   RUN_DIR: the continuation's `vms train --out` (its latest model_N is banked)
#   WALL_SECONDS: how long the continuation trained (wall clock)
set -euo pipefail
NAME=$1
RUN=$2
WALL=$3
VMS=${4:-target/release/vms}
M="models/$NAME"
D="docs/models/$NAME"
[ -f "$M/config.toml" ] || { echo "bank.sh: $M/config.toml missing (not a campaign model)" >&2; exit 2; }
latest=$(ls "$RUN"/model_*.json 2>/dev/null | sed 's/.*model_\([0-9]*\)\.json/\1/' | sort -n | tail -1)
[ -n "$latest" ] || { echo "bank.sh: no checkpoint in $RUN" >&2; exit 2; }
ckpt="$RUN/model_$latest"
for ext in json safetensors; do
  [ -f "$ckpt.$ext" ] || { echo "bank.sh: $ckpt.$ext missing" >&2; exit 2; }
done

# The model's target clips (its config's motions), rebuilt by its dataset recipe if absent.
motions=$(python3 -c 'import sys, tomllib; print(" ".join(tomllib.load(open(sys.argv[1], "rb"))["motions"]))' "$M/config.toml")
for m in $motions; do
  [ -e "$m" ] || "$M/dataset.sh" "$VMS"
done

k=1
[ -f "$M/history.csv" ] && k=$(($(tail -n +2 "$M/history.csv" | wc -l) + 1))
mkdir -p "$D"
eval_dir="$D/eval-$k"
rm -rf "$eval_dir"
# shellcheck disable=SC2086
"$VMS" eval "$ckpt" --motions $motions --rollouts 1 --out "$eval_dir" > /dev/null
# The report stays small: its GIFs (vms eval's best and worst clip, ~1 MB each) are not kept;
# `vms render --eval` or `docs/view/make.sh` draws a banked model when a picture is wanted.
rm -f "$eval_dir/best.gif" "$eval_dir/worst.gif"
# The run's metrics, every 10th iteration and the last (a few hundred bytes per row).
awk -F, 'NR == 1 || $1 % 10 == 0 { print; next } { last = $0 } END { if (last != "") print last }' \
  "$RUN/metrics.csv" > "$D/metrics-$k.csv"

start_iter=0
prev=$(ls "$M"/model_*.json 2>/dev/null | head -1 || true)
[ -n "$prev" ] && start_iter=$(python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["training_step"])' "$prev")

# Replace the banked state: the JSON last, so that a copy cut short leaves no whole checkpoint
# that mixes two continuations (`vms train --resume DIR` takes only a model_N with both files).
rm -f "$M"/model_*
for ext in safetensors optim.safetensors json; do
  [ -f "$ckpt.$ext" ] && cp "$ckpt.$ext" "$M/model_$latest.$ext"
done

[ -f "$M/history.csv" ] || echo "continuation,date,commit,start_iteration,end_iteration,samples,wall_s,machine,success_rate,e_mpkpe_mm,e_mpjpe_rad,mean_frames,clip_frames,success_rate_strict" > "$M/history.csv"
python3 - "$M/model_$latest.json" "$eval_dir/eval.json" "$k" "$start_iter" "$WALL" >> "$M/history.csv" <<'PY'
import json, os, subprocess, sys, datetime
meta = json.load(open(sys.argv[1]))
ev = json.load(open(sys.argv[2]))
k, start, wall = sys.argv[3], sys.argv[4], sys.argv[5]
samples = (meta.get("trainer") or {}).get("samples", "")
cpu = "unknown CPU"
for line in open("/proc/cpuinfo"):
    if line.startswith("model name"):
        cpu = line.split(":", 1)[1].strip()
        break
machine = f"{os.cpu_count()} cores {cpu}".replace(",", " ")
commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
clips = ev["clips"]
frames = ev["scored_frames"] / max(ev["rollouts"], 1)
clip_frames = sum(c["frames"] for c in clips) / max(len(clips), 1)
date = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d")
print(f'{k},{date},{commit},{start},{meta["training_step"]},{samples},{wall},{machine},'
      f'{ev["success_rate"]:.4f},{ev["e_mpkpe_mm"]:.1f},{ev["e_mpjpe_rad"]:.4f},{frames:.1f},{clip_frames:.1f},'
      f'{ev.get("success_rate_strict", float("nan")):.4f}')
PY
tail -n 1 "$M/history.csv"
# The campaign's curve: success, E_mpkpe and frames per rollout against cumulative samples.
"$VMS" plot --csv "$M/history.csv" --x samples --columns success_rate,success_rate_strict,e_mpkpe_mm,mean_frames \
  --out "$D/history.png" > /dev/null || echo "bank.sh: no history.png (see the error above)" >&2
du -sh "$M"
