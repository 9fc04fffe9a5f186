//! The control loop, one tick at a time: read the robot's state, build the policy's observation
//! with the environment's own code (`vms_sim::obs_builder::ObsBuilder`), run the policy, turn its
//! action into joint targets (q* = b + scale · a, clamped to the joint limits) with the gains it
//! was trained with, and send them. Around it, what a robot needs:
//! - **start-up ramp**: from the measured pose to the clip's first frame over `ramp_s` (PD on the
//!   interpolated targets) before the policy takes over;
//! - **watchdog**: before the first state the motors are damped while the controller waits; after
//!   it, no state or one older than `stale_after` puts them into damping, and so does a tilt beyond
//!   `max_tilt` (a fall), a policy error or a non-finite action; that damping latches until the
//!   controller is rebuilt;
//! - **stop**: [`Controller::stop`] sends damping (what Ctrl-C and SIGTERM call before exit);
//! - **heading alignment**: when tracking starts, the robot's yaw and ground position are mapped
//!   onto the clip's first frame, so a robot facing elsewhere tracks the clip in its own frame;
//! - **hold**: past the clip's last frame the robot holds that frame's joints;
//! - **tick log**: one JSON line per tick (phase, frame, joint state, the observation's SHA-256,
//!   the action and the targets), for replay.

use std::io::Write;
use std::time::Duration;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use sha2::{Digest, Sha256};
use vms_config::obs::{LayoutParams, ObsLayouts};
use vms_robot::{Robot, G1_DOF};
use vms_sim::env::Reference;
use vms_sim::obs_builder::ObsBuilder;
use vms_sim::state::KinState;

use crate::action_spec::{ActionBase, ActionSpec, ObservationKind};
use crate::error::RuntimeError;
use crate::io::{JointCommand, RobotIo, RobotState};

/// A policy: one observation row in, 23 actions out.
pub trait Policy {
    fn act(&mut self, row: &[f32]) -> Result<Vec<f32>, String>;
}

/// The controller's safety settings.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlConfig {
    /// Start-up: PD from the measured pose to the clip's first frame over this long [s] (0:
    /// the policy starts at once).
    pub ramp_s: f64,
    /// A state older than this (or none at all) puts the motors into damping.
    pub stale_after: Duration,
    /// kd of damping [N m s/rad].
    pub damping_kd: f64,
    /// The pelvis tilt (angle between its z axis and the world's) beyond which the controller
    /// damps [rad].
    pub max_tilt: f64,
    /// When tracking starts, map the robot's heading and ground position onto the clip's first
    /// frame (a yaw about z and a horizontal shift, applied to every later state): a robot that
    /// starts facing elsewhere, or whose IMU's yaw has drifted, tracks the clip in its own frame.
    pub align_heading: bool,
}

impl Default for ControlConfig {
    fn default() -> Self {
        ControlConfig {
            ramp_s: 2.0,
            stale_after: Duration::from_millis(60),
            damping_kd: 3.0,
            max_tilt: 1.0,
            align_heading: true,
        }
    }
}

/// Why the motors are damped.
#[derive(Debug, Clone, PartialEq)]
pub enum DampingReason {
    /// No state, or a stale one.
    Stale,
    /// The pelvis tilted past `max_tilt`.
    Fell,
    /// The policy failed or returned a bad action.
    Policy(String),
    /// The controller was stopped.
    Stopped,
}

/// Where the controller is.
#[derive(Debug, Clone, PartialEq)]
pub enum Phase {
    /// Before the first state.
    Waiting,
    /// Tick `k` of the start-up ramp from `from`.
    Ramp {
        k: usize,
        from: [f64; G1_DOF],
    },
    /// The policy drives the robot.
    Track,
    /// Past the clip's end: holding its last frame.
    Hold,
    Damping(DampingReason),
}

impl Phase {
    pub fn name(&self) -> &'static str {
        match self {
            Phase::Waiting => "waiting",
            Phase::Ramp { .. } => "ramp",
            Phase::Track => "track",
            Phase::Hold => "hold",
            Phase::Damping(_) => "damping",
        }
    }
}

/// What one tick did.
#[derive(Debug, Clone, PartialEq)]
pub struct Tick {
    pub phase: Phase,
    /// The reference frame the robot was compared with at this tick.
    pub frame: usize,
    pub command: JointCommand,
    /// The policy's row (tracking ticks).
    pub observation: Option<Vec<f32>>,
    pub action: Option<Vec<f32>>,
}

