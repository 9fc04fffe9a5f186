"""sim2sim: an exported VMS policy (`vms export --onnx`) tracking clips in MuJoCo, the gate
before a robot. Everything comes from the ONNX file's metadata (`vms.obs_spec`: the observation
field by field, the reference's derivation, keybody offsets, the action and PD law, armature,
start and termination) and from the clips; the observation is rebuilt here from that spec alone,
independently of the Rust code, so a layout drift shows as a different action.

    pip install -r bench/sim2sim-requirements.txt
    vms motion inspect builtin:squat --json > squat.json     # or any clip, dataset clip file
    python3 bench/sim2sim_mujoco.py MODEL.onnx --motions squat.json [--json OUT] [--trace OUT]

`vms sim2sim CHECKPOINT --motions …` runs this script and `vms eval` side by side.

Prints (or writes with --json) a report with the keys of `vms eval --json` (success_rate,
e_mpkpe_mm, …, scored_frames, terminations, clips[…]) plus `engine`; --trace writes, per clip,
the observation rows and actions of the first --trace-steps control steps, and the root
position and joints after every step. Exit status 3: a
Python package is missing; 2: bad input (a spec version this script does not know, a clip
without the 23 joints).
"""
import argparse
import collections
import copy
import json
import os
import sys

try:
    import mujoco
    import numpy as np
    import onnxruntime as ort
except ImportError as e:  # the caller decides whether that is a skip or a failure
    print(f"sim2sim_mujoco.py: {e} (pip install -r bench/sim2sim-requirements.txt)", file=sys.stderr)
    sys.exit(3)

SPEC_VERSION = 2
HERE = os.path.dirname(os.path.abspath(__file__))


def fail(msg):
    print(f"sim2sim_mujoco.py: {msg}", file=sys.stderr)
    sys.exit(2)


def quat_mat(xyzw):
    x, y, z, w = xyzw
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def rot6d(r):
    """The spec's 6-D rotation: the first two columns of R, column by column."""
    return np.concatenate([r[:, 0], r[:, 1]])


def rotvec(r):
    """Rotation vector (axis · angle) of a rotation matrix."""
    q, v = np.zeros(4), np.zeros(3)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(r).flatten())
    mujoco.mju_quat2Vel(v, q, 1.0)
    return v


def diff_pairs(n):
    """The (a, b) of the spec's central differences, one-sided at the ends."""
    out = []
    for t in range(n):
        if t == 0:
            out.append((0, min(1, n - 1)))
        elif t + 1 == n:
            out.append((t - 1, t))
        else:
            out.append((t - 1, t + 1))
    return out


