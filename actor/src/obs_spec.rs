//! The observation spec of an exported policy (`vms.obs_spec` in the ONNX metadata, version
//! [`OBS_SPEC_VERSION`]): everything a runtime in another language needs to rebuild the policy's
//! input row and apply its output, field by field, without reading this code —
//!
//! - `blocks` and `fields`: the order of the blocks in the row (teacher state, goal, history, or
//!   the student's history and goal) and every field's absolute offset, width, `quantity` (a key
//!   of `quantities`, each defined there by its formula), `time` (control steps from now: 0, +h
//!   for the goal's frames, −s for the history's) and what it repeats over (`per`: joints in
//!   `joint_names` order, keybodies in `keybodies` order);
//! - `conventions`: the world frame, the root, the 6-D rotation layout, the units;
//! - `reference`: how the reference series are derived from a clip (50 Hz, central differences,
//!   forward kinematics on the exported URDF), which frame the robot is compared with and the
//!   clamping at the clip's end;
//! - `keybodies`: each keybody's link, the moving body it is fixed to and the constant offset
//!   (a simulator that merges fixed links, as MuJoCo does with a URDF, has only the body);
//! - `history`: its steps, order and start-up fill;
//! - `action`: the target formula of the action mode, the hold over the physics steps, the PD
//!   law with its gains, effort limits and the joints' armature;
//! - `start` and `termination`: how an evaluation episode begins and ends, as `vms eval` runs it.
//!
//! `actor/tests/export.rs` rebuilds the environment's rows from this spec alone, and
//! `bench/sim2sim_mujoco.py` runs exported policies in MuJoCo from it.

use serde_json::{json, Value};
use vms_config::obs::{Layout, ROT6D};
use vms_config::{ActionMode, EnvConfig, ObservationKind};
use vms_robot::{JointKind, Robot, G1_DOF};

/// Version of the spec's format; a runtime refuses a version it does not know. 2: the start
/// grounds the clip by its floor (`start.contact_z` gone; the clip JSON carries `floor_z` and
/// `flight`), the reference is raised by the start's shift Δz, and the keybody termination has
/// modes (`termination.keybody`, `end_effectors`, `end_effector_height_dev`).
pub const OBS_SPEC_VERSION: u32 = 2;

/// The quantities a field can hold, each with its definition. R, p: the root (pelvis) rotation
/// matrix and position in the world; v, ω: the world linear velocity of the root's origin and
/// the world angular velocity; p_k, R_k: keybody k's position and rotation in the world; the
/// subscript ref marks the same of a reference frame.
pub const QUANTITIES: [(&str, &str); 13] = [
    ("joint_pos", "q_j: joint angle [rad]"),
    ("joint_vel", "q̇_j: joint velocity [rad/s]"),
    (
        "root_lin_vel_local",
        "Rᵀ v [m/s], v the world velocity of the root link's origin (not its centre of mass; \
         MuJoCo's free-joint qvel[0:3])",
    ),
    (
        "root_ang_vel_local",
        "Rᵀ ω [rad/s] (MuJoCo's free-joint qvel[3:6])",
    ),
    ("keybody_pos_local", "Rᵀ (p_k − p) [m], x y z per keybody"),
    ("keybody_rot6d_local", "rot6d(Rᵀ R_k) per keybody"),
    (
        "root_pos_error_local",
        "Rᵀ (p_ref(t) − p) [m]: the current reference frame's root",
    ),
    (
        "root_rot_error6d",
        "rot6d(Rᵀ R_ref(t)): the current reference frame's root rotation",
    ),
    (
        "last_action",
        "a_{t−1}: the policy's raw output of the previous control step (unclipped, unscaled); \
         zeros at the start",
    ),
    ("ref_joint_pos", "q_ref(t+h) [rad]"),
    (
        "ref_joint_vel",
        "q̇_ref(t+h) [rad/s] (see reference.joint_vel)",
    ),
    (
        "ref_keybody_pos_local",
        "R_ref(t+h)ᵀ (p_k,ref(t+h) − p_ref(t+h)) [m]: relative to that frame's own root",
    ),
    (
        "ref_keybody_rot6d_local",
        "rot6d(R_ref(t+h)ᵀ R_k,ref(t+h)): relative to that frame's own root",
    ),
];

/// The PD actuation a policy was trained with: gains of the config's gain set, the URDF's
/// effort limits and the robot's armature, per joint in the 23-DoF order.
#[derive(Debug, Clone, PartialEq)]
pub struct Actuation {
    pub kp: [f64; G1_DOF],
    pub kd: [f64; G1_DOF],
    /// Effort limits [N m].
    pub effort: [f64; G1_DOF],
    /// Armature (reflected rotor inertia) [kg m²].
    pub armature: [f64; G1_DOF],
    /// scale_j of q*_j = b_j + scale_j · a_j [rad] (`env.action_scale`).
    pub action_scale: [f64; G1_DOF],
}

