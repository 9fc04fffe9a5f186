//! The controller in the project's engine (`SimRobot`): with no ramp it retraces the training
//! environment step for step (the same rows, so the same actions and states) for a teacher and a
//! student; the ramp interpolates from the measured pose to the clip's first frame; before the
//! first state it damps and waits; after it a stale state, a fall, a non-finite action and a
//! stop each put the motors into damping, which latches; targets stay within the joint limits; the tick log has a line per tick; a spec it
//! cannot follow is refused naming the field.

use std::io::Write;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde_json::Value;
use vms_actor::evaluate::{EvalOptions, ObservationKind};
use vms_actor::obs_spec::obs_spec;
use vms_config::{EnvConfig, TrainConfig};
use vms_policy::{shape_of, PolicyKind};
use vms_robot::{Robot, G1_DOF};
use vms_runtime::{
    CommandMode, ControlConfig, Controller, DampingReason, Phase, Policy, RobotIo, SimRobot,
};
use vms_sim::env::{Reference, TrackingEnv};

/// The project's policy as the runtime sees one: a row in, 23 actions out.
struct Net(vms_policy::Policy);

impl Policy for Net {
    fn act(&mut self, row: &[f32]) -> Result<Vec<f32>, String> {
        self.0.mean_action(row, 1).map_err(|e| e.to_string())
    }
}

/// A policy that always answers `value`.
struct Constant(f32);

impl Policy for Constant {
    fn act(&mut self, _row: &[f32]) -> Result<Vec<f32>, String> {
        Ok(vec![self.0; G1_DOF])
    }
}

fn clip(name: &str) -> Reference {
    let robot = Robot::g1();
    let spec = vms_motion::builtin::find(name).unwrap();
    Reference::new(vms_motion::builtin::generate(spec, robot).unwrap(), robot)
}

/// The smoke preset's env as `vms eval` runs it (nominal physics, no RSI noise), and a random
/// policy of `kind` with actions large enough to matter.
fn setup(kind: PolicyKind) -> (TrainConfig, EnvConfig, Net) {
    let mut cfg = TrainConfig::preset("smoke").unwrap();
    cfg.actor.output_init_scale = 1.0;
    let env = EvalOptions {
        env: cfg.env.clone(),
        rollouts: 1,
        randomize: false,
        seed: 0,
        batch: 1,
    }
    .env_config();
    let policy = vms_policy::Policy::new(shape_of(&cfg, kind), candle_core::Device::Cpu).unwrap();
    (cfg, env, Net(policy))
}

fn no_ramp() -> ControlConfig {
    ControlConfig {
        ramp_s: 0.0,
        ..ControlConfig::default()
    }
}

#[test]
fn with_no_ramp_the_controller_retraces_the_environment() {
    let robot = Robot::g1();
    for (kind, observation) in [
        (PolicyKind::Teacher, ObservationKind::Teacher),
        (PolicyKind::Student, ObservationKind::Student),
    ] {
        let (_, env_cfg, mut net) = setup(kind);
        let reference = clip("walk_forward");
        let spec = obs_spec(&env_cfg, observation, robot);
        let mut ctl = Controller::new(robot, &spec, reference.clone(), no_ramp()).unwrap();
        let mut sim = SimRobot::at_reference(robot, &env_cfg, &reference, 0);
        let mut env = TrackingEnv::new(robot, Arc::new(vec![reference]), env_cfg, 0);
        env.reset_at(0, 0, 0).unwrap();
        let mut steps = 0;
        for k in 0..40 {
            let tick = ctl.tick(&mut sim, &mut net).unwrap();
            assert_eq!(tick.phase, Phase::Track, "{kind:?} tick {k}");
            assert_eq!(tick.frame, env.frame(), "{kind:?} tick {k}");
            let mut row = Vec::new();
            match observation {
                ObservationKind::Student => env.student_obs(&mut row),
                _ => env.teacher_obs(&mut row),
            }
            let ours = tick.observation.unwrap();
            let worst = ours
                .iter()
                .zip(&row)
                .map(|(a, b)| (a - b).abs() / (1.0 + b.abs()))
                .fold(0.0f32, f32::max);
            assert!(worst < 1e-4, "{kind:?} tick {k}: rows differ by {worst}");
            let a = net.act(&row).unwrap();
            let a: [f64; G1_DOF] = std::array::from_fn(|i| a[i] as f64);
            let r = env.step(&a);
            steps += 1;
            if r.terminated() || r.truncated {
                break;
            }
        }
        assert!(steps >= 10, "{kind:?}: {steps} steps compared");
    }
}

