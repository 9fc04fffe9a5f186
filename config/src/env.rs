//! The tracking environment's configuration (`[env]` of a training config): horizon, history,
//! decimation, rewards (Table II), randomization (Table III), RSI noise, termination, engine.

use serde::{Deserialize, Serialize};

/// Which physics engine steps the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Engine {
    /// Own articulated-body dynamics with impulse contacts (fast; the default).
    #[default]
    Articulated,
    /// rapier3d's multibody and contact solver.
    Rapier,
}

impl std::str::FromStr for Engine {
    type Err = String;
    fn from_str(s: &str) -> Result<Engine, String> {
        match s {
            "articulated" => Ok(Engine::Articulated),
            "rapier" => Ok(Engine::Rapier),
            other => Err(format!(
                "unknown physics engine {other:?} (expected \"articulated\" or \"rapier\")"
            )),
        }
    }
}

impl std::fmt::Display for Engine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Engine::Articulated => "articulated",
            Engine::Rapier => "rapier",
        })
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum TrackingMode {
    #[default]
    Segment,
    Stepwise,
    Global,
}

impl std::str::FromStr for TrackingMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "segment" => Ok(TrackingMode::Segment),
            "stepwise" => Ok(TrackingMode::Stepwise),
            "global" => Ok(TrackingMode::Global),
            o => Err(format!(
                "unknown tracking mode `{o}` (segment, stepwise, global)"
            )),
        }
    }
}

/// Weights w and scales σ of every term (Table II weights). The σ are this project's; the
/// field's G1 trackers (BeyondMimic, mjlab) use exp(−mean‖e‖²/std²) with std 0.3 m for body
/// positions (σ = 0.09 m² here) and 0.4 rad for orientations (σ = 0.16 rad²): the default
/// `sigma_keybody_pos` = 0.01 m² is 9× stricter than theirs (the reward halves at 83 mm of RMS
/// keybody error) and is a lever (`docs/levers-task`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardConfig {
    pub mode: TrackingMode,
    pub w_root_pos: f64,
    pub w_root_vel: f64,
    pub w_root_rot: f64,
    pub w_keybody_pos: f64,
    pub w_keybody_vel: f64,
    pub w_keybody_rot: f64,
    pub w_action_rate: f64,
    pub w_feet_slip: f64,
    pub w_torque_limits: f64,
    pub w_joint_limits: f64,
    pub w_joint_vel: f64,
    pub w_joint_acc: f64,
    /// σ of ‖p − p_ref‖² [m²].
    pub sigma_root_pos: f64,
    /// σ of ‖v − v_ref‖² [(m/s)²].
    pub sigma_root_vel: f64,
    /// σ of angle(r, r_ref)² [rad²].
    pub sigma_root_rot: f64,
    /// σ of mean_k ‖p^K − p^K_ref‖² [m²].
    pub sigma_keybody_pos: f64,
    /// σ of mean_k ‖v^K − v^K_ref‖² [(m/s)²].
    pub sigma_keybody_vel: f64,
    /// σ of mean_k angle(r^K, r^K_ref)² [rad²].
    pub sigma_keybody_rot: f64,
    /// Torques above this fraction of the effort limit are penalized.
    pub soft_torque_limit: f64,
    /// Joint positions outside this fraction of the range (about its middle) are penalized.
    pub soft_joint_limit: f64,
    /// Factor s on every penalty (negative-weight term): r = Σ_track w_i r_i + s Σ_pen w_j r_j.
    /// The trainer's penalty curriculum moves it (humanoidverse/PBHC style); 1 = Table II.
    pub penalty_scale: f64,
    /// Multiply the summed reward by the policy step Δt = 0.02 s, as legged_gym and Isaac Lab
    /// do (the Table II weights are then per second and returns stay O(1–10)).
    pub scale_by_dt: bool,
}

impl Default for RewardConfig {
    fn default() -> Self {
        RewardConfig {
            mode: TrackingMode::Segment,
            w_root_pos: 1.5,
            w_root_vel: 1.5,
            w_root_rot: 1.5,
            w_keybody_pos: 3.0,
            w_keybody_vel: 2.0,
            w_keybody_rot: 2.0,
            w_action_rate: -0.1,
            w_feet_slip: -0.1,
            w_torque_limits: -5.0,
            w_joint_limits: -10.0,
            w_joint_vel: -1e-4,
            w_joint_acc: -3e-7,
            sigma_root_pos: 0.09,
            sigma_root_vel: 1.0,
            sigma_root_rot: 0.16,
            sigma_keybody_pos: 0.01,
            sigma_keybody_vel: 1.0,
            sigma_keybody_rot: 0.16,
            soft_torque_limit: 0.85,
            soft_joint_limit: 0.95,
            penalty_scale: 1.0,
            scale_by_dt: true,
        }
    }
}

