#!/usr/bin/env bash
# docs/queue.sh RUNS_DIR EVAL_DIR CONFIG.toml...
# For each config, one after the other: `vms train --config CONFIG --out RUNS_DIR/NAME --threads 1`
# (NAME: the config's file stem), then `vms eval` of the final checkpoint on its training clips
# (10 rollouts each) into EVAL_DIR/NAME.json, and, when UNSEEN holds motion specs, on those into
# EVAL_DIR/NAME.unseen.json. Two queues side by side fill a 2-core machine.
set -euo pipefail
VMS=${VMS:-target/release/vms}
runs=$1 evals=$2
shift 2
mkdir -p "$runs" "$evals"
for cfg in "$@"; do
  name=$(basename "$cfg" .toml)
  out=$runs/$name
  it=$(awk -F' = ' '/^iterations/ {print $2; exit}' "$cfg")
  "$VMS" train --config "$cfg" --out "$out" --threads 1 > "$out.log" 2>&1
  "$VMS" eval "$out/model_$it" --rollouts 10 --json > "$evals/$name.json" 2> "$out.eval.log"
  if [ -n "${UNSEEN:-}" ]; then
    # shellcheck disable=SC2086
    "$VMS" eval "$out/model_$it" --motions $UNSEEN --rollouts 10 --json > "$evals/$name.unseen.json" 2>> "$out.eval.log"
  fi
done