class Robot:
    """The G1 of the exported URDF in MuJoCo: a free root, the floor, the spec's armature."""

    def __init__(self, urdf, spec):
        ms = mujoco.MjSpec.from_file(urdf)
        root = ms.worldbody.first_body()
        if root.name != spec["conventions"]["root"]:
            fail(f"{urdf}: the first body is {root.name}, the policy's root is {spec['conventions']['root']}")
        root.add_freejoint()
        for g in ms.geoms:
            g.contype, g.conaffinity = 0, 1
        ms.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1], contype=1, conaffinity=0)
        act = spec["action"]
        ms.option.timestep = 1.0 / act["physics_hz"]
        self.m = ms.compile()
        m = self.m
        names = spec["joint_names"]
        jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
        if min(jid) < 0:
            fail(f"{urdf}: joints {[n for n, j in zip(names, jid) if j < 0]} missing")
        self.qadr = np.array([m.jnt_qposadr[j] for j in jid])
        self.dadr = np.array([m.jnt_dofadr[j] for j in jid])
        m.dof_armature[self.dadr] = act["armature"]
        self.kb_body = []
        for k in spec["keybodies"]:
            b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, k["body"])
            if b < 0:
                fail(f"{urdf}: keybody {k['name']}'s body {k['body']} missing")
            self.kb_body.append((b, np.array(k["offset_pos"]), quat_mat(k["offset_quat_xyzw"])))
        self.geoms = [i for i in range(m.ngeom) if m.geom_type[i] != mujoco.mjtGeom.mjGEOM_PLANE]

    def set_pose(self, d, pos, xyzw, q):
        d.qpos[:3] = pos
        d.qpos[3:7] = [xyzw[3], xyzw[0], xyzw[1], xyzw[2]]  # MuJoCo: w x y z
        d.qpos[self.qadr] = q
        mujoco.mj_kinematics(self.m, d)

    def keybodies(self, d):
        """World positions and rotations of the keybodies (after mj_kinematics)."""
        pos, rot = [], []
        for b, off_p, off_r in self.kb_body:
            rb = d.xmat[b].reshape(3, 3)
            pos.append(d.xpos[b] + rb @ off_p)
            rot.append(rb @ off_r)
        return np.array(pos), np.array(rot)

    def lowest(self, d):
        """Lowest world z of the collision geometry (spheres, capsules, boxes)."""
        z = np.inf
        for i in self.geoms:
            c, r, s, t = d.geom_xpos[i], d.geom_xmat[i].reshape(3, 3), self.m.geom_size[i], self.m.geom_type[i]
            if t == mujoco.mjtGeom.mjGEOM_SPHERE:
                zi = c[2] - s[0]
            elif t == mujoco.mjtGeom.mjGEOM_CAPSULE:
                zi = c[2] - abs(r[2, 2]) * s[1] - s[0]
            elif t == mujoco.mjtGeom.mjGEOM_BOX:
                zi = c[2] - np.abs(r[2]) @ s
            else:
                zi = c[2]
            z = min(z, zi)
        return z


class Reference:
    """A clip's series as the spec derives them."""

    def __init__(self, clip, robot, fps):
        self.name = clip["name"]
        self.pos = np.array(clip["root_pos"], dtype=float)
        quat = np.array(clip["root_quat_xyzw"], dtype=float)
        self.q = np.array(clip["q"], dtype=float)
        n = len(self.q)
        if self.q.ndim != 2 or self.q.shape[1] != len(robot.qadr) or len(self.pos) != n or len(quat) != n:
            fail(f"clip {self.name}: expected T × 3 root_pos, T × 4 root_quat_xyzw and T × {len(robot.qadr)} q")
        if abs(clip.get("fps", fps) - fps) > 1e-9:
            fail(f"clip {self.name}: {clip.get('fps')} fps, the policy runs at {fps}")
        # The spec's grounding: every frame's root lowered by the floor under it, f(t); the
        # clip's floor series come with it (`vms motion inspect --json` writes them).
        if "floor_z" not in clip or "flight" not in clip:
            fail(f"clip {self.name}: no floor_z/flight series (write the clip with `vms motion inspect --json`)")
        floor, self.flight = np.array(clip["floor_z"], dtype=float), np.array(clip["flight"], dtype=bool)
        if floor.shape != (n,) or self.flight.shape != (n,) or not np.all(np.isfinite(floor)):
            fail(f"clip {self.name}: floor_z and flight must hold one finite value per frame ({n})")
        self.pos[:, 2] -= floor
        self.n = n
        dt = 1.0 / fps
        self.rot = np.array([quat_mat(x) for x in quat])
        pairs = diff_pairs(n)
        h = np.array([max(b - a, 1) * dt for a, b in pairs])
        self.q_vel = np.array([self.q[b] - self.q[a] for a, b in pairs]) / h[:, None]
        self.vel = np.array([self.pos[b] - self.pos[a] for a, b in pairs]) / h[:, None]
        self.ang_vel = np.array([rotvec(self.rot[b] @ self.rot[a].T) for a, b in pairs]) / h[:, None]
        d = mujoco.MjData(robot.m)
        self.kb_pos, self.kb_rot, self.lowest = [], [], []
        for t in range(n):
            robot.set_pose(d, self.pos[t], quat[t], self.q[t])
            p, r = robot.keybodies(d)
            self.kb_pos.append(p)
            self.kb_rot.append(r)
            self.lowest.append(robot.lowest(d))
        self.quat = quat

    def at(self, t):
        return min(t, self.n - 1)

    def lifted(self, dz):
        """This reference raised by dz (the spec's reference shift Δz)."""
        r = copy.copy(self)
        r.pos = self.pos + [0.0, 0.0, dz]
        r.kb_pos = [p + [0.0, 0.0, dz] for p in self.kb_pos]
        r.lowest = [z + dz for z in self.lowest]
        return r


