//! Rollout storage: T steps × N envs of observations, actions, log-probabilities, values,
//! rewards and episode ends, and the generalized advantage estimate.

/// GAE(γ, λ) over T steps × N envs (row-major by step). Time-outs are handled by the caller
/// (rsl_rl style: the reward of a truncated step already includes γ V(s_T)); `dones` marks every
/// episode end. Returns (advantages Â, returns R = Â + V).
///
/// δ_t = r_t + γ (1 − d_t) V_{t+1} − V_t,   Â_t = δ_t + γ λ (1 − d_t) Â_{t+1}
pub fn gae(
    rewards: &[f32],
    values: &[f32],
    dones: &[bool],
    last_values: &[f32],
    gamma: f32,
    lambda: f32,
) -> (Vec<f32>, Vec<f32>) {
    let n = last_values.len();
    let t_len = rewards.len() / n.max(1);
    let mut adv = vec![0.0f32; rewards.len()];
    let mut next_adv = vec![0.0f32; n];
    for t in (0..t_len).rev() {
        for e in 0..n {
            let i = t * n + e;
            let next_value = if t + 1 < t_len {
                values[i + n]
            } else {
                last_values[e]
            };
            let not_done = if dones[i] { 0.0 } else { 1.0 };
            let delta = rewards[i] + gamma * not_done * next_value - values[i];
            next_adv[e] = delta + gamma * lambda * not_done * next_adv[e];
            adv[i] = next_adv[e];
        }
    }
    let ret = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, ret)
}

/// One PPO batch. Vectors are row-major (step, env, feature).
#[derive(Debug, Clone, Default)]
pub struct RolloutStorage {
    pub steps: usize,
    pub envs: usize,
    pub actor_dim: usize,
    pub critic_dim: usize,
    pub action_dim: usize,
    pub actor_obs: Vec<f32>,
    pub critic_obs: Vec<f32>,
    pub actions: Vec<f32>,
    /// log π_old(a | s).
    pub log_probs: Vec<f32>,
    /// μ_old and σ_old of the behaviour policy (for the KL).
    pub means: Vec<f32>,
    pub stds: Vec<f32>,
    /// V_old(s).
    pub values: Vec<f32>,
    pub rewards: Vec<f32>,
    pub dones: Vec<bool>,
    pub advantages: Vec<f32>,
    pub returns: Vec<f32>,
    /// a_ref, the imitation term's labels (rows × action_dim; empty without the term).
    pub reference_actions: Vec<f32>,
    /// Where only the first rows are the behaviour policy's own transitions (the rest their
    /// mirrors, `ppo.symmetry`): how many. The KL that adapts the learning rate is theirs alone
    /// (rsl_rl), since the mirrors' μ_old is the mirror of another state's mean. None: all.
    pub kl_rows: Option<usize>,
}

impl RolloutStorage {
    pub fn new(
        steps: usize,
        envs: usize,
        actor_dim: usize,
        critic_dim: usize,
        action_dim: usize,
    ) -> Self {
        RolloutStorage {
            steps,
            envs,
            actor_dim,
            critic_dim,
            action_dim,
            ..Default::default()
        }
    }

    pub fn clear(&mut self) {
        for v in [
            &mut self.actor_obs,
            &mut self.critic_obs,
            &mut self.actions,
            &mut self.log_probs,
            &mut self.means,
            &mut self.stds,
            &mut self.values,
            &mut self.rewards,
            &mut self.advantages,
            &mut self.returns,
            &mut self.reference_actions,
        ] {
            v.clear();
        }
        self.dones.clear();
    }

    /// Transitions stored so far.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }
    pub fn is_full(&self) -> bool {
        self.len() == self.steps * self.envs
    }

    /// Computes advantages (normalized over the batch) and returns.
    pub fn compute_returns(&mut self, last_values: &[f32], gamma: f32, lambda: f32) {
        let (adv, ret) = gae(
            &self.rewards,
            &self.values,
            &self.dones,
            last_values,
            gamma,
            lambda,
        );
        let n = adv.len().max(1) as f32;
        let mean = adv.iter().sum::<f32>() / n;
        let std = (adv.iter().map(|a| (a - mean).powi(2)).sum::<f32>() / n).sqrt();
        self.advantages = adv.iter().map(|a| (a - mean) / (std + 1e-8)).collect();
        self.returns = ret;
    }
}
