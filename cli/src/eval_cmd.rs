//! `vms eval`: a checkpoint on every clip of a motion set with the paper's metrics (success,
//! E_mpkpe, E_mpjpe, E_pos, E_vel), in one process; `--json` prints the report, `--out DIR`
//! writes `eval.json`, `clips.csv`, `table.md` (Table I's shape) and two PNG plots (errors
//! against clip duration as the paper's Fig. 6; success per clip). `--replay` scores the
//! reference itself (zero errors: the frame-alignment check) instead of a policy; `--pd-baseline`
//! scores PD tracking of the reference joints with no policy (what a policy has to improve on).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use plotters::prelude::*;
use vms_actor::eval_run::DriverKind;
use vms_actor::evaluate::EvalOptions;
use vms_actor::loaded::load_policy;
use vms_config::eval::{EvalReport, Metrics};
use vms_config::TrainConfig;
use vms_robot::Robot;
use vms_view::rollout::RolloutSpec;

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

/// What drives the robot and on which clips: the flags `vms eval`, `vms render` and `vms view`
/// share.
#[derive(Args, Clone)]
pub struct DriveArgs {
    /// The checkpoint (path without extension, e.g. runs/x/model_100, or its .json).
    pub checkpoint: Option<PathBuf>,
    /// Motions: `builtin:NAME` or dataset directories (default: the checkpoint's own).
    #[arg(long, visible_alias = "motion", num_args = 1..)]
    pub motions: Vec<String>,
    /// On: domain randomization, pushes and RSI noise with the config's ranges (Table III
    /// unless changed), even where training had them off. Off: nominal physics.
    #[arg(long, value_enum, default_value_t = OnOff::Off)]
    pub randomize: OnOff,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Replays the reference kinematically instead of running a policy (shifted by
    /// `--replay-shift` frames): zero errors and 100 % success when frames are aligned.
    #[arg(long)]
    pub replay: bool,
    #[arg(long, default_value_t = 0, allow_hyphen_values = true)]
    pub replay_shift: isize,
    /// Drives the robot by PD tracking of the reference joints (q* = q_ref(t + 1), no policy)
    /// instead of a policy: the baseline without balance feedback. With a CHECKPOINT, under that
    /// checkpoint's env config; without one, the smoke preset's.
    #[arg(long, conflicts_with = "replay")]
    pub pd_baseline: bool,
}

impl DriveArgs {
    /// The rollouts these flags ask for (R per clip, `batch` stepped together), with the
    /// checkpoint's env config (the smoke preset's without one).
    pub fn spec(&self, rollouts: usize, batch: usize) -> anyhow::Result<RolloutSpec> {
        let loaded = match (&self.checkpoint, self.replay || self.pd_baseline) {
            (Some(c), _) => Some(Arc::new(load_policy(c)?)),
            (None, true) => None,
            (None, false) => bail!(
                "give a CHECKPOINT (or --replay to score the reference itself, --pd-baseline to \
                 score PD tracking of its joints)"
            ),
        };
        let (config, motions) = match &loaded {
            Some(l) => (l.config.clone(), l.motions_or(&self.motions)),
            None => {
                let c = TrainConfig::preset("smoke")?;
                let m = if self.motions.is_empty() {
                    c.motions.clone()
                } else {
                    self.motions.clone()
                };
                (c, m)
            }
        };
        let robot = Robot::g1();
        let refs = Arc::new(vms_actor::motions::references(&motions, robot, &|_| None)?);
        let kind = if self.replay {
            DriverKind::Replay {
                shift: self.replay_shift,
            }
        } else if self.pd_baseline {
            DriverKind::PdBaseline
        } else {
            DriverKind::Policy
        };
        Ok(RolloutSpec {
            robot,
            refs,
            policy: loaded,
            checkpoint: self.checkpoint.as_ref().map(|c| c.display().to_string()),
            kind,
            opts: EvalOptions {
                env: config.env.clone(),
                rollouts,
                randomize: self.randomize == OnOff::On,
                seed: self.seed,
                batch,
            },
        })
    }
}

#[derive(Args)]
pub struct EvalArgs {
    #[command(flatten)]
    drive: DriveArgs,
    /// Rollouts per clip (the paper samples 1,000).
    #[arg(long, default_value_t = 1)]
    rollouts: usize,
    /// Writes eval.json, clips.csv, table.md, PNG plots and GIFs of the best and the worst
    /// clip here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// With --out: records rollout 0 of every clip in DIR/rollouts/ (one .npz per clip and
    /// index.json) for `vms view --eval DIR` and `vms render --eval DIR`.
    #[arg(long, requires = "out")]
    record: bool,
    /// With --out: also runs the checkpoint, exported, in MuJoCo on the same clips (`vms
    /// sim2sim`) and writes DIR/sim2sim/{sim2sim.json,table.md}.
    #[arg(long, requires = "out")]
    sim2sim: bool,
    /// The Python interpreter of --sim2sim (default: $VMS_PYTHON, else python3).
    #[arg(long, requires = "sim2sim")]
    python: Option<String>,
    /// Prints the report as one JSON object.
    #[arg(long)]
    json: bool,
    /// Rollouts stepped together.
    #[arg(long, default_value_t = 64)]
    batch: usize,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

pub fn run(a: EvalArgs) -> anyhow::Result<()> {
    if let Some(t) = a.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .context("--threads")?;
    }
    let spec = a.drive.spec(a.rollouts, a.batch)?;
    let bar = rollout_bar(spec.refs.len() * a.rollouts, "rollouts", a.json);
    let clips: Vec<usize> = (0..spec.refs.len()).collect();
    let (report, mut recordings) = spec.run(&clips, &mut |_, _, _, _, _| true, &mut |n| {
        bar.set_position(n as u64)
    })?;
    bar.finish_and_clear();
    if let Some(dir) = &a.out {
        write_outputs(&report, dir)?;
        write_clip_gifs(spec.robot, &recordings, dir)?;
        if a.record {
            vms_view::recording::write_dir(
                &dir.join(vms_view::recording::ROLLOUTS_DIR),
                &mut recordings,
            )?;
        }
        if a.sim2sim {
            let (Some(loaded), DriverKind::Policy) = (&spec.policy, spec.kind) else {
                bail!("--sim2sim compares a checkpoint's policy (not --replay or --pd-baseline)");
            };
            let name = spec.checkpoint.clone().unwrap_or_else(|| "policy".into());
            let python = crate::sim2sim_cmd::python(a.python.as_deref());
            let out = crate::sim2sim_cmd::compare(loaded, &name, spec.refs.clone(), &python, 4)?;
            crate::sim2sim_cmd::write(&dir.join("sim2sim"), &out)?;
        }
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", report.markdown());
        if let Some(dir) = &a.out {
            println!(
                "\nwrote {}/{{eval.json,clips.csv,table.md,errors_vs_duration.png,success.png,best.gif,worst.gif}}{}{}",
                dir.display(),
                if a.record { " and rollouts/" } else { "" },
                if a.sim2sim { " and sim2sim/" } else { "" }
            );
        }
    }
    Ok(())
}

/// `best.gif` and `worst.gif`: the recorded rollouts (rollout 0) of the clip that went best
/// (completed, then the lowest E_mpkpe) and worst (the fewest frames survived, then the highest
/// E_mpkpe), every second step at 320×240.
pub fn write_clip_gifs(
    robot: &Robot,
    recordings: &[vms_view::recording::Recording],
    dir: &Path,
) -> anyhow::Result<()> {
    let key = |r: &&vms_view::recording::Recording| {
        (
            r.meta.success,
            r.steps.len() as f64 / r.meta.clip_frames.max(1) as f64,
            -r.meta.e_mpkpe_mm,
        )
    };
    let cmp = |a: &&vms_view::recording::Recording, b: &&vms_view::recording::Recording| {
        key(a)
            .partial_cmp(&key(b))
            .unwrap_or(std::cmp::Ordering::Equal)
    };
    let opts = vms_view::render::RenderOptions {
        size: (320, 240),
        every: 2,
        ..Default::default()
    };
    for (name, pick) in [
        ("best.gif", recordings.iter().max_by(cmp)),
        ("worst.gif", recordings.iter().min_by(cmp)),
    ] {
        if let Some(r) = pick {
            vms_view::render::render(robot, r, &dir.join(name), &opts)?;
        }
    }
    Ok(())
}

/// A progress bar over `n` rollouts (hidden when stdout carries JSON).
pub fn rollout_bar(n: usize, what: &str, hidden: bool) -> ProgressBar {
    let bar = ProgressBar::new(n as u64);
    bar.set_style(
        ProgressStyle::with_template(&format!("{{bar:40}} {{pos}}/{{len}} {what}, eta {{eta}}"))
            .expect("valid template"),
    );
    if hidden {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar
}

/// eval.json, clips.csv, table.md and the two plots.
pub fn write_outputs(report: &EvalReport, dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let write = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(&p, text).with_context(|| format!("writing {}", p.display()))
    };
    write("eval.json", serde_json::to_string_pretty(report)?)?;
    write("clips.csv", report.csv())?;
    write("table.md", report.markdown())?;
    plot_errors(report, &dir.join("errors_vs_duration.png"))?;
    plot_success(report, &dir.join("success.png"))?;
    Ok(())
}

/// Four panels (E_mpkpe, E_mpjpe, E_pos, E_vel), each clip a point at its duration.
fn plot_errors(report: &EvalReport, png: &Path) -> anyhow::Result<()> {
    crate::plot_cmd::register_font()?;
    let draw = |e: &dyn std::fmt::Display| anyhow::anyhow!("{}: {e}", png.display());
    let root = BitMapBackend::new(png, (1000, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw(&e))?;
    type Get = fn(&Metrics) -> f64;
    let panels: [(&str, Get); 4] = [
        ("E_mpkpe (mm)", |m| m.e_mpkpe_mm),
        ("E_mpjpe (rad)", |m| m.e_mpjpe_rad),
        ("E_pos (mm)", |m| m.e_pos_mm),
        ("E_vel (m/s)", |m| m.e_vel_mps),
    ];
    let x1 = report
        .clips
        .iter()
        .map(|c| c.duration_s)
        .fold(1.0f64, f64::max)
        * 1.05;
    for (area, (name, get)) in root.split_evenly((2, 2)).iter().zip(panels) {
        let pts: Vec<(f64, f64)> = report
            .clips
            .iter()
            .map(|c| (c.duration_s, get(&c.metrics)))
            .collect();
        let y1 = pts.iter().map(|p| p.1).fold(0.0f64, f64::max).max(1e-6) * 1.1;
        let mut chart = ChartBuilder::on(area)
            .caption(format!("{name} vs clip duration"), ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..x1, 0.0..y1)
            .map_err(|e| draw(&e))?;
        chart
            .configure_mesh()
            .x_desc("duration (s)")
            .light_line_style(WHITE)
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(|e| draw(&e))?;
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 4, BLUE.filled())))
            .map_err(|e| draw(&e))?;
    }
    root.present().map_err(|e| draw(&e))?;
    Ok(())
}