#[test]
fn the_ramp_goes_from_the_measured_pose_to_the_first_frame() {
    let robot = Robot::g1();
    let (_, env_cfg, mut net) = setup(PolicyKind::Teacher);
    let reference = clip("squat");
    let spec = obs_spec(&env_cfg, ObservationKind::Teacher, robot);
    let cfg = ControlConfig {
        ramp_s: 0.1,
        ..ControlConfig::default()
    };
    let mut ctl = Controller::new(robot, &spec, reference.clone(), cfg).unwrap();
    // The robot starts in the squat's deepest frame; the clip starts standing.
    let mut sim = SimRobot::at_reference(robot, &env_cfg, &reference, 200);
    let from = sim.read().unwrap().unwrap().q;
    let to = reference.clip.q[0];
    let (lo, hi) = robot.joint_limits();
    for k in 0..5 {
        let t = ctl.tick(&mut sim, &mut net).unwrap();
        assert!(
            matches!(t.phase, Phase::Ramp { .. }),
            "tick {k}: {:?}",
            t.phase
        );
        assert!(t.observation.is_none());
        let alpha = (k + 1) as f64 / 5.0;
        for j in 0..G1_DOF {
            let want = (from[j] + alpha * (to[j] - from[j])).clamp(lo[j], hi[j]);
            // `from` is the state of the first read; the ramp starts from it.
            assert!((t.command.q[j] - want).abs() < 1e-9, "tick {k} joint {j}");
        }
    }
    let t = ctl.tick(&mut sim, &mut net).unwrap();
    assert_eq!(t.phase, Phase::Track);
    assert_eq!(t.frame, 0);
}

#[test]
fn a_stale_state_a_fall_a_bad_action_and_a_stop_each_damp() {
    let robot = Robot::g1();
    let (_, env_cfg, mut net) = setup(PolicyKind::Teacher);
    let reference = clip("stand");
    let spec = obs_spec(&env_cfg, ObservationKind::Teacher, robot);
    // The link goes dead at 0.3 s: within the stale window the controller still tracks, then it
    // damps and stays damped.
    let mut sim = SimRobot::at_reference(robot, &env_cfg, &reference, 0);
    sim.mute_after = Some(Duration::from_millis(300));
    let mut ctl = Controller::new(robot, &spec, reference.clone(), no_ramp()).unwrap();
    let mut phases = Vec::new();
    for _ in 0..30 {
        phases.push(ctl.tick(&mut sim, &mut net).unwrap());
    }
    let first_damped = phases
        .iter()
        .position(|t| matches!(t.phase, Phase::Damping(_)))
        .expect("damped");
    let at = first_damped as f64 * 0.02;
    assert!((0.3..=0.4).contains(&at), "damped at {at} s");
    assert_eq!(
        phases[first_damped].phase,
        Phase::Damping(DampingReason::Stale)
    );
    for t in &phases[first_damped..] {
        assert_eq!(t.command.mode, CommandMode::Damping);
        assert!(t.command.kp.iter().all(|&k| k == 0.0));
        assert!(t.command.kd.iter().all(|&k| k > 0.0));
    }
    // A non-finite action.
    let mut sim = SimRobot::at_reference(robot, &env_cfg, &reference, 0);
    let mut ctl = Controller::new(robot, &spec, reference.clone(), no_ramp()).unwrap();
    let t = ctl.tick(&mut sim, &mut Constant(f32::NAN)).unwrap();
    assert!(
        matches!(t.phase, Phase::Damping(DampingReason::Policy(_))),
        "{:?}",
        t.phase
    );
    // Saturated actions: the targets stop at the joint limits, and the robot falls.
    let mut sim = SimRobot::at_reference(robot, &env_cfg, &reference, 0);
    let mut ctl = Controller::new(robot, &spec, reference.clone(), no_ramp()).unwrap();
    let (_, hi) = robot.joint_limits();
    let t = ctl.tick(&mut sim, &mut Constant(100.0)).unwrap();
    assert_eq!(t.command.q, hi);
    let mut fell = false;
    for _ in 0..250 {
        if ctl.tick(&mut sim, &mut Constant(100.0)).unwrap().phase
            == Phase::Damping(DampingReason::Fell)
        {
            fell = true;
            break;
        }
    }
    assert!(fell, "{:?}", ctl.phase());
    // A stop.
    let mut sim = SimRobot::at_reference(robot, &env_cfg, &reference, 0);
    let mut ctl = Controller::new(robot, &spec, reference, no_ramp()).unwrap();
    ctl.tick(&mut sim, &mut net).unwrap();
    assert_eq!(sim.last_command().unwrap().mode, CommandMode::Track);
    ctl.stop(&mut sim).unwrap();
    assert_eq!(sim.last_command().unwrap().mode, CommandMode::Damping);
    let t = ctl.tick(&mut sim, &mut net).unwrap();
    assert_eq!(t.phase, Phase::Damping(DampingReason::Stopped));
}

