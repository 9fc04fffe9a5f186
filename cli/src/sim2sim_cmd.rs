//! `vms sim2sim CHECKPOINT --motions …`: the checkpoint tracks every clip in the project's engine
//! (as `vms eval` runs it: nominal physics, frame 0, deterministic actions) and, exported to ONNX,
//! in MuJoCo (`bench/sim2sim_mujoco.py`, built into this binary, run by `python3` with `mujoco`
//! and `onnxruntime`: `pip install -r bench/sim2sim-requirements.txt`), which rebuilds the
//! observation from the export's `vms.obs_spec` alone. Prints per clip success, frames and
//! E_mpkpe in each engine, the clips where they disagree most, and how far MuJoCo's observations
//! and actions of the first control steps are from the project's (the first from the same start
//! state: a layout or convention drift shows there); `--json` prints it all as one object,
//! `--out DIR` writes `sim2sim.json` and `table.md`.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;

use anyhow::{bail, Context};
use clap::Args;
use serde_json::{json, Value};
use vms_actor::eval_run::{run_eval, DriverKind};
use vms_actor::evaluate::EvalOptions;
use vms_actor::loaded::{load_policy, observation_of, LoadedPolicy};
use vms_robot::Robot;
use vms_sim::env::Reference;

/// The MuJoCo runner, as committed in `bench/`.
const SCRIPT: &str = include_str!("../../bench/sim2sim_mujoco.py");

#[derive(Args)]
pub struct Sim2SimArgs {
    /// The checkpoint (path without extension, or its .json).
    checkpoint: PathBuf,
    /// Motions: `builtin:NAME` or dataset directories (default: the checkpoint's own).
    #[arg(long, visible_alias = "motion", num_args = 1..)]
    motions: Vec<String>,
    /// Control steps whose observations and actions are compared between the engines.
    #[arg(long, default_value_t = 4)]
    trace_steps: usize,
    /// The Python interpreter with mujoco and onnxruntime (default: $VMS_PYTHON, else python3).
    #[arg(long)]
    python: Option<String>,
    /// Prints the comparison as one JSON object.
    #[arg(long)]
    json: bool,
    /// Writes sim2sim.json and table.md here.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// The project's engine's rows and actions of the first `steps` control steps of rollout 0 of
/// each clip (the reset state first).
type Trace = Vec<(Vec<Vec<f32>>, Vec<Vec<f32>>)>;

fn max_diff(a: &[f32], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (*x as f64 - y).abs()).fold(
        if a.len() == b.len() {
            0.0
        } else {
            f64::INFINITY
        },
        f64::max,
    )
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .map(|a| a.iter().filter_map(Value::as_f64).collect())
        .unwrap_or_default()
}

/// Runs the MuJoCo side in `dir`: its report and its trace.
fn mujoco(
    python: &str,
    dir: &Path,
    onnx: &[u8],
    clips: &[Value],
    steps: usize,
) -> anyhow::Result<(Value, Value)> {
    let write = |name: &str, bytes: &[u8]| -> anyhow::Result<PathBuf> {
        let p = dir.join(name);
        std::fs::write(&p, bytes).with_context(|| format!("writing {}", p.display()))?;
        Ok(p)
    };
    let script = write("sim2sim_mujoco.py", SCRIPT.as_bytes())?;
    let urdf = write("g1_23dof.urdf", vms_robot::g1::G1_URDF.as_bytes())?;
    let model = write("policy.onnx", onnx)?;
    let mut files = Vec::new();
    for (i, c) in clips.iter().enumerate() {
        files.push(write(&format!("clip_{i}.json"), c.to_string().as_bytes())?);
    }
    let (report, trace) = (dir.join("mujoco.json"), dir.join("trace.json"));
    let out = Command::new(python)
        .arg(&script)
        .arg(&model)
        .arg("--motions")
        .args(&files)
        .arg("--urdf")
        .arg(&urdf)
        .arg("--json")
        .arg(&report)
        .arg("--trace")
        .arg(&trace)
        .args(["--trace-steps", &steps.to_string()])
        .output()
        .with_context(|| format!("starting {python} (set --python or VMS_PYTHON)"))?;
    let stderr = String::from_utf8_lossy(&out.stderr);
    match out.status.code() {
        Some(0) => {}
        Some(3) => bail!(
            "{} (the MuJoCo side needs `{python} -m pip install -r bench/sim2sim-requirements.txt`)",
            stderr.trim()
        ),
        _ => bail!("the MuJoCo runner failed ({}): {}", out.status, stderr.trim()),
    }
    let read = |p: &Path| -> anyhow::Result<Value> {
        let text =
            std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
        serde_json::from_str(&text).with_context(|| format!("parsing {}", p.display()))
    };
    Ok((read(&report)?, read(&trace)?))
}

