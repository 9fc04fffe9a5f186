//! The motion-tracking environment: one G1 following one reference clip per episode.
//!
//! Episode: reset at a sampled (motion, frame) with noised reference state initialization
//! (Table III), per-episode domain randomization (base mass, friction, motor strength, default
//! joint positions) and random pushes; the policy acts at 50 Hz (decimation 4 over 200 Hz physics)
//! with targets q* = q_default + δ + scale · a (or, with residual actions, q_ref(t + 1) + δ +
//! scale · a); termination on falls (root height, tilt, end-effector height or — as an option —
//! world-frame keybody deviation from the reference) and truncation at the motion's end.
//!
//! One reference shift: the vertical shift Δz that the start placement gives the robot (its
//! lowest point on the floor in stance frames) is carried by the reference for the whole episode
//! — rewards, observations, terminations, the assist target and the evaluation metrics all
//! compare the robot with the reference raised by Δz (`reference_lift`). Every random choice
//! comes from one per-episode seed and is recorded in [`EpisodeInfo`], so an episode replays
//! exactly. Frame alignment: after policy step k the robot is compared with reference frame
//! start + k (the reset state is frame start).

use std::sync::Arc;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::Serialize;
use vms_config::ObservationKind;
use vms_robot::{Robot, G1_DOF};

use crate::actuation::PdController;
use crate::obs::{LayoutParams, ObsLayouts};
use crate::obs_builder::{ObsBuilder, Writer};
use crate::reward::{regularizers, tracking_terms, RegInputs, RewardTerms};
use crate::state::KinState;
use crate::world::{G1World, WorldConfig};

pub use crate::reference::Reference;

pub use vms_config::eval::FallCauses;
pub use vms_config::{
    ActionMode, ActionScale, EnvConfig, GainSet, KeybodyTermination, Randomization, RsiNoise,
    Termination,
};

/// The observation layouts of an env config for a robot.
pub fn layouts(config: &EnvConfig, robot: &Robot) -> ObsLayouts {
    ObsLayouts::new(LayoutParams {
        horizon: config.horizon,
        history: config.history,
        keybodies: robot.keybodies.len(),
    })
}

/// The keybodies (indices into `Robot::keybodies`) of the end-effector-height termination: the
/// hands and the ankles.
pub fn end_effectors(robot: &Robot) -> Vec<usize> {
    robot
        .keybodies
        .iter()
        .enumerate()
        .filter(|(_, k)| k.name.ends_with("hand") || k.name.ends_with("ankle"))
        .map(|(i, _)| i)
        .collect()
}

/// Everything random about one episode (for exact replay).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeInfo {
    pub seed: u64,
    pub motion: usize,
    pub start_frame: usize,
    pub friction: f64,
    pub base_mass_offset: f64,
    pub motor_strength: [f64; G1_DOF],
    pub default_pos_offset: [f64; G1_DOF],
    /// (policy step, [Δv; Δω]) of every push so far (world frame; Δv_z = 0).
    pub pushes: Vec<(usize, [f64; 6])>,
}

/// Per-step tracking errors for evaluation (paper §IV metrics).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct TrackingErrors {
    /// Mean keybody position error relative to the root [mm].
    pub mpkpe_mm: f64,
    /// Mean joint position error [rad].
    pub mpjpe_rad: f64,
    /// Global root position error [mm].
    pub pos_mm: f64,
    /// Root linear velocity error [m/s].
    pub vel: f64,
    /// Mean world-frame keybody deviation mean_k ‖p^K − p^K_ref‖ [m] (the strict success
    /// criterion's measure; not one of the paper's four errors).
    pub keybody_dev_m: f64,
}