/// A robot whose first `silent` reads have no state yet (a link still coming up).
struct Late {
    sim: SimRobot,
    silent: usize,
}

impl RobotIo for Late {
    fn read(&mut self) -> Result<Option<vms_runtime::RobotState>, vms_runtime::RuntimeError> {
        if self.silent > 0 {
            self.silent -= 1;
            return Ok(None);
        }
        self.sim.read()
    }
    fn send(&mut self, c: &vms_runtime::JointCommand) -> Result<(), vms_runtime::RuntimeError> {
        self.sim.send(c)
    }
    fn now(&self) -> Duration {
        self.sim.now()
    }
}

#[test]
fn before_the_first_state_the_controller_damps_and_waits() {
    let robot = Robot::g1();
    let (_, env_cfg, mut net) = setup(PolicyKind::Teacher);
    let reference = clip("stand");
    let spec = obs_spec(&env_cfg, ObservationKind::Teacher, robot);
    let mut ctl = Controller::new(robot, &spec, reference.clone(), no_ramp()).unwrap();
    let mut io = Late {
        sim: SimRobot::at_reference(robot, &env_cfg, &reference, 0),
        silent: 3,
    };
    for _ in 0..3 {
        let t = ctl.tick(&mut io, &mut net).unwrap();
        assert_eq!(t.phase, Phase::Waiting);
        assert_eq!(t.command.mode, CommandMode::Damping);
    }
    let t = ctl.tick(&mut io, &mut net).unwrap();
    assert_eq!(t.phase, Phase::Track);
    assert_eq!(t.frame, 0);
}

#[test]
fn a_robot_facing_elsewhere_tracks_the_clip_in_its_own_frame() {
    let robot = Robot::g1();
    let (_, env_cfg, mut net) = setup(PolicyKind::Teacher);
    let reference = clip("walk_forward");
    let spec = obs_spec(&env_cfg, ObservationKind::Teacher, robot);
    let rows = |yaw: f64, align: bool, net: &mut Net| {
        let cfg = ControlConfig {
            ramp_s: 0.0,
            align_heading: align,
            ..ControlConfig::default()
        };
        let mut ctl = Controller::new(robot, &spec, reference.clone(), cfg).unwrap();
        let mut sim = SimRobot::at_reference(robot, &env_cfg, &reference, 0);
        sim.turn(yaw, nalgebra::Vector2::new(1.5, -0.7));
        (0..15)
            .map(|_| ctl.tick(&mut sim, net).unwrap().observation.unwrap())
            .collect::<Vec<_>>()
    };
    let straight = rows(0.0, true, &mut net);
    let turned = rows(1.2, true, &mut net);
    let unaligned = rows(1.2, false, &mut net);
    let worst = |a: &[Vec<f32>], b: &[Vec<f32>]| {
        a.iter()
            .flatten()
            .zip(b.iter().flatten())
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max)
    };
    // The physics does not care where the robot faces: aligned, the rows are the same up to
    // the contacts of a turned world, which are not bit for bit the straight one's (measured
    // over runs with the random network's large actions: 4e-7 to 7e-3 apart, mostly ~1e-6).
    let d = worst(&straight, &turned);
    println!("aligned rows: {d:.1e} apart over 15 ticks");
    assert!(d < 0.05, "aligned rows differ by {d}");
    // Without the alignment the root errors see the turn and the shift.
    let d = worst(&straight, &unaligned);
    assert!(d > 0.5, "unaligned rows differ by only {d}");
}