/// Domain randomization ranges (paper Table III). `enabled = false` gives nominal physics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Randomization {
    pub enabled: bool,
    /// Added base (pelvis) mass [kg].
    pub base_mass: [f64; 2],
    pub friction: [f64; 2],
    pub motor_strength: [f64; 2],
    /// Offset of the default joint positions [rad].
    pub default_pos: [f64; 2],
    /// Push: root linear velocity kick, uniform in ±this per horizontal axis [m/s].
    pub push_vel: f64,
    /// Push: root angular velocity kick, uniform in ±this about each axis (roll, pitch, yaw)
    /// [rad/s] (paper: "additional linear and angular velocities").
    pub push_ang_vel: f64,
    /// Seconds between pushes, uniform in this range.
    pub push_interval_s: [f64; 2],
}

impl Default for Randomization {
    fn default() -> Self {
        Randomization {
            enabled: true,
            base_mass: [-3.0, 3.0],
            friction: [0.1, 1.6],
            motor_strength: [0.9, 1.1],
            default_pos: [-0.01, 0.01],
            push_vel: 0.5,
            push_ang_vel: 0.5,
            push_interval_s: [5.0, 10.0],
        }
    }
}

/// Noised reference state initialization: Gaussian standard deviations (Table III).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RsiNoise {
    pub joint_pos: f64,
    pub root_pos: f64,
    pub root_vel: f64,
    pub root_rot: f64,
    pub root_ang_vel: f64,
}

impl RsiNoise {
    /// No noise: episodes start exactly on the reference.
    pub fn off() -> RsiNoise {
        RsiNoise {
            joint_pos: 0.0,
            root_pos: 0.0,
            root_vel: 0.0,
            root_rot: 0.0,
            root_ang_vel: 0.0,
        }
    }
}

impl Default for RsiNoise {
    fn default() -> Self {
        RsiNoise {
            joint_pos: 0.1,
            root_pos: 0.05,
            root_vel: 0.2,
            root_rot: 0.1,
            root_ang_vel: 0.5,
        }
    }
}

/// Which keybody test ends an episode (`[env.termination] keybody`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KeybodyTermination {
    /// BeyondMimic's: an end effector (hands, ankles) whose height z differs from its
    /// reference's by more than `end_effector_height_dev`. Horizontal drift never ends an
    /// episode; the root-position and keybody rewards deal with it.
    #[default]
    EndEffectorHeight,
    /// Any keybody farther than `keybody_dev` from its reference in the world frame (3-D): fires
    /// on root drift and on yaw × arm length, which the root-relative keybody reward does not
    /// measure. An option, and the strict end of a termination curriculum (PBHC).
    World,
}

impl KeybodyTermination {
    pub fn name(self) -> &'static str {
        match self {
            KeybodyTermination::EndEffectorHeight => "end_effector_height",
            KeybodyTermination::World => "world",
        }
    }
}

/// When an episode ends early (each threshold widened by 1 + s of the termination curriculum
/// while training). Against the reference as the episode carries it (shifted with its start).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Termination {
    /// |z − z_ref| of the root (pelvis) beyond this [m].
    pub root_height_dev: f64,
    /// The keybody test (`end_effector_height`, the default, or `world`).
    pub keybody: KeybodyTermination,
    /// `keybody = "end_effector_height"`: |z_e − z_e,ref| of a hand or ankle beyond this [m].
    pub end_effector_height_dev: f64,
    /// `keybody = "world"`: any keybody farther than this from its world reference [m].
    pub keybody_dev: f64,
    /// Difference of the projected gravity's z between robot and reference beyond this.
    pub tilt_dev: f64,
}

impl Default for Termination {
    fn default() -> Self {
        Termination {
            root_height_dev: 0.25,
            keybody: KeybodyTermination::EndEffectorHeight,
            end_effector_height_dev: 0.25,
            keybody_dev: 1.0,
            tilt_dev: 0.8,
        }
    }
}

/// Which PD gains actuate the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum GainSet {
    /// The robot config's training gains (PBHC; the paper's setting): zero actions do not
    /// balance the robot, the policy must.
    #[default]
    Robot,
    /// `vms_sim::hold::stand_gains`: legs and waist stiff enough to stand passively, for
    /// quick learning checks.
    Stand,
}