/// The controller of one clip.
pub struct Controller {
    robot: &'static Robot,
    spec: ActionSpec,
    reference: Reference,
    obs: ObsBuilder,
    config: ControlConfig,
    phase: Phase,
    tracking: bool,
    frame: usize,
    last_action: [f64; G1_DOF],
    /// The heading alignment (a yaw about z and a horizontal shift) fixed when tracking starts.
    align: Isometry3<f64>,
    buf: Vec<Isometry3<f64>>,
    log: Option<Box<dyn Write + Send>>,
    ticks: u64,
}

fn fail<T>(what: String) -> Result<T, RuntimeError> {
    Err(RuntimeError::Spec(what))
}

impl Controller {
    /// A controller for the policy of the export spec `spec` (`vms.obs_spec`, parsed) tracking
    /// `reference` on `robot`.
    pub fn new(
        robot: &'static Robot,
        spec: &serde_json::Value,
        reference: Reference,
        config: ControlConfig,
    ) -> Result<Controller, RuntimeError> {
        let action = ActionSpec::from_obs_spec(spec)?;
        let count = |v: &serde_json::Value, what: &str| {
            v.as_u64()
                .map(|x| x as usize)
                .ok_or_else(|| RuntimeError::Spec(format!("{what}: missing")))
        };
        let params = LayoutParams {
            horizon: count(&spec["goal"]["horizon"], "goal.horizon")?,
            history: count(&spec["history"]["steps"], "history.steps")?,
            keybodies: spec["keybodies"].as_array().map_or(0, Vec::len),
        };
        if params.keybodies != robot.keybodies.len() {
            return fail(format!(
                "{} keybodies, the robot has {}",
                params.keybodies,
                robot.keybodies.len()
            ));
        }
        let layouts = ObsLayouts::new(params);
        let dim = match action.observation {
            ObservationKind::Teacher => layouts.teacher_dim(),
            ObservationKind::TeacherHistory => layouts.teacher_dim() + layouts.student_state.dim(),
            ObservationKind::Student => layouts.student_dim(),
        };
        if dim != action.dim {
            return fail(format!(
                "dim {} disagrees with its layout ({dim} values)",
                action.dim
            ));
        }
        if action.control_hz.is_nan()
            || action.control_hz <= 0.0
            || config.ramp_s.is_nan()
            || config.ramp_s < 0.0
        {
            return fail(format!(
                "control_hz {} / ramp_s {}",
                action.control_hz, config.ramp_s
            ));
        }
        Ok(Controller {
            robot,
            spec: action,
            reference,
            obs: ObsBuilder::new(layouts),
            config,
            phase: Phase::Waiting,
            tracking: false,
            frame: 0,
            last_action: [0.0; G1_DOF],
            align: Isometry3::identity(),
            buf: vec![Isometry3::identity(); robot.model.links.len()],
            log: None,
            ticks: 0,
        })
    }

    /// Writes one JSON line per tick to `log`.
    pub fn with_log(mut self, log: Box<dyn Write + Send>) -> Controller {
        self.log = Some(log);
        self
    }

    pub fn phase(&self) -> &Phase {
        &self.phase
    }

    /// Ticks of the start-up ramp.
    fn ramp_ticks(&self) -> usize {
        (self.config.ramp_s * self.spec.control_hz).round() as usize
    }

    /// The robot's root pose as reported (the root at the origin where the back end does not
    /// know its position: the student's observation does not read it).
    fn measured_root(s: &RobotState) -> Isometry3<f64> {
        let p = s.root_pos.unwrap_or_else(Vector3::zeros);
        Isometry3::from_parts(Translation3::from(p), s.root_rot)
    }

    /// The alignment that maps the measured root's heading and ground position onto the clip's
    /// first frame: a rotation about z and a horizontal translation.
    fn alignment(&self, s: &RobotState) -> Isometry3<f64> {
        if !self.config.align_heading {
            return Isometry3::identity();
        }
        let yaw = |r: &UnitQuaternion<f64>| {
            let m = r.to_rotation_matrix();
            m[(1, 0)].atan2(m[(0, 0)])
        };
        let r0 = self.reference.frame(0);
        let turn = UnitQuaternion::from_axis_angle(
            &Vector3::z_axis(),
            yaw(&r0.root_rot) - yaw(&s.root_rot),
        );
        let p = turn * Self::measured_root(s).translation.vector;
        let shift = Vector3::new(r0.root_pos.x - p.x, r0.root_pos.y - p.y, 0.0);
        Isometry3::from_parts(Translation3::from(shift), turn)
    }

