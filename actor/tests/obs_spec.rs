//! The export's observation spec (`vms.obs_spec`) is enough to rebuild the policy's input: the
//! rows of the teacher, the teacher with its history and the student are rebuilt here from the
//! spec alone — each field from its `quantity`, `time` and `per`, out of world-frame robot states
//! and reference frames, with the spec's clamping and history fill — and must equal the
//! environment's own rows, over steps with random actions and at a clip's end. The keybody
//! offsets must carry each keybody's body to its link.

use std::sync::Arc;

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use serde_json::Value;
use vms_actor::evaluate::ObservationKind;
use vms_actor::obs_spec::{obs_spec, OBS_SPEC_VERSION};
use vms_config::TrainConfig;
use vms_robot::{Robot, G1_DOF};
use vms_sim::env::{Reference, TrackingEnv};
use vms_sim::state::KinState;

/// One control step as a runtime sees it: the robot's state, the reference frame it is compared
/// with, and the action that led to it.
struct Step {
    state: KinState,
    frame: usize,
    last_action: [f64; G1_DOF],
}

/// The spec's 6-D rotation: the first two columns of R, column by column.
fn rot6d(r: &Matrix3<f64>) -> Vec<f64> {
    vec![
        r[(0, 0)],
        r[(1, 0)],
        r[(2, 0)],
        r[(0, 1)],
        r[(1, 1)],
        r[(2, 1)],
    ]
}

fn mat(q: &UnitQuaternion<f64>) -> Matrix3<f64> {
    *q.to_rotation_matrix().matrix()
}

fn local(r: &Matrix3<f64>, v: Vector3<f64>) -> Vec<f64> {
    let l = r.transpose() * v;
    vec![l.x, l.y, l.z]
}

/// One field's values from its quantity: `now` is the step the field's `time` points at (the
/// history's past steps, else the current one), `reference` the clip.
fn quantity(name: &str, now: &Step, reference: &Reference, time: i64) -> Vec<f64> {
    let s = &now.state;
    let r = mat(&s.root_rot);
    let last = reference.clip.frames() - 1;
    let at = |t: usize| KinState::from_reference(&reference.clip, &reference.track, t.min(last));
    let kb = |x: &KinState| {
        let rx = mat(&x.root_rot);
        let pos: Vec<f64> = x
            .keybody_pos
            .iter()
            .flat_map(|p| local(&rx, p - x.root_pos))
            .collect();
        let rot: Vec<f64> = x
            .keybody_rot
            .iter()
            .flat_map(|k| rot6d(&(rx.transpose() * mat(k))))
            .collect();
        (pos, rot)
    };
    match name {
        "joint_pos" => s.q.to_vec(),
        "joint_vel" => s.q_vel.to_vec(),
        "root_lin_vel_local" => local(&r, s.root_lin_vel),
        "root_ang_vel_local" => local(&r, s.root_ang_vel),
        "keybody_pos_local" => kb(s).0,
        "keybody_rot6d_local" => kb(s).1,
        "root_pos_error_local" => local(&r, at(now.frame).root_pos - s.root_pos),
        "root_rot_error6d" => rot6d(&(r.transpose() * mat(&at(now.frame).root_rot))),
        "last_action" => now.last_action.to_vec(),
        _ => {
            let g = at(now.frame + time as usize);
            match name {
                "ref_joint_pos" => g.q.to_vec(),
                "ref_joint_vel" => g.q_vel.to_vec(),
                "ref_keybody_pos_local" => kb(&g).0,
                "ref_keybody_rot6d_local" => kb(&g).1,
                other => panic!("the spec names an unknown quantity `{other}`"),
            }
        }
    }
}

