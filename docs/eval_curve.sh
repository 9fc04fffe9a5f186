#!/usr/bin/env bash
# docs/eval_curve.sh RUN_DIR OUT_DIR EVERY ROLLOUTS [MOTION...]
# Evaluates every checkpoint RUN_DIR/model_K with K a multiple of EVERY (`vms eval`, nominal
# physics, ROLLOUTS per clip; the checkpoint's training clips unless MOTIONs are given), writes
# OUT_DIR/model_K.json, OUT_DIR/eval_curve.csv (iteration, success, E_mpkpe, E_mpjpe, E_pos,
# E_vel) and OUT_DIR/eval_curve.png (`vms plot`): the paper's metrics as a learning curve.
set -euo pipefail
VMS=${VMS:-target/release/vms}
run=$1 out=$2 every=$3 rollouts=$4
shift 4
motions=()
if [ $# -gt 0 ]; then motions=(--motions "$@"); fi
mkdir -p "$out"
for meta in $(ls "$run"/model_*.json | grep -v optim | sort -t_ -k2 -n); do
  k=$(basename "$meta" .json); k=${k#model_}
  if [ $((k % every)) -ne 0 ] || [ -s "$out/model_$k.json" ]; then continue; fi
  "$VMS" eval "$run/model_$k" "${motions[@]}" --rollouts "$rollouts" --json > "$out/model_$k.json"
done
python3 - "$out" <<'PY'
import glob, json, os, sys
out = sys.argv[1]
rows = []
for p in glob.glob(os.path.join(out, "model_*.json")):
    k = int(os.path.basename(p)[6:-5])
    d = json.load(open(p))
    rows.append((k, 100 * d["success_rate"], d["e_mpkpe_mm"], d["e_mpjpe_rad"], d["e_pos_mm"], d["e_vel_mps"],
                 d["scored_frames"] / max(d["rollouts"], 1)))
rows.sort()
with open(os.path.join(out, "eval_curve.csv"), "w") as f:
    f.write("iteration,success_pct,e_mpkpe_mm,e_mpjpe_rad,e_pos_mm,e_vel_mps,frames_per_rollout\n")
    for r in rows:
        f.write(",".join(f"{x:.4f}" if isinstance(x, float) else str(x) for x in r) + "\n")
PY
"$VMS" plot --csv "$out/eval_curve.csv" --out "$out/eval_curve.png" --columns success_pct,e_mpkpe_mm,frames_per_rollout