impl TrackingErrors {
    /// Names of [`TrackingErrors::values`], as metrics.csv and TensorBoard name them.
    pub const NAMES: [&'static str; 4] = ["mpkpe_mm", "mpjpe_rad", "pos_mm", "vel_mps"];

    /// [E_mpkpe, E_mpjpe, E_pos, E_vel] in [`TrackingErrors::NAMES`] order.
    pub fn values(&self) -> [f64; 4] {
        [self.mpkpe_mm, self.mpjpe_rad, self.pos_mm, self.vel]
    }

    pub fn between(robot: &KinState, reference: &KinState) -> TrackingErrors {
        let k = robot.keybody_pos_local.len().max(1) as f64;
        TrackingErrors {
            mpkpe_mm: 1000.0
                * robot
                    .keybody_pos_local
                    .iter()
                    .zip(&reference.keybody_pos_local)
                    .map(|(a, b)| (a - b).norm())
                    .sum::<f64>()
                / k,
            mpjpe_rad: robot
                .q
                .iter()
                .zip(&reference.q)
                .map(|(a, b)| (a - b).abs())
                .sum::<f64>()
                / G1_DOF as f64,
            pos_mm: 1000.0 * (robot.root_pos - reference.root_pos).norm(),
            vel: (robot.root_lin_vel - reference.root_lin_vel).norm(),
            keybody_dev_m: robot
                .keybody_pos
                .iter()
                .zip(&reference.keybody_pos)
                .map(|(a, b)| (a - b).norm())
                .sum::<f64>()
                / k,
        }
    }
}

/// What one policy step returns.
#[derive(Debug, Clone, PartialEq)]
pub struct StepResult {
    pub reward: f64,
    pub terms: RewardTerms,
    pub errors: TrackingErrors,
    /// Which termination thresholds this step exceeded.
    pub fall: FallCauses,
    /// Ended by the motion's end (bootstrap from the value).
    pub truncated: bool,
}

impl StepResult {
    /// Ended by a fall (no bootstrapping): some termination threshold was exceeded.
    pub fn terminated(&self) -> bool {
        self.fall.any()
    }
}

/// Time spent in this env since it was made.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EnvTiming {
    pub physics: std::time::Duration,
    pub reward: std::time::Duration,
    /// Building the observation rows (counted by `VecEnv::step`).
    pub observation: std::time::Duration,
    pub physics_steps: u64,
}

/// One environment.
pub struct TrackingEnv {
    pub timing: EnvTiming,
    robot: &'static Robot,
    refs: Arc<Vec<Reference>>,
    pub config: EnvConfig,
    world: G1World,
    pd: PdController,
    rng: ChaCha8Rng,
    pub episode: EpisodeInfo,
    /// Policy steps taken in this episode.
    pub step_count: usize,
    next_push: usize,
    default_pos: [f64; G1_DOF],
    last_q_vel: [f64; G1_DOF],
    last_torques: [f64; G1_DOF],
    state: KinState,
    /// a_{t−1}, the K-step history and the observation rows.
    obs: ObsBuilder,
    fk_buf: Vec<Isometry3<f64>>,
    /// s of the assistive root wrench (`vms_config::assist`): set by the learner's curriculum
    /// during training, 0 (off) otherwise.
    pub assist_scale: f64,
    /// s of the termination curriculum (`runner.termination_curriculum`): the termination
    /// thresholds are multiplied by 1 + s; set by the learner during training, 0 otherwise.
    pub termination_slack: f64,
    /// Δz: how far the start placement moved the root above the reference frame's root [m];
    /// the reference the episode is compared with carries the same shift throughout.
    reference_lift: f64,
    /// Indices into the keybodies of the end effectors (hands, ankles) of the
    /// end-effector-height termination.
    end_effectors: Vec<usize>,
    /// scale_j of q*_j = b_j + scale_j · a_j (`env.action_scale`).
    action_scale: [f64; G1_DOF],
}

fn uniform(rng: &mut ChaCha8Rng, r: [f64; 2]) -> f64 {
    if r[1] > r[0] {
        rng.random_range(r[0]..r[1])
    } else {
        r[0]
    }
}