/// A log sink the test can read back.
#[derive(Clone, Default)]
struct Shared(Arc<Mutex<Vec<u8>>>);

impl Write for Shared {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[test]
fn every_tick_is_logged_and_past_the_clip_the_robot_holds_its_last_frame() {
    let robot = Robot::g1();
    let (_, env_cfg, _) = setup(PolicyKind::Teacher);
    // The first 0.6 s of `stand`: a zero action (PD on the default pose) keeps the robot up
    // that long.
    let mut short = clip("stand").clip;
    short.q.truncate(30);
    short.root_pos.truncate(30);
    short.root_rot.truncate(30);
    let reference = Reference::new(short, robot);
    let frames = reference.clip.frames();
    let spec = obs_spec(&env_cfg, ObservationKind::Teacher, robot);
    let log = Shared::default();
    let cfg = ControlConfig {
        ramp_s: 0.04,
        ..ControlConfig::default()
    };
    let mut ctl = Controller::new(robot, &spec, reference.clone(), cfg)
        .unwrap()
        .with_log(Box::new(log.clone()));
    let mut sim = SimRobot::at_reference(robot, &env_cfg, &reference, 0);
    let n = frames + 5;
    let mut last = None;
    for _ in 0..n {
        last = Some(ctl.tick(&mut sim, &mut Constant(0.0)).unwrap());
    }
    let last = last.unwrap();
    assert_eq!(last.phase, Phase::Hold, "{:?}", ctl.phase());
    assert_eq!(last.command.q, reference.clip.q[frames - 1]);
    let text = String::from_utf8(log.0.lock().unwrap().clone()).unwrap();
    let lines: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), n);
    assert_eq!(lines[0]["phase"], "ramp");
    assert_eq!(lines[2]["phase"], "track");
    assert_eq!(lines[2]["obs_sha256"].as_str().unwrap().len(), 16);
    assert_eq!(lines[2]["action"].as_array().unwrap().len(), G1_DOF);
    assert_eq!(lines[n - 1]["phase"], "hold");
    assert!(lines[n - 1]["obs_sha256"].is_null());
}

#[test]
fn a_spec_it_cannot_follow_is_refused_naming_the_field() {
    let robot = Robot::g1();
    let (_, env_cfg, _) = setup(PolicyKind::Teacher);
    let spec = obs_spec(&env_cfg, ObservationKind::Teacher, robot);
    let refuse = |edit: &dyn Fn(&mut Value), what: &str| {
        let mut s = spec.clone();
        edit(&mut s);
        let e = Controller::new(robot, &s, clip("stand"), no_ramp())
            .err()
            .unwrap_or_else(|| panic!("accepted with {what}"))
            .to_string();
        assert!(e.contains(what), "{e}");
    };
    refuse(
        &|s| s["version"] = (vms_runtime::action_spec::SPEC_VERSION + 1).into(),
        "version",
    );
    refuse(
        &|s| s["action"]["kp"] = serde_json::json!([1.0, 2.0]),
        "action.kp",
    );
    refuse(&|s| s["action"]["base"] = "elsewhere".into(), "action.base");
    refuse(&|s| s["dim"] = 7.into(), "dim");
    refuse(&|s| s["observation"] = "oracle".into(), "observation");
}

