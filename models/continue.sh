#!/usr/bin/env bash
# One continuation of a campaign model, as a fresh clone runs it: resumes models/NAME from its
# committed state (or starts it, if it has none yet), trains at the lowest CPU priority for
# SECONDS, stops the run (SIGTERM: `vms train` saves its last checkpoint), then banks it
# (models/bank.sh: evaluation, new state in models/NAME, a row of history.csv). Commit
# models/NAME and docs/models/NAME afterwards.
# Usage: models/continue.sh NAME SECONDS [VMS_BINARY]   (default: target/release/vms)
set -euo pipefail
NAME=$1
SECONDS_TO_TRAIN=$2
VMS=${3:-target/release/vms}
M="models/$NAME"
[ -f "$M/config.toml" ] || { echo "continue.sh: $M/config.toml missing (not a campaign model)" >&2; exit 2; }
motions=$(python3 -c 'import sys, tomllib; print(" ".join(tomllib.load(open(sys.argv[1], "rb"))["motions"]))' "$M/config.toml")
for m in $motions; do
  [ -e "$m" ] || "$M/dataset.sh" "$VMS"
done
RUN="runs/models/$NAME/$(date -u +%Y%m%dT%H%M%SZ)"
mkdir -p "$RUN"
resume=()
ls "$M"/model_*.json > /dev/null 2>&1 && resume=(--resume "$M")
t0=$(date +%s)
# timeout sends SIGTERM at the deadline; the run stops after its iteration and saves.
timeout -s TERM "$SECONDS_TO_TRAIN" nice -n 19 "$VMS" train --config "$M/config.toml" \
  --out "$RUN" "${resume[@]}" --iterations 100000000 > "$RUN/train.log" 2>&1 || true
wall=$(($(date +%s) - t0))
models/bank.sh "$NAME" "$RUN" "$wall" "$VMS"