impl TrackingEnv {
    pub fn new(
        robot: &'static Robot,
        refs: Arc<Vec<Reference>>,
        config: EnvConfig,
        seed: u64,
    ) -> TrackingEnv {
        assert!(!refs.is_empty(), "at least one reference motion");
        let layouts = layouts(&config, robot);
        let world = G1World::new(
            robot,
            &WorldConfig {
                engine: config.engine,
                solver_iterations: config.solver_iterations,
                pgs_sweeps: config.pgs_sweeps,
                ..Default::default()
            },
        );
        let gains = crate::hold::gains_of(config.gains, robot);
        let action_scale = crate::actuation::action_scale(config.action_scale, robot, &gains);
        let pd = PdController::new(robot, gains);
        let state = refs[0].frame(0);
        let mut env = TrackingEnv {
            timing: EnvTiming::default(),
            robot,
            refs,
            config,
            world,
            pd,
            rng: ChaCha8Rng::seed_from_u64(seed),
            episode: EpisodeInfo {
                seed,
                motion: 0,
                start_frame: 0,
                friction: 1.0,
                base_mass_offset: 0.0,
                motor_strength: [1.0; G1_DOF],
                default_pos_offset: [0.0; G1_DOF],
                pushes: Vec::new(),
            },
            step_count: 0,
            next_push: usize::MAX,
            default_pos: robot.default_pose(),
            last_q_vel: [0.0; G1_DOF],
            last_torques: [0.0; G1_DOF],
            state,
            obs: ObsBuilder::new(layouts),
            fk_buf: vec![Isometry3::identity(); robot.model.links.len()],
            assist_scale: 0.0,
            termination_slack: 0.0,
            reference_lift: 0.0,
            end_effectors: end_effectors(robot),
            action_scale,
        };
        env.reset(seed);
        env
    }

    pub fn reference(&self) -> &Reference {
        &self.refs[self.episode.motion]
    }

    /// How many reference motions the env draws its episodes from.
    pub fn motions(&self) -> usize {
        self.refs.len()
    }

    /// The reference frame the robot is compared with now.
    pub fn frame(&self) -> usize {
        self.episode.start_frame + self.step_count
    }

    /// Starts an episode from `seed`: samples the motion, start frame, randomization and RSI noise.
    pub fn reset(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        let motion = self.rng.random_range(0..self.refs.len());
        let frames = self.refs[motion].clip.frames();
        let start_frame = self.rng.random_range(0..frames.saturating_sub(2).max(1));
        self.begin(seed, motion, start_frame);
    }

    /// Starts an episode of `motion` at `start_frame` (evaluation: frame 0 of every clip); the
    /// randomization and RSI noise still come from `seed`. Errors when the motion or frame does
    /// not exist, or the clip is too short to take a step (fewer than 2 frames).
    pub fn reset_at(
        &mut self,
        seed: u64,
        motion: usize,
        start_frame: usize,
    ) -> Result<(), crate::SimError> {
        let Some(r) = self.refs.get(motion) else {
            return Err(crate::SimError::Episode(format!(
                "motion {motion} of {}",
                self.refs.len()
            )));
        };
        if start_frame + 1 >= r.clip.frames() {
            return Err(crate::SimError::Episode(format!(
                "start frame {start_frame} of `{}` ({} frames): no step left",
                r.clip.name,
                r.clip.frames()
            )));
        }
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.begin(seed, motion, start_frame);
        Ok(())
    }