/// The Python interpreter `vms sim2sim` runs: `--python`, else $VMS_PYTHON, else python3.
pub fn python(given: Option<&str>) -> String {
    given
        .map(str::to_string)
        .or_else(|| std::env::var("VMS_PYTHON").ok())
        .unwrap_or_else(|| "python3".into())
}

/// The clip JSON of a reference for the MuJoCo script: the grounded clip's series with its floor
/// series as `vms motion inspect --json` writes them (`vms_motion::ground::clip_json_with_floor`):
/// `floor_z` 0 at every frame (the clip is grounded already) and `flight`, which frames are
/// flight frames.
fn clip_json(r: &Reference) -> Value {
    let n = r.clip.frames();
    let flight: Vec<bool> = (0..n).map(|t| r.flight(t)).collect();
    vms_motion::ground::clip_json_with_floor(&r.clip, &vec![0.0; n], &flight)
}

/// The comparison of `loaded` (reports name it `name`) on `refs` in both engines, the first
/// `trace_steps` control steps' rows and actions compared.
pub fn compare(
    loaded: &LoadedPolicy,
    name: &str,
    refs: Arc<Vec<Reference>>,
    python: &str,
    trace_steps: usize,
) -> anyhow::Result<Value> {
    let robot = Robot::g1();
    // The project's engine, recording the first steps' rows of rollout 0 of every clip.
    let observation = observation_of(loaded);
    let opts = EvalOptions {
        env: loaded.config.env.clone(),
        rollouts: 1,
        randomize: false,
        seed: 0,
        batch: 64,
    };
    let mut rows: Vec<Vec<Vec<f32>>> = vec![Vec::new(); refs.len()];
    let clips: Vec<usize> = (0..refs.len()).collect();
    let report = run_eval(
        robot,
        refs.clone(),
        &clips,
        Some(loaded),
        Some(name),
        DriverKind::Policy,
        &opts,
        &mut |_| true,
        &mut |o| {
            let r = &mut rows[o.clip];
            if o.rollout == 0 && !o.ended && r.len() < trace_steps {
                let mut row = Vec::new();
                o.env.observation(observation, &mut row);
                r.push(row);
            }
        },
    )?;
    let mut trace: Trace = Vec::new();
    for r in rows {
        let actions = r
            .iter()
            .map(|row| loaded.act(row, 1))
            .collect::<Result<Vec<_>, _>>()?;
        trace.push((r, actions));
    }

    // MuJoCo, from the export and the clips alone.
    let onnx = vms_actor::export::onnx(loaded, robot)?;
    let series: Vec<Value> = refs.iter().map(clip_json).collect();
    let tmp = tempfile::tempdir().context("a temporary folder")?;
    let (mj, mj_trace) = mujoco(python, tmp.path(), &onnx, &series, trace_steps)?;

    let vms = serde_json::to_value(&report)?;
    let mut per_clip = Vec::new();
    for (i, (rows, actions)) in trace.iter().enumerate() {
        let (v, m, t) = (&vms["clips"][i], &mj["clips"][i], &mj_trace[i]);
        let obs_diff: Vec<f64> = rows
            .iter()
            .zip(t["obs"].as_array().into_iter().flatten())
            .map(|(r, o)| max_diff(r, &numbers(o)))
            .collect();
        let action_diff: Vec<f64> = actions
            .iter()
            .zip(t["actions"].as_array().into_iter().flatten())
            .map(|(r, o)| max_diff(r, &numbers(o)))
            .collect();
        let side = |x: &Value| {
            json!({
                "success_rate": x["success_rate"],
                "scored_frames": x["scored_frames"],
                "e_mpkpe_mm": x["e_mpkpe_mm"],
                "e_mpjpe_rad": x["e_mpjpe_rad"],
                "terminations": x["terminations"],
            })
        };
        per_clip.push(json!({
            "name": v["name"],
            "frames": v["frames"],
            "vms": side(v),
            "mujoco": side(m),
            "frames_difference": m["scored_frames"].as_i64().unwrap_or(0)
                - v["scored_frames"].as_i64().unwrap_or(0),
            "obs_max_diff": obs_diff,
            "action_max_diff": action_diff,
        }));
    }
    Ok(json!({
        "checkpoint": name,
        "engines": ["vms", mj["engine"]],
        "vms": vms,
        "mujoco": mj,
        "clips": per_clip,
    }))
}

