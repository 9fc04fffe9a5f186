#!/usr/bin/env bash
# The lever study's three clips (docs/levers-real/dataset.sh), one dataset each, for one teacher
# per clip: OUT/levers1-stance (Horse-stance_pose), OUT/levers1-walk (ASAP walk_level1),
# OUT/levers1-punch (Hooks_punch), imported from ../shared/reference/motions (or $VMS_SHARED).
# Usage: docs/many-teacher/dataset.sh [VMS_BINARY] [OUT_DIR]   (default: target/release/vms, data)
set -euo pipefail
VMS=${1:-target/release/vms}
OUT=${2:-data}
M=${VMS_SHARED:-../shared}/reference/motions
for pair in stance:TeleHuman_PBHC/Horse-stance_pose.pkl \
  walk:LeCAR-Lab_ASAP/0-motions_raw_tairantestbed_smpl_video_walk_level1_filter_amass.pkl \
  punch:TeleHuman_PBHC/Hooks_punch.pkl; do
  name=${pair%%:*} file=${pair#*:}
  rm -rf "$OUT/levers1-$name"
  "$VMS" motion import "$M/$file" --out "$OUT/levers1-$name" > /dev/null
  "$VMS" motion list "$OUT/levers1-$name" | tail -1
done
