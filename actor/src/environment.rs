//! What `collect` needs from a batch of environments, and its implementation for the G1
//! tracking envs ([`SimEnv`] over `vms_sim::VecEnv`). Other tasks (the learner's tests) bring
//! their own.

use vms_robot::G1_DOF;
use vms_sim::env::TrackingErrors;
use vms_sim::reward::RewardTerms;
use vms_sim::vec_env::VecEnv;

/// The random choices of one env's current episode (for exact replay).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EpisodeRecord {
    pub seed: u64,
    pub motion: usize,
    pub motion_name: String,
    pub start_frame: usize,
    pub friction: f64,
    pub base_mass_offset: f64,
    pub motor_strength: Vec<f64>,
    pub default_pos_offset: Vec<f64>,
}

#[derive(Debug, Clone, Default)]
pub struct StepBatch {
    pub rewards: Vec<f32>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    /// The mean of each named reward term over the envs.
    pub terms: Vec<(String, f64)>,
    /// The mean of each named tracking error over the envs (E_mpkpe, … of the step; empty for
    /// tasks without a reference).
    pub errors: Vec<(String, f64)>,
    /// CPU time of the step's phases, summed over the envs (zero where not measured).
    pub phases: vms_sim::vec_env::PhaseTimes,
}

pub trait Environment {
    fn num_envs(&self) -> usize;
    fn actor_dim(&self) -> usize;
    /// The critic observation; its first `actor_dim` values are the actor observation.
    fn critic_dim(&self) -> usize;
    fn action_dim(&self) -> usize;
    /// Hash of the observation layouts.
    fn layout_hash(&self) -> String;
    /// Raw critic observations, N × critic_dim.
    fn critic_obs(&self) -> Vec<f32>;
    /// Steps every env (auto-resetting finished ones).
    fn step(&mut self, actions: &[f32]) -> StepBatch;
    /// Sets the factor s on the regularization penalties.
    fn set_penalty_scale(&mut self, scale: f64);
    /// Sets the scale s of the assistive root wrench (tasks without one ignore it).
    fn set_assist_scale(&mut self, _scale: f64) {}
    /// Sets the termination curriculum's slack s: thresholds × (1 + s) (tasks without
    /// terminations ignore it).
    fn set_termination_slack(&mut self, _slack: f64) {}
    /// Per clip, the probability that an episode starts in it (empty where not known).
    fn sampling(&self) -> Vec<(String, f64)> {
        Vec::new()
    }
    /// The current episode of env `env` (after any auto-reset).
    fn episode(&self, _env: usize) -> EpisodeRecord {
        EpisodeRecord::default()
    }
    /// Every env's K-step proprioceptive history, N × K·F (oldest step first; refilled with K
    /// copies of the first step on reset), for a policy with a history encoder; empty where
    /// the task has none.
    fn history(&self) -> Vec<f32> {
        Vec::new()
    }
    /// Every env's reference action a_ref (the action whose PD targets are the next reference
    /// frame's joints), N × action_dim, the label of the imitation term; empty where the task
    /// has none.
    fn reference_actions(&self) -> Vec<f32> {
        Vec::new()
    }
    /// Env `env`'s state now, as the live viewer draws it (None for tasks without a robot to
    /// draw); the collector fills in the step's reward and ending.
    fn view_step(&self, _env: usize) -> Option<vms_proto::ViewStep> {
        None
    }
}

/// The G1 tracking envs.
pub struct SimEnv(pub VecEnv);

impl Environment for SimEnv {
    fn num_envs(&self) -> usize {
        self.0.len()
    }
    fn actor_dim(&self) -> usize {
        self.0.envs[0].layouts().teacher_dim()
    }
    fn critic_dim(&self) -> usize {
        self.0.envs[0].layouts().critic_dim()
    }
    fn action_dim(&self) -> usize {
        G1_DOF
    }
    fn layout_hash(&self) -> String {
        self.0.envs[0].layouts().hash()
    }
    fn critic_obs(&self) -> Vec<f32> {
        self.0.critic_obs()
    }
    fn set_penalty_scale(&mut self, scale: f64) {
        self.0.set_penalty_scale(scale);
    }
    fn set_assist_scale(&mut self, scale: f64) {
        self.0.set_assist_scale(scale);
    }
    fn set_termination_slack(&mut self, slack: f64) {
        self.0.set_termination_slack(slack);
    }
    fn step(&mut self, actions: &[f32]) -> StepBatch {
        let phases = self.0.step(actions);
        let m = self.0.mean_terms();
        let mut terms: Vec<(String, f64)> = RewardTerms::NAMES
            .iter()
            .zip(m.values())
            .map(|(n, v)| (n.to_string(), v))
            .collect();
        // Σ w_i r_i over the six tracking terms (per step, before Δt scaling).
        terms.push((
            "tracking_reward".into(),
            m.tracking_total(&self.0.envs[0].config.reward),
        ));
        let errors = TrackingErrors::NAMES
            .iter()
            .zip(self.0.mean_errors())
            .map(|(n, v)| (n.to_string(), v))
            .collect();
        StepBatch {
            rewards: self.0.rewards(),
            terminated: self.0.terminated(),
            truncated: self.0.truncated(),
            terms,
            errors,
            phases,
        }
    }
    fn sampling(&self) -> Vec<(String, f64)> {
        self.0.sampling_weights()
    }
    fn history(&self) -> Vec<f32> {
        self.0.history_obs()
    }
    fn reference_actions(&self) -> Vec<f32> {
        self.0.reference_actions()
    }
    fn view_step(&self, env: usize) -> Option<vms_proto::ViewStep> {
        let e = self.0.envs.get(env)?;
        let s = e.robot_state();
        let t = e.frame();
        let r = e.reference();
        let f = e.reference_frame(t);
        let err = TrackingErrors::between(s, &f);
        let v3 = |v: &nalgebra::Vector3<f64>| v.iter().map(|&x| x as f32).collect();
        let q4 = |q: &nalgebra::UnitQuaternion<f64>| q.coords.iter().map(|&x| x as f32).collect();
        let joints = |q: &[f64; G1_DOF]| q.iter().map(|&x| x as f32).collect();
        Some(vms_proto::ViewStep {
            root_pos: v3(&s.root_pos),
            root_quat_xyzw: q4(&s.root_rot),
            dof_pos: joints(&s.q),
            ref_frame: t as u32,
            ref_root_pos: v3(&f.root_pos),
            ref_root_quat_xyzw: q4(&f.root_rot),
            ref_dof_pos: joints(&f.q),
            mpkpe_mm: err.mpkpe_mm as f32,
            mpjpe_rad: err.mpjpe_rad as f32,
            pos_mm: err.pos_mm as f32,
            clip: r.clip.name.clone(),
            clip_frames: r.clip.frames() as u32,
            ..Default::default()
        })
    }
    fn episode(&self, env: usize) -> EpisodeRecord {
        let e = &self.0.envs[env];
        let ep = &e.episode;
        EpisodeRecord {
            seed: ep.seed,
            motion: ep.motion,
            motion_name: e.reference().clip.name.clone(),
            start_frame: ep.start_frame,
            friction: ep.friction,
            base_mass_offset: ep.base_mass_offset,
            motor_strength: ep.motor_strength.to_vec(),
            default_pos_offset: ep.default_pos_offset.to_vec(),
        }
    }
}
