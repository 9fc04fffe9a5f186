#!/usr/bin/env bash
# The clips this model trains on, rebuilt from ../shared/reference/motions (or $VMS_SHARED): the
# real-clip split (docs/real/split.sh: 36 train / 10 unseen) and its 18 train clips of the target
# categories standing, walking and arm (docs/real/targets.sh) into data/real-targets: the clips
# of teacher-targets, by the same recipe.
# Usage: models/teacher-task/dataset.sh [VMS_BINARY]   (default: target/release/vms)
set -euo pipefail
VMS=${1:-target/release/vms}
docs/real/split.sh "$VMS" data > /dev/null
docs/real/targets.sh "$VMS" data