/// The scale of the action per joint in q*_j = b_j + scale_j · a_j.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ActionScale {
    /// The robot config's one scale for every joint (0.25 rad; PBHC, the paper).
    #[default]
    Robot,
    /// 0.25 · τmax_j / kp_j per joint (BeyondMimic's and mjlab's G1): a unit action asks for a
    /// quarter of the joint's effort limit from the PD law, so that weak, stiff joints (wrists,
    /// ankles) move less and strong, soft ones more than under one scale.
    Effort,
}

impl ActionScale {
    pub fn name(self) -> &'static str {
        match self {
            ActionScale::Robot => "robot",
            ActionScale::Effort => "effort",
        }
    }
}

/// What the policy's action a means: the joint targets are q* = b + scale · a with the base b of
/// this mode (δ: the episode's randomized default-position offset).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ActionMode {
    /// b = q_default + δ: the paper's and the public trackers' (PBHC, BeyondMimic) action.
    #[default]
    Absolute,
    /// b = q_ref(t + 1) + δ: a correction around the next reference frame's joints, so that a
    /// zero action is the PD baseline (PD tracking of the reference, no balance feedback) and
    /// the policy learns the feedback (a residual policy). A runtime needs the reference joints
    /// to apply it (`vms.action_mode` in the export).
    Residual,
}

impl ActionMode {
    pub fn name(self) -> &'static str {
        match self {
            ActionMode::Absolute => "absolute",
            ActionMode::Residual => "residual",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvConfig {
    /// Future reference frames H (goal window and segment-reward window).
    pub horizon: usize,
    /// Past steps K in the student state.
    pub history: usize,
    /// Physics steps per policy step. Only 4 runs (200 Hz physics, 50 Hz policy: one 50 Hz
    /// reference frame per policy step); `TrainConfig::validate` refuses any other.
    pub decimation: usize,
    pub reward: RewardConfig,
    pub randomization: Randomization,
    pub rsi: RsiNoise,
    pub termination: Termination,
    /// Physics engine (`articulated`, the default, or `rapier`).
    pub engine: Engine,
    /// rapier: solver iterations per physics step.
    pub solver_iterations: usize,
    /// articulated: largest number of projected Gauss–Seidel sweeps per physics step.
    pub pgs_sweeps: usize,
    pub gains: GainSet,
    pub sampling: MotionSampling,
    /// The action's base (`absolute`, the default, or `residual`).
    pub action: ActionMode,
    /// The action's scale per joint (`robot`, the default: one scale; `effort`: 0.25 τmax/kp).
    pub action_scale: ActionScale,
    /// The assistive root wrench's spring–damper (used only while the learner's assist scale
    /// is above 0: `runner.assist`).
    pub assist: crate::AssistGains,
}

/// How episodes pick their clip and start frame. Uniform (the default): a clip uniformly, then
/// a start frame uniformly. Adaptive (BeyondMimic's and GMT's lever, not in the paper): each
/// clip is cut into time bins of `bin_s` seconds; a running failure count per bin (an
/// exponential moving average, weight `ema` per vectorized step, of the terminations that
/// happened in it) is spread to the `kernel_bins` bins before it with weights
/// `kernel_decay`^k (an episode should start a little before the hard part), normalized, and
/// mixed with the uniform law: p = (1 − floor) · p_fail + floor · p_uniform, so that no bin is
/// starved. Until a termination is seen, p = p_uniform.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MotionSampling {
    pub adaptive: bool,
    pub bin_s: f64,
    pub floor: f64,
    pub ema: f64,
    pub kernel_bins: usize,
    pub kernel_decay: f64,
}

impl Default for MotionSampling {
    fn default() -> Self {
        MotionSampling {
            adaptive: false,
            bin_s: 1.0,
            floor: 0.1,
            ema: 0.001,
            kernel_bins: 3,
            kernel_decay: 0.8,
        }
    }
}

/// Physics time step [s] (200 Hz).
pub const PHYSICS_DT: f64 = 0.005;

impl EnvConfig {
    /// The policy step Δt = decimation · physics Δt [s] (0.02 s, 50 Hz).
    pub fn policy_dt(&self) -> f64 {
        self.decimation as f64 * PHYSICS_DT
    }
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig {
            horizon: 5,
            history: 10,
            decimation: 4,
            reward: RewardConfig::default(),
            randomization: Randomization::default(),
            rsi: RsiNoise::default(),
            termination: Termination::default(),
            engine: Engine::default(),
            solver_iterations: 1,
            pgs_sweeps: 20,
            gains: GainSet::Robot,
            action: ActionMode::Absolute,
            action_scale: ActionScale::Robot,
            assist: crate::AssistGains::default(),
            sampling: MotionSampling::default(),
        }
    }
}