    fn begin(&mut self, seed: u64, motion: usize, start_frame: usize) {
        let dr = self.config.randomization.clone();
        let (friction, base_mass_offset, motor_strength, default_pos_offset) = if dr.enabled {
            (
                uniform(&mut self.rng, dr.friction),
                uniform(&mut self.rng, dr.base_mass),
                std::array::from_fn(|_| uniform(&mut self.rng, dr.motor_strength)),
                std::array::from_fn(|_| uniform(&mut self.rng, dr.default_pos)),
            )
        } else {
            (1.0, 0.0, [1.0; G1_DOF], [0.0; G1_DOF])
        };
        self.episode = EpisodeInfo {
            seed,
            motion,
            start_frame,
            friction,
            base_mass_offset,
            motor_strength,
            default_pos_offset,
            pushes: Vec::new(),
        };
        self.world.set_friction(friction);
        self.world.set_base_mass_offset(base_mass_offset);
        self.pd.strength = motor_strength;
        let nominal = self.robot.default_pose();
        self.default_pos = std::array::from_fn(|i| nominal[i] + default_pos_offset[i]);
        self.step_count = 0;
        self.next_push = if dr.enabled {
            self.push_delay()
        } else {
            usize::MAX
        };
        // Noised reference state initialization.
        let r = self.refs[motion].frame(start_frame);
        let n = self.config.rsi.clone();
        let mut g = |s: f64| {
            if s > 0.0 {
                Normal::new(0.0, s)
                    .expect("finite std")
                    .sample(&mut self.rng)
            } else {
                0.0
            }
        };
        let (lo, hi) = self.robot.joint_limits();
        let q: [f64; G1_DOF] =
            std::array::from_fn(|i| (r.q[i] + g(n.joint_pos)).clamp(lo[i], hi[i]));
        let pos = r.root_pos + Vector3::new(g(n.root_pos), g(n.root_pos), g(n.root_pos));
        let rot = UnitQuaternion::from_scaled_axis(Vector3::new(
            g(n.root_rot),
            g(n.root_rot),
            g(n.root_rot),
        )) * r.root_rot;
        let v = r.root_lin_vel + Vector3::new(g(n.root_vel), g(n.root_vel), g(n.root_vel));
        let w =
            r.root_ang_vel + Vector3::new(g(n.root_ang_vel), g(n.root_ang_vel), g(n.root_ang_vel));
        let mut root = Isometry3::from_parts(Translation3::from(pos), rot);
        self.refs[motion].place(start_frame, self.robot, &mut root, &q, &mut self.fk_buf);
        self.reference_lift = root.translation.z - r.root_pos.z;
        self.obs.set_reference_lift(self.reference_lift);
        self.world
            .set_state(&root, &q, &[v.x, v.y, v.z, w.x, w.y, w.z], &r.q_vel);
        self.last_torques = [0.0; G1_DOF];
        self.state = self.read_state();
        self.last_q_vel = self.state.q_vel;
        let r = &self.refs[motion];
        self.obs.reset(&self.state, r, start_frame);
    }

    fn push_delay(&mut self) -> usize {
        let s = uniform(&mut self.rng, self.config.randomization.push_interval_s);
        self.step_count + (s / self.config.policy_dt()).round().max(1.0) as usize
    }

    fn read_state(&mut self) -> KinState {
        let root = self.world.root_pose();
        let (v, w) = self.world.root_twist();
        let (q, qd) = self.world.joint_state();
        KinState::from_robot(self.robot, &root, v, w, q, qd, &mut self.fk_buf)
    }

    /// The robot's current kinematic state.
    pub fn robot_state(&self) -> &KinState {
        &self.state
    }

    /// The reference frames the goal previews at the current frame t: t + 1 … t + H (each
    /// clamped to the clip's last frame when read).
    pub fn goal_frames(&self) -> std::ops::RangeInclusive<usize> {
        self.frame() + 1..=self.frame() + self.config.horizon
    }

    /// The segment-reward window after a step that reached frame t: t … t + H − 1, exactly the
    /// frames the observation before the step previewed (its `goal_frames`); the first is the
    /// current frame, which the step-wise terms use alone.
    pub fn reward_window_frames(&self) -> std::ops::Range<usize> {
        self.frame()..self.frame() + self.config.horizon.max(1)
    }

    /// Δz: the vertical shift of the reference this episode is compared with [m] (the start
    /// placement's; 0 for a start exactly on a grounded reference frame).
    pub fn reference_lift(&self) -> f64 {
        self.reference_lift
    }

