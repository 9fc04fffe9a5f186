#!/usr/bin/env bash
# Imports the train clips of the issue's target categories (standing, walking, arm: the rule of
# categories.py on the clip names) into OUT/real-targets, an 18-clip subset of OUT/real-train (19
# before the import skipped near-duplicates), by
# importing again the source files that OUT/real-train's manifest records (run split.sh first).
# Usage: docs/real/targets.sh [VMS_BINARY] [OUT_DIR]   (default: target/release/vms, data)
set -euo pipefail
VMS=${1:-target/release/vms}
OUT=${2:-data}
HERE=$(dirname "$0")
rm -rf "$OUT/real-targets"
python3 - "$OUT/real-train/manifest.json" "$HERE" <<'PY' > "$OUT/.targets.tsv"
import json, sys
sys.path.insert(0, sys.argv[2])
from categories import category
for c in json.load(open(sys.argv[1]))["clips"]:
    if not category(c["name"]).startswith("other"):
        print(f'{c["source_path"]}\t{c["format"]}')
PY
while IFS=$'\t' read -r path format; do
  order=()
  case "$format" in csv*) case "$path" in *NVlabs_ProtoMotions/*) order=(--quat-order wxyz) ;; esac ;; esac
  "$VMS" motion import "$path" --out "$OUT/real-targets" "${order[@]}" > /dev/null
done < "$OUT/.targets.tsv"
rm "$OUT/.targets.tsv"
"$VMS" motion list "$OUT/real-targets" | tail -1