impl Actuation {
    pub fn of(env: &EnvConfig, robot: &Robot) -> Actuation {
        let gains = vms_sim::gains_of(env.gains, robot);
        Actuation {
            action_scale: vms_sim::actuation::action_scale(env.action_scale, robot, &gains),
            kp: gains.kp,
            kd: gains.kd,
            effort: std::array::from_fn(|j| robot.model.dof_joint(j).limit.effort),
            armature: std::array::from_fn(|j| robot.config.joint[j].armature),
        }
    }
}

/// (quantity, time, per) of a layout field, from its name (`q`, `t+3/q_ref`, `t-2/action`, …).
fn meaning(name: &str) -> (&'static str, i64, &'static str) {
    let (time, base) = match name.split_once('/') {
        Some((tag, base)) => {
            let t = tag.strip_prefix('t').unwrap_or(tag);
            (
                if t.is_empty() {
                    0
                } else {
                    t.parse().unwrap_or(0)
                },
                base,
            )
        }
        None => (0, name),
    };
    let (quantity, per) = match (name.contains('/') && time > 0, base) {
        (false, "q") => ("joint_pos", "joint"),
        (false, "q_vel") => ("joint_vel", "joint"),
        (false, "root_lin_vel") => ("root_lin_vel_local", ""),
        (false, "root_ang_vel") => ("root_ang_vel_local", ""),
        (false, "keybody_pos") => ("keybody_pos_local", "keybody"),
        (false, "keybody_rot6d") => ("keybody_rot6d_local", "keybody"),
        (false, "root_pos_error") => ("root_pos_error_local", ""),
        (false, "root_rot_error6d") => ("root_rot_error6d", ""),
        (false, "last_action" | "action") => ("last_action", "joint"),
        (true, "q_ref") => ("ref_joint_pos", "joint"),
        (true, "q_vel_ref") => ("ref_joint_vel", "joint"),
        (true, "keybody_pos_ref") => ("ref_keybody_pos_local", "keybody"),
        (true, "keybody_rot6d_ref") => ("ref_keybody_rot6d_local", "keybody"),
        _ => ("unknown", ""),
    };
    (quantity, time, per)
}

fn fields(block: &str, layout: &Layout, at: usize, out: &mut Vec<Value>) {
    for f in &layout.fields {
        let (quantity, time, per) = meaning(&f.name);
        let mut v = json!({
            "name": f.name,
            "block": block,
            "offset": at + f.offset,
            "dim": f.dim,
            "quantity": quantity,
            "time": time,
        });
        if !per.is_empty() {
            v["per"] = per.into();
        }
        out.push(v);
    }
}

/// Each keybody: its link, the nearest moving body it is rigidly fixed to (following fixed
/// joints up the tree) and the link's constant pose in that body's frame.
fn keybodies(robot: &Robot) -> Vec<Value> {
    let model = &robot.model;
    robot
        .keybodies
        .iter()
        .map(|k| {
            let mut pose = nalgebra::Isometry3::identity();
            let mut l = k.link;
            while let Some(j) = model.links[l].parent_joint {
                let joint = &model.joints[j];
                if joint.kind != JointKind::Fixed {
                    break;
                }
                pose = joint.origin * pose;
                l = joint.parent;
            }
            let (t, r) = (pose.translation.vector, pose.rotation.coords);
            json!({
                "name": k.name,
                "link": model.links[k.link].name,
                "body": model.links[l].name,
                "offset_pos": [t.x, t.y, t.z],
                "offset_quat_xyzw": [r[0], r[1], r[2], r[3]],
            })
        })
        .collect()
}

/// The physics a policy was trained in, as a second simulator must rebuild it: the contact
/// model, the solver, joint damping and friction (none), the limits.
fn physics(env: &EnvConfig) -> Value {
    use vms_sim::articulated as art;
    let contact = match env.engine {
        vms_config::Engine::Articulated => format!(
            "rigid, inelastic contacts of the robot's collision primitives (the URDF's spheres, \
             capsules, boxes, cylinders) with the ground plane z = 0 only (no self-collision): \
             closed-form points against the plane, kept within {} m above it (speculative); \
             Coulomb friction in a circular cone |λ_t| ≤ μ λ_n with μ = friction, on both \
             tangents of every point; impulses at the physics step, solved with the joint \
             limits by projected Gauss–Seidel (at most pgs_sweeps sweeps, stop at {} N s); \
             penetration beyond {} m removed at {} of it per step (Baumgarte)",
            art::CONTACT_MARGIN,
            art::IMPULSE_TOLERANCE,
            art::PENETRATION_SLOP,
            art::BAUMGARTE
        ),
        vms_config::Engine::Rapier => "rapier3d's multibody with its contact solver \
            (solver_iterations per step): the robot's collision primitives against a ground \
            plane only (no self-collision), friction μ on both, restitution 0"
            .to_string(),
    };
    json!({
        "engine": env.engine.to_string(),
        "dt": vms_sim::PHYSICS_DT,
        "gravity": [0.0, 0.0, -9.81],
        "contact": contact,
        "friction": vms_sim::WorldConfig::default().friction,
        "friction_note": "μ at nominal physics (evaluation); training draws it per episode where \
                          randomization is on",
        "restitution": vms_sim::WorldConfig::default().restitution,
        "pgs_sweeps": env.pgs_sweeps,
        "solver_iterations": env.solver_iterations,
        "joint_damping": 0.0,
        "joint_friction_loss": 0.0,
        "joints": "no passive damping or friction loss: the PD law is the only joint torque; \
                   the URDF position limits are unilateral constraints in the contact solve; \
                   action.armature adds to each joint's diagonal inertia",
    })
}