    /// The robot's kinematic state from a report, in the clip's frame (after the alignment).
    fn kin(&mut self, s: &RobotState) -> KinState {
        let root = self.align * Self::measured_root(s);
        let turn = self.align.rotation;
        let v = turn * s.root_lin_vel.unwrap_or_else(Vector3::zeros);
        KinState::from_robot(
            self.robot,
            &root,
            v,
            root.rotation * s.gyro,
            s.q,
            s.q_vel,
            &mut self.buf,
        )
    }

    fn command(&self, target: [f64; G1_DOF]) -> JointCommand {
        let (lo, hi) = self.robot.joint_limits();
        JointCommand {
            mode: crate::io::CommandMode::Track,
            q: std::array::from_fn(|i| target[i].clamp(lo[i], hi[i])),
            q_vel: [0.0; G1_DOF],
            kp: self.spec.kp,
            kd: self.spec.kd,
            tau: [0.0; G1_DOF],
        }
    }

    fn row(&self, kin: &KinState) -> Vec<f32> {
        let mut row = Vec::with_capacity(self.spec.dim);
        let (r, f) = (&self.reference, self.frame);
        match self.spec.observation {
            ObservationKind::Teacher => self.obs.teacher_obs(kin, r, f, &mut row),
            ObservationKind::TeacherHistory => self.obs.teacher_history_obs(kin, r, f, &mut row),
            ObservationKind::Student => self.obs.student_obs(r, f, &mut row),
        }
        row
    }

    fn finish(
        &mut self,
        io: &mut dyn RobotIo,
        state: Option<&RobotState>,
        tick: Tick,
    ) -> Result<Tick, RuntimeError> {
        io.send(&tick.command)?;
        if let Some(log) = self.log.as_mut() {
            let sha = tick.observation.as_ref().map(|row| {
                let mut h = Sha256::new();
                for x in row {
                    h.update(x.to_le_bytes());
                }
                format!("{:x}", h.finalize())[..16].to_string()
            });
            let line = serde_json::json!({
                "tick": self.ticks,
                "t": state.map(|s| s.stamp.as_secs_f64()),
                "phase": tick.phase.name(),
                "reason": match &tick.phase {
                    Phase::Damping(r) => Some(format!("{r:?}")),
                    _ => None,
                },
                "frame": tick.frame,
                "q": state.map(|s| s.q.to_vec()),
                "q_vel": state.map(|s| s.q_vel.to_vec()),
                "obs_sha256": sha,
                "action": tick.action,
                "target": tick.command.q.to_vec(),
                "kp": tick.command.kp.to_vec(),
                "kd": tick.command.kd.to_vec(),
            });
            writeln!(log, "{line}").map_err(|e| RuntimeError::Robot(format!("tick log: {e}")))?;
        }
        Ok(tick)
    }

    fn damp(
        &mut self,
        io: &mut dyn RobotIo,
        state: Option<&RobotState>,
        reason: DampingReason,
    ) -> Result<Tick, RuntimeError> {
        if !matches!(self.phase, Phase::Damping(_)) {
            self.phase = Phase::Damping(reason);
        }
        let tick = Tick {
            phase: self.phase.clone(),
            frame: self.frame,
            command: JointCommand::damping(self.config.damping_kd),
            observation: None,
            action: None,
        };
        self.finish(io, state, tick)
    }

