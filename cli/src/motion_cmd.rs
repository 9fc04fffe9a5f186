//! `vms motion inspect | import | list | builtin`.

use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::Subcommand;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use vms_motion::import::import_paths;
use vms_motion::{Dataset, LoadedMotion, QuatOrder, ReadOptions};
use vms_robot::Robot;

#[derive(Subcommand)]
pub enum MotionCmd {
    /// Read one motion file (CSV, pickle, NPZ, `builtin:NAME` or a dataset's
    /// `clips/ID.safetensors`), resample it to 50 Hz and report it.
    Inspect {
        file: PathBuf,
        /// Quaternion order of CSV files.
        #[arg(long, default_value = "xyzw")]
        quat_order: QuatOrder,
        /// One JSON object with the metadata and the resampled series.
        #[arg(long)]
        json: bool,
        /// Shift the root height so that the clip's stance soles rest on the floor (the feet's
        /// stance level, `vms_motion::floor`).
        #[arg(long)]
        ground: bool,
    },
    /// Import files and directories (recursively) into a content-hashed dataset.
    Import {
        #[arg(required = true)]
        paths: Vec<PathBuf>,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value = "xyzw")]
        quat_order: QuatOrder,
        /// Import the valid files and report the invalid ones instead of failing.
        #[arg(long)]
        skip_invalid: bool,
        /// Shift each clip's root height so that its stance soles rest on the floor (the feet's
        /// stance level with a slow per-frame correction, `vms_motion::floor`; reported as a
        /// `Grounded` warning).
        #[arg(long)]
        ground: bool,
        /// Keep clips that nearly repeat one already in the dataset or imported with them (the
        /// same motion in two formats: joints within 0.05 rad and root within 5 cm RMS); by
        /// default they are skipped and listed.
        #[arg(long)]
        keep_near_duplicates: bool,
    },
    /// List the clips of a dataset.
    List {
        dir: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Write the built-in procedural motion set as a dataset.
    Builtin {
        #[arg(long)]
        out: PathBuf,
    },
}

pub fn run(cmd: MotionCmd) -> anyhow::Result<()> {
    match cmd {
        MotionCmd::Inspect {
            file,
            quat_order,
            json,
            ground,
        } => inspect(
            file,
            ReadOptions {
                quat_order,
                ground,
                ..ReadOptions::default()
            },
            json,
        ),
        MotionCmd::Import {
            paths,
            out,
            quat_order,
            skip_invalid,
            ground,
            keep_near_duplicates,
        } => import(
            paths,
            out,
            ReadOptions {
                quat_order,
                ground,
                keep_near_duplicates,
            },
            skip_invalid,
        ),
        MotionCmd::List { dir, json } => list(dir, json),
        MotionCmd::Builtin { out } => builtin(out),
    }
}

fn inspect(file: PathBuf, options: ReadOptions, as_json: bool) -> anyhow::Result<()> {
    let robot = Robot::g1();
    let motions = vms_motion::open(&file.to_string_lossy(), &options, robot)?;
    if motions.len() > 1 {
        tracing::warn!(
            "{} holds {} clips; showing the first ({})",
            file.display(),
            motions.len(),
            motions[0].clip.name
        );
    }
    let m = &motions[0];
    let c = &m.clip;
    let floor = vms_motion::Floor::estimate(&m.track, c.fps).map(|f| f.report(&m.track.lowest_z));
    if as_json {
        let mut v = json!({
            "format": m.format.as_str(),
            "clips_in_file": motions.len(),
            "source_fps": m.source_fps,
            "source_frames": m.source_frames,
            "source_dof": m.source_dof,
            "frames": c.frames(),
            "duration_s": c.duration(),
            "warnings": m.warnings,
            "lowest_z": m.track.lowest_z,
            "floor": floor,
        });
        // The clip's series and its floor's.
        if let (Some(o), serde_json::Value::Object(series)) =
            (v.as_object_mut(), vms_motion::ground::clip_json(c, robot))
        {
            o.extend(series);
        }
        println!("{}", serde_json::to_string(&v)?);
    } else {
        println!("{}: {} ({})", file.display(), c.name, m.format.as_str());
        println!(
            "  source: {} frames at {} Hz, {} joints",
            m.source_frames, m.source_fps, m.source_dof
        );
        println!(
            "  resampled: {} frames at {} Hz, {:.2} s",
            c.frames(),
            c.fps,
            c.duration()
        );
        if let Some(f) = floor {
            println!(
                "  floor: offset {:+.1} mm (drift {:.1} mm), stance {:.0} % of frames, lowest point above it p10/p50/p90 {:+.1}/{:+.1}/{:+.1} mm, frame-0 start drop {:.1} mm, starts > 1 cm up {:.1} % of frames",
                1000.0 * f.offset_m,
                1000.0 * f.drift_m,
                100.0 * f.stance_fraction,
                1000.0 * f.lowest_p10_m,
                1000.0 * f.lowest_p50_m,
                1000.0 * f.lowest_p90_m,
                1000.0 * f.frame0_drop_m,
                100.0 * f.airborne_start_fraction
            );
        }
        print_warnings(&c.name, &m.warnings);
    }
    Ok(())
}