/// The input row rebuilt from the spec: `steps` are the episode's control steps so far, the
/// current one last.
fn rebuild(spec: &Value, steps: &[Step], reference: &Reference) -> Vec<f32> {
    let dim = spec["dim"].as_u64().unwrap() as usize;
    let mut row = vec![f32::NAN; dim];
    let mut covered = 0;
    for f in spec["fields"].as_array().unwrap() {
        let (offset, width) = (
            f["offset"].as_u64().unwrap() as usize,
            f["dim"].as_u64().unwrap() as usize,
        );
        assert_eq!(offset, covered, "fields tile the row in order: {f}");
        covered += width;
        let time = f["time"].as_i64().unwrap();
        let block = f["block"].as_str().unwrap();
        // History fields look back; before the first step the spec fills with the start state.
        let now = if block == "history" {
            let back = (-time) as usize;
            &steps[steps.len().saturating_sub(1 + back)]
        } else {
            steps.last().unwrap()
        };
        let time = if block == "history" { 0 } else { time };
        let values = quantity(f["quantity"].as_str().unwrap(), now, reference, time);
        let per = match f["per"].as_str() {
            Some("joint") => G1_DOF,
            Some("keybody") => spec["keybodies"].as_array().unwrap().len(),
            _ => 1,
        };
        assert_eq!(values.len(), width, "{f}");
        assert_eq!(width % per, 0, "{f}");
        for (x, v) in row[offset..offset + width].iter_mut().zip(values) {
            *x = v as f32;
        }
    }
    assert_eq!(covered, dim);
    row
}

fn env_row(env: &TrackingEnv, observation: ObservationKind) -> Vec<f32> {
    let mut row = Vec::new();
    env.observation(observation, &mut row);
    row
}

fn assert_close(a: &[f32], b: &[f32], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: widths");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= 1e-5 * (1.0 + y.abs()),
            "{what}: value {i}: spec {x}, environment {y}"
        );
    }
}

#[test]
fn the_observation_spec_rebuilds_the_environments_rows() {
    let robot = Robot::g1();
    let spec_clip = vms_motion::builtin::find("walk_forward").unwrap();
    let reference = Reference::new(
        vms_motion::builtin::generate(spec_clip, robot).unwrap(),
        robot,
    );
    let refs = Arc::new(vec![reference.clone()]);
    let mut cfg = TrainConfig::preset("smoke").unwrap().env;
    cfg.history = 3;
    cfg.horizon = 4;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for observation in [
        ObservationKind::Teacher,
        ObservationKind::TeacherHistory,
        ObservationKind::Student,
    ] {
        let spec = obs_spec(&cfg, observation, robot);
        assert_eq!(spec["version"], OBS_SPEC_VERSION);
        assert_eq!(spec["observation"], observation.name());
        // From the first frame, and three frames before the clip's end (the goal clamps).
        for start in [0, reference.clip.frames() - 3] {
            let mut env = TrackingEnv::new(robot, refs.clone(), cfg.clone(), 1);
            env.reset_at(7, 0, start).unwrap();
            let mut steps = vec![Step {
                state: env.robot_state().clone(),
                frame: env.frame(),
                last_action: [0.0; G1_DOF],
            }];
            for k in 0..6 {
                let what = format!("{} from frame {start}, step {k}", observation.name());
                assert_close(
                    &rebuild(&spec, &steps, &reference),
                    &env_row(&env, observation),
                    &what,
                );
                let a: [f64; G1_DOF] = std::array::from_fn(|_| rng.random_range(-0.3..0.3));
                let r = env.step(&a);
                if r.truncated || r.terminated() {
                    break;
                }
                steps.push(Step {
                    state: env.robot_state().clone(),
                    frame: env.frame(),
                    last_action: a,
                });
            }
        }
    }
}