/// `net`'s ONNX export with the spec of `observation` (what `vms export` writes, less the keys the
/// runtime does not read), in `dir`.
fn export(
    dir: &std::path::Path,
    net: &Net,
    env: &EnvConfig,
    observation: ObservationKind,
) -> std::path::PathBuf {
    let spec = obs_spec(env, observation, Robot::g1());
    let meta = vec![
        ("vms.obs_dim".to_string(), net.0.shape.row_dim().to_string()),
        ("vms.obs_spec".to_string(), spec.to_string()),
        ("vms.policy_kind".to_string(), "teacher".to_string()),
    ];
    let bytes = vms_policy::onnx::export(&net.0, &meta).unwrap();
    let path = dir.join(format!("{}.onnx", observation.name()));
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn the_onnx_policy_drives_the_controller_as_the_project_inference_does() {
    let robot = Robot::g1();
    let dir = tempfile::tempdir().unwrap();
    for (kind, observation) in [
        (PolicyKind::Teacher, ObservationKind::Teacher),
        (PolicyKind::Student, ObservationKind::Student),
    ] {
        let (_, env_cfg, mut net) = setup(kind);
        let path = export(dir.path(), &net, &env_cfg, observation);
        let mut onnx = vms_runtime::OnnxPolicy::load(&path).unwrap();
        let reference = clip("squat");
        let spec = onnx.obs_spec().unwrap();
        let mut ctl = Controller::new(robot, &spec, reference.clone(), no_ramp()).unwrap();
        let mut sim = SimRobot::at_reference(robot, &env_cfg, &reference, 0);
        for k in 0..20 {
            let t = ctl.tick(&mut sim, &mut onnx).unwrap();
            let row = t.observation.unwrap();
            let ours = t.action.unwrap();
            let theirs = net.act(&row).unwrap();
            let worst = ours
                .iter()
                .zip(&theirs)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max);
            assert!(
                worst < 1e-5,
                "{kind:?} tick {k}: tract and the project differ by {worst}"
            );
        }
        assert!(vms_runtime::OnnxPolicy::load(&dir.path().join("nope.onnx"))
            .err()
            .unwrap()
            .to_string()
            .contains("nope.onnx"));
    }
}

fn lines(path: &std::path::Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn the_binary_tracks_then_stops_in_damping_also_on_sigterm() {
    let dir = tempfile::tempdir().unwrap();
    let (_, env_cfg, net) = setup(PolicyKind::Teacher);
    let onnx = export(dir.path(), &net, &env_cfg, ObservationKind::Teacher);
    let log = dir.path().join("ticks.jsonl");
    let bin = env!("CARGO_BIN_EXE_vms-runtime");
    let o = std::process::Command::new(bin)
        .args([
            "--onnx",
            onnx.to_str().unwrap(),
            "--motion",
            "builtin:stand",
        ])
        .args([
            "--seconds",
            "1",
            "--ramp-s",
            "0.2",
            "--log",
            log.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let l = lines(&log);
    assert_eq!(l.len(), 51, "50 ticks and the stop");
    assert!(l[..10].iter().all(|t| t["phase"] == "ramp"));
    assert_eq!(l[10]["phase"], "track");
    assert_eq!(l[50]["phase"], "damping");
    assert_eq!(l[50]["reason"], "Stopped");
    // Paced in real time, a SIGTERM ends it within a tick or two, in damping.
    let mut child = std::process::Command::new(bin)
        .args([
            "--onnx",
            onnx.to_str().unwrap(),
            "--motion",
            "builtin:stand",
        ])
        .args([
            "--seconds",
            "60",
            "--ramp-s",
            "0",
            "--realtime",
            "--log",
            log.to_str().unwrap(),
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(700));
    let killed = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let t0 = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "no exit after SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(status.success(), "{status:?}");
    let l = lines(&log);
    assert!(l.len() < 200, "{} ticks in 0.7 s of real time", l.len());
    assert_eq!(l.last().unwrap()["reason"], "Stopped");
    // A missing file and an unknown clip are named.
    let o = std::process::Command::new(bin)
        .args(["--onnx", "/nonexistent/p.onnx", "--motion", "builtin:stand"])
        .output()
        .unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("p.onnx"));
    let o = std::process::Command::new(bin)
        .args(["--onnx", onnx.to_str().unwrap(), "--motion", "builtin:nope"])
        .output()
        .unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("nope"));
}
