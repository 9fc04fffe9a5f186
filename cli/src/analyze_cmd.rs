//! `vms analyze experts CHECKPOINT --motions … --out DIR`: how a mixture actor uses its experts
//! (paper Figs. 3–4): `experts.json` (per clip the mean router weight of each expert; the PCA
//! points), `experts_heatmap.png` (clips × experts, darker = more weight) and `experts_pca.png`
//! (the mixed expert feature of every step on its first two principal components, one colour
//! per clip).
//!
//! `vms analyze physics --config FILE [--motions …] [--episodes N] [--json]`: how
//! far each randomized physics field moves the history window the encoder reads
//! (`vms_sim::sensitivity`): a table per field and feature group, or JSON.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::Context;
use clap::{Args, Subcommand};
use plotters::prelude::*;
use vms_actor::experts::{analyze, ExpertReport};
use vms_actor::loaded::load_policy;
use vms_robot::Robot;

#[derive(Subcommand)]
pub enum AnalyzeCmd {
    /// Expert activation per clip (heat map) and a PCA of the expert features.
    Experts(ExpertsArgs),
    /// How much each randomized physics field changes the encoder's history window.
    Physics(PhysicsArgs),
}

#[derive(Args)]
pub struct PhysicsArgs {
    /// A training config (TOML): its env (randomization ranges, pushes, action mode, history
    /// length) and motions.
    #[arg(long)]
    config: PathBuf,
    /// Motions (default: the config's).
    #[arg(long, num_args = 1..)]
    motions: Vec<String>,
    /// Starts (seeds 0, 1, …: clip, frame and start noise as in training) per field.
    #[arg(long, default_value_t = 256)]
    episodes: usize,
    /// Print JSON instead of the table.
    #[arg(long)]
    json: bool,
    /// Instead of the table, write (window, physics) pairs under the config's full
    /// randomization to DIR (`histories.npy` rows × K·F, `physics.npy` rows × 48,
    /// `episode.npy`), for fitting an estimator offline (`docs/encoder/fit.py`).
    #[arg(long)]
    dump: Option<PathBuf>,
    /// With `--dump`: policy steps per episode at most.
    #[arg(long, default_value_t = 60)]
    steps: usize,
    /// With `--dump`: a window every this many steps.
    #[arg(long, default_value_t = 5)]
    every: usize,
    /// With `--dump`: Gaussian noise of this σ added to every action (a training rollout's
    /// exploration, in action units).
    #[arg(long, default_value_t = 0.0)]
    action_noise: f64,
}