#[test]
fn the_spec_carries_each_keybody_from_its_body_to_its_link() {
    let robot = Robot::g1();
    let cfg = TrainConfig::preset("smoke").unwrap().env;
    let spec = obs_spec(&cfg, ObservationKind::Teacher, robot);
    let root = nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(0.3, -0.2, 0.8),
        UnitQuaternion::from_euler_angles(0.1, -0.2, 0.7),
    );
    let q: Vec<f64> = (0..G1_DOF).map(|j| 0.1 * (j as f64).sin()).collect();
    let poses = vms_robot::forward_kinematics(&robot.model, &root, &q).unwrap();
    let model = &robot.model;
    let keybodies = spec["keybodies"].as_array().unwrap();
    assert_eq!(keybodies.len(), robot.keybodies.len());
    let mut moved = 0;
    for k in keybodies {
        let link = model.link_index(k["link"].as_str().unwrap()).unwrap();
        let body = model.link_index(k["body"].as_str().unwrap()).unwrap();
        // The body moves: it is the root or the child of a moving joint.
        assert!(model.links[body]
            .parent_joint
            .is_none_or(|j| model.joints[j].kind.is_movable()));
        let f = |key: &str| -> Vec<f64> {
            k[key]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        let (t, r) = (f("offset_pos"), f("offset_quat_xyzw"));
        let offset = nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::new(t[0], t[1], t[2]),
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(r[3], r[0], r[1], r[2])),
        );
        let got = poses[body] * offset;
        let want = poses[link];
        assert!(
            (got.translation.vector - want.translation.vector).norm() < 1e-9
                && got.rotation.angle_to(&want.rotation) < 1e-9,
            "keybody {k}"
        );
        moved += usize::from(body != link);
    }
    // The head and hand frames are fixed links on the torso and the (locked-wrist) arms.
    assert!(moved >= 3, "{moved} keybodies sit on another body");
}

/// What a second simulator must not guess is in the spec and says what this engine does: the
/// contact model and its constants, no joint damping or friction loss, the nominal friction,
/// the solver effort of the config; and the history's `steps_layout` is where the fields are.
#[test]
fn the_spec_states_the_physics_and_the_history_layout() {
    let robot = Robot::g1();
    let mut cfg = TrainConfig::preset("smoke").unwrap().env;
    cfg.history = 4;
    cfg.pgs_sweeps = 13;
    let spec = obs_spec(&cfg, ObservationKind::Student, robot);
    let p = &spec["physics"];
    assert_eq!(p["engine"], "articulated");
    assert_eq!(p["pgs_sweeps"], 13);
    assert_eq!(p["friction"], 1.0);
    assert_eq!(p["restitution"], 0.0);
    assert_eq!(p["joint_damping"], 0.0);
    assert_eq!(p["joint_friction_loss"], 0.0);
    assert_eq!(p["dt"], vms_sim::PHYSICS_DT);
    let contact = p["contact"].as_str().unwrap();
    assert!(contact.contains("no self-collision"), "{contact}");
    assert!(
        contact.contains(&vms_sim::articulated::CONTACT_MARGIN.to_string()),
        "{contact}"
    );
    cfg.engine = vms_config::Engine::Rapier;
    let rapier = obs_spec(&cfg, ObservationKind::Student, robot);
    assert_eq!(rapier["physics"]["engine"], "rapier");
    assert!(spec["start"]["joint_clamp"].as_str().is_some());
    assert!(spec["keybody_offsets"].as_str().unwrap().contains("R_body"));

    // Step t−s of the history: its fields in step_fields order, at block + (K−1−s)·features.
    let h = &spec["history"];
    let (k, features) = (
        h["steps"].as_i64().unwrap(),
        h["features"].as_i64().unwrap(),
    );
    let block = spec["blocks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|b| b["name"] == "history")
        .unwrap()["offset"]
        .as_i64()
        .unwrap();
    let order: Vec<&str> = h["step_fields"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    for s in 0..k {
        let fields: Vec<&Value> = spec["fields"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|f| f["block"] == "history" && f["time"] == -s)
            .collect();
        let names: Vec<&str> = fields
            .iter()
            .map(|f| f["quantity"].as_str().unwrap())
            .collect();
        assert_eq!(names, order, "step t-{s}");
        assert_eq!(
            fields[0]["offset"].as_i64().unwrap(),
            block + (k - 1 - s) * features,
            "step t-{s}"
        );
        let width: i64 = fields.iter().map(|f| f["dim"].as_i64().unwrap()).sum();
        assert_eq!(width, features, "step t-{s}");
    }
}
