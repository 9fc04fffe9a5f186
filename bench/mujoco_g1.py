"""Side-by-side reference for `vms bench sim --standing`: the same G1 (the project's URDF) in
MuJoCo, standing under explicit PD at 200 Hz with the same gains, armature and spawn height.

    pip install mujoco numpy
    python3 bench/mujoco_g1.py [--seconds 20]

Prints the time per physics step of mj_step alone and of the whole loop (PD in numpy), and the
same standing figures as `vms sim hold --stand-gains`. Not part of the test suite.
"""
import argparse
import os
import time
import tomllib

import mujoco
import numpy as np

here = os.path.dirname(os.path.abspath(__file__))
root = os.path.dirname(here)
ap = argparse.ArgumentParser()
ap.add_argument("--seconds", type=float, default=20.0)
ap.add_argument("--stand-kp", type=float, default=300.0)
args = ap.parse_args()

cfg = tomllib.load(open(os.path.join(root, "robot", "g1_23dof.toml"), "rb"))
spec = mujoco.MjSpec.from_file(os.path.join(root, "robot", "g1_23dof.urdf"))
pelvis = spec.worldbody.first_body()
pelvis.add_freejoint()
for g in spec.geoms:
    g.contype, g.conaffinity = 0, 1
spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1], contype=1, conaffinity=0)
spec.option.timestep = 0.005
m = spec.compile()
d = mujoco.MjData(m)

names = [j["name"] for j in cfg["joint"]]
qadr = np.array([m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in names])
dadr = np.array([m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in names])
q0 = np.array([j["default_pos"] for j in cfg["joint"]])
kp = np.array([j["kp"] for j in cfg["joint"]])
kd = np.array([j["kd"] for j in cfg["joint"]])
kp[:15], kd[:15] = args.stand_kp, 5.0
m.dof_armature[dadr] = [j["armature"] for j in cfg["joint"]]
effort = np.array([m.jnt_actfrcrange[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)][1] or 1e9 for n in names])
effort = np.where(effort > 0, effort, 1e9)

d.qpos[qadr] = q0
d.qpos[2] = 1.0
mujoco.mj_forward(m, d)


def lowest_z(i):
    """Lowest world z of geom i (sphere, capsule, box)."""
    c, r, s = d.geom_xpos[i], d.geom_xmat[i].reshape(3, 3), m.geom_size[i]
    t = m.geom_type[i]
    if t == mujoco.mjtGeom.mjGEOM_SPHERE:
        return c[2] - s[0]
    if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return c[2] - abs(r[2, 2]) * s[1] - s[0]
    if t == mujoco.mjtGeom.mjGEOM_BOX:
        return c[2] - np.abs(r[2]) @ s
    return c[2]


lowest = min(lowest_z(i) for i in range(m.ngeom) if m.geom_type[i] != mujoco.mjtGeom.mjGEOM_PLANE)
d.qpos[2] = 1.0 - lowest + 1e-3
mujoco.mj_forward(m, d)
z0 = d.qpos[2]

steps = int(args.seconds / 0.005)
t_step = 0.0
min_z, max_tilt = z0, 0.0
t0 = time.perf_counter()
for k in range(steps):
    q, qd = d.qpos[qadr], d.qvel[dadr]
    d.qfrc_applied[dadr] = np.clip(kp * (q0 - q) - kd * qd, -effort, effort)
    a = time.perf_counter()
    mujoco.mj_step(m, d)
    t_step += time.perf_counter() - a
    w, x, y, z = d.qpos[3:7]
    up_z = 1 - 2 * (x * x + y * y)
    min_z = min(min_z, d.qpos[2])
    max_tilt = max(max_tilt, np.degrees(np.arccos(np.clip(up_z, -1, 1))))
total = time.perf_counter() - t0
print(f"mujoco {mujoco.__version__}: {m.nbody} bodies, {m.ngeom} geoms, {steps} steps")
print(f"  mj_step alone: {1e6 * t_step / steps:.1f} µs per step; whole loop with numpy PD: {1e6 * total / steps:.1f} µs")
print(f"  standing: pelvis {z0:.3f} m → min {min_z:.3f} m, max tilt {max_tilt:.1f}°, contacts now {d.ncon}")
