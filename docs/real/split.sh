#!/usr/bin/env bash
# Imports the real retargeted G1 clips of ../shared/reference/motions into two datasets, train and
# unseen, by a fixed rule (the clips stay out of the repository):
#  1. the originals of MANIFEST.tsv (not the derived CSVs beside the pickles);
#  2. without the motion types that need contacts other than the feet: "acrobatic flip" and
#     "fall and get up" (what the paper's curation removes);
#  3. sorted by clip name (byte order), every 4th clip (the 4th, 8th, …) is unseen, except that the
#     three clips derived from the LAFAN1 take dance1_subject2 (Charleston_dance, dance,
#     dance1_subject2_f121-722) all stay in train;
#  4. the Kimodo CSVs (NVlabs_ProtoMotions) are read with --quat-order wxyz (their SOURCE.txt).
# Usage: docs/real/split.sh [VMS_BINARY] [OUT_DIR]   (default: target/release/vms, data)
set -euo pipefail
VMS=${1:-target/release/vms}
OUT=${2:-data}
SHARED=${VMS_SHARED:-../shared}
M="$SHARED/reference/motions"
mkdir -p "$OUT"
rm -rf "$OUT/real-train" "$OUT/real-unseen"
tail -n +2 "$M/MANIFEST.tsv" | awk -F'\t' '$11 != "acrobatic flip" && $11 != "fall and get up" {print $1}' |
  while read -r p; do n=$(basename "$p"); echo "${n%.*}	$p"; done | LC_ALL=C sort > "$OUT/.real-clips.tsv"
i=0
while IFS=$'\t' read -r name path; do
  i=$((i + 1))
  split=train
  case "$name" in
    Charleston_dance | dance | dance1_subject2_f121-722) ;;
    *) if [ $((i % 4)) -eq 0 ]; then split=unseen; fi ;;
  esac
  order=()
  case "$path" in NVlabs_ProtoMotions/*) order=(--quat-order wxyz) ;; esac
  "$VMS" motion import "$M/$path" --out "$OUT/real-$split" "${order[@]}" > /dev/null
  echo "$split	$name"
done < "$OUT/.real-clips.tsv"
rm "$OUT/.real-clips.tsv"
"$VMS" motion list "$OUT/real-train" | tail -1
"$VMS" motion list "$OUT/real-unseen" | tail -1