    /// Reference frame `t` as this episode tracks it: raised by [`Self::reference_lift`].
    pub fn reference_frame(&self, t: usize) -> KinState {
        let mut k = self.reference().frame(t);
        k.lift(self.reference_lift);
        k
    }

    /// The reference states of `reward_window_frames` (clamped at the clip's end), shifted.
    fn window(&self) -> Vec<KinState> {
        self.reward_window_frames()
            .map(|t| self.reference_frame(t))
            .collect()
    }

    /// A kinematic step for evaluation checks: instead of simulating, the robot is set to the
    /// reference frame `frame() + 1 + shift` (clamped to the clip; as this episode carries it)
    /// and the step is scored as a policy step with a zero action. `shift = 0` replays the reference (zero tracking errors
    /// when frames are aligned); `shift = 1` is an off-by-one trajectory with known errors.
    pub fn step_replay(&mut self, shift: isize) -> StepResult {
        let last = self.reference().clip.frames() as isize - 1;
        let t = (self.frame() as isize + 1 + shift).clamp(0, last) as usize;
        let r = self.reference_frame(t);
        let v = r.root_twist6();
        self.world.set_state(&r.root_pose(), &r.q, &v, &r.q_vel);
        self.last_torques = [0.0; G1_DOF];
        self.finish_step(&[0.0; G1_DOF])
    }

    /// The action whose PD targets are the next reference frame's joint positions,
    /// a_j = (q_ref,j(t + 1) − q_default,j − δ_j) / scale_j: PD tracking of the reference joints with no
    /// feedback on the root or balance, the baseline a tracking policy has to improve on.
    /// With `action = "residual"` it is −δ / scale (zero without randomization).
    pub fn reference_action(&self) -> [f64; G1_DOF] {
        let q = self.next_reference_joints();
        let b = self.action_base();
        std::array::from_fn(|i| (q[i] - b[i]) / self.action_scale[i])
    }

    /// scale_j of the joint targets q*_j = b_j + scale_j · a_j (`env.action_scale`).
    pub fn action_scale(&self) -> &[f64; G1_DOF] {
        &self.action_scale
    }

    /// q_ref(t + 1): the joints of the next reference frame. Only the joints of the frame
    /// (clamped to the clip, as `Reference::frame` clamps): this runs for every env at every
    /// collected step.
    fn next_reference_joints(&self) -> &[f64; G1_DOF] {
        let clip = &self.reference().clip;
        &clip.q[(self.frame() + 1).min(clip.frames() - 1)]
    }

    /// The base b of the joint targets q* = b + scale · a (`ActionMode`): q_default + δ, or
    /// q_ref(t + 1) + δ for residual actions.
    pub fn action_base(&self) -> [f64; G1_DOF] {
        match self.config.action {
            ActionMode::Absolute => self.default_pos,
            ActionMode::Residual => {
                let q = self.next_reference_joints();
                let delta = &self.episode.default_pos_offset;
                std::array::from_fn(|i| q[i] + delta[i])
            }
        }
    }

    /// Where the assist pulls the pelvis during the next policy step: the root of the next
    /// reference frame (clamped to the clip), lifted as the episode's start was.
    fn assist_target(&self) -> crate::assist::RootTarget {
        let r = self.reference();
        let t = (self.frame() + 1).min(r.clip.frames() - 1);
        crate::assist::RootTarget {
            pos: r.clip.root_pos[t] + Vector3::new(0.0, 0.0, self.reference_lift),
            rot: r.clip.root_rot[t],
            lin_vel: r.track.root_lin_vel[t],
            ang_vel: r.track.root_ang_vel[t],
        }
    }

