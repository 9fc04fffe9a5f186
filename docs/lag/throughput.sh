#!/usr/bin/env bash
# Samples/s of `vms train` as issue 29 measured it: 40 iterations of a config on 2 threads, the
# median of iterations 11-40 (metrics.csv's samples_per_s), for several binaries one after the
# other, ROUNDS times interleaved. Usage:
#   docs/lag/throughput.sh OUT.csv ROUNDS NAME=BINARY[:LAG] ...
# (LAG: the --max-lag flag, for binaries that have it.) Writes rows name,config,round,samples_per_s.
set -euo pipefail
OUT=$1; ROUNDS=$2; shift 2
echo "name,config,round,samples_per_s" > "$OUT"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for round in $(seq 1 "$ROUNDS"); do
  for config in targets smoke; do
    for spec in "$@"; do
      name=${spec%%=*}; rest=${spec#*=}; bin=${rest%%:*}; lag=()
      [ "$rest" != "$bin" ] && lag=(--max-lag "${rest#*:}")
      src=(--config docs/real/targets.toml); [ $config = smoke ] && src=(--preset smoke)
      rm -rf "$tmp/run"
      "$bin" train "${src[@]}" --iterations 40 --threads 2 "${lag[@]}" --out "$tmp/run" > "$tmp/log" 2>&1
      sps=$(python3 -c "import csv, statistics, sys; r = list(csv.DictReader(open(sys.argv[1]))); print(round(statistics.median(float(x['samples_per_s']) for x in r[10:40])))" "$tmp/run/metrics.csv")
      echo "$name,$config,$round,$sps" | tee -a "$OUT"
    done
  done
done
