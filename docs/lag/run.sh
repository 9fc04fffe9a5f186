#!/usr/bin/env bash
# Learning with and without collection overlapping the update (runner.max_lag 0 / 1) at equal
# samples: the smoke preset, two seeds, 600 iterations each (921,600 samples), one run after
# the other on 2 threads, then the curves (20-iteration running means) of episode length and
# tracking reward. Usage: docs/lag/run.sh [VMS_BINARY]   (default: target/release/vms)
set -euo pipefail
VMS=${1:-target/release/vms}
D=docs/lag
R=runs/lag
mkdir -p "$R"
for seed in 1 2; do
  for lag in 0 1; do
    out="$R/lag${lag}_seed${seed}"
    [ -f "$out/metrics.csv" ] && [ "$(wc -l < "$out/metrics.csv")" -gt 600 ] && continue
    rm -rf "$out"
    t0=$(date +%s.%N)
    "$VMS" train --config "$D/smoke_seed${seed}.toml" --max-lag "$lag" --threads 2 \
      --out "$out" > "$R/lag${lag}_seed${seed}.log" 2>&1
    echo "lag${lag}_seed${seed},$(python3 -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.1f}')" "$t0" "$(date +%s.%N)")" >> "$R/wall.csv"
  done
done
runs=()
for seed in 1 2; do for lag in 0 1; do runs+=("lag${lag}_seed${seed}=$R/lag${lag}_seed${seed}/metrics.csv"); done; done
for col in mean_episode_length term_tracking_reward; do
  python3 docs/merge_runs.py "$col" 20 "$D/$col.csv" "${runs[@]}"
  "$VMS" plot --csv "$D/$col.csv" --out "$D/$col.png" \
    --columns lag0_seed1,lag1_seed1,lag0_seed2,lag1_seed2
done
cp "$R/wall.csv" "$D/wall.csv"
