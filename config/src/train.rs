//! The whole training configuration of a `TRAIN_TEACHER` job (what `vms train --config` and
//! `vms submit train-teacher --config` read), its presets and its validation.

use serde::{Deserialize, Serialize};

use crate::actor::{ActorConfig, ActorKind};
use crate::encoder::EncoderConfig;
use crate::env::{EnvConfig, Randomization, RsiNoise};
use crate::error::ConfigError;
use crate::ppo::PpoConfig;
use crate::runner::RunnerConfig;

/// Names of the built-in procedural motions (`vms_motion::builtin::catalog`, checked equal by a
/// test there), usable as `builtin:NAME` in `motions`.
pub const BUILTIN_MOTIONS: &[&str] = &[
    "stand",
    "squat",
    "arm_wave",
    "arm_swing",
    "torso_twist",
    "weight_shift",
    "march_in_place",
    "walk_forward",
    "turn_in_place",
    "kick",
];

/// The presets `--preset NAME` accepts.
pub const PRESETS: &[&str] = &["smoke", "default"];

/// The whole training configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    /// Environments in all (split over the job's work units in the service).
    pub num_envs: usize,
    /// Reference motions: `builtin:NAME`, a dataset directory, or (in the service)
    /// `artifact:NAME`, a dataset stored in the coordinator's artifact store.
    pub motions: Vec<String>,
    pub runner: RunnerConfig,
    pub env: EnvConfig,
    pub actor: ActorConfig,
    pub ppo: PpoConfig,
    /// The history encoder (off by default).
    pub encoder: EncoderConfig,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            num_envs: 64,
            motions: BUILTIN_MOTIONS
                .iter()
                .map(|n| format!("builtin:{n}"))
                .collect(),
            runner: RunnerConfig::default(),
            env: EnvConfig::default(),
            actor: ActorConfig::default(),
            ppo: PpoConfig::default(),
            encoder: EncoderConfig::default(),
        }
    }
}

/// Where one entry of `motions` comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MotionSource {
    Builtin(String),
    /// A dataset directory on this host.
    Dataset(String),
    /// A dataset in the artifact store, under this name.
    Artifact(String),
}

impl MotionSource {
    pub fn parse(entry: &str) -> MotionSource {
        if let Some(n) = entry.strip_prefix("builtin:") {
            MotionSource::Builtin(n.to_string())
        } else if let Some(n) = entry.strip_prefix("artifact:") {
            MotionSource::Artifact(n.to_string())
        } else {
            MotionSource::Dataset(entry.to_string())
        }
    }
}

impl TrainConfig {
    /// A built-in configuration by name (see [`PRESETS`]).
    pub fn preset(name: &str) -> Result<TrainConfig, ConfigError> {
        match name {
            // The paper's teacher: full networks, all built-in motions, RSI noise, domain
            // randomization with linear and angular pushes, and the history encoder (a TOML
            // config starts from the same values with the encoder off).
            "default" => Ok(TrainConfig {
                encoder: EncoderConfig {
                    enabled: true,
                    ..EncoderConfig::default()
                },
                ..TrainConfig::default()
            }),
            // Minutes on 2 cores: a small OMoE teacher on three built-in motions, with the
            // paper's gains, rewards and observations, but without RSI noise and domain
            // randomization (the robustness machinery costs samples that a smoke run does not
            // have) and with a policy head that starts near zero (cleanrl-style).
            "smoke" => Ok(TrainConfig {
                num_envs: 64,
                motions: ["stand", "squat", "arm_swing"]
                    .iter()
                    .map(|n| format!("builtin:{n}"))
                    .collect(),
                runner: RunnerConfig {
                    steps_per_env: 24,
                    iterations: 600,
                    save_every: 100,
                    seed: 1,
                    ..RunnerConfig::default()
                },
                actor: ActorConfig {
                    kind: ActorKind::Omoe,
                    experts: 4,
                    expert_hidden: vec![128],
                    feature_dim: 64,
                    router_hidden: vec![64],
                    head_hidden: vec![64],
                    init_std: 0.3,
                    output_init_scale: 0.01,
                },
                ppo: PpoConfig {
                    learning_rate: 3e-4,
                    critic_hidden: vec![128, 64],
                    ..PpoConfig::default()
                },
                env: EnvConfig {
                    randomization: Randomization {
                        enabled: false,
                        ..Randomization::default()
                    },
                    rsi: RsiNoise::off(),
                    ..EnvConfig::default()
                },
                encoder: EncoderConfig::default(),
            }),
            o => Err(ConfigError::new(
                "preset",
                format!("unknown preset `{o}` ({})", PRESETS.join(", ")),
            )),
        }
    }