def state_of(robot, d):
    """The robot's world-frame state after mj_kinematics."""
    w, x, y, z = d.qpos[3:7]
    r = quat_mat([x, y, z, w])
    kp, kr = robot.keybodies(d)
    return {
        "p": d.qpos[:3].copy(), "R": r, "v": d.qvel[:3].copy(), "w": r @ d.qvel[3:6],
        "q": d.qpos[robot.qadr].copy(), "qd": d.qvel[robot.dadr].copy(), "kp": kp, "kr": kr,
    }


def local_keybodies(p, r, kp, kr):
    pos = np.concatenate([r.T @ (x - p) for x in kp])
    rot = np.concatenate([rot6d(r.T @ x) for x in kr])
    return pos, rot


def quantity(name, step, ref, time):
    """One field's values: `step` is the control step the field's time points at."""
    s, f = step["state"], step["frame"]
    r = s["R"]
    if name == "joint_pos":
        return s["q"]
    if name == "joint_vel":
        return s["qd"]
    if name == "root_lin_vel_local":
        return r.T @ s["v"]
    if name == "root_ang_vel_local":
        return r.T @ s["w"]
    if name == "keybody_pos_local":
        return local_keybodies(s["p"], r, s["kp"], s["kr"])[0]
    if name == "keybody_rot6d_local":
        return local_keybodies(s["p"], r, s["kp"], s["kr"])[1]
    t = ref.at(f)
    if name == "root_pos_error_local":
        return r.T @ (ref.pos[t] - s["p"])
    if name == "root_rot_error6d":
        return rot6d(r.T @ ref.rot[t])
    if name == "last_action":
        return step["last_action"]
    g = ref.at(f + time)
    if name == "ref_joint_pos":
        return ref.q[g]
    if name == "ref_joint_vel":
        return ref.q_vel[g]
    if name == "ref_keybody_pos_local":
        return local_keybodies(ref.pos[g], ref.rot[g], ref.kb_pos[g], ref.kb_rot[g])[0]
    if name == "ref_keybody_rot6d_local":
        return local_keybodies(ref.pos[g], ref.rot[g], ref.kb_pos[g], ref.kb_rot[g])[1]
    fail(f"the spec names quantity {name!r}, unknown to this script (spec version {SPEC_VERSION})")


def observation(spec, steps, ref):
    row = np.zeros(spec["dim"], dtype=np.float32)
    for fld in spec["fields"]:
        time = fld["time"]
        if fld["block"] == "history":
            step, time = steps[max(len(steps) - 1 + time, 0)], 0
        else:
            step = steps[-1]
        v = quantity(fld["quantity"], step, ref, time)
        row[fld["offset"]:fld["offset"] + fld["dim"]] = v
    return row


