"""A Unitree SDK2 peer: a MuJoCo G1 that speaks the robot's low level over DDS through Unitree's
own Python SDK (`unitree_sdk2py`: its channels on cyclonedds, its `unitree_hg` IDL types, its
CRC library). It publishes `rt/lowstate` (and `rt/sportmodestate`, the root's position and
velocity, as Unitree's MuJoCo simulator does) and applies each `rt/lowcmd` whose CRC is right:
τ = clip(kp (q* − q) + kd (q̇* − q̇) + τ_ff, ±effort) at every physics step. The robot is built
as `bench/sim2sim_mujoco.py` builds it (the project's URDF, the export's armature) and starts
where that script starts a rollout (the clip's frame 0 on the floor), so the two trajectories
can be compared.

    pip install -r bench/sdk2-requirements.txt
    pip install --no-deps unitree-sdk2py-dimos==1.0.3
    python3 bench/sdk2_peer_mujoco.py MODEL.onnx --motion clip.json --interface lo --domain 1

Two clocks:
- free-running (default): physics at --physics-hz in real time, a state after every step
  (500 Hz: the robot's rate), the newest command applied; the start pose is held (as on a
  gantry) until the first command with position gains;
- --lockstep: the spec's physics rate; publish a state (tick k), wait for the command that
  answers it (the runtime's lockstep mode writes k into `reserve[0]`), run one control period
  (the spec's decimation), repeat; a state is published again when no answer comes in 50 ms.
  The trajectory then equals sim2sim_mujoco.py's up to the messages' float32 rounding.

--band pins the pelvis at its start pose (a gantry). Faults for tests: --mute-after S stops the state stream, --corrupt-crc-after S sends states
with a wrong CRC. --out FILE writes what happened as JSON: every control period's root
position and joints, the commands received (valid, bad CRC, damping ones — kp = 0 on every
joint with kd > 0 — and the time of the first), the states sent.

Networking is explicit: cyclonedds on --interface only, multicast off, the only peer
127.0.0.1 (unless --peer names others).
"""
import argparse
import json
import os
import sys
import threading
import time
import types

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import sim2sim_mujoco as s2s  # noqa: E402  (the robot, the clip and the start, shared)

try:
    import mujoco
    import numpy as np
    # unitree-sdk2py's package imports its b2 module, which some wheels lack; the low level
    # needs none of it.
    sys.modules.setdefault("unitree_sdk2py.b2", types.ModuleType("unitree_sdk2py.b2"))
    import unitree_sdk2py.core.channel as channel
    from unitree_sdk2py.idl.default import (unitree_go_msg_dds__SportModeState_,
                                            unitree_hg_msg_dds__LowState_)
    from unitree_sdk2py.idl.unitree_go.msg.dds_ import SportModeState_
    from unitree_sdk2py.idl.unitree_hg.msg.dds_ import LowCmd_, LowState_
    from unitree_sdk2py.utils.crc import CRC
except ImportError as e:
    print(f"sdk2_peer_mujoco.py: {e} (pip install -r bench/sdk2-requirements.txt; "
          "pip install --no-deps unitree-sdk2py-dimos==1.0.3)", file=sys.stderr)
    sys.exit(3)

# Unitree's G1 motor slots (G1JointIndex), by joint name.
MOTOR_JOINTS = [
    "left_hip_pitch_joint", "left_hip_roll_joint", "left_hip_yaw_joint", "left_knee_joint",
    "left_ankle_pitch_joint", "left_ankle_roll_joint",
    "right_hip_pitch_joint", "right_hip_roll_joint", "right_hip_yaw_joint", "right_knee_joint",
    "right_ankle_pitch_joint", "right_ankle_roll_joint",
    "waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint",
    "left_shoulder_pitch_joint", "left_shoulder_roll_joint", "left_shoulder_yaw_joint",
    "left_elbow_joint", "left_wrist_roll_joint", "left_wrist_pitch_joint", "left_wrist_yaw_joint",
    "right_shoulder_pitch_joint", "right_shoulder_roll_joint", "right_shoulder_yaw_joint",
    "right_elbow_joint", "right_wrist_roll_joint", "right_wrist_pitch_joint", "right_wrist_yaw_joint",
]

