"""Checks a VMS physics engine against MuJoCo on a free-flight trajectory (no ground, joint
limits off, torques τ_i = AMP · sin(0.7 i + 0.05 k) at physics step k), and writes the test
fixture `sim/tests/data/mujoco_free_flight.json` that `sim/tests/articulated.rs` replays.

    cargo run --release -p vms-sim --example trajectory -- articulated 2 > traj.json
    python3 bench/mujoco_check.py traj.json [--write sim/tests/data/mujoco_free_flight.json]

Prints the largest differences between the given trajectory and MuJoCo's at each saved step.
"""
import json
import os
import sys
import tomllib

import mujoco
import numpy as np

here = os.path.dirname(os.path.abspath(__file__))
root = os.path.dirname(here)
traj = json.load(open(sys.argv[1]))
write = sys.argv[sys.argv.index("--write") + 1] if "--write" in sys.argv else None
out = []
cfg = tomllib.load(open(os.path.join(root, "robot", "g1_23dof.toml"), "rb"))
spec = mujoco.MjSpec.from_file(os.path.join(root, "robot", "g1_23dof.urdf"))
spec.worldbody.first_body().add_freejoint()
for g in spec.geoms:
    g.contype, g.conaffinity = 0, 0
spec.option.timestep = 0.005
for j in spec.joints:
    j.limited = 0
m = spec.compile()
d = mujoco.MjData(m)
names = [j["name"] for j in cfg["joint"]]
qadr = np.array([m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in names])
dadr = np.array([m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in names])
m.dof_armature[dadr] = [j["armature"] for j in cfg["joint"]]
m.dof_damping[:] = 0
s0 = traj["states"][0]
d.qpos[:3] = s0["pos"]
d.qpos[3:7] = s0["quat"]
d.qpos[qadr] = s0["q"]
rot = np.zeros(9)
mujoco.mju_quat2Mat(rot, np.array(s0["quat"]))
R = rot.reshape(3, 3)
d.qvel[:3] = s0["v"]
d.qvel[3:6] = R.T @ np.array(s0["w"])  # MuJoCo: angular velocity in the body frame
d.qvel[dadr] = s0["qd"]
saved = {s["step"]: s for s in traj["states"]}
amp = traj["amp"]
for step in range(0, 101):
    if step in saved:
        s = saved[step]
        mujoco.mju_quat2Mat(rot, d.qpos[3:7])
        w = rot.reshape(3, 3) @ d.qvel[3:6]
        out.append({"step": step, "pos": d.qpos[:3].tolist(), "quat": d.qpos[3:7].tolist(),
                    "v": d.qvel[:3].tolist(), "w": w.tolist(), "q": d.qpos[qadr].tolist(),
                    "qd": d.qvel[dadr].tolist()})
        print(f"step {step:3}: dq {np.abs(d.qpos[qadr] - s['q']).max():.2e} dqd {np.abs(d.qvel[dadr] - s['qd']).max():.2e} "
              f"dpos {np.linalg.norm(d.qpos[:3] - s['pos']):.2e} dv {np.linalg.norm(d.qvel[:3] - s['v']):.2e} dw {np.linalg.norm(w - s['w']):.2e}")
    tau = amp * np.sin(np.arange(23) * 0.7 + step * 0.05)
    d.qfrc_applied[:] = 0
    d.qfrc_applied[dadr] = tau
    mujoco.mj_step(m, d)
if write:
    with open(write, "w") as f:
        json.dump({"generator": f"bench/mujoco_check.py, MuJoCo {mujoco.__version__}, dt 0.005, Euler",
                   "amp": amp, "states": out}, f, indent=1)
    print(f"wrote {write}")