    /// One policy step with action a (23 values).
    pub fn step(&mut self, action: &[f64; G1_DOF]) -> StepResult {
        if self.step_count == self.next_push {
            let (pv, pw) = (
                self.config.randomization.push_vel,
                self.config.randomization.push_ang_vel,
            );
            let mut kick = [0.0; 6];
            for (k, x) in kick.iter_mut().enumerate() {
                *x = match k {
                    0 | 1 => self.rng.random_range(-pv..=pv),
                    2 => 0.0,
                    _ => self.rng.random_range(-pw..=pw),
                };
            }
            self.world.push_root(
                Vector3::new(kick[0], kick[1], kick[2]),
                Vector3::new(kick[3], kick[4], kick[5]),
            );
            self.episode.pushes.push((self.step_count, kick));
            self.next_push = self.push_delay();
        }
        let base = self.action_base();
        let target: [f64; G1_DOF] =
            std::array::from_fn(|i| base[i] + self.action_scale[i] * action[i]);
        let assist = (self.assist_scale > 0.0).then(|| self.assist_target());
        let t0 = std::time::Instant::now();
        for _ in 0..self.config.decimation {
            let (q, qd) = self.world.joint_state();
            let tau = self.pd.torques(&target, &q, &qd);
            self.world.apply_joint_torques(&tau);
            if let Some(goal) = &assist {
                let (v, w) = self.world.root_twist();
                let (f, t) = crate::assist::root_wrench(
                    &self.config.assist,
                    self.assist_scale,
                    goal,
                    &self.world.root_pose(),
                    &v,
                    &w,
                );
                self.world.apply_root_wrench(f, t);
            }
            self.world.step();
            self.last_torques = tau;
        }
        self.timing.physics += t0.elapsed();
        self.timing.physics_steps += self.config.decimation as u64;
        self.finish_step(action)
    }

    /// After the world has moved one policy step: the new state, rewards, errors, termination.
    fn finish_step(&mut self, action: &[f64; G1_DOF]) -> StepResult {
        let t1 = std::time::Instant::now();
        self.step_count += 1;
        self.state = self.read_state();
        let refs = self.window();
        let mut terms = tracking_terms(&self.config.reward, &self.state, &refs);
        let dt = self.config.policy_dt();
        let q_acc: [f64; G1_DOF] =
            std::array::from_fn(|i| (self.state.q_vel[i] - self.last_q_vel[i]) / dt);
        let (lo, hi) = self.robot.joint_limits();
        let effort = self.pd.effort;
        let ankles = [
            self.robot.keybodies.len() - 2,
            self.robot.keybodies.len() - 1,
        ];
        let foot_vel_xy = ankles.map(|k| self.state.keybody_lin_vel[k].xy().norm());
        let foot_contact = self.foot_contacts();
        regularizers(
            &self.config.reward,
            &self.state,
            &RegInputs {
                action,
                last_action: self.obs.last_action(),
                torques: &self.last_torques,
                effort: &effort,
                lower: &lo,
                upper: &hi,
                q_acc: &q_acc,
                foot_vel_xy,
                foot_contact,
            },
            &mut terms,
        );
        let r = &self.config.reward;
        let reward = terms.total(r) * if r.scale_by_dt { dt } else { 1.0 };
        let errors = TrackingErrors::between(&self.state, &refs[0]);
        self.last_q_vel = self.state.q_vel;
        self.obs.push(
            &self.state,
            &self.refs[self.episode.motion],
            self.frame(),
            action,
        );
        let fall = self.fall_causes(&refs[0]);
        let terminated = fall.any();
        let truncated = !terminated && self.frame() + 1 >= self.reference().clip.frames();
        self.timing.reward += t1.elapsed();
        StepResult {
            reward,
            terms,
            errors,
            fall,
            truncated,
        }
    }

    /// Feet touching the ground: the sole's lowest point within 1 cm of it.
    pub fn foot_contacts(&self) -> [bool; 2] {
        self.robot.feet.map(|f| {
            let link = &self.robot.model.links[f];
            link.collisions
                .iter()
                .map(|c| c.lowest_z(&self.fk_buf[f]))
                .fold(f64::INFINITY, f64::min)
                < 0.01
        })
    }