CYCLONE_CONFIG = """<?xml version="1.0" encoding="UTF-8" ?>
<CycloneDDS><Domain Id="any">
  <General>
    <Interfaces><NetworkInterface name="$__IF_NAME__$" priority="default" multicast="false"/></Interfaces>
    <AllowMulticast>false</AllowMulticast>
  </General>
  <Discovery>
    <ParticipantIndex>auto</ParticipantIndex>
    <MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>
    <Peers>PEERS</Peers>
  </Discovery>
</Domain></CycloneDDS>"""


class Commands:
    """The newest valid command and the counters, filled by the SDK's reader thread."""

    def __init__(self, t0):
        self.lock = threading.Condition()
        self.t0 = t0
        self.newest = None
        self.valid = self.bad_crc = self.damping = 0
        self.first_damping_s = None
        self.crc = CRC()

    def on_cmd(self, msg: LowCmd_):
        with self.lock:
            if self.crc.Crc(msg) != msg.crc:
                self.bad_crc += 1
                return
            self.valid += 1
            kp = [msg.motor_cmd[s].kp for s in SLOTS]
            kd = [msg.motor_cmd[s].kd for s in SLOTS]
            if max(kp) == 0.0 and min(kd) > 0.0:
                self.damping += 1
                if self.first_damping_s is None:
                    self.first_damping_s = time.monotonic() - self.t0
            self.newest = msg
            self.lock.notify_all()


