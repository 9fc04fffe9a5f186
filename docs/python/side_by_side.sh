#!/usr/bin/env bash
# Issue 47's side-by-side: `vms train` against rsl_rl's PPO through the Python binding, the same
# config (docs/python/side_by_side{,_s2}.toml), two seeds each, 4,900 iterations = 15.05 M
# samples, one thread per run, the runs one after the other. Needs the release build, the
# dataset of docs/levers-real (docs/levers-real/dataset.sh) and, for rsl_rl, PyTorch,
# tensordict and rsl-rl-lib beside the package (pip install "./python[rsl_rl]").
# Usage: docs/python/side_by_side.sh RUNS_DIR [PYTHON]
set -euo pipefail
RUNS=$1
PY=${2:-python3}
VMS=${VMS:-target/release/vms}
mkdir -p "$RUNS"
for cfg in docs/python/side_by_side.toml docs/python/side_by_side_s2.toml; do
  name=$(basename "$cfg" .toml)
  seed=$(awk -F' = ' '/^seed/ {print $2; exit}' "$cfg")
  "$VMS" train --config "$cfg" --out "$RUNS/vms_$name" --threads 1 > "$RUNS/vms_$name.log" 2>&1
  "$PY" bench/rsl_rl_train.py --config "$cfg" --out "$RUNS/rsl_$name" --samples 15052800 \
    --threads 1 --seed "$seed" > "$RUNS/rsl_$name.log" 2>&1
done