    /// One control tick.
    pub fn tick(
        &mut self,
        io: &mut dyn RobotIo,
        policy: &mut dyn Policy,
    ) -> Result<Tick, RuntimeError> {
        self.ticks += 1;
        let state = io.read()?;
        let now = io.now();
        let Some(s) = state.filter(|s| now.saturating_sub(s.stamp) <= self.config.stale_after)
        else {
            if self.phase == Phase::Waiting {
                // Before the first state: damping, and still waiting for one.
                let tick = Tick {
                    phase: Phase::Waiting,
                    frame: 0,
                    command: JointCommand::damping(self.config.damping_kd),
                    observation: None,
                    action: None,
                };
                return self.finish(io, None, tick);
            }
            return self.damp(io, None, DampingReason::Stale);
        };
        if let Phase::Damping(r) = &self.phase {
            let r = r.clone();
            return self.damp(io, Some(&s), r);
        }
        let tilt = (s.root_rot.inverse() * Vector3::z())
            .z
            .clamp(-1.0, 1.0)
            .acos();
        if !tilt.is_finite() || tilt > self.config.max_tilt {
            return self.damp(io, Some(&s), DampingReason::Fell);
        }
        let privileged = self.spec.observation.privileged();
        if privileged && (s.root_pos.is_none() || s.root_lin_vel.is_none()) {
            // A teacher observes the root's position and velocity: never guess them.
            let why = "the policy's observation needs the root position and velocity, and the \
                       robot reports none (a state estimator, or a simulator's \
                       rt/sportmodestate: --sport-state)";
            return self.damp(io, Some(&s), DampingReason::Policy(why.into()));
        }
        if self.phase == Phase::Waiting {
            self.phase = if self.ramp_ticks() > 0 {
                Phase::Ramp { k: 0, from: s.q }
            } else {
                Phase::Track
            };
        }
        let frames = self.reference.clip.frames();
        match self.phase.clone() {
            Phase::Ramp { k, from } => {
                let n = self.ramp_ticks();
                let to = self.reference.clip.q[0];
                let alpha = (k + 1) as f64 / n as f64;
                let target = std::array::from_fn(|i| from[i] + alpha * (to[i] - from[i]));
                let tick = Tick {
                    phase: self.phase.clone(),
                    frame: 0,
                    command: self.command(target),
                    observation: None,
                    action: None,
                };
                self.phase = if k + 1 >= n {
                    Phase::Track
                } else {
                    Phase::Ramp { k: k + 1, from }
                };
                self.finish(io, Some(&s), tick)
            }
            Phase::Track => {
                if !self.tracking {
                    self.align = self.alignment(&s);
                }
                let kin = self.kin(&s);
                if self.tracking {
                    self.obs
                        .push(&kin, &self.reference, self.frame, &self.last_action);
                } else {
                    self.obs.reset(&kin, &self.reference, self.frame);
                    self.tracking = true;
                }
                let row = self.row(&kin);
                let a = match policy.act(&row) {
                    Ok(a) if a.len() == G1_DOF && a.iter().all(|x| x.is_finite()) => a,
                    Ok(a) => {
                        let why = format!(
                            "{} actions, finite: {}",
                            a.len(),
                            a.iter().all(|x| x.is_finite())
                        );
                        return self.damp(io, Some(&s), DampingReason::Policy(why));
                    }
                    Err(e) => return self.damp(io, Some(&s), DampingReason::Policy(e)),
                };
                let base = match self.spec.base {
                    ActionBase::DefaultPos => self.spec.default_pos,
                    ActionBase::NextReference => {
                        self.reference.clip.q[(self.frame + 1).min(frames - 1)]
                    }
                };
                let scale = &self.spec.action_scale;
                let target = std::array::from_fn(|i| base[i] + scale[i] * a[i] as f64);
                self.last_action = std::array::from_fn(|i| a[i] as f64);
                let tick = Tick {
                    phase: Phase::Track,
                    frame: self.frame,
                    command: self.command(target),
                    observation: Some(row),
                    action: Some(a),
                };
                self.frame += 1;
                if self.frame + 1 >= frames {
                    self.phase = Phase::Hold;
                }
                self.finish(io, Some(&s), tick)
            }
            Phase::Hold => {
                let tick = Tick {
                    phase: Phase::Hold,
                    frame: self.frame,
                    command: self.command(self.reference.clip.q[frames - 1]),
                    observation: None,
                    action: None,
                };
                self.finish(io, Some(&s), tick)
            }
            Phase::Waiting | Phase::Damping(_) => unreachable!("handled above"),
        }
    }

    /// Stops: damping from now on (what Ctrl-C and SIGTERM call before the process exits).
    pub fn stop(&mut self, io: &mut dyn RobotIo) -> Result<Tick, RuntimeError> {
        self.phase = Phase::Damping(DampingReason::Stopped);
        self.damp(io, None, DampingReason::Stopped)
    }
}