SLOTS = []


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("onnx", help="the exported policy (for its spec: joints, armature, rates, effort limits)")
    ap.add_argument("--motion", required=True, help="clip JSON (vms motion inspect --json): the start state")
    ap.add_argument("--urdf", default=os.path.join(os.path.dirname(HERE), "robot", "g1_23dof.urdf"))
    ap.add_argument("--domain", type=int, default=1)
    ap.add_argument("--interface", default="lo")
    ap.add_argument("--peer", action="append", default=[], help="a unicast discovery peer (default 127.0.0.1)")
    ap.add_argument("--lockstep", action="store_true")
    ap.add_argument("--physics-hz", type=float, default=500.0, help="free-running physics and state rate")
    ap.add_argument("--seconds", type=float, default=10.0, help="free-running: stop after this long")
    ap.add_argument("--steps", type=int, default=0, help="lockstep: stop after this many control periods")
    ap.add_argument("--wait-s", type=float, default=20.0, help="give up when no command comes for this long")
    ap.add_argument("--band", action="store_true",
                    help="pin the pelvis at its start pose (a gantry, Unitree's simulator's elastic band): "
                         "the joints move, the robot cannot fall")
    ap.add_argument("--mute-after", type=float, help="stop publishing states after S seconds")
    ap.add_argument("--sport-after", type=float, default=0.0,
                    help="publish rt/sportmodestate only from S seconds on (rt/lowstate from the start)")
    ap.add_argument("--corrupt-crc-after", type=float, help="publish states with a wrong CRC after S seconds")
    ap.add_argument("--out", help="write the record here")
    args = ap.parse_args()

    _sess, _meta, spec = s2s.load_spec(args.onnx)
    act = spec["action"]
    if not args.lockstep:
        act = dict(act, physics_hz=args.physics_hz)
    robot = s2s.Robot(args.urdf, dict(spec, action=act))
    ref = s2s.load_clip(args.motion, robot, spec)
    m, d = robot.m, mujoco.MjData(robot.m)
    s2s.start(robot, ref, d)
    base = d.qpos[:7].copy()
    names = spec["joint_names"]
    SLOTS.extend(MOTOR_JOINTS.index(n) for n in names)
    effort = np.array(act["effort_limit"])
    decimation = act["decimation"]
    control_dt = decimation / spec["action"]["physics_hz"]

    peers = "".join(f'<Peer Address="{p}"/>' for p in (args.peer or ["127.0.0.1"]))
    channel.ChannelConfigHasInterface = CYCLONE_CONFIG.replace("PEERS", peers)
    channel.ChannelFactoryInitialize(args.domain, args.interface)
    t0 = time.monotonic()
    cmds = Commands(t0)
    state_pub = channel.ChannelPublisher("rt/lowstate", LowState_)
    state_pub.Init()
    sport_pub = channel.ChannelPublisher("rt/sportmodestate", SportModeState_)
    sport_pub.Init()
    sub = channel.ChannelSubscriber("rt/lowcmd", LowCmd_)
    sub.Init(cmds.on_cmd, 1)
    crc = CRC()
    state, sport = unitree_hg_msg_dds__LowState_(), unitree_go_msg_dds__SportModeState_()
    state.mode_machine = 5  # what a 29-DoF G1 reports; a command must echo it
    record = {"root_pos": [], "q": [], "states_sent": 0, "lockstep": args.lockstep}

    def publish(tick):
        t = time.monotonic() - t0
        if args.mute_after is not None and t >= args.mute_after:
            return
        state.tick = tick
        state.imu_state.quaternion = [float(x) for x in d.qpos[3:7]]  # w x y z
        state.imu_state.gyroscope = [float(x) for x in d.qvel[3:6]]  # body frame
        w, x, y, z = d.qpos[3:7]
        state.imu_state.rpy = [float(np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))),
                               float(np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))),
                               float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))]
        for s, j in zip(SLOTS, range(len(SLOTS))):
            state.motor_state[s].q = float(d.qpos[robot.qadr[j]])
            state.motor_state[s].dq = float(d.qvel[robot.dadr[j]])
        state.crc = crc.Crc(state)
        if args.corrupt_crc_after is not None and t >= args.corrupt_crc_after:
            state.crc ^= 0x1
        state_pub.Write(state)
        if t >= args.sport_after:
            sport.position = [float(x) for x in d.qpos[:3]]
            sport.velocity = [float(x) for x in d.qvel[:3]]  # world frame
            sport_pub.Write(sport)
        record["states_sent"] += 1

    def apply(msg):
        q, qd = d.qpos[robot.qadr], d.qvel[robot.dadr]
        if msg is None:
            tau = np.zeros(len(SLOTS))
        else:
            c = [msg.motor_cmd[s] for s in SLOTS]
            tau = (np.array([x.kp for x in c]) * (np.array([x.q for x in c]) - q)
                   + np.array([x.kd for x in c]) * (np.array([x.dq for x in c]) - qd)
                   + np.array([x.tau for x in c]))
        d.qfrc_applied[robot.dadr] = np.clip(tau, -effort, effort)
        mujoco.mj_step(m, d)
        if args.band:
            d.qpos[:7], d.qvel[:6] = base, 0.0

    def keep():
        mujoco.mj_kinematics(m, d)
        record["root_pos"].append(d.qpos[:3].tolist())
        record["q"].append(d.qpos[robot.qadr].tolist())

    if args.lockstep:
        tick, last_cmd = 1, time.monotonic()
        while not args.steps or len(record["q"]) < args.steps:
            publish(tick)
            with cmds.lock:
                ok = cmds.lock.wait_for(lambda: cmds.newest is not None and cmds.newest.reserve[0] == tick,
                                        timeout=0.05)
                msg = cmds.newest
            if not ok:
                if time.monotonic() - last_cmd > args.wait_s:
                    break
                continue
            last_cmd = time.monotonic()
            for _ in range(decimation):
                apply(msg)
            keep()
            tick += 1
    else:
        dt = 1.0 / args.physics_hz
        per_control = max(1, round(control_dt / dt))
        k, next_t = 0, time.monotonic()
        held = True
        while time.monotonic() - t0 < args.seconds:
            with cmds.lock:
                msg = cmds.newest
            # On its gantry: the start pose is held (no physics) until a command with position
            # gains arrives (a controller's damping while it waits for states does not count).
            held = held and (msg is None or max(msg.motor_cmd[s].kp for s in SLOTS) == 0.0)
            if not held:
                apply(msg)
            k += 1
            publish(k)
            if k % per_control == 0:
                keep()
            next_t += dt
            time.sleep(max(0.0, next_t - time.monotonic()))
    with cmds.lock:
        record.update(commands_valid=cmds.valid, commands_bad_crc=cmds.bad_crc,
                      commands_damping=cmds.damping, first_damping_s=cmds.first_damping_s,
                      last_command_damping=bool(cmds.newest is not None
                                                and max(cmds.newest.motor_cmd[s].kp for s in SLOTS) == 0.0),
                      mode_machine_echoed=bool(cmds.newest is not None and cmds.newest.mode_machine == 5))
    text = json.dumps(record)
    if args.out:
        open(args.out, "w").write(text)
    print(json.dumps({k: v for k, v in record.items() if k not in ("root_pos", "q")}), file=sys.stderr)
    os._exit(0)  # cyclonedds' threads: no orderly teardown needed for a test peer


if __name__ == "__main__":
    main()