/// Writes `data` (rows × `width`) as a little-endian `.npy` array.
fn write_npy<T: npyz::Serialize + npyz::AutoSerialize + Copy>(
    path: &Path,
    data: &[T],
    width: Option<usize>,
) -> anyhow::Result<()> {
    let shape: Vec<u64> = match width {
        Some(w) => vec![(data.len() / w.max(1)) as u64, w as u64],
        None => vec![data.len() as u64],
    };
    let file = std::io::BufWriter::new(
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?,
    );
    use npyz::WriterBuilder;
    let mut w = npyz::WriteOptions::<T>::new()
        .default_dtype()
        .shape(&shape)
        .writer(file)
        .begin_nd()
        .with_context(|| format!("writing {}", path.display()))?;
    w.extend(data.iter().copied())
        .with_context(|| format!("writing {}", path.display()))?;
    w.finish()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

#[derive(Args)]
pub struct ExpertsArgs {
    /// The checkpoint (an OMoE or soft-MoE actor).
    checkpoint: PathBuf,
    /// Motions (default: the checkpoint's own).
    #[arg(long, num_args = 1..)]
    motions: Vec<String>,
    #[arg(long)]
    out: PathBuf,
}

pub fn run(cmd: AnalyzeCmd) -> anyhow::Result<()> {
    match cmd {
        AnalyzeCmd::Experts(a) => experts(a),
        AnalyzeCmd::Physics(a) => physics(a),
    }
}

fn physics(a: PhysicsArgs) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(&a.config)
        .with_context(|| format!("reading {}", a.config.display()))?;
    let config = vms_config::TrainConfig::from_toml(&text)
        .map_err(|e| anyhow::anyhow!("{}: {e}", a.config.display()))?;
    config
        .validate()
        .map_err(|e| anyhow::anyhow!("{}: {e}", a.config.display()))?;
    let motions = if a.motions.is_empty() {
        config.motions.clone()
    } else {
        a.motions.clone()
    };
    let robot = Robot::g1();
    let refs = Arc::new(vms_actor::motions::references(&motions, robot, &|_| None)?);
    if let Some(dir) = &a.dump {
        let bar = crate::eval_cmd::rollout_bar(a.episodes, "episodes", false);
        let d = vms_sim::sensitivity::physics_dataset(
            robot,
            refs,
            &config.env,
            vms_sim::sensitivity::DatasetOptions {
                episodes: a.episodes,
                steps: a.steps,
                every: a.every,
                action_noise: a.action_noise,
            },
            &|| bar.inc(1),
        )?;
        bar.finish_and_clear();
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        write_npy(
            &dir.join("histories.npy"),
            &d.histories,
            Some(d.history_dim),
        )?;
        let p = d.physics.len() / d.episode.len().max(1);
        write_npy(&dir.join("physics.npy"), &d.physics, Some(p))?;
        let ep: Vec<i64> = d.episode.iter().map(|&e| e as i64).collect();
        write_npy(&dir.join("episode.npy"), &ep, None)?;
        println!(
            "wrote {} windows of {} values from {} episodes to {}/{{histories,physics,episode}}.npy",
            d.episode.len(),
            d.history_dim,
            d.episode.iter().collect::<std::collections::BTreeSet<_>>().len(),
            dir.display()
        );
        return Ok(());
    }
    let report = vms_sim::sensitivity::physics_sensitivity(robot, refs, &config.env, a.episodes)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    let groups: Vec<&str> = report
        .first()
        .map(|r| r.groups.iter().map(|(g, _)| g.as_str()).collect())
        .unwrap_or_default();
    println!(
        "RMS of (h_hi - h_lo) / sigma of the {}-step window after a common start, the field at the two ends of its range:",
        config.env.history
    );
    println!(
        "{:<20} {:>15} {:>8} {:>8} {}",
        "field",
        "range",
        "episodes",
        "window",
        groups
            .iter()
            .map(|g| format!(" {g:>16}"))
            .collect::<String>()
    );
    for r in &report {
        println!(
            "{:<20} {:>15} {:>8} {:>8.4} {}",
            r.field,
            format!("[{}, {}]", r.low, r.high),
            r.episodes,
            r.window,
            r.groups
                .iter()
                .map(|(_, v)| format!(" {v:>16.4}"))
                .collect::<String>()
        );
    }
    Ok(())
}

fn experts(a: ExpertsArgs) -> anyhow::Result<()> {
    let loaded = load_policy(&a.checkpoint)?;
    let refs = Arc::new(vms_actor::motions::of_checkpoint(
        &loaded,
        &a.motions,
        Robot::g1(),
    )?);
    let report = analyze(&loaded, refs)?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let json = a.out.join("experts.json");
    std::fs::write(&json, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("writing {}", json.display()))?;
    heatmap(&report, &a.out.join("experts_heatmap.png"))?;
    scatter(&report, &a.out.join("experts_pca.png"))?;
    for c in &report.clips {
        let w: Vec<String> = c.mean_weights.iter().map(|w| format!("{w:.2}")).collect();
        println!(
            "{:<20} {:>5} steps  α = [{}]",
            c.name,
            c.steps,
            w.join(", ")
        );
    }
    println!(
        "PCA: {:.0} % + {:.0} % of the feature variance; wrote {}/{{experts.json,experts_heatmap.png,experts_pca.png}}",
        100.0 * report.pca_explained[0],
        100.0 * report.pca_explained[1],
        a.out.display()
    );
    Ok(())
}

