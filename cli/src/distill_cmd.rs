//! `vms distill`: the student by DAgger in one process (paper §III-D) — the same loop as the
//! service's `DISTILL_STUDENT` job (`vms_learner::train_loop` with the `Distill` stage), with
//! `vms_actor::dagger` rollouts under the β-mixed policy, labelled by the frozen teacher, in
//! process; student checkpoints (`kind: student`) that `vms eval` and `vms export` read like
//! a teacher's, `metrics.csv`, `curve.png`.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use vms_actor::collect::ChunkSource;
use vms_actor::dagger::DaggerCollector;
use vms_actor::loaded::load_policy;
use vms_actor::SimEnv;
use vms_config::{BetaSchedule, DistillConfig};
use vms_learner::stats::MetricsCsv;
use vms_learner::train_loop::{self, Hooks, Incoming, Transport};
use vms_learner::{BatchAssembler, Distill, DistillStats, LearnerError};
use vms_policy::{shape_of, Policy, PolicyKind};
use vms_proto::{DaggerChunk, PolicyWeights};
use vms_robot::Robot;
use vms_sim::vec_env::VecEnv;

#[derive(Args)]
pub struct DistillArgs {
    /// The teacher checkpoint (path without extension, or its .json).
    #[arg(long)]
    teacher: PathBuf,
    /// TOML with any of the distillation settings (iterations, num_envs, steps_per_env,
    /// epochs, minibatches, learning_rate, max_grad_norm, buffer_iterations, save_every, seed,
    /// [beta] start/end/hold/decay, [actor] …).
    #[arg(long)]
    config: Option<PathBuf>,
    #[arg(long)]
    iterations: Option<usize>,
    #[arg(long)]
    num_envs: Option<usize>,
    /// Motions: `builtin:NAME` or dataset directories (default: the teacher's).
    #[arg(long, num_args = 1..)]
    motions: Vec<String>,
    #[arg(long)]
    out: PathBuf,
    /// Continue from a student checkpoint of this distillation.
    #[arg(long)]
    resume: Option<PathBuf>,
    /// Worker threads for the environments (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

/// The distillation settings of `--config FILE` with the command-line overrides, validated.
fn load_config(a: &DistillArgs) -> anyhow::Result<DistillConfig> {
    let mut c = match &a.config {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            vms_config::toml_text::parse::<DistillConfig>(&text, "")
                .map_err(|e| anyhow::anyhow!("{}: invalid distillation config: {e}", p.display()))?
        }
        None => DistillConfig::default(),
    };
    if let Some(n) = a.iterations {
        c.iterations = n;
    }
    if let Some(n) = a.num_envs {
        c.num_envs = n;
    }
    c.validate()?;
    Ok(c)
}

/// `vms distill`'s transport: the DAgger collector lives in this process; each broadcast
/// version is followed (β from its iteration) and asking for a chunk collects it.
struct InProcess {
    collector: DaggerCollector,
    steps: usize,
    schedule: BetaSchedule,
    beta: f64,
    fresh: bool,
}

impl Transport<DaggerChunk> for InProcess {
    fn publish(&mut self, w: &PolicyWeights) -> Result<(), LearnerError> {
        self.collector
            .apply_weights(w)
            .map_err(|e| LearnerError::Batch(e.to_string()))?;
        self.beta = self.schedule.beta(w.iteration as usize);
        self.fresh = true;
        Ok(())
    }
    fn next(&mut self, _timeout: Duration) -> Result<Option<Incoming<DaggerChunk>>, LearnerError> {
        if !std::mem::take(&mut self.fresh) {
            return Ok(None);
        }
        let c = self
            .collector
            .collect(self.steps, self.beta)
            .map_err(|e| LearnerError::Batch(e.to_string()))?;
        Ok(Some(Incoming::Chunk(Box::new(c))))
    }
}

/// metrics.csv, the log line, the progress bar and checkpoints of each iteration.
struct Outputs {
    csv: MetricsCsv,
    bar: ProgressBar,
    out: PathBuf,
    save_every: usize,
}