def start(robot, ref, d):
    """The spec's start: the grounded reference's frame 0 (pose, twist, joint velocities),
    moved vertically so that its lowest point is on the floor (a foot in stance) or at the
    frame's height above it (flight). Returns the reference raised by the start's shift Δz."""
    robot.set_pose(d, ref.pos[0], ref.quat[0], ref.q[0])
    low = ref.lowest[0]
    clearance = max(low, 0.0) if ref.flight[0] and np.isfinite(low) else 0.0
    d.qpos[2] += clearance - robot.lowest(d)
    d.qvel[:3] = ref.vel[0]
    d.qvel[3:6] = ref.rot[0].T @ ref.ang_vel[0]  # MuJoCo: the free joint's ω in the body frame
    d.qvel[robot.dadr] = ref.q_vel[0]
    mujoco.mj_kinematics(robot.m, d)
    return ref.lifted(d.qpos[2] - ref.pos[0][2])


def load_spec(path):
    """The ONNX session and its observation spec (fails on a spec this script does not know)."""
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    sess = ort.InferenceSession(path, opts, providers=["CPUExecutionProvider"])
    meta = sess.get_modelmeta().custom_metadata_map
    if "vms.obs_spec" not in meta:
        fail(f"{path}: no vms.obs_spec in its metadata (exported by an older vms?)")
    spec = json.loads(meta["vms.obs_spec"])
    if spec.get("version") != SPEC_VERSION:
        fail(f"{path}: observation spec version {spec.get('version')}, this script reads {SPEC_VERSION}")
    return sess, meta, spec


def load_clip(path, robot, spec):
    try:
        clip = json.load(open(path))
    except (OSError, ValueError) as e:
        fail(f"{path}: {e}")
    return Reference(clip, robot, spec["reference"]["fps"])


def rollout(robot, spec, sess, ref, trace_steps, max_steps):
    m, act, term = robot.m, spec["action"], spec["termination"]
    d = mujoco.MjData(m)
    ref = start(robot, ref, d)
    names = [k["name"] for k in spec["keybodies"]]
    if any(e not in names for e in term.get("end_effectors", [])):
        fail(f"termination.end_effectors {term.get('end_effectors')}: not all among the keybodies {names}")
    ee = np.array([names.index(e) for e in term.get("end_effectors", [])], dtype=int)
    kp, kd = np.array(act["kp"]), np.array(act["kd"])
    effort, scale = np.array(act["effort_limit"]), np.array(act["action_scale"], dtype=float)
    default = np.array(act["default_pos"])
    hist = spec["history"]["steps"]
    steps = collections.deque([{"state": state_of(robot, d), "frame": 0, "last_action": np.zeros(len(kp))}],
                              maxlen=hist + 1)
    input_name = sess.get_inputs()[0].name
    sums = np.zeros(4)
    frames, success, causes = 0, False, {}
    # The first steps' observations and actions; every step's root position and joints.
    trace = {"obs": [], "actions": [], "root_pos": [], "q": []}
    t = 0
    while True:
        obs = observation(spec, list(steps), ref)
        a = sess.run(None, {input_name: obs[None, :]})[0][0].astype(np.float64)
        if len(trace["obs"]) < trace_steps:
            trace["obs"].append(obs.tolist())
            trace["actions"].append(a.tolist())
        base = default if act["base"] == "default_pos" else ref.q[ref.at(t + 1)]
        target = base + scale * a
        for _ in range(act["decimation"]):
            q, qd = d.qpos[robot.qadr], d.qvel[robot.dadr]
            d.qfrc_applied[robot.dadr] = np.clip(kp * (target - q) - kd * qd, -effort, effort)
            mujoco.mj_step(m, d)
        mujoco.mj_kinematics(m, d)
        t += 1
        s = state_of(robot, d)
        steps.append({"state": s, "frame": t, "last_action": a})
        trace["root_pos"].append(s["p"].tolist())
        trace["q"].append(s["q"].tolist())
        f = ref.at(t)
        rp, _ = local_keybodies(s["p"], s["R"], s["kp"], s["kr"])
        fp, _ = local_keybodies(ref.pos[f], ref.rot[f], ref.kb_pos[f], ref.kb_rot[f])
        k = len(robot.kb_body)
        e = np.array([
            1000 * np.linalg.norm((rp - fp).reshape(k, 3), axis=1).mean(),
            np.abs(s["q"] - ref.q[f]).mean(),
            1000 * np.linalg.norm(s["p"] - ref.pos[f]),
            np.linalg.norm(s["v"] - ref.vel[f]),
        ])
        if np.all(np.isfinite(e)):
            frames += 1
            sums += e
        causes = {
            "root_height": bool(abs(s["p"][2] - ref.pos[f][2]) > term["root_height_dev"]),
            "tilt": bool(abs(s["R"][2, 2] - ref.rot[f][2, 2]) > term["tilt_dev"]),
            "keybody": bool(term["keybody"] == "world" and np.any(
                np.linalg.norm(s["kp"] - ref.kb_pos[f], axis=1) > term["keybody_dev"])),
            "end_effector": bool(term["keybody"] == "end_effector_height" and np.any(
                np.abs(s["kp"][ee, 2] - ref.kb_pos[f][ee, 2]) > term["end_effector_height_dev"])),
            "non_finite": bool(not np.all(np.isfinite(s["p"]))),
        }
        if any(causes.values()):
            break
        if t + 1 >= ref.n or (max_steps and t >= max_steps):
            success = t + 1 >= ref.n
            break
    return {"frames": frames, "success": success, "sums": sums, "causes": causes}, trace


