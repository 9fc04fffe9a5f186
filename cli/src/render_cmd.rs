//! `vms render`: one clip's rollout drawn without a browser, for reports and CI — an animated
//! GIF or a PNG contact sheet of the robot beside its reference ghost from a fixed camera. The
//! rollout runs with the code of `vms eval` (a checkpoint, `--replay`, `--pd-baseline`), or is
//! read from `vms eval --out DIR --record` (`--eval DIR`).

use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::Args;
use vms_robot::Robot;
use vms_view::recording::Recording;
use vms_view::render::{render, RenderOptions};

use crate::eval_cmd::DriveArgs;

#[derive(Args)]
pub struct RenderArgs {
    #[command(flatten)]
    drive: DriveArgs,
    /// Reads the rollout from a recording (`vms eval --out DIR --record`) instead of running it.
    #[arg(long, conflicts_with_all = ["checkpoint", "replay", "pd_baseline"])]
    eval: Option<PathBuf>,
    /// The clip to draw, by name (default: the first of the motions or the recording).
    #[arg(long)]
    clip: Option<String>,
    /// The image: `.gif` (animation) or `.png` (contact sheet).
    #[arg(long)]
    out: PathBuf,
    /// Steps drawn, `A..B` (B excluded; either side may be left out).
    #[arg(long, default_value = "..")]
    frames: String,
    /// Every k-th of those steps.
    #[arg(long, default_value_t = 1)]
    every: usize,
    /// Image size WxH in pixels (a contact sheet's tile size).
    #[arg(long, default_value = "480x360")]
    size: String,
    /// Tiles of a PNG contact sheet.
    #[arg(long, default_value_t = 8)]
    tiles: usize,
    /// No text overlay.
    #[arg(long)]
    no_text: bool,
}

/// `A..B`, `A..`, `..B`, `..`.
pub fn parse_range(s: &str) -> anyhow::Result<std::ops::Range<usize>> {
    let Some((a, b)) = s.split_once("..") else {
        bail!("--frames {s}: expected A..B (either side may be left out)");
    };
    let num = |t: &str, d: usize| -> anyhow::Result<usize> {
        if t.is_empty() {
            Ok(d)
        } else {
            t.parse()
                .with_context(|| format!("--frames {s}: `{t}` is not a frame number"))
        }
    };
    let r = num(a, 0)?..num(b, usize::MAX)?;
    if r.start >= r.end {
        bail!("--frames {s}: empty range");
    }
    Ok(r)
}

/// `WxH`.
pub fn parse_size(s: &str) -> anyhow::Result<(u32, u32)> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .with_context(|| format!("--size {s}: expected WxH, e.g. 480x360"))?;
    let p = |t: &str| {
        t.trim()
            .parse::<u32>()
            .with_context(|| format!("--size {s}: `{t}`"))
    };
    Ok((p(w)?, p(h)?))
}

fn pick<'a>(
    recs: &'a [Recording],
    clip: &Option<String>,
    what: &str,
) -> anyhow::Result<&'a Recording> {
    match clip {
        None => recs.first().with_context(|| format!("{what}: no clips")),
        Some(name) => recs.iter().find(|r| &r.meta.clip == name).with_context(|| {
            format!(
                "{what}: no clip `{name}` (clips: {})",
                recs.iter()
                    .map(|r| r.meta.clip.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        }),
    }
}

pub fn run(a: RenderArgs) -> anyhow::Result<()> {
    let opts = RenderOptions {
        size: parse_size(&a.size)?,
        steps: parse_range(&a.frames)?,
        every: a.every.max(1),
        tiles: a.tiles.max(1),
        text: !a.no_text,
    };
    let robot = Robot::g1();
    let recs = match &a.eval {
        Some(dir) => vms_view::recording::read_dir(dir)?,
        None => {
            let spec = a.drive.spec(1, 1)?;
            let index = match &a.clip {
                None => 0,
                Some(name) => spec
                    .refs
                    .iter()
                    .position(|r| &r.clip.name == name)
                    .with_context(|| {
                        format!(
                            "--clip {name}: not among the motions ({})",
                            spec.refs
                                .iter()
                                .map(|r| r.clip.name.as_str())
                                .collect::<Vec<_>>()
                                .join(", ")
                        )
                    })?,
            };
            spec.run(&[index], &mut |_, _, _, _, _| true, &mut |_| {})?
                .1
        }
    };
    let source = a
        .eval
        .as_ref()
        .map_or_else(|| "the motions".to_string(), |d| d.display().to_string());
    let rec = pick(&recs, &a.clip, &source)?;
    let r = render(robot, rec, &a.out, &opts)?;
    println!(
        "wrote {} ({} {} of {}x{}; clip {}, {} steps, {})",
        a.out.display(),
        r.frames,
        if a.out.extension().is_some_and(|e| e == "png") {
            "tiles"
        } else {
            "frames"
        },
        r.width,
        r.height,
        rec.meta.clip,
        rec.steps.len(),
        vms_view::scene::ending(rec.meta.success, &rec.meta.terminated_by)
    );
    Ok(())
}