/// The log line of a distillation iteration.
fn log_distill(s: &DistillStats) {
    tracing::info!(
        "it {:>5}  β {:.2} (teacher acted {:>5.1} %)  action mse {:.5}  loss {:.5}  ep len {:>6.1}  {:>6.0} samples/s",
        s.iteration,
        s.beta,
        100.0 * s.teacher_fraction,
        s.action_mse,
        s.loss,
        s.mean_episode_length,
        s.samples_per_s
    );
}

impl Hooks<Distill> for Outputs {
    fn on_iteration(
        &mut self,
        s: &DistillStats,
        distill: &Distill,
        _b: &BatchAssembler<DaggerChunk>,
    ) -> Result<(), LearnerError> {
        self.csv.write_distill(s)?;
        self.bar.suspend(|| log_distill(s));
        self.bar.inc(1);
        if distill.iteration.is_multiple_of(self.save_every) {
            distill.save(&self.out)?;
        }
        Ok(())
    }
}

pub fn run(a: DistillArgs) -> anyhow::Result<()> {
    let cfg = load_config(&a)?;
    let teacher = load_policy(&a.teacher)?;
    let mut distill = Distill::from_teacher(
        &teacher,
        teacher.base.display().to_string(),
        cfg.clone(),
        &a.motions,
    )
    .with_context(|| format!("--teacher {}", a.teacher.display()))?;
    let tc = cfg.student_config(&teacher.config, &a.motions);
    let robot = Robot::g1();
    let refs = Arc::new(vms_actor::motions::references(&tc.motions, robot, &|_| {
        None
    })?);
    if let Some(r) = &a.resume {
        let base = vms_policy::checkpoint::resolve(r)?;
        distill.resume(&base)?;
        tracing::info!(
            "resumed from {} at iteration {}",
            base.display(),
            distill.iteration
        );
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.unwrap_or(0))
        .build()?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    std::fs::write(a.out.join("distill.toml"), toml::to_string_pretty(&cfg)?)?;
    pool.install(|| -> anyhow::Result<()> {
        let env = SimEnv(VecEnv::new(
            robot,
            refs,
            tc.env.clone(),
            cfg.num_envs,
            vms_sim::vec_env::episode_seed(cfg.seed, 0, distill.iteration as u64),
        ));
        let acting = Policy::new(shape_of(&tc, PolicyKind::Student), candle_core::Device::Cpu)?;
        let source = ChunkSource {
            job_id: "distill".into(),
            actor_id: "in-process".into(),
            lease_id: "in-process".into(),
            unit: 0,
        };
        let collector = DaggerCollector::new(
            env,
            teacher.policy,
            acting,
            source,
            vms_sim::vec_env::episode_seed(cfg.seed, usize::MAX, distill.iteration as u64),
        )?;
        let mut transport = InProcess {
            collector,
            steps: cfg.steps_per_env,
            schedule: cfg.beta.clone(),
            beta: 1.0,
            fresh: false,
        };
        let csv = MetricsCsv::create(&a.out.join("metrics.csv"), a.resume.is_some())?;
        let todo = cfg.iterations.saturating_sub(distill.iteration);
        let bar = ProgressBar::new(todo as u64);
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} iterations, eta {eta}")
                .expect("valid template"),
        );
        let mut outputs = Outputs {
            csv,
            bar,
            out: a.out.clone(),
            save_every: cfg.save_every,
        };
        // Stops cleanly (after the current iteration, with a checkpoint) on SIGINT/SIGTERM.
        let stop = vms_worker::on_signals();
        let mut batches = BatchAssembler::new(distill.spec().clone(), 1, 0);
        train_loop::run(
            &mut distill,
            &mut batches,
            &mut transport,
            &mut outputs,
            "distill",
            cfg.iterations,
            &stop,
        )?;
        outputs.bar.finish_and_clear();
        let (base, _) = distill.save(&a.out)?;
        tracing::info!("saved {}", base.display());
        // The distillation's action error, loss, episode length and β.
        crate::train_cmd::draw_columns(
            &a.out,
            &["action_mse", "loss", "mean_episode_length", "beta"],
        );
        Ok(())
    })
}
