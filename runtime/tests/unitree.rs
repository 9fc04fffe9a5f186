//! The Unitree SDK2 back end. Its CRC equals Unitree's own library's (test vectors computed with
//! the SDK's `crc_amd64.so` through `unitree_sdk2py.utils.crc`); the 23 joints land on
//! Unitree's G1 motor slots. Then `vms-runtime --backend unitree` against a real SDK2 peer
//! (`bench/sdk2_peer_mujoco.py`: Unitree's Python SDK on cyclonedds, a MuJoCo G1), the two
//! inside a network namespace of their own that has only loopback (so DDS reaches nothing
//! else, whatever it binds): the campaign's teacher and its student, exported, track a clip in
//! lockstep and their trajectories equal `bench/sim2sim_mujoco.py`'s on the same ONNX (the
//! teacher's root state from `rt/sportmodestate`, refused without it); with the peer running
//! free at 500 Hz (the pelvis on a gantry, so that only the safety logic is under test), states
//! with a wrong CRC, a state stream that stops, and Ctrl-C each end in damping commands that the
//! peer receives.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;
use vms_robot::{Robot, G1_DOF};
use vms_runtime::unitree::crc::{low_cmd_crc, low_state_crc};
use vms_runtime::unitree::hg::{LowCmd, LowState};
use vms_runtime::unitree::MotorMap;

#[test]
fn the_crc_is_unitrees() {
    // unitree_hg_msg_dds__LowCmd_() with motor_cmd[0].q = 0.5, motor_cmd[3].kp = 40.
    let mut c = LowCmd::default();
    c.motor_cmd[0].q = 0.5;
    c.motor_cmd[3].kp = 40.0;
    assert_eq!(low_cmd_crc(&c), 0x900e_6521);
    // The crc field itself is not covered.
    c.crc = 0xdead_beef;
    assert_eq!(low_cmd_crc(&c), 0x900e_6521);
    c.motor_cmd[34].kd = 1.0;
    assert_ne!(low_cmd_crc(&c), 0x900e_6521);
    // unitree_hg_msg_dds__LowState_() with tick = 7.
    let mut s = LowState {
        tick: 7,
        ..LowState::default()
    };
    assert_eq!(low_state_crc(&s), 0x1f6e_8f79);
    s.imu_state.temperature = 1;
    assert_ne!(low_state_crc(&s), 0x1f6e_8f79);
}

