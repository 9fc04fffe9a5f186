//! `vms distill`: the student by DAgger in one process (paper §III-D) — `vms_actor::dagger`
//! rollouts under the β-mixed policy, labelled by the frozen teacher, and
//! `vms_learner::distill` regression steps; student checkpoints (`kind: student`) that
//! `vms eval` and `vms export` read like a teacher's, `metrics.csv`, `curve.png`.

use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{bail, Context};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use vms_actor::collect::ChunkSource;
use vms_actor::dagger::DaggerCollector;
use vms_actor::loaded::load_policy;
use vms_actor::service::policy_shape_of;
use vms_actor::SimEnv;
use vms_config::{DistillConfig, TrainConfig};
use vms_learner::{Distill, DistillSpec, DistillStats};
use vms_policy::{Policy, PolicyKind};
use vms_robot::{Robot, G1_DOF};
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
            toml::from_str::<DistillConfig>(&text).map_err(|e| {
                anyhow::anyhow!(
                    "{}: invalid distillation config: {}",
                    p.display(),
                    e.message()
                )
            })?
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

/// Copies the learner's student (weights, observation statistics, version) into the acting one.
fn sync(dst: &mut Policy, src: &Policy) -> anyhow::Result<()> {
    dst.set_params(&src.named_params()?)?;
    dst.actor_norm = src.actor_norm.clone();
    dst.critic_norm = src.critic_norm.clone();
    dst.version = src.version;
    Ok(())
}

pub fn run(a: DistillArgs) -> anyhow::Result<()> {
    let cfg = load_config(&a)?;
    let teacher = load_policy(&a.teacher)?;
    if teacher.kind() != PolicyKind::Teacher {
        bail!(
            "--teacher {}: a {} checkpoint (distil from a teacher)",
            a.teacher.display(),
            teacher.kind().name()
        );
    }
    // The student's training config: the teacher's env (observations, randomization), the
    // student's actor.
    let mut tc: TrainConfig = teacher.config.clone();
    tc.actor = cfg.actor.clone().unwrap_or_else(|| tc.actor.clone());
    tc.motions = teacher.motions_or(&a.motions);
    tc.num_envs = cfg.num_envs;
    let robot = Robot::g1();
    let refs = Arc::new(vms_actor::motions::references(&tc.motions, robot, &|_| {
        None
    })?);
    let layouts = vms_config::g1_layouts(&tc.env);
    let spec = DistillSpec {
        layout_hash: layouts.hash(),
        student_dim: layouts.student_dim(),
        action_dim: G1_DOF,
    };
    let shape = policy_shape_of(&tc, PolicyKind::Student);
    let student = Policy::new(shape.clone(), candle_core::Device::Cpu)?;
    // The student keeps the teacher's critic (on the critic observation), for a later PPO
    // fine-tuning of the student.
    student.copy_params_from(&teacher.policy, "critic.")?;
    let mut student = student;
    student.critic_norm = teacher.policy.critic_norm.clone();
    let mut distill = Distill::new(
        student,
        spec,
        cfg.clone(),
        serde_json::to_value(&tc)?,
        teacher.base.display().to_string(),
    )?;
    if let Some(r) = &a.resume {
        distill.resume(&vms_actor::loaded::checkpoint_base(r))?;
        tracing::info!(
            "resumed from {} at iteration {}",
            r.display(),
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
        let mut acting = Policy::new(shape, candle_core::Device::Cpu)?;
        sync(&mut acting, &distill.student)?;
        let source = ChunkSource {
            job_id: "distill".into(),
            actor_id: "in-process".into(),
            lease_id: "in-process".into(),
            unit: 0,
        };
        let mut collector = DaggerCollector::new(
            env,
            teacher.policy,
            acting,
            source,
            vms_sim::vec_env::episode_seed(cfg.seed, usize::MAX, distill.iteration as u64),
        )?;
        let csv_path = a.out.join("metrics.csv");
        let append = a.resume.is_some() && csv_path.exists();
        let mut csv = std::fs::OpenOptions::new()
            .create(true)
            .append(append)
            .write(true)
            .truncate(!append)
            .open(&csv_path)
            .with_context(|| format!("opening {}", csv_path.display()))?;
        if !append {
            writeln!(csv, "{}", DistillStats::CSV_HEADER)?;
        }
        let todo = cfg.iterations.saturating_sub(distill.iteration);
        let bar = ProgressBar::new(todo as u64);
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} iterations, eta {eta}")
                .expect("valid template"),
        );
        let stop = Arc::new(AtomicBool::new(false));
        {
            let stop = stop.clone();
            crate::train_cmd::ctrlc_handler(move || stop.store(true, Ordering::SeqCst));
        }
        while distill.iteration < cfg.iterations && !stop.load(Ordering::SeqCst) {
            let beta = cfg.beta.beta(distill.iteration);
            let t0 = Instant::now();
            let chunk = collector.collect(cfg.steps_per_env, beta)?;
            let collect_s = t0.elapsed().as_secs_f64();
            let mut s = distill.update(std::slice::from_ref(&chunk))?;
            sync(&mut collector.student, &distill.student)?;
            s.collect_s = collect_s;
            s.samples_per_s = s.transitions as f64 / (collect_s + s.learn_s).max(1e-9);
            writeln!(csv, "{}", s.csv_row())?;
            bar.suspend(|| {
                tracing::info!(
                    "it {:>5}  β {:.2} (teacher acted {:>5.1} %)  action mse {:.5}  loss {:.5}  ep len {:>6.1}  {:>6.0} samples/s",
                    s.iteration,
                    s.beta,
                    100.0 * s.teacher_fraction,
                    s.action_mse,
                    s.loss,
                    s.mean_episode_length,
                    s.samples_per_s
                )
            });
            bar.inc(1);
            if distill.iteration.is_multiple_of(cfg.save_every) {
                distill.save(&a.out)?;
            }
        }
        bar.finish_and_clear();
        let base = distill.save(&a.out)?;
        tracing::info!("saved {}", base.display());
        // The distillation's action error, loss, episode length and β.
        crate::train_cmd::draw_columns(
            &a.out,
            &["action_mse", "loss", "mean_episode_length", "beta"],
        );
        Ok(())
    })
}