/// Writes `sim2sim.json` and `table.md` of a comparison into `dir`.
pub fn write(dir: &Path, out: &Value) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let files = [
        ("sim2sim.json", serde_json::to_string_pretty(out)?),
        ("table.md", table(out)),
    ];
    for (f, text) in files {
        let p = dir.join(f);
        std::fs::write(&p, text).with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}

pub fn run(a: Sim2SimArgs) -> anyhow::Result<()> {
    let loaded = load_policy(&a.checkpoint)?;
    let refs = Arc::new(vms_actor::motions::of_checkpoint(
        &loaded,
        &a.motions,
        Robot::g1(),
    )?);
    let name = a.checkpoint.display().to_string();
    let out = compare(
        &loaded,
        &name,
        refs,
        &python(a.python.as_deref()),
        a.trace_steps,
    )?;
    if let Some(dir) = &a.out {
        write(dir, &out)?;
    }
    if a.json {
        println!("{out}");
    } else {
        print!("{}", table(&out));
    }
    Ok(())
}

/// The comparison as a Markdown table, clips in order, then the largest disagreements.
pub fn table(out: &Value) -> String {
    let f = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    let mut s = format!(
        "sim2sim of {}: vms vs {}\n\n| clip | frames | vms success | vms frames | vms E_mpkpe mm | \
         MuJoCo success | MuJoCo frames | MuJoCo E_mpkpe mm | step-0 action Δ |\n|---|---|---|---|---|---|---|---|---|\n",
        out["checkpoint"].as_str().unwrap_or(""),
        out["engines"][1].as_str().unwrap_or("mujoco"),
    );
    let clips = out["clips"].as_array().cloned().unwrap_or_default();
    for c in &clips {
        s += &format!(
            "| {} | {} | {:.0} % | {} | {:.1} | {:.0} % | {} | {:.1} | {:.1e} |\n",
            c["name"].as_str().unwrap_or(""),
            c["frames"],
            100.0 * f(&c["vms"]["success_rate"]),
            c["vms"]["scored_frames"],
            f(&c["vms"]["e_mpkpe_mm"]),
            100.0 * f(&c["mujoco"]["success_rate"]),
            c["mujoco"]["scored_frames"],
            f(&c["mujoco"]["e_mpkpe_mm"]),
            f(&c["action_max_diff"][0]),
        );
    }
    let (v, m) = (&out["vms"], &out["mujoco"]);
    s += &format!(
        "| **all** | | {:.0} % | {} | {:.1} | {:.0} % | {} | {:.1} | |\n",
        100.0 * f(&v["success_rate"]),
        v["scored_frames"],
        f(&v["e_mpkpe_mm"]),
        100.0 * f(&m["success_rate"]),
        m["scored_frames"],
        f(&m["e_mpkpe_mm"]),
    );
    let mut worst: Vec<&Value> = clips.iter().collect();
    worst.sort_by_key(|c| std::cmp::Reverse(c["frames_difference"].as_i64().unwrap_or(0).abs()));
    let names: Vec<String> = worst
        .iter()
        .take(3)
        .map(|c| {
            format!(
                "{} ({:+} frames)",
                c["name"].as_str().unwrap_or(""),
                c["frames_difference"].as_i64().unwrap_or(0)
            )
        })
        .collect();
    s += &format!(
        "\nLargest disagreements (MuJoCo − vms frames): {}\n",
        names.join(", ")
    );
    s
}