/// One bar per clip: its success rate.
fn plot_success(report: &EvalReport, png: &Path) -> anyhow::Result<()> {
    crate::plot_cmd::register_font()?;
    let draw = |e: &dyn std::fmt::Display| anyhow::anyhow!("{}: {e}", png.display());
    let n = report.clips.len().max(1);
    let root = BitMapBackend::new(png, ((60 + 28 * n as u32).max(500), 420)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption("success per clip (%)", ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(120)
        .y_label_area_size(50)
        .build_cartesian_2d((0..n.saturating_sub(1)).into_segmented(), 0.0..100.0)
        .map_err(|e| draw(&e))?;
    let names: Vec<String> = report.clips.iter().map(|c| c.name.clone()).collect();
    chart
        .configure_mesh()
        .x_labels(n)
        .light_line_style(WHITE)
        .x_label_formatter(&|v| match v {
            SegmentValue::CenterOf(i) => names.get(*i).cloned().unwrap_or_default(),
            _ => String::new(),
        })
        .x_label_style(
            ("sans-serif", 11)
                .into_font()
                .transform(FontTransform::Rotate90),
        )
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(|e| draw(&e))?;
    chart
        .draw_series(report.clips.iter().enumerate().map(|(i, c)| {
            Rectangle::new(
                [
                    (SegmentValue::Exact(i), 0.0),
                    (SegmentValue::Exact(i + 1), 100.0 * c.metrics.success_rate),
                ],
                GREEN.mix(0.7).filled(),
            )
        }))
        .map_err(|e| draw(&e))?;
    root.present().map_err(|e| draw(&e))?;
    Ok(())
}
