//! `vms distill`: the student by DAgger in one process (paper §III-D) — the same loop as the
//! service's `DISTILL_STUDENT` job (`vms_learner::train_loop` with the `Distill` stage), with
//! `vms_actor::dagger` rollouts under the β-mixed policy, labelled by the frozen teacher, in
//! process; student checkpoints (`kind: student`) that `vms eval` and `vms export` read like
//! a teacher's, `metrics.csv`, TensorBoard scalars, `curve.png` (the outputs of `vms train`,
//! `vms_learner::outputs`).

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use vms_actor::acting::{Seeds, StudentActing};
use vms_actor::collect::ChunkSource;
use vms_actor::loaded::load_policy;
use vms_config::DistillConfig;
use vms_learner::in_process::InProcess;
use vms_learner::{Distill, DistillStats};
use vms_robot::Robot;

/// One teacher for every clip, or one per motion cluster (`vms distill`, `vms submit distill`).
#[derive(Args)]
pub struct TeacherChoice {
    /// The teacher: a checkpoint path (without extension, or its .json); for `vms submit`
    /// also `JOB_ID/model_N`, a training job's checkpoint artifact.
    #[arg(
        long,
        required_unless_present = "teachers",
        conflicts_with = "teachers"
    )]
    pub teacher: Option<String>,
    /// The many-teacher route: a TOML of `[[cluster]]` tables (name, teacher checkpoint,
    /// motions; `vms_config::teachers`): each cluster's clips are labelled by its own teacher
    /// and the student learns all of them (`vms submit` sends the file as text, and the
    /// coordinator checks every teacher and clip).
    #[arg(long, conflicts_with = "motions")]
    pub teachers: Option<PathBuf>,
}

#[derive(Args)]
pub struct DistillArgs {
    #[command(flatten)]
    pub teachers: TeacherChoice,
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

pub fn run(a: DistillArgs) -> anyhow::Result<()> {
    let cfg = load_config(&a)?;
    let robot = Robot::g1();
    // One teacher for every clip, or one per cluster of the teachers file.
    let (loaded, clusters, motions, name) = match (&a.teachers.teacher, &a.teachers.teachers) {
        (_, Some(file)) => {
            let text = std::fs::read_to_string(file)
                .with_context(|| format!("reading {}", file.display()))?;
            let clusters = vms_config::TeachersFile::from_toml(&text)
                .map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?
                .cluster;
            let bases: Vec<PathBuf> = clusters.iter().map(|c| PathBuf::from(&c.teacher)).collect();
            let loaded = vms_actor::teachers::load(&clusters, &bases)
                .with_context(|| format!("--teachers {}", file.display()))?;
            let motions: Vec<String> = clusters.iter().flat_map(|c| c.motions.clone()).collect();
            let name = vms_config::teachers::label(&clusters);
            (loaded, clusters, motions, name)
        }
        (Some(t), None) => {
            let teacher = load_policy(std::path::Path::new(t))?;
            let name = teacher.base.display().to_string();
            (vec![teacher], Vec::new(), a.motions.clone(), name)
        }
        (None, None) => anyhow::bail!("give --teacher CHECKPOINT or --teachers FILE"),
    };
    // The first (or only) teacher's env and config are the student's.
    let mut distill = Distill::from_teacher(&loaded[0], name.clone(), cfg.clone(), &motions)
        .with_context(|| format!("the teacher {name}"))?;
    let tc = cfg.student_config(&loaded[0].config, &motions);
    let (refs, teachers) = vms_actor::teachers::references_and_teachers(
        &clusters,
        &tc.motions,
        loaded,
        robot,
        &|_| None,
    )?;
    if let Some(r) = &a.resume {
        crate::train_cmd::resume(&mut distill, r)?;
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    std::fs::write(a.out.join("distill.toml"), toml::to_string_pretty(&cfg)?)?;
    crate::train_cmd::pool(a.threads)?.install(|| -> anyhow::Result<()> {
        let acting = StudentActing::with_teachers(
            &cfg,
            &tc,
            teachers,
            refs,
            cfg.num_envs,
            Seeds::of(cfg.seed, distill.iteration as u64),
            ChunkSource::in_process("distill"),
        )?;
        let mut transport = InProcess::new(acting, 0);
        let run = crate::train_cmd::Run {
            out: &a.out,
            name: "distill",
            resumed: a.resume.is_some(),
            save_every: cfg.save_every,
            iterations: cfg.iterations,
            max_lag: 0,
        };
        crate::train_cmd::run_in_process(&mut distill, &mut transport, &run, log_distill)?;
        Ok(())
    })?;
    // The distillation's action error, loss, episode length and β.
    crate::train_cmd::draw_columns(
        &a.out,
        &["action_mse", "loss", "mean_episode_length", "beta"],
    );
    Ok(())
}