fn heatmap(r: &ExpertReport, png: &Path) -> anyhow::Result<()> {
    crate::plot_cmd::register_font()?;
    let draw = |e: &dyn std::fmt::Display| anyhow::anyhow!("{}: {e}", png.display());
    let (rows, cols) = (r.clips.len().max(1), r.experts.max(1));
    let root = BitMapBackend::new(png, (200 + 80 * cols as u32, 100 + 34 * rows as u32))
        .into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw(&e))?;
    let top = r
        .clips
        .iter()
        .flat_map(|c| c.mean_weights.iter().copied())
        .fold(1e-9f64, f64::max);
    let mut chart = ChartBuilder::on(&root)
        .caption("mean expert weight per clip", ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(140)
        .build_cartesian_2d(
            (0..cols - 1).into_segmented(),
            (0..rows - 1).into_segmented(),
        )
        .map_err(|e| draw(&e))?;
    let names: Vec<String> = r.clips.iter().map(|c| c.name.clone()).collect();
    let centre = |v: &SegmentValue<usize>| match v {
        SegmentValue::CenterOf(i) => Some(*i),
        _ => None,
    };
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(cols)
        .y_labels(rows)
        .x_label_formatter(&|v| centre(v).map(|i| format!("expert {i}")).unwrap_or_default())
        .y_label_formatter(&|v| {
            centre(v)
                .and_then(|i| names.get(i).cloned())
                .unwrap_or_default()
        })
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(|e| draw(&e))?;
    chart
        .draw_series(r.clips.iter().enumerate().flat_map(|(y, c)| {
            c.mean_weights.iter().enumerate().map(move |(x, &w)| {
                let t = (w / top).clamp(0.0, 1.0);
                let shade = (255.0 * (1.0 - t)) as u8;
                Rectangle::new(
                    [
                        (SegmentValue::Exact(x), SegmentValue::Exact(y)),
                        (SegmentValue::Exact(x + 1), SegmentValue::Exact(y + 1)),
                    ],
                    RGBColor(shade, shade, 255).filled(),
                )
            })
        }))
        .map_err(|e| draw(&e))?;
    root.present().map_err(|e| draw(&e))?;
    Ok(())
}

fn scatter(r: &ExpertReport, png: &Path) -> anyhow::Result<()> {
    crate::plot_cmd::register_font()?;
    let draw = |e: &dyn std::fmt::Display| anyhow::anyhow!("{}: {e}", png.display());
    let root = BitMapBackend::new(png, (800, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw(&e))?;
    let bounds = |k: usize| {
        let (lo, hi) = r.pca_points.iter().fold((f64::MAX, f64::MIN), |(a, b), p| {
            (a.min(p.1[k]), b.max(p.1[k]))
        });
        if lo > hi {
            (-1.0, 1.0)
        } else {
            let pad = ((hi - lo) * 0.05).max(1e-6);
            (lo - pad, hi + pad)
        }
    };
    let ((x0, x1), (y0, y1)) = (bounds(0), bounds(1));
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "expert features, PCA ({:.0} % + {:.0} % of the variance)",
                100.0 * r.pca_explained[0],
                100.0 * r.pca_explained[1]
            ),
            ("sans-serif", 16),
        )
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| draw(&e))?;
    chart
        .configure_mesh()
        .x_desc("PC 1")
        .y_desc("PC 2")
        .light_line_style(WHITE)
        .label_style(("sans-serif", 11))
        .draw()
        .map_err(|e| draw(&e))?;
    for (c, clip) in r.clips.iter().enumerate() {
        let colour = Palette99::pick(c).to_rgba();
        chart
            .draw_series(
                r.pca_points
                    .iter()
                    .filter(|p| p.0 == c)
                    .map(|p| Circle::new((p.1[0], p.1[1]), 2, colour.filled())),
            )
            .map_err(|e| draw(&e))?
            .label(clip.name.clone())
            .legend(move |(x, y)| Circle::new((x, y), 4, colour.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 11))
        .draw()
        .map_err(|e| draw(&e))?;
    root.present().map_err(|e| draw(&e))?;
    Ok(())
}
