//! `vms-runtime`: an exported policy (`vms export --onnx`) tracking a clip through a robot back
//! end, with nothing from training but the ONNX file and the clip. Back end today: `sim` (the
//! project's engine, in process, lockstep; `--realtime` paces it at the policy's rate). Ctrl-C
//! and SIGTERM put the motors into damping before the process exits. Its own binary: the ONNX
//! runtime (tract) stays out of `vms`'s build.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use clap::{Parser, ValueEnum};
use vms_robot::Robot;
use vms_runtime::{ControlConfig, Controller, OnnxPolicy, Phase, SimRobot};
use vms_sim::env::Reference;

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Backend {
    /// The project's engine, in process.
    Sim,
}

#[derive(Parser)]
#[command(
    version,
    about = "An exported VMS policy driving a G1: vms-runtime --onnx F --motion M"
)]
struct Args {
    /// The exported policy (`vms export CHECKPOINT --onnx FILE`).
    #[arg(long)]
    onnx: PathBuf,
    /// The clip to track: `builtin:NAME`, a motion file, or a dataset's `clips/ID.safetensors`.
    #[arg(long)]
    motion: String,
    #[arg(long, value_enum, default_value_t = Backend::Sim)]
    backend: Backend,
    /// Start-up ramp from the measured pose to the clip's first frame [s].
    #[arg(long, default_value_t = 2.0)]
    ramp_s: f64,
    /// Damping when the newest state is older than this [ms].
    #[arg(long, default_value_t = 60)]
    stale_ms: u64,
    /// Stop after this long [s] (default: the ramp and the clip, then one second of hold).
    #[arg(long)]
    seconds: Option<f64>,
    /// Pace the ticks at the policy's rate (a simulator otherwise runs as fast as it can).
    #[arg(long)]
    realtime: bool,
    /// One JSON line per tick here.
    #[arg(long)]
    log: Option<PathBuf>,
    /// With the `sim` back end: the robot starts at this frame of the clip (default 0).
    #[arg(long, default_value_t = 0)]
    start_frame: usize,
}

fn clip(motion: &str, robot: &'static Robot) -> anyhow::Result<Reference> {
    let clip = if let Some(name) = motion.strip_prefix("builtin:") {
        vms_motion::builtin::generate(vms_motion::builtin::find(name)?, robot)?
    } else if motion.ends_with(".safetensors") {
        let (ds, entry) = vms_motion::Dataset::of_clip_file(Path::new(motion))?;
        ds.load_clip(&entry)?
    } else {
        let mut m = vms_motion::load_file(Path::new(motion), &Default::default(), robot)?;
        m.remove(0).clip
    };
    Ok(Reference::new(clip, robot))
}

fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("VMS_LOG")
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    let a = Args::parse();
    let robot = Robot::g1();
    let mut policy = OnnxPolicy::load(&a.onnx)?;
    let spec = policy.obs_spec()?;
    let reference = clip(&a.motion, robot)?;
    if a.start_frame >= reference.clip.frames() {
        bail!(
            "--start-frame {}: the clip has {} frames",
            a.start_frame,
            reference.clip.frames()
        );
    }
    let config = ControlConfig {
        ramp_s: a.ramp_s,
        stale_after: Duration::from_millis(a.stale_ms),
        ..ControlConfig::default()
    };
    let mut ctl = Controller::new(robot, &spec, reference.clone(), config)?;
    if let Some(p) = &a.log {
        let f = std::fs::File::create(p).with_context(|| format!("creating {}", p.display()))?;
        ctl = ctl.with_log(Box::new(std::io::BufWriter::new(f)));
    }
    let env: vms_config::EnvConfig = vms_config::EnvConfig {
        decimation: spec["action"]["decimation"].as_u64().unwrap_or(4) as usize,
        ..Default::default()
    };
    let mut io = match a.backend {
        Backend::Sim => SimRobot::at_reference(robot, &env, &reference, a.start_frame),
    };
    let hz = spec["action"]["control_hz"].as_f64().unwrap_or(50.0);
    let period = Duration::from_secs_f64(1.0 / hz);
    let seconds = a
        .seconds
        .unwrap_or(a.ramp_s + reference.clip.duration() + 1.0);
    let ticks = (seconds * hz).round() as u64;
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst)).context("signal handler")?;
    tracing::info!(
        "{}: {} ({} observation), tracking {} ({} frames) for {ticks} ticks at {hz} Hz",
        a.onnx.display(),
        policy
            .metadata
            .get("vms.policy_kind")
            .map_or("?", String::as_str),
        spec["observation"].as_str().unwrap_or("?"),
        reference.clip.name,
        reference.clip.frames()
    );
    let start = Instant::now();
    let mut last = Phase::Waiting;
    for k in 0..ticks {
        if stop.load(Ordering::SeqCst) {
            tracing::info!("stopping: damping");
            break;
        }
        let t = ctl.tick(&mut io, &mut policy)?;
        if std::mem::discriminant(&t.phase) != std::mem::discriminant(&last) {
            tracing::info!("tick {k}: {:?} (frame {})", t.phase, t.frame);
            last = t.phase.clone();
        }
        if a.realtime {
            let next = start + period * (k as u32 + 1);
            std::thread::sleep(next.saturating_duration_since(Instant::now()));
        }
    }
    ctl.stop(&mut io)?;
    tracing::info!("done: {:?}", ctl.phase());
    Ok(())
}
