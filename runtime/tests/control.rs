//! The controller in the project's engine (`SimRobot`): with no ramp it retraces the training
//! environment step for step (the same rows, so the same actions and states) for a teacher and a
//! student; the ramp interpolates from the measured pose to the clip's first frame; a stale
//! state, a fall, a non-finite action and a stop each put the motors into damping, which
//! latches; targets stay within the joint limits; the tick log has a line per tick; a spec it
//! cannot follow is refused naming the field.

use std::io::Write;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde_json::Value;
use vms_actor::evaluate::{EvalOptions, Observation};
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
        (PolicyKind::Teacher, Observation::Teacher),
        (PolicyKind::Student, Observation::Student),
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
                Observation::Student => env.student_obs(&mut row),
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
    let spec = obs_spec(&env_cfg, Observation::Teacher, robot);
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
    let spec = obs_spec(&env_cfg, Observation::Teacher, robot);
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
    let spec = obs_spec(&env_cfg, Observation::Teacher, robot);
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
    let spec = obs_spec(&env_cfg, Observation::Teacher, robot);
    let refuse = |edit: &dyn Fn(&mut Value), what: &str| {
        let mut s = spec.clone();
        edit(&mut s);
        let e = Controller::new(robot, &s, clip("stand"), no_ramp())
            .err()
            .unwrap_or_else(|| panic!("accepted with {what}"))
            .to_string();
        assert!(e.contains(what), "{e}");
    };
    refuse(&|s| s["version"] = 2.into(), "version");
    refuse(
        &|s| s["action"]["kp"] = serde_json::json!([1.0, 2.0]),
        "action.kp",
    );
    refuse(&|s| s["action"]["base"] = "elsewhere".into(), "action.base");
    refuse(&|s| s["dim"] = 7.into(), "dim");
    refuse(&|s| s["observation"] = "oracle".into(), "observation");
}
