#!/usr/bin/env python3
"""The per-clip floor table of issue 46 (item 1).

For every clip of a dataset (default data/real-targets, built by
models/teacher-targets-residual/dataset.sh): the start placement of the previous rule (the
clip's floor = the lowest point over all frames; a frame more than 5 cm above it started in the
air at that height) beside the contact rule of `vms_motion::floor` (`vms motion inspect
--json`'s `floor`).

Usage: docs/levers-task/floors.py [VMS_BINARY] [DATASET]
"""
import json
import subprocess
import sys
from pathlib import Path

vms = sys.argv[1] if len(sys.argv) > 1 else "target/release/vms"
ds = Path(sys.argv[2] if len(sys.argv) > 2 else "data/real-targets")
manifest = json.loads((ds / "manifest.json").read_text())
print("| clip | old: frame-0 drop (mm) | old: starts in the air | new: offset (mm) | new: drift (mm) "
      "| new: stance | new: lowest above floor p10 / p50 / p90 (mm) | new: frame-0 drop (mm) "
      "| new: starts > 1 cm up |")
print("|---|---:|---:|---:|---:|---:|---|---:|---:|")
for c in sorted(manifest["clips"], key=lambda c: c["name"]):
    out = subprocess.run([vms, "motion", "inspect", str(ds / c["file"]), "--json"],
                         capture_output=True, text=True, check=True).stdout
    d = json.loads(out)
    z, f = d["lowest_z"], d["floor"]
    low = min(z)
    old = [x - low if x - low > 0.05 else 0.0 for x in z]
    air = 100 * sum(1 for x in old if x > 0.01) / len(z)
    name = c["name"].replace("0-motions_raw_tairantestbed_smpl_video_", "")[:40]
    print(f"| {name} | {1000 * old[0]:.0f} | {air:.0f} % | {1000 * f['offset_m']:+.1f} "
          f"| {1000 * f['drift_m']:.1f} | {100 * f['stance_fraction']:.0f} % "
          f"| {1000 * f['lowest_p10_m']:+.1f} / {1000 * f['lowest_p50_m']:+.1f} / "
          f"{1000 * f['lowest_p90_m']:+.1f} | {1000 * f['frame0_drop_m']:.0f} "
          f"| {100 * f['airborne_start_fraction']:.1f} % |")