/// The spec of the input row of a policy that reads `observation`, trained with `env` on `robot`.
pub fn obs_spec(env: &EnvConfig, observation: ObservationKind, robot: &Robot) -> Value {
    let layouts = vms_config::g1_layouts(env);
    let mut blocks = Vec::new();
    let mut out = Vec::new();
    let mut at = 0;
    let mut block = |name: &str, layout: &Layout, out: &mut Vec<Value>| {
        blocks.push(json!({"name": name, "offset": at, "dim": layout.dim()}));
        fields(name, layout, at, out);
        at += layout.dim();
    };
    match observation {
        ObservationKind::Teacher | ObservationKind::TeacherHistory => {
            block("teacher_state", &layouts.teacher_state, &mut out);
            block("teacher_goal", &layouts.teacher_goal, &mut out);
            if observation == ObservationKind::TeacherHistory {
                block("history", &layouts.student_state, &mut out);
            }
        }
        ObservationKind::Student => {
            block("history", &layouts.student_state, &mut out);
            block("student_goal", &layouts.student_goal, &mut out);
        }
    }
    let act = Actuation::of(env, robot);
    let physics_hz = (1.0 / vms_sim::PHYSICS_DT).round();
    let base = match env.action {
        ActionMode::Absolute => "default_pos",
        ActionMode::Residual => "q_ref(t+1)",
    };
    let t = &env.termination;
    json!({
        "version": OBS_SPEC_VERSION,
        "observation": observation.name(),
        "dim": at,
        "blocks": blocks,
        "fields": out,
        "quantities": QUANTITIES.iter().map(|(k, d)| (k.to_string(), Value::from(*d)))
            .collect::<serde_json::Map<_, _>>(),
        "conventions": {
            "world": "right-handed, z up, gravity (0, 0, −9.81) m/s²; the floor is the plane z = 0",
            "root": robot
                .model
                .links
                .iter()
                .find(|l| l.parent_joint.is_none())
                .map_or("", |l| l.name.as_str()),
            "rot6d": format!(
                "the first two columns of the 3×3 rotation matrix, column by column: \
                 [R00, R10, R20, R01, R11, R21] ({ROT6D} values)"
            ),
            "order": "fields in row order; within a field joints in joint_names order, keybodies \
                      in keybodies order, x y z within a vector",
            "units": "m, rad, s",
            "dtype": "float32",
        },
        "joint_names": robot.model.dof_names(),
        "keybodies": keybodies(robot),
        "keybody_offsets": "offset_pos and offset_quat_xyzw are the link's pose in its body's \
                            frame: p_link = p_body + R_body · offset_pos, R_link = R_body · \
                            R(offset_quat_xyzw)",
        "physics": physics(env),
        "reference": {
            "fps": vms_motion::POLICY_FPS,
            "source": "the clip's root position, root rotation and 23 joint angles per frame at \
                       50 Hz (`vms motion inspect --json` prints them)",
            "joint_vel": "central differences (x(t+1) − x(t−1)) / (2 Δt), one-sided \
                          (x(1) − x(0)) / Δt and (x(T−1) − x(T−2)) / Δt at the ends",
            "root_lin_vel": "as joint_vel, of the root position (world)",
            "root_ang_vel": "the rotation vector of R(b) R(a)ᵀ over (b − a) Δt with (a, b) as for \
                             joint_vel (world)",
            "keybodies": "forward kinematics of the robot's URDF at each frame (`vms export \
                          --urdf FILE` writes it)",
            "frame": "after control step k of an episode that started at frame s the robot is \
                      compared with frame t = s + k",
            "clamp": "a frame index past the clip's last frame reads the last frame",
        },
        "goal": {
            "horizon": layouts.params.horizon,
            "frames": "t+1 … t+H of the reference, each clamped to the clip's last frame",
        },
        "history": {
            "steps": layouts.params.history,
            "features": layouts.history_features(),
            "order": "oldest first: t−K+1 … t; step t−s holds that step's state and the action \
                      that led to it",
            "at_start": "K copies of the start state's features (its last_action zeros)",
            "step_fields": ["joint_pos", "joint_vel", "root_ang_vel_local", "root_rot_error6d",
                            "last_action"],
            "steps_layout": "step t−s (s = K−1 … 0) is the `history` fields whose time is −s, \
                             step_fields in that order, at offset block + (K−1−s) · features; \
                             its root_rot_error6d is against the reference frame of that step, \
                             its last_action the action that led to it",
        },
        "action": {
            "mode": env.action.name(),
            "target": format!("q*_j = b_j + action_scale_j · a_j with b = {base}"),
            "base": base,
            "action_scale": act.action_scale.to_vec(),
            "action_scale_rule": match env.action_scale {
                vms_config::ActionScale::Robot => "the robot's one scale for every joint".to_string(),
                vms_config::ActionScale::Effort => format!(
                    "{} · effort_limit_j / kp_j",
                    vms_sim::actuation::EFFORT_ACTION_FRACTION
                ),
            },
            "default_pos": robot.default_pose().to_vec(),
            "hold": format!(
                "q* is held for the {} physics steps of a control step",
                env.decimation
            ),
            "control_hz": physics_hz / env.decimation as f64,
            "physics_hz": physics_hz,
            "decimation": env.decimation,
            "pd": "τ_j = clamp(kp_j (q*_j − q_j) − kd_j q̇_j, −effort_j, effort_j), at every \
                   physics step from that step's q, q̇",
            "kp": act.kp.to_vec(),
            "kd": act.kd.to_vec(),
            "effort_limit": act.effort.to_vec(),
            "armature": act.armature.to_vec(),
        },
        "start": {
            "frame": 0,
            "state": "the reference frame's root pose, root twist (v, ω world), joint angles \
                      and joint velocities",
            "height": "the clip is first grounded: every frame's root height lowered by f(t), the \
                       floor under that frame (`vms_motion::floor`: a foot is in stance when it \
                       moves slower than stance_speed_mps for at least stance_min_s; s(t) = the \
                       lowest sole in stance; f = the median of s within ±drift_window_s, smoothed \
                       over ±drift_smooth_s). At the start the root moves vertically so that the \
                       lowest point of the collision geometry, at the start's (noised, clamped) \
                       joint angles, is at z = c: c = 0 where a foot is in stance at the start \
                       frame, else the frame's lowest point above the floor (flight)",
            "stance_speed_mps": vms_motion::floor::STANCE_SPEED,
            "stance_min_s": vms_motion::floor::STANCE_MIN_S,
            "drift_window_s": vms_motion::floor::DRIFT_WINDOW_S,
            "drift_smooth_s": vms_motion::floor::DRIFT_SMOOTH_S,
            "joint_clamp": "the start's joint angles (the frame's, plus the RSI noise in \
                            training; none in evaluation) are clamped to the URDF joint limits; \
                            joint velocities are the reference's, unclamped",
            "reference_shift": "Δz = the start root's height − the grounded reference frame's: the \
                                reference the episode is compared with (Δp, rewards, terminations, \
                                metrics) is raised by Δz for the whole episode",
        },
        "termination": {
            "root_height_dev": t.root_height_dev,
            "tilt_dev": t.tilt_dev,
            "keybody": t.keybody.name(),
            "end_effector_height_dev": t.end_effector_height_dev,
            "keybody_dev": t.keybody_dev,
            "end_effectors": vms_sim::env::end_effectors(robot)
                .into_iter()
                .map(|k| robot.keybodies[k].name.clone())
                .collect::<Vec<_>>(),
            "rules": "after each control step, against reference frame t raised by Δz: |p_z − \
                      p_ref,z| > root_height_dev; |g_z − g_ref,z| > tilt_dev with g = Rᵀ (0, 0, 1); \
                      keybody = end_effector_height: any end effector's |z_e − z_e,ref| > \
                      end_effector_height_dev; keybody = world: any |p_k − p_k,ref| (world) > \
                      keybody_dev; a non-finite root. The clip's last frame ends the episode as a \
                      success",
        },
        "metrics": {
            "e_mpkpe_mm": "1000 · mean over keybodies of |Rᵀ(p_k − p) − R_refᵀ(p_k,ref − p_ref)|",
            "e_mpjpe_rad": "mean over joints of |q_j − q_ref,j|",
            "e_pos_mm": "1000 · |p − p_ref|",
            "e_vel_mps": "|v − v_ref|",
            "averaged": "over the scored frames (every control step of the episode)",
        },
    })
}