fn print_warnings(name: &str, warnings: &[vms_motion::Warning]) {
    for w in warnings {
        eprintln!("warning: {name}: {}", w.message);
    }
}

fn import(
    paths: Vec<PathBuf>,
    out: PathBuf,
    options: ReadOptions,
    skip_invalid: bool,
) -> anyhow::Result<()> {
    let robot = Robot::g1();
    let files = vms_motion::import::collect_inputs(&paths)?;
    let bar = ProgressBar::new(files.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} {msg}").expect("valid template"),
    );
    let report = import_paths(&paths, &out, &options, skip_invalid, robot, |f| {
        bar.set_message(
            f.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
        );
        bar.inc(1);
    });
    bar.finish_and_clear();
    let report = report?;
    for e in &report.skipped {
        eprintln!("skipped: {e}");
    }
    let mut n_warn = 0;
    for (name, ws) in &report.warnings {
        n_warn += ws.len();
        print_warnings(name, ws);
    }
    for d in &report.summary.duplicates {
        eprintln!("duplicate: {d}");
    }
    for d in &report.summary.near_duplicates {
        eprintln!("near-duplicate, skipped (--keep-near-duplicates keeps it): {d}");
    }
    let ds = Dataset::open(&out)?;
    println!(
        "imported {} clips from {} files into {} ({} skipped as invalid, {} duplicates, {} near-duplicates, {} warnings); dataset now has {} clips, {} frames, {:.1} s",
        report.summary.added.len(),
        report.files,
        out.display(),
        report.skipped.len(),
        report.summary.duplicates.len(),
        report.summary.near_duplicates.len(),
        n_warn,
        ds.manifest.clips.len(),
        ds.manifest.total_frames(),
        ds.manifest.total_duration()
    );
    Ok(())
}

fn list(dir: PathBuf, as_json: bool) -> anyhow::Result<()> {
    let ds = Dataset::open(&dir)?;
    if as_json {
        println!("{}", serde_json::to_string_pretty(&ds.manifest.clips)?);
        return Ok(());
    }
    println!(
        "{:<16}  {:<40} {:<9} {:>6} {:>8} {:>5}",
        "id", "name", "format", "frames", "seconds", "warn"
    );
    for c in &ds.manifest.clips {
        println!(
            "{:<16}  {:<40} {:<9} {:>6} {:>8.2} {:>5}",
            c.id,
            c.name,
            c.format.as_str(),
            c.frames,
            c.duration_s,
            c.warnings.len()
        );
    }
    let counts = ds.warning_counts();
    println!(
        "{} clips, {} frames, {:.1} s at {} Hz{}",
        ds.manifest.clips.len(),
        ds.manifest.total_frames(),
        ds.manifest.total_duration(),
        ds.manifest.fps,
        if counts.is_empty() {
            String::new()
        } else {
            format!(
                "; warnings: {}",
                counts
                    .iter()
                    .map(|(k, n)| format!("{k:?} {n}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        }
    );
    Ok(())
}

fn builtin(out: PathBuf) -> anyhow::Result<()> {
    let robot = Robot::g1();
    let specs = vms_motion::builtin::catalog();
    let bar = ProgressBar::new(specs.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} {msg}").expect("valid template"),
    );
    let mut motions: Vec<LoadedMotion> = Vec::new();
    for spec in specs {
        bar.set_message(spec.name);
        let clip = vms_motion::builtin::generate(spec, robot)
            .with_context(|| format!("generating built-in clip {}", spec.name))?;
        motions.push(vms_motion::builtin::to_loaded(clip, robot));
        bar.inc(1);
    }
    bar.finish_and_clear();
    if motions.iter().any(|m| !m.warnings.is_empty()) {
        for m in &motions {
            print_warnings(&m.clip.name, &m.warnings);
        }
        bail!("built-in clips raised warnings");
    }
    let mut ds = Dataset::open_or_new(&out, robot)?;
    // The procedural set is designed clip by clip: keep every one (some stand still alike).
    let s = ds.add(&motions, true)?;
    println!(
        "wrote {} built-in clips to {} ({} already present); dataset has {} clips, {:.1} s",
        s.added.len(),
        out.display(),
        s.duplicates.len(),
        ds.manifest.clips.len(),
        ds.manifest.total_duration()
    );
    Ok(())
}