def metrics(rollouts):
    frames = sum(r["frames"] for r in rollouts)
    total = sum((r["sums"] for r in rollouts), np.zeros(4))
    mean = total / frames if frames else np.zeros(4)
    term = {"failed": 0, "root_height": 0, "tilt": 0, "keybody": 0, "end_effector": 0, "non_finite": 0}
    for r in rollouts:
        if not r["success"]:
            term["failed"] += 1
            for k, v in r["causes"].items():
                term[k] += int(v)
    return {
        "success_rate": sum(r["success"] for r in rollouts) / max(len(rollouts), 1),
        "e_mpkpe_mm": mean[0], "e_mpjpe_rad": mean[1], "e_pos_mm": mean[2], "e_vel_mps": mean[3],
        "rollouts": len(rollouts), "scored_frames": frames, "terminations": term,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("onnx")
    ap.add_argument("--motions", nargs="+", required=True, help="clip JSON files (vms motion inspect --json)")
    ap.add_argument("--urdf", default=os.path.join(os.path.dirname(HERE), "robot", "g1_23dof.urdf"))
    ap.add_argument("--json", help="write the report here (default: print it)")
    ap.add_argument("--trace", help="write the first control steps' observations and actions (and every "
                    "step's root position and joints) here")
    ap.add_argument("--trace-steps", type=int, default=4)
    ap.add_argument("--max-steps", type=int, default=0, help="stop each rollout after N steps (0: the clip)")
    args = ap.parse_args()

    sess, meta, spec = load_spec(args.onnx)
    robot = Robot(args.urdf, spec)
    fps = spec["reference"]["fps"]
    clips, traces, all_rollouts = [], [], []
    for path in args.motions:
        ref = load_clip(path, robot, spec)
        r, trace = rollout(robot, spec, sess, ref, args.trace_steps, args.max_steps)
        all_rollouts.append(r)
        clips.append({"name": ref.name, "frames": ref.n, "duration_s": (ref.n - 1) / fps, **metrics([r])})
        traces.append({"name": ref.name, **trace})
    report = {"engine": f"mujoco {mujoco.__version__}", "checkpoint": args.onnx,
              "policy_kind": meta.get("vms.policy_kind"), "rollouts_per_clip": 1, "randomize": False,
              **metrics(all_rollouts), "clips": clips}
    text = json.dumps(report, indent=1)
    if args.json:
        open(args.json, "w").write(text)
    else:
        print(text)
    if args.trace:
        json.dump(traces, open(args.trace, "w"))


if __name__ == "__main__":
    main()