#[test]
fn the_joints_land_on_unitrees_motor_slots() {
    let map = MotorMap::g1(Robot::g1()).unwrap();
    // Legs and waist 0–14, shoulders and elbows 15–18 and 22–25; the wrists are held.
    let expected: Vec<usize> = (0..19).chain(22..26).collect();
    assert_eq!(map.slot.to_vec(), expected);
    assert_eq!(map.held, vec![19, 20, 21, 26, 27, 28]);
    assert_eq!(map.slot.len(), G1_DOF);
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Why the peer cannot run here, if it cannot: a missing Python package or no way to make a
/// network namespace.
fn peer_missing() -> Option<String> {
    let probe = "import sys, types; sys.modules['unitree_sdk2py.b2'] = types.ModuleType('b2'); \
                 import mujoco, onnxruntime, cyclonedds, unitree_sdk2py.core.channel, \
                 unitree_sdk2py.utils.crc";
    match Command::new("python3").args(["-c", probe]).output() {
        Ok(o) if o.status.success() => {}
        Ok(o) => return Some(String::from_utf8_lossy(&o.stderr).trim().to_string()),
        Err(e) => return Some(format!("python3: {e}")),
    }
    match Command::new("unshare")
        .args(["--net", "ip", "link", "set", "lo", "up"])
        .output()
    {
        Ok(o) if o.status.success() => None,
        Ok(o) => Some(format!(
            "unshare --net: {}",
            String::from_utf8_lossy(&o.stderr).trim()
        )),
        Err(e) => Some(format!("unshare: {e}")),
    }
}

/// `models/NAME` exported to ONNX in `dir`.
fn export(dir: &Path, name: &str) -> PathBuf {
    let loaded = vms_actor::loaded::load_policy(&root().join("models").join(name))
        .unwrap_or_else(|e| panic!("models/{name}: {e}"));
    let onnx = dir.join(format!("{name}.onnx"));
    std::fs::write(
        &onnx,
        vms_actor::export::onnx(&loaded, Robot::g1()).unwrap(),
    )
    .unwrap();
    onnx
}

/// The clip's series (`vms motion inspect --json`).
fn clip_json(dir: &Path) -> PathBuf {
    let robot = Robot::g1();
    let spec = vms_motion::builtin::find("squat").unwrap();
    let clip = vms_motion::builtin::generate(spec, robot).unwrap();
    let json = dir.join("squat.json");
    std::fs::write(
        &json,
        vms_motion::ground::clip_json(&clip, robot).to_string(),
    )
    .unwrap();
    json
}

struct Run {
    peer: Value,
    log: Vec<Value>,
    stderr: String,
    runtime_rc: i32,
}

/// The peer and the runtime in a fresh network namespace (loopback only), on domain 1;
/// `interrupt_s`: SIGINT to the runtime that long after its first tick past waiting.
fn run(
    dir: &Path,
    name: &str,
    onnx: &Path,
    clip: &Path,
    peer_args: &str,
    runtime_args: &str,
    interrupt_s: Option<f64>,
) -> Run {
    let d = dir.join(name);
    std::fs::create_dir_all(&d).unwrap();
    // The interrupt counts from the runtime's first tick past waiting, not from its start: a
    // peer that starts slowly (MuJoCo's import on a loaded machine) must not turn the test
    // into one of Ctrl-C while waiting.
    let interrupt = interrupt_s.map_or(String::new(), |s| {
        format!(
            r#"until grep -Eq '"phase": ?"(ramp|track)"' {d}/log.jsonl 2>/dev/null || ! kill -0 $R 2>/dev/null; do sleep 0.05; done
sleep {s}; kill -INT $R"#,
            d = d.display()
        )
    });
    let script = format!(
        r#"set -u
ip link set lo up
python3 {peer} {onnx} --motion {clip} --domain 1 --interface lo --out {d}/peer.json {peer_args} 2> {d}/peer.err &
P=$!
{runtime} --onnx {onnx} --motion builtin:squat --backend unitree --domain 1 --network 127.0.0.1 \
  --log {d}/log.jsonl {runtime_args} 2> {d}/runtime.err &
R=$!
{interrupt}
wait $R; echo $? > {d}/runtime.rc
wait $P; echo $? > {d}/peer.rc
"#,
        peer = root().join("bench/sdk2_peer_mujoco.py").display(),
        onnx = onnx.display(),
        clip = clip.display(),
        d = d.display(),
        runtime = env!("CARGO_BIN_EXE_vms-runtime"),
    );
    let status = Command::new("timeout")
        .args(["120", "unshare", "--net", "bash", "-c", &script])
        .env("VMS_LOG", "info,rustdds=error")
        .status()
        .unwrap();
    let read = |f: &str| std::fs::read_to_string(d.join(f)).unwrap_or_default();
    assert!(
        status.success(),
        "{name}: the namespace's script failed ({status})"
    );
    assert_eq!(
        read("peer.rc").trim(),
        "0",
        "{name}: the peer failed: {}",
        read("peer.err")
    );
    let peer: Value = serde_json::from_str(&read("peer.json"))
        .unwrap_or_else(|e| panic!("{name}: peer record: {e}; {}", read("peer.err")));
    let log = read("log.jsonl")
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    Run {
        peer,
        log,
        stderr: read("runtime.err"),
        runtime_rc: read("runtime.rc").trim().parse().unwrap_or(-1),
    }
}

fn phases(log: &[Value]) -> Vec<(String, Option<String>)> {
    log.iter()
        .map(|l| {
            (
                l["phase"].as_str().unwrap().to_string(),
                l["reason"].as_str().map(str::to_string),
            )
        })
        .collect()
}

/// Tracked (or ramped) before the fault, then damped for `reason` until the end, and the last
/// command the peer saw was damping.
fn damped_after_tracking(r: &Run, name: &str, before: &str, reason: &str) {
    let p = phases(&r.log);
    let first_damping = p
        .iter()
        .position(|(ph, _)| ph == "damping")
        .unwrap_or_else(|| panic!("{name}: never damped: {p:?}"));
    assert!(
        p[..first_damping].iter().any(|(ph, _)| ph == before),
        "{name}: no {before} tick before damping: {p:?}"
    );
    assert_eq!(
        p[first_damping].1.as_deref(),
        Some(reason),
        "{name}: damped for another reason: {p:?}"
    );
    assert!(
        p[first_damping..].iter().all(|(ph, _)| ph == "damping"),
        "{name}: damping did not latch: {p:?}"
    );
    assert_eq!(r.runtime_rc, 0, "{name}: runtime: {}", r.stderr);
    assert_eq!(
        r.peer["last_command_damping"], true,
        "{name}: the peer's last command: {}",
        r.peer
    );
    assert_eq!(r.peer["commands_bad_crc"], 0, "{name}: {}", r.peer);
}

/// `vms-runtime` in lockstep with the peer: its first actions and the trajectory equal
/// `sim2sim_mujoco.py`'s on the same ONNX file and clip.
fn lockstep_equals_sim2sim(dir: &Path, name: &str, onnx: &Path, clip: &Path, extra: &str) {
    let r = run(
        dir,
        name,
        onnx,
        clip,
        "--lockstep --wait-s 3",
        &format!("--lockstep-ms 3000 --ramp-s 0 --seconds 1.4 {extra}"),
        None,
    );
    assert_eq!(r.runtime_rc, 0, "{name} runtime: {}", r.stderr);
    assert_eq!(r.peer["commands_bad_crc"], 0, "{name}: {}", r.peer);
    assert_eq!(r.peer["mode_machine_echoed"], true, "{name}: {}", r.peer);
    let trace = dir.join(format!("{name}-s2s-trace.json"));
    let s2s = Command::new("python3")
        .arg(root().join("bench/sim2sim_mujoco.py"))
        .arg(onnx)
        .arg("--motions")
        .arg(clip)
        .arg("--json")
        .arg(dir.join(format!("{name}-s2s.json")))
        .arg("--trace")
        .arg(&trace)
        .args(["--max-steps", "60"])
        .output()
        .unwrap();
    assert!(
        s2s.status.success(),
        "{name} sim2sim: {}",
        String::from_utf8_lossy(&s2s.stderr)
    );
    let t: Value = serde_json::from_str(&std::fs::read_to_string(&trace).unwrap()).unwrap();
    let t = &t[0];
    let series = |v: &Value| -> Vec<Vec<f64>> { serde_json::from_value(v.clone()).unwrap() };
    let (pq, sq) = (series(&r.peer["q"]), series(&t["q"]));
    let (pp, sp) = (series(&r.peer["root_pos"]), series(&t["root_pos"]));
    // Up to MuJoCo's termination (after a fall the two diverge chaotically), at most 40 steps.
    let n = 40.min(sq.len().saturating_sub(1)).min(pq.len());
    assert!(
        n >= 10,
        "{name}: too short to compare: peer {} steps, sim2sim {}",
        pq.len(),
        sq.len()
    );
    let max_dq = (0..n)
        .flat_map(|k| (0..G1_DOF).map(move |j| (k, j)))
        .map(|(k, j)| (pq[k][j] - sq[k][j]).abs())
        .fold(0.0, f64::max);
    let max_dp = (0..n)
        .map(|k| {
            (0..3)
                .map(|i| (pp[k][i] - sp[k][i]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(0.0, f64::max);
    println!("{name} vs sim2sim over {n} steps: |Δq| ≤ {max_dq:.2e} rad, |Δp| ≤ {max_dp:.2e} m");
    // The messages carry float32: the rounding, not a drift, is what may differ.
    assert!(max_dq < 1e-3, "{name}: joints differ by {max_dq} rad");
    assert!(max_dp < 1e-3, "{name}: root differs by {max_dp} m");
    let tracked: Vec<&Value> = r.log.iter().filter(|l| l["phase"] == "track").collect();
    for k in 0..4 {
        let a: Vec<f64> = serde_json::from_value(tracked[k]["action"].clone()).unwrap();
        let b: Vec<f64> = serde_json::from_value(t["actions"][k].clone()).unwrap();
        let d = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(d < 1e-4, "{name}: action {k} differs by {d}");
    }
}

#[test]
fn the_runtime_drives_an_sdk2_peer() {
    if let Some(why) = peer_missing() {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must run the SDK2 peer: {why} (pip install -r tests/python-requirements.txt; \
             pip install --no-deps -r bench/sdk2-nodeps-requirements.txt; root for unshare)"
        );
        println!(
            "SKIP: SDK2 peer ({why}; pip install -r tests/python-requirements.txt; \
             pip install --no-deps -r bench/sdk2-nodeps-requirements.txt)"
        );
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let clip = clip_json(dir.path());
    let onnx = export(dir.path(), "teacher-targets-residual");
    // Lockstep: the same trajectory as sim2sim_mujoco.py's, for the teacher (its root position
    // and velocity from rt/sportmodestate) and the student (the low level alone).
    lockstep_equals_sim2sim(
        dir.path(),
        "lockstep-teacher",
        &onnx,
        &clip,
        "--sport-state",
    );
    let student = export(dir.path(), "student-targets-residual");
    lockstep_equals_sim2sim(dir.path(), "lockstep-student", &student, &clip, "");

    // Free-running at 500 Hz: a corrupted state stream, a dead one, Ctrl-C.
    let r = run(
        dir.path(),
        "bad-crc",
        &onnx,
        &clip,
        "--band --seconds 6 --corrupt-crc-after 2.5",
        "--sport-state --ramp-s 4 --seconds 5",
        None,
    );
    damped_after_tracking(&r, "bad-crc", "ramp", "Stale");
    let dropped = r
        .stderr
        .lines()
        .find_map(|l| {
            l.split_once(" states (")?
                .1
                .split_once(" dropped")?
                .0
                .parse::<u64>()
                .ok()
        })
        .unwrap_or(0);
    assert!(dropped > 0, "no state dropped for its CRC: {}", r.stderr);

    let r = run(
        dir.path(),
        "stale",
        &onnx,
        &clip,
        "--band --seconds 6 --mute-after 2.5",
        "--sport-state --ramp-s 4 --seconds 5",
        None,
    );
    damped_after_tracking(&r, "stale", "ramp", "Stale");

    let r = run(
        dir.path(),
        "ctrl-c",
        &onnx,
        &clip,
        "--band --seconds 6",
        "--sport-state --ramp-s 4 --seconds 30",
        Some(3.0),
    );
    damped_after_tracking(&r, "ctrl-c", "ramp", "Stopped");

    // The sport state's first sample 1.5 s after the low state's (the two topics match in
    // either order): the runtime waits for both, then ramps and tracks, damping only when its
    // time is up (never for a missing root).
    let r = run(
        dir.path(),
        "late-sport-state",
        &onnx,
        &clip,
        "--band --seconds 8 --sport-after 1.5",
        "--sport-state --ramp-s 1 --seconds 3",
        None,
    );
    let p = phases(&r.log);
    let first = p
        .iter()
        .position(|(ph, _)| ph != "waiting")
        .unwrap_or_else(|| panic!("late-sport-state: never left waiting: {p:?}"));
    assert_eq!(p[first].0, "ramp", "late-sport-state: {p:?}");
    assert!(
        p.iter().any(|(ph, _)| ph == "track"),
        "late-sport-state: never tracked: {p:?}"
    );
    assert!(
        p.iter()
            .all(|(ph, why)| ph != "damping" || why.as_deref() == Some("Stopped")),
        "late-sport-state damped before its end: {p:?}"
    );

    // A teacher without the root's position and velocity: damping, naming what is missing.
    let r = run(
        dir.path(),
        "no-sport-state",
        &onnx,
        &clip,
        "--band --seconds 4",
        "--ramp-s 0 --seconds 2",
        None,
    );
    let p = phases(&r.log);
    let why = p
        .iter()
        .find_map(|(ph, why)| (ph == "damping").then_some(why.clone()).flatten())
        .unwrap_or_else(|| panic!("no-sport-state: never damped: {p:?}"));
    assert!(why.contains("--sport-state"), "no-sport-state: {why}");
    assert!(
        p.iter().all(|(ph, _)| ph != "track"),
        "no-sport-state tracked: {p:?}"
    );
}
