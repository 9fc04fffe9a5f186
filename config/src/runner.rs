//! The training loop's settings (`[runner]`) and the penalty curriculum (after humanoidverse /
//! PBHC): the regularization penalties start scaled down by s₀ so that an untrained policy is
//! rewarded for staying alive, and the scale s follows how many of the recent episodes (the last
//! 100) end by time-out — the clip's end — rather than by termination, f_timeout:
//! s ← s · (1 + δ) if f_timeout > f_up, s ← s · (1 − δ) if f_timeout < f_down, clamped to
//! [s_min, s_max]. A perfect tracker reaches f_timeout = 1 on any dataset, however short its clips
//! and wherever its episodes start (the humanoidverse level, a mean episode length in steps, is
//! out of reach of episodes that end with clips shorter than it). Updated once per iteration; s
//! is saved in checkpoints with the rest of the runner state.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunnerConfig {
    /// Steps per env per iteration (T).
    pub steps_per_env: usize,
    pub iterations: usize,
    /// Save a checkpoint every this many iterations (and at the end).
    pub save_every: usize,
    pub seed: u64,
    pub penalty_curriculum: PenaltyCurriculum,
    /// Where the networks run: `cpu`, or `cuda:N` in a build with the `cuda` feature.
    pub device: String,
    /// σ, the policy lag `vms train` takes (as the service's `max_lag`): 0 on-policy, the
    /// collection waiting for each update; 1 collects batch k + 1 with version k while the
    /// update of batch k runs, so that both proceed at once. PPO's ratio uses the behaviour
    /// policy's log-probabilities either way. At most 4.
    pub max_lag: u32,
    /// The assistive root wrench's annealing rule (off by default; `vms_config::assist`).
    pub assist: crate::AssistCurriculum,
    /// The termination curriculum (off by default): the env's termination thresholds
    /// (`[env.termination]`) widened by the factor 1 + s, s annealed toward 0 as the policy
    /// completes its clips. Evaluation, curation, export and deployment use the thresholds as
    /// they are.
    pub termination_curriculum: TerminationCurriculum,
}

impl RunnerConfig {
    /// The three curricula where a run starts them: [penalty factor s, assist scale,
    /// termination slack] (the learner's first policy version, the Python env's first episode).
    pub fn initial_curricula(&self) -> [f64; 3] {
        [
            self.penalty_curriculum.initial,
            self.assist.start(),
            self.termination_curriculum.start(),
        ]
    }
}

/// The termination curriculum's rule (`[runner.termination_curriculum]`): the leniency s of the
/// termination thresholds, which the env multiplies by 1 + s (s₀ = `initial` = 1 by default:
/// twice as lenient at the start).
pub type TerminationCurriculum = crate::AnnealedScale;

impl Default for RunnerConfig {
    fn default() -> Self {
        RunnerConfig {
            steps_per_env: 24,
            iterations: 1000,
            save_every: 100,
            seed: 1,
            penalty_curriculum: PenaltyCurriculum::default(),
            device: "cpu".into(),
            max_lag: 0,
            assist: crate::AssistCurriculum::default(),
            termination_curriculum: TerminationCurriculum::default(),
        }
    }
}

/// The penalty curriculum of the public G1 trackers (humanoidverse / PBHC): the regularization
/// penalties start scaled down by s₀ so that an untrained policy is rewarded for staying alive,
/// and the scale s follows the fraction f of recent episodes that ended by time-out (the clip's
/// end, not a fall): s ← s · (1 + δ) if f > f_up, s ← s · (1 − δ) if f < f_down, clamped to
/// [s_min, s_max]. The learner applies it once per iteration (`vms_learner::PpoStage`) and
/// saves s in its checkpoints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PenaltyCurriculum {
    /// Off: the scale stays at `initial`.
    pub enabled: bool,
    /// s₀.
    pub initial: f64,
    pub min: f64,
    pub max: f64,
    /// f_down: below this fraction of recent episodes ending by time-out, penalties soften.
    pub timeout_down: f64,
    /// f_up: above this fraction, penalties harden.
    pub timeout_up: f64,
    /// δ, the relative change per iteration.
    pub degree: f64,
    /// The former levels (a mean episode length in steps), still read from older configs and
    /// checkpoints so that they load, and ignored.
    #[serde(default, skip_serializing)]
    pub level_down: Option<f64>,
    #[serde(default, skip_serializing)]
    pub level_up: Option<f64>,
}

impl Default for PenaltyCurriculum {
    fn default() -> Self {
        PenaltyCurriculum {
            enabled: true,
            initial: 0.1,
            // Above 0: the rule is multiplicative, and a scale that reached 0 could never rise.
            min: 0.01,
            max: 1.0,
            timeout_down: 0.5,
            timeout_up: 0.8,
            degree: 0.02,
            level_down: None,
            level_up: None,
        }
    }
}

impl PenaltyCurriculum {
    /// The next scale given the current one and the fraction of recent episodes that ended by
    /// time-out (NaN: no episode ended yet, the scale is kept).
    pub fn next(&self, scale: f64, timeout_fraction: f64) -> f64 {
        if !self.enabled || timeout_fraction.is_nan() {
            return scale;
        }
        let s = if timeout_fraction > self.timeout_up {
            scale * (1.0 + self.degree)
        } else if timeout_fraction < self.timeout_down {
            scale * (1.0 - self.degree)
        } else {
            scale
        };
        s.clamp(self.min, self.max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_follows_the_timeout_fraction_within_bounds() {
        let c = PenaltyCurriculum::default();
        assert_eq!(c.next(0.1, 0.9), 0.1 * 1.02);
        assert_eq!(c.next(0.1, 0.2), 0.1 * 0.98);
        assert_eq!(c.next(0.1, 0.6), 0.1);
        assert_eq!(c.next(0.1, f64::NAN), 0.1);
        assert_eq!(c.next(1.0, 1.0), 1.0);
        let off = PenaltyCurriculum {
            enabled: false,
            ..c.clone()
        };
        assert_eq!(off.next(0.3, 1.0), 0.3);
        // A perfect tracker on clips of any length raises the scale to its maximum.
        let mut s = c.initial;
        for _ in 0..200 {
            s = c.next(s, 1.0);
        }
        assert_eq!(s, c.max);
        // After a long run of failures it still recovers: the floor keeps it above 0.
        for _ in 0..1000 {
            s = c.next(s, 0.0);
        }
        assert_eq!(s, c.min);
        assert!(c.min > 0.0);
        for _ in 0..300 {
            s = c.next(s, 1.0);
        }
        assert_eq!(s, c.max);
    }

    #[test]
    fn older_configs_with_episode_length_levels_still_load() {
        let c: PenaltyCurriculum = toml::from_str("level_down = 50.0\nlevel_up = 150.0").unwrap();
        assert_eq!(c.timeout_up, PenaltyCurriculum::default().timeout_up);
        assert!(!toml::to_string(&c).unwrap().contains("level_up"));
    }
}
