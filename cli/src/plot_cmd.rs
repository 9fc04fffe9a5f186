//! `vms plot`: draws columns of a metrics CSV (e.g. `DIR/metrics.csv` of `vms train`) against
//! `iteration` (or another column, `--x`: a campaign's `history.csv` against `samples`) as a
//! PNG, one panel per column, with plotters. Text needs a TrueType font: the
//! file named by `VMS_FONT`, else the first of the usual system fonts that exists.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::Args;
use plotters::prelude::*;

/// Columns drawn when none are named (those of them that the CSV has).
pub const DEFAULT_COLUMNS: [&str; 5] = [
    "mean_episode_length",
    "term_tracking_reward",
    "error_mpkpe_mm",
    "mean_reward",
    "value_loss",
];

#[derive(Args)]
pub struct PlotArgs {
    /// The CSV (header row; an `iteration` column, or the `--x` column).
    #[arg(long)]
    csv: PathBuf,
    /// The column on the x axis.
    #[arg(long, default_value = "iteration")]
    x: String,
    /// The PNG to write.
    #[arg(long)]
    out: PathBuf,
    /// Comma-separated columns (default: episode length, tracking reward, E_mpkpe of the
    /// training rollouts, reward, value loss).
    #[arg(long, value_delimiter = ',')]
    columns: Vec<String>,
}

pub fn run(a: PlotArgs) -> anyhow::Result<()> {
    let cols: Vec<String> = if a.columns.is_empty() {
        default_columns(&a.csv)?
    } else {
        a.columns
    };
    plot_csv(&a.csv, &a.out, &a.x, &cols)?;
    println!("wrote {}", a.out.display());
    Ok(())
}

/// The [`DEFAULT_COLUMNS`] that `csv`'s header has (older runs' CSVs lack some).
pub fn default_columns(csv: &Path) -> anyhow::Result<Vec<String>> {
    use std::io::BufRead;
    let file = std::fs::File::open(csv).with_context(|| format!("{}", csv.display()))?;
    let mut line = String::new();
    std::io::BufReader::new(file)
        .read_line(&mut line)
        .with_context(|| format!("{}", csv.display()))?;
    let header: Vec<&str> = line.trim_end().split(',').collect();
    Ok(DEFAULT_COLUMNS
        .iter()
        .filter(|c| header.contains(c))
        .map(|c| c.to_string())
        .collect())
}

/// Registers a TrueType font as plotters' "sans-serif" (once per process).
pub fn register_font() -> anyhow::Result<()> {
    vms_view::font::register_font().map_err(anyhow::Error::msg)
}

/// Reads column `x` and each of `cols` from a CSV; rows with a non-numeric cell are skipped
/// for that column.
fn read_columns(csv: &Path, x: &str, cols: &[String]) -> anyhow::Result<Vec<Vec<(f64, f64)>>> {
    let text =
        std::fs::read_to_string(csv).with_context(|| format!("reading {}", csv.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .with_context(|| format!("{}: empty file", csv.display()))?
        .split(',')
        .collect();
    let find = |name: &str| {
        header.iter().position(|h| *h == name).with_context(|| {
            format!(
                "{}: no column `{name}` (columns: {})",
                csv.display(),
                header.join(", ")
            )
        })
    };
    let it = find(x)?;
    let idx: Vec<usize> = cols
        .iter()
        .map(|c| find(c))
        .collect::<anyhow::Result<_>>()?;
    let mut series = vec![Vec::new(); cols.len()];
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        let Some(x) = cells.get(it).and_then(|c| c.parse::<f64>().ok()) else {
            continue;
        };
        for (s, &i) in series.iter_mut().zip(&idx) {
            if let Some(y) = cells.get(i).and_then(|c| c.parse::<f64>().ok()) {
                if y.is_finite() {
                    s.push((x, y));
                }
            }
        }
    }
    Ok(series)
}

/// Plots `cols` of `csv` against column `x` into `png` (one panel per column, stacked; points
/// marked where there are few).
pub fn plot_csv(csv: &Path, png: &Path, x: &str, cols: &[String]) -> anyhow::Result<()> {
    if cols.is_empty() {
        bail!("no column to plot");
    }
    let series = read_columns(csv, x, cols)?;
    register_font()?;
    let height = 260 * cols.len() as u32;
    let root = BitMapBackend::new(png, (900, height)).into_drawing_area();
    let draw = |e: &dyn std::fmt::Display| anyhow::anyhow!("{}: {e}", png.display());
    root.fill(&WHITE).map_err(|e| draw(&e))?;
    for (panel, (name, pts)) in root
        .split_evenly((cols.len(), 1))
        .iter()
        .zip(cols.iter().zip(&series))
    {
        let (x0, x1) = pts
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.0), b.max(p.0)));
        let (y0, y1) = pts
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.1), b.max(p.1)));
        let (x0, x1) = if pts.is_empty() {
            (0.0, 1.0)
        } else {
            (x0, x1.max(x0 + 1.0))
        };
        let pad = ((y1 - y0).abs() * 0.05).max(1e-9);
        let (y0, y1) = if pts.is_empty() {
            (0.0, 1.0)
        } else {
            (y0 - pad, y1 + pad)
        };
        let mut chart = ChartBuilder::on(panel)
            .caption(name, ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| draw(&e))?;
        chart
            .configure_mesh()
            .x_desc(x)
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(|e| draw(&e))?;
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), &BLUE))
            .map_err(|e| draw(&e))?;
        if pts.len() <= 50 {
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 4, BLUE.filled())))
                .map_err(|e| draw(&e))?;
        }
    }
    root.present().map_err(|e| draw(&e))?;
    Ok(())
}
