//! `vms train`: trains the PPO teacher in one process — the same collect → learn loop as the
//! service (`vms_learner::train_loop`), with the collector in process instead of over zenoh.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{bail, Context};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use vms_actor::acting::{Seeds, TeacherActing};
use vms_actor::collect::ChunkSource;
use vms_config::TrainConfig;
use vms_learner::in_process::InProcess;
use vms_learner::outputs::{Iteration, Outputs};
use vms_learner::stats::IterationStats;
use vms_learner::train_loop;
use vms_learner::{BatchAssembler, PpoStage, Stage};
use vms_robot::Robot;

#[derive(Args)]
pub struct TrainArgs {
    /// TOML config (any subset of the fields of a preset).
    #[arg(long, conflicts_with = "preset")]
    pub config: Option<PathBuf>,
    /// Built-in config: `smoke` (minutes on 2 cores) or `default` (paper-sized networks).
    #[arg(long)]
    pub preset: Option<String>,
    #[arg(long)]
    pub iterations: Option<usize>,
    #[arg(long)]
    pub out: PathBuf,
    /// Resume from a checkpoint (path without extension, e.g. runs/x/model_100), or from the
    /// latest checkpoint in a directory (a run's --out, a model in models/).
    #[arg(long)]
    pub resume: Option<PathBuf>,
    /// Where the networks run: cpu, or cuda:N in a build with `--features cuda`.
    #[arg(long)]
    pub device: Option<String>,
    /// Worker threads, shared by the environments and the update (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// The policy lag σ (`runner.max_lag`): 1 overlaps the collection of batch k + 1 with the
    /// update of batch k; 0 is on-policy.
    #[arg(long)]
    pub max_lag: Option<u32>,
}

pub fn log_iteration(s: &IterationStats) {
    tracing::info!(
        "it {:>5}  {:>6.0} samples/s (collect {:.2} s, learn {:.2} s)  reward {:>7.4}  ep len {:>6.1}  E_mpkpe {:>5.1} mm  kl {:.4}  lr {:.1e}  std {:.3}  pen {:.3}{}{}  | {}",
        s.iteration,
        s.samples_per_s,
        s.collect_s,
        s.learn_s,
        s.mean_reward,
        s.mean_episode_length,
        s.errors
            .iter()
            .find(|(n, _)| n == "mpkpe_mm")
            .map_or(f64::NAN, |e| e.1),
        s.update.kl,
        s.update.learning_rate,
        s.mean_std,
        s.penalty_scale,
        if s.assist_scale > 0.0 {
            format!("  assist {:.3}", s.assist_scale)
        } else {
            String::new()
        },
        if s.termination_slack > 0.0 {
            format!("  slack {:.3}", s.termination_slack)
        } else {
            String::new()
        },
        s.terms.iter().take(6).map(|(n, v)| format!("{n} {v:.3}")).collect::<Vec<_>>().join(" ")
    );
    if let Some(e) = &s.encoder {
        // mse(ẑ) / mse(constant) per physics field: below 1 where the encoder beats the mean.
        tracing::info!(
            "it {:>5}  encoder loss {:.4}  relative mse {}",
            s.iteration,
            e.loss,
            e.fields
                .iter()
                .map(|f| format!("{} {:.3}", f.name, f.relative()))
                .collect::<Vec<_>>()
                .join(" ")
        );
    }
}

/// The training config of `--config FILE` or `--preset NAME`, with the `--iterations` override.
pub fn load_config(
    config: Option<&Path>,
    preset: Option<&str>,
    iterations: Option<usize>,
) -> anyhow::Result<TrainConfig> {
    let text = match config {
        Some(path) => Some(
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?,
        ),
        None => None,
    };
    if config.is_none() && preset.is_none() {
        bail!("give --preset NAME or --config FILE");
    }
    let it = iterations.map(|n| n as i64);
    TrainConfig::resolve(preset, text.as_deref(), it).map_err(|e| match config {
        Some(p) => anyhow::anyhow!("{}: invalid training config: {e}", p.display()),
        None => anyhow::anyhow!("{e}"),
    })
}

/// Draws `DIR/curve.png` from `DIR/metrics.csv` (the training columns).
pub fn draw_curve(out: &Path) {
    match crate::plot_cmd::default_columns(&out.join("metrics.csv")) {
        Ok(cols) => draw_columns(out, &cols.iter().map(String::as_str).collect::<Vec<_>>()),
        Err(e) => tracing::warn!("no curve.png: {e:#}"),
    }
}

/// Draws `columns` of `DIR/metrics.csv` as `DIR/curve.png` (a warning where it cannot).
pub fn draw_columns(out: &Path, columns: &[&str]) {
    let cols: Vec<String> = columns.iter().map(|s| s.to_string()).collect();
    match crate::plot_cmd::plot_csv(
        &out.join("metrics.csv"),
        &out.join("curve.png"),
        "iteration",
        &cols,
    ) {
        Ok(()) => tracing::info!("curve: {}", out.join("curve.png").display()),
        Err(e) => tracing::warn!("no curve.png: {e:#}"),
    }
}