    /// Parses a TOML config (any subset of the fields); an error names the dotted field and the
    /// line (`runner.iterations: line 4, column 14: …`), unknown fields included.
    pub fn from_toml(text: &str) -> Result<TrainConfig, ConfigError> {
        crate::toml_text::parse(text, "")
    }

    /// The config of a job: a preset or a TOML text (exactly one), then an iteration override.
    pub fn resolve(
        preset: Option<&str>,
        toml_text: Option<&str>,
        iterations: Option<i64>,
    ) -> Result<TrainConfig, ConfigError> {
        let mut cfg = match (preset, toml_text) {
            (Some(_), Some(_)) => {
                return Err(ConfigError::new(
                    "config",
                    "give a preset or a config, not both",
                ))
            }
            (Some(p), None) => TrainConfig::preset(p)?,
            (None, Some(t)) => TrainConfig::from_toml(t)?,
            (None, None) => return Err(ConfigError::new("preset", "give a preset or a config")),
        };
        if let Some(n) = iterations {
            if n <= 0 {
                return Err(ConfigError::new(
                    "iterations",
                    format!("must be positive, got {n}"),
                ));
            }
            cfg.runner.iterations = n as usize;
        }
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks what a run needs before anything starts; the error names the field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let positive = |field: &str, v: usize| {
            if v == 0 {
                Err(ConfigError::new(field, "must be positive"))
            } else {
                Ok(())
            }
        };
        positive("num_envs", self.num_envs)?;
        positive("runner.steps_per_env", self.runner.steps_per_env)?;
        positive("runner.iterations", self.runner.iterations)?;
        if self.runner.max_lag > 4 {
            return Err(ConfigError::new(
                "runner.max_lag",
                format!("{} is above 4", self.runner.max_lag),
            ));
        }
        positive("ppo.epochs", self.ppo.epochs)?;
        positive("ppo.minibatches", self.ppo.minibatches)?;
        positive("env.horizon", self.env.horizon)?;
        positive("env.history", self.env.history)?;
        self.encoder.validate(self.env.history)?;
        if self.env.decimation != 4 {
            return Err(ConfigError::new(
                "env.decimation",
                format!(
                    "only 4 is supported (200 Hz physics, 50 Hz policy and reference), got {}",
                    self.env.decimation
                ),
            ));
        }
        if self.motions.is_empty() {
            return Err(ConfigError::new("motions", "no reference motion given"));
        }
        for (i, m) in self.motions.iter().enumerate() {
            let field = format!("motions[{i}]");
            match MotionSource::parse(m) {
                MotionSource::Builtin(n) if !BUILTIN_MOTIONS.contains(&n.as_str()) => {
                    return Err(ConfigError::new(
                        field,
                        format!(
                            "unknown built-in motion `{n}` ({})",
                            BUILTIN_MOTIONS.join(", ")
                        ),
                    ))
                }
                MotionSource::Dataset(p) | MotionSource::Artifact(p) if p.is_empty() => {
                    return Err(ConfigError::new(field, "empty motion source"))
                }
                _ => {}
            }
        }
        let ms = &self.env.sampling;
        for (field, x, ok) in [
            ("env.sampling.bin_s", ms.bin_s, ms.bin_s > 0.0),
            (
                "env.sampling.floor",
                ms.floor,
                (0.0..=1.0).contains(&ms.floor),
            ),
            ("env.sampling.ema", ms.ema, ms.ema > 0.0 && ms.ema <= 1.0),
            (
                "env.sampling.kernel_decay",
                ms.kernel_decay,
                (0.0..=1.0).contains(&ms.kernel_decay),
            ),
        ] {
            if !(x.is_finite() && ok) {
                return Err(ConfigError::new(field, format!("{x} is out of range")));
            }
        }
        let pc = &self.runner.penalty_curriculum;
        crate::timeout_band::check_timeout_band(
            "runner.penalty_curriculum",
            pc.timeout_down,
            pc.timeout_up,
        )?;
        if self.ppo.symmetry && self.encoder.enabled {
            return Err(ConfigError::new(
                "ppo.symmetry",
                "the history encoder's windows have no mirror yet: turn one of them off",
            ));
        }
        self.runner.assist.validate("runner.assist")?;
        self.runner
            .termination_curriculum
            .validate("runner.termination_curriculum")?;
        self.env.assist.validate("env.assist")?;
        for (field, c) in [
            ("ppo.imitation_coef", self.ppo.imitation_coef),
            ("ppo.min_std", self.ppo.min_std),
            ("ppo.entropy_coef", self.ppo.entropy_coef),
        ] {
            if !(c.is_finite() && c >= 0.0) {
                return Err(ConfigError::new(
                    field,
                    format!("must be zero or positive and finite, got {c}"),
                ));
            }
        }
        let t = &self.env.termination;
        for (field, x) in [
            ("env.termination.root_height_dev", t.root_height_dev),
            (
                "env.termination.end_effector_height_dev",
                t.end_effector_height_dev,
            ),
            ("env.termination.keybody_dev", t.keybody_dev),
            ("env.termination.tilt_dev", t.tilt_dev),
        ] {
            if !(x.is_finite() && x > 0.0) {
                return Err(ConfigError::new(
                    field,
                    format!("must be positive and finite, got {x}"),
                ));
            }
        }
        for (field, x) in [
            ("ppo.learning_rate", self.ppo.learning_rate),
            ("ppo.critic_learning_rate", self.ppo.critic_learning_rate),
            ("actor.init_std", self.actor.init_std),
        ] {
            if !(x.is_finite() && x > 0.0) {
                return Err(ConfigError::new(
                    field,
                    format!("must be positive and finite, got {x}"),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate_and_unknown_ones_are_named() {
        for p in PRESETS {
            TrainConfig::preset(p).unwrap().validate().unwrap();
        }
        let e = TrainConfig::preset("huge").unwrap_err();
        assert_eq!(e.field, "preset");
    }

    #[test]
    fn the_imitation_weight_anneals_to_zero_and_a_negative_one_is_refused() {
        let mut c = TrainConfig::preset("smoke").unwrap();
        assert_eq!(c.ppo.imitation_weight(0), 0.0, "off by default");
        c.ppo.imitation_coef = 2.0;
        c.ppo.imitation_iterations = 100;
        assert_eq!(c.ppo.imitation_weight(0), 2.0);
        assert!((c.ppo.imitation_weight(25) - 1.5).abs() < 1e-12);
        assert_eq!(c.ppo.imitation_weight(100), 0.0);
        assert_eq!(c.ppo.imitation_weight(500), 0.0);
        c.ppo.imitation_iterations = 0;
        assert_eq!(c.ppo.imitation_weight(500), 2.0, "K_im = 0: constant");
        c.validate().unwrap();
        c.ppo.imitation_coef = -1.0;
        assert_eq!(c.validate().unwrap_err().field, "ppo.imitation_coef");
    }

    #[test]
    fn the_default_preset_is_the_papers_teacher() {
        let c = TrainConfig::preset("default").unwrap();
        assert!(c.encoder.enabled, "history encoder on");
        let dr = &c.env.randomization;
        assert!(dr.enabled, "domain randomization on");
        assert!(
            dr.push_vel > 0.0 && dr.push_ang_vel > 0.0,
            "linear and angular pushes"
        );
        assert!(
            c.env.rsi.joint_pos > 0.0 && c.env.rsi.root_ang_vel > 0.0,
            "noised RSI"
        );
        assert_eq!(c.motions.len(), BUILTIN_MOTIONS.len());
        assert_eq!(c.actor.kind, ActorKind::Omoe);
        assert_eq!(c.env.reward.mode, crate::env::TrackingMode::Segment);
        // A TOML config starts from the same values with the encoder off.
        assert!(!TrainConfig::from_toml("").unwrap().encoder.enabled);
    }

    #[test]
    fn bad_specs_name_their_field() {
        let e = TrainConfig::resolve(Some("smoke"), None, Some(-3)).unwrap_err();
        assert_eq!(e.field, "iterations");
        let e = TrainConfig::resolve(None, Some("num_envs = 0"), None).unwrap_err();
        assert_eq!(e.field, "num_envs");
        let e = TrainConfig::resolve(None, Some("[ppo]\nlearnin_rate = 1.0"), None).unwrap_err();
        assert_eq!(e.field, "ppo.learnin_rate", "{e}");
        let e = TrainConfig::resolve(None, Some("motions = []"), None).unwrap_err();
        assert_eq!(e.field, "motions");
        let e =
            TrainConfig::resolve(None, Some("motions = [\"builtin:moonwalk\"]"), None).unwrap_err();
        assert_eq!(e.field, "motions[0]");
        let e = TrainConfig::resolve(None, Some("[env]\ndecimation = 2"), None).unwrap_err();
        assert_eq!(e.field, "env.decimation");
        let ok = TrainConfig::resolve(Some("smoke"), None, Some(7)).unwrap();
        assert_eq!(ok.runner.iterations, 7);
        let e = TrainConfig::resolve(None, Some("[env]\naction = \"delta\""), None).unwrap_err();
        assert_eq!(e.field, "env.action", "{e}");
        let e = TrainConfig::from_toml("[ppo]\nmin_std = -0.1")
            .unwrap()
            .validate()
            .unwrap_err();
        assert_eq!(e.field, "ppo.min_std", "{e}");
        let e = TrainConfig::from_toml("[env.termination]\nend_effector_height_dev = 0.0")
            .unwrap()
            .validate()
            .unwrap_err();
        assert_eq!(e.field, "env.termination.end_effector_height_dev", "{e}");
        let e = TrainConfig::from_toml("[env.termination]\nkeybody = \"elbows\"").unwrap_err();
        assert!(e.to_string().contains("env.termination.keybody"), "{e}");
        let both = "[ppo]\nsymmetry = true\n[encoder]\nenabled = true";
        let e = TrainConfig::resolve(None, Some(both), None).unwrap_err();
        assert_eq!(e.field, "ppo.symmetry", "{e}");
        let e = TrainConfig::resolve(None, Some("[runner.assist]\nstep = -1.0"), None).unwrap_err();
        assert_eq!(e.field, "runner.assist.step", "{e}");
        let e = TrainConfig::resolve(
            None,
            Some("[runner.termination_curriculum]\ntimeout_up = 2.0"),
            None,
        )
        .unwrap_err();
        assert_eq!(e.field, "runner.termination_curriculum.timeout_up", "{e}");
        let e = TrainConfig::resolve(None, Some("[env.assist]\nkp_pos = inf"), None).unwrap_err();
        assert_eq!(e.field, "env.assist.kp_pos", "{e}");
    }

    #[test]
    fn actions_are_absolute_unless_the_config_says_residual() {
        use crate::ActionMode;
        assert_eq!(
            TrainConfig::preset("smoke").unwrap().env.action,
            ActionMode::Absolute
        );
        let c = TrainConfig::from_toml("[env]\naction = \"residual\"").unwrap();
        assert_eq!(c.env.action, ActionMode::Residual);
    }
}
