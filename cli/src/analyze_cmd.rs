//! `vms analyze experts CHECKPOINT --motions … --out DIR`: how a mixture actor uses its experts
//! (paper Figs. 3–4): `experts.json` (per clip the mean router weight of each expert; the PCA
//! points), `experts_heatmap.png` (clips × experts, darker = more weight) and `experts_pca.png`
//! (the mixed expert feature of every step on its first two principal components, one colour
//! per clip).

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
    let AnalyzeCmd::Experts(a) = cmd;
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