pub fn run(args: TrainArgs) -> anyhow::Result<()> {
    let mut cfg = load_config(
        args.config.as_deref(),
        args.preset.as_deref(),
        args.iterations,
    )?;
    if let Some(d) = &args.device {
        cfg.runner.device = d.clone();
    }
    if let Some(l) = args.max_lag {
        cfg.runner.max_lag = l;
        cfg.validate().context("--max-lag")?;
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    std::fs::write(args.out.join("config.toml"), toml::to_string_pretty(&cfg)?)?;
    pool(args.threads)?.install(|| -> anyhow::Result<()> {
        let mut learn = PpoStage::from_config(&cfg)?;
        tracing::info!(
            "products in {} (ppo.precision = {}; {})",
            learn.ppo.precision.name(),
            cfg.ppo.precision.name(),
            crate::cpu::cpu_summary()
        );
        if let Some(r) = &args.resume {
            resume(&mut learn, r)?;
        }
        let mut transport = teacher_in_process(&cfg, learn.iteration, "train")?;
        let run = Run {
            out: &args.out,
            name: "train",
            resumed: args.resume.is_some(),
            save_every: cfg.runner.save_every,
            iterations: cfg.runner.iterations,
            max_lag: cfg.runner.max_lag,
        };
        run_in_process(&mut learn, &mut transport, &run, log_iteration)
    })?;
    draw_curve(&args.out);
    Ok(())
}

/// Continues `stage` from `--resume PATH` (a checkpoint, or the latest one in a directory).
pub fn resume<S: Stage>(stage: &mut S, from: &Path) -> anyhow::Result<()> {
    let base = vms_policy::checkpoint::resolve(from)?;
    stage.resume(&base)?;
    tracing::info!(
        "resumed from {} at iteration {}",
        base.display(),
        stage.iteration()
    );
    Ok(())
}

/// Where and how far an in-process run goes.
pub struct Run<'a> {
    pub out: &'a Path,
    /// The job id its chunks and broadcasts carry.
    pub name: &'a str,
    /// Whether it continues a run in `out` (metrics.csv is appended to).
    pub resumed: bool,
    pub save_every: usize,
    pub iterations: usize,
    /// σ of its batches (the transport's).
    pub max_lag: u32,
}

/// Runs `stage` in process to `run.iterations` with the run's `Outputs` (a progress bar, `log`
/// of each iteration, checkpoints), stopping cleanly (after the current iteration, with a
/// checkpoint) on SIGINT/SIGTERM, and saves the final state.
pub fn run_in_process<S, A>(
    stage: &mut S,
    transport: &mut InProcess<A>,
    run: &Run<'_>,
    log: fn(&S::Stats),
) -> anyhow::Result<()>
where
    S: Stage,
    S::Stats: vms_learner::outputs::Figures,
    A: vms_proto::acting::Acting<Chunk = S::Chunk>,
{
    let mut batches = BatchAssembler::new(stage.spec().clone(), 1, run.max_lag as u64);
    let bar = progress_bar(run.iterations.saturating_sub(stage.iteration()));
    let mut outputs = Outputs::create(
        run.out,
        run.name,
        run.resumed,
        run.save_every,
        run.iterations,
        |it: Iteration<'_, S>| {
            bar.suspend(|| log(it.stats));
            bar.inc(1);
            Ok(())
        },
    )?;
    let stop = vms_worker::on_signals();
    train_loop::run(
        stage,
        &mut batches,
        transport,
        &mut outputs,
        run.name,
        run.iterations,
        &stop,
    )?;
    bar.finish_and_clear();
    let (base, _) = outputs.finish(stage)?;
    tracing::info!("saved {}", base.display());
    Ok(())
}

/// The threads of an in-process run (`threads`: default all cores); the run goes inside its
/// `install`, where every parallel call is a cheap join (a call from outside a pool waits on
/// a wake-up), and an overlapped run's acting side gets a pool of the same size.
pub fn pool(threads: Option<usize>) -> anyhow::Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .context("--threads")
}

/// The acting side of a `cfg` run that starts at iteration `start`, followed in process with
/// the run's policy lag (`runner.max_lag`).
pub fn teacher_in_process(
    cfg: &TrainConfig,
    start: usize,
    name: &str,
) -> anyhow::Result<InProcess<TeacherActing>> {
    let refs = vms_actor::motions::references(&cfg.motions, Robot::g1(), &|_| None)?;
    let acting = TeacherActing::new(
        cfg,
        Arc::new(refs),
        cfg.num_envs,
        Seeds::of(cfg.runner.seed, start as u64),
        ChunkSource::in_process(name),
    )?;
    Ok(InProcess::new(acting, cfg.runner.max_lag as u64))
}

/// The iterations bar of a run with `todo` iterations to go.
pub fn progress_bar(todo: usize) -> ProgressBar {
    let bar = ProgressBar::new(todo as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} iterations, eta {eta}")
            .expect("valid template"),
    );
    bar
}
