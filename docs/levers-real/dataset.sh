#!/usr/bin/env bash
# The lever study's fixed subset of the campaign's target clips, one per target category
# (standing: Horse-stance_pose, walking: ASAP walk_level1, arm: Hooks_punch), imported from
# ../shared/reference/motions (or $VMS_SHARED) into OUT/levers3, and grounded at import
# (`--ground`: each clip's root height shifted so that its lowest body point touches the floor)
# into OUT/levers3-ground.
# Usage: docs/levers-real/dataset.sh [VMS_BINARY] [OUT_DIR]   (default: target/release/vms, data)
set -euo pipefail
VMS=${1:-target/release/vms}
OUT=${2:-data}
M=${VMS_SHARED:-../shared}/reference/motions
rm -rf "$OUT/levers3" "$OUT/levers3-ground"
for f in TeleHuman_PBHC/Horse-stance_pose.pkl \
  LeCAR-Lab_ASAP/0-motions_raw_tairantestbed_smpl_video_walk_level1_filter_amass.pkl \
  TeleHuman_PBHC/Hooks_punch.pkl; do
  "$VMS" motion import "$M/$f" --out "$OUT/levers3" > /dev/null
  "$VMS" motion import "$M/$f" --out "$OUT/levers3-ground" --ground > /dev/null 2>&1
done
"$VMS" motion list "$OUT/levers3" | tail -1
"$VMS" motion list "$OUT/levers3-ground" | tail -1