    /// The termination thresholds (widened by 1 + `termination_slack`) the current state
    /// exceeds against reference state `r` (shifted as the episode carries it).
    fn fall_causes(&self, r: &KinState) -> FallCauses {
        let t = &self.config.termination;
        let widen = 1.0 + self.termination_slack;
        let s = &self.state;
        let up = |q: &UnitQuaternion<f64>| (q.inverse() * Vector3::z()).z;
        FallCauses {
            root_height: (s.root_pos.z - r.root_pos.z).abs() > widen * t.root_height_dev,
            tilt: (up(&s.root_rot) - up(&r.root_rot)).abs() > widen * t.tilt_dev,
            keybody: t.keybody == KeybodyTermination::World
                && s.keybody_pos
                    .iter()
                    .zip(&r.keybody_pos)
                    .any(|(a, b)| (a - b).norm() > widen * t.keybody_dev),
            end_effector: t.keybody == KeybodyTermination::EndEffectorHeight
                && self.end_effectors.iter().any(|&k| {
                    (s.keybody_pos[k].z - r.keybody_pos[k].z).abs()
                        > widen * t.end_effector_height_dev
                }),
            non_finite: !s.root_pos.iter().all(|x| x.is_finite()),
        }
    }

    /// The observation layouts of this env.
    pub fn layouts(&self) -> &ObsLayouts {
        self.obs.layouts()
    }

    /// Writes the teacher observation [s_tea, g_tea] into `out` (cleared first).
    pub fn teacher_obs(&self, out: &mut Vec<f32>) {
        self.obs
            .teacher_obs(&self.state, self.reference(), self.frame(), out);
    }

    /// Writes the critic observation [s_tea, g_tea, privileged] into `out`.
    pub fn critic_obs(&self, out: &mut Vec<f32>) {
        self.teacher_obs(out);
        let e = &self.episode;
        let contacts = self.foot_contacts();
        let mut w = Writer::new(out, &self.layouts().critic_privileged);
        w.put("friction", [e.friction]);
        w.put("base_mass_offset", [e.base_mass_offset]);
        w.put("motor_strength", e.motor_strength);
        w.put("default_pos_offset", e.default_pos_offset);
        w.put("root_height", [self.state.root_pos.z]);
        w.put("foot_contact", contacts.map(|c| c as u8 as f64));
        w.done();
    }

    /// Writes the K-step proprioceptive history [s_{t−K+1} … s_t] (oldest first; the student
    /// state, what the history encoder reads) into `out` (cleared first).
    pub fn history_obs(&self, out: &mut Vec<f32>) {
        self.obs.history_obs(out);
    }

    /// Writes the teacher observation with the K-step history behind it, [s_tea, g_tea, h]
    /// (the row of a teacher with a history encoder), into `out`.
    pub fn teacher_history_obs(&self, out: &mut Vec<f32>) {
        self.obs
            .teacher_history_obs(&self.state, self.reference(), self.frame(), out);
    }

    /// Writes the student observation [s_stu (K steps, oldest first), g_stu] into `out`.
    pub fn student_obs(&self, out: &mut Vec<f32>) {
        self.obs.student_obs(self.reference(), self.frame(), out);
    }

    /// Writes the row of observation `kind` into `out` (cleared first).
    pub fn observation(&self, kind: ObservationKind, out: &mut Vec<f32>) {
        match kind {
            ObservationKind::Teacher => self.teacher_obs(out),
            ObservationKind::TeacherHistory => self.teacher_history_obs(out),
            ObservationKind::Student => self.student_obs(out),
        }
    }

    /// The simulated world (for tools and tests).
    pub fn world(&self) -> &G1World {
        &self.world
    }

    /// Applied torques of the last physics step.
    pub fn last_torques(&self) -> &[f64; G1_DOF] {
        &self.last_torques
    }
}
