//! `vms curate`: dataset curation in one process (paper §III-A, `vms_actor::curation`): the
//! arguments, a progress bar, `curation_report.json` (every excluded clip with its reason and
//! figures) and `oracle_eval.json` beside the curated dataset, and the summary.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use vms_actor::curation::CurationOptions;
use vms_config::curate::StaticFilters;

use crate::eval_cmd::OnOff;

#[derive(Args)]
pub struct CurateArgs {
    /// The source dataset directory.
    dataset: PathBuf,
    /// The oracle checkpoint (path without extension).
    #[arg(long)]
    oracle: PathBuf,
    /// The curated dataset directory to write (must not hold a dataset).
    #[arg(long)]
    out: PathBuf,
    /// Lowest oracle success rate a clip keeps its place with.
    #[arg(long, default_value_t = 1.0)]
    min_success: f64,
    #[arg(long, default_value_t = 1)]
    rollouts: usize,
    #[arg(long, value_enum, default_value_t = OnOff::Off)]
    randomize: OnOff,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// TOML with thresholds of the static filters (fields of `StaticFilters`; the rest default).
    #[arg(long)]
    filters: Option<PathBuf>,
    /// Prints the curation report as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: CurateArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        (0.0..=1.0).contains(&a.min_success),
        "--min-success: a rate in [0, 1], got {}",
        a.min_success
    );
    let filters: StaticFilters = match &a.filters {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            vms_config::toml_text::parse(&text, "")
                .map_err(|e| anyhow::anyhow!("{}: invalid filters: {e}", p.display()))?
        }
        None => StaticFilters::default(),
    };
    let bar = crate::eval_cmd::rollout_bar(0, "oracle rollouts", a.json);
    let (report, eval) = vms_actor::curation::curate_dataset(
        &a.dataset,
        &a.oracle,
        &a.out,
        &CurationOptions {
            min_success: a.min_success,
            rollouts: a.rollouts,
            randomize: a.randomize == OnOff::On,
            seed: a.seed,
            filters,
        },
        &mut |n, total| {
            bar.set_length(total as u64);
            bar.set_position(n as u64);
        },
    )?;
    bar.finish_and_clear();
    let write = |name: &str, text: String| {
        let p = a.out.join(name);
        std::fs::write(&p, text).with_context(|| format!("writing {}", p.display()))
    };
    write(
        "curation_report.json",
        serde_json::to_string_pretty(&report)?,
    )?;
    write("oracle_eval.json", serde_json::to_string_pretty(&eval)?)?;
    let floors = floor_reports(&a.dataset)?;
    write("floors.json", serde_json::to_string_pretty(&floors)?)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "kept {} of {} clips in {}",
            report.clips_kept,
            report.clips_in,
            a.out.display()
        );
        for e in &report.excluded {
            println!("  excluded {} ({}): {}", e.clip, e.reason, e.message);
        }
        for f in floors.as_array().into_iter().flatten() {
            println!(
                "  floor {}: offset {:+.1} mm, stance {:.0} %, lowest above floor p10/p50/p90 {:+.1}/{:+.1}/{:+.1} mm, frame-0 drop {:.1} mm",
                f["clip"].as_str().unwrap_or("?"),
                1000.0 * f["offset_m"].as_f64().unwrap_or(f64::NAN),
                100.0 * f["stance_fraction"].as_f64().unwrap_or(f64::NAN),
                1000.0 * f["lowest_p10_m"].as_f64().unwrap_or(f64::NAN),
                1000.0 * f["lowest_p50_m"].as_f64().unwrap_or(f64::NAN),
                1000.0 * f["lowest_p90_m"].as_f64().unwrap_or(f64::NAN),
                1000.0 * f["frame0_drop_m"].as_f64().unwrap_or(f64::NAN),
            );
        }
    }
    Ok(())
}

/// Per clip of the source dataset, its floor (`vms_motion::floor`) as `vms motion inspect`
/// reports it: offset, drift, stance fraction, lowest point above the floor, frame-0 drop.
fn floor_reports(dataset: &std::path::Path) -> anyhow::Result<serde_json::Value> {
    let robot = vms_robot::Robot::g1();
    let ds = vms_motion::Dataset::open(dataset)?;
    let mut out = Vec::new();
    for entry in &ds.manifest.clips {
        let clip = ds.load_clip(entry)?;
        let track = vms_motion::MotionTrack::new(&clip, robot);
        let mut v = match vms_motion::Floor::estimate(&track, clip.fps) {
            Some(f) => serde_json::to_value(f.report(&track.lowest_z))?,
            None => serde_json::json!({}),
        };
        v["clip"] = serde_json::Value::String(clip.name.clone());
        out.push(v);
    }
    Ok(serde_json::Value::Array(out))
}
