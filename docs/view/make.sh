#!/usr/bin/env bash
# The pictures of the README's top and of "Watching a policy": the campaign teacher
# (models/teacher-targets) evaluated on its 18 real training clips with every rollout recorded,
# the clip it tracks longest rendered beside its ghost (teacher.gif), and the browser viewer on
# that recording, paused mid-clip, in headless Chromium (viewer.png).
# Usage: docs/view/make.sh [VMS_BINARY]   (default: target/release/vms; needs data/real-targets,
# made by models/teacher-targets/dataset.sh, and Debian's chromium for the screenshot)
set -euo pipefail
VMS=${1:-target/release/vms}
OUT=runs/view-eval
[ -d data/real-targets ] || models/teacher-targets/dataset.sh "$VMS"
"$VMS" eval models/teacher-targets --motions data/real-targets --out "$OUT" --record --json > "$OUT.json"
# The clip whose rollout survives the most frames (ties: the lower E_mpkpe).
best=$(python3 -c '
import json, sys
idx = json.load(open(sys.argv[1] + "/rollouts/index.json"))
b = max(idx, key=lambda r: (r["steps"] / r["clip_frames"], -r["e_mpkpe_mm"]))
print(b["clip"])' "$OUT")
echo "best clip: $best"
"$VMS" render --eval "$OUT" --clip "$best" --out docs/view/teacher.gif --every 2 --size 400x300
cp "$OUT/eval.json" docs/view/eval.json
# The viewer page on the same recording, paused at step 60 of that clip.
index=$(python3 -c '
import json, sys
idx = json.load(open(sys.argv[1] + "/rollouts/index.json"))
print([r["clip"] for r in idx].index(sys.argv[2]))' "$OUT" "$best")
port=18088
"$VMS" view --eval "$OUT" --listen 127.0.0.1:$port &
view=$!
trap 'kill $view 2>/dev/null || true' EXIT
sleep 2
profile=$(mktemp -d)
chromium --headless --no-sandbox --disable-gpu --enable-unsafe-swiftshader --use-angle=swiftshader \
  --disable-background-networking --disable-component-update --disable-sync --no-first-run \
  --user-data-dir="$profile" --window-size=1100,700 --hide-scrollbars --virtual-time-budget=8000 \
  --screenshot=docs/view/viewer.png "http://127.0.0.1:$port/?clip=$index&frame=60"
rm -rf "$profile"
ls -la docs/view/teacher.gif docs/view/viewer.png
