//! `vms-runtime`: an exported policy (`vms export --onnx`) tracking a clip through a robot back
//! end, with nothing from training but the ONNX file and the clip. Back ends: `sim` (the
//! project's engine, in process, lockstep; `--realtime` paces it at the policy's rate) and
//! `unitree` (Unitree SDK2 over DDS: `rt/lowstate` in, `rt/lowcmd` out, on `--domain` and
//! `--network`; paced at the policy's rate, or in `--lockstep-ms` with a simulator). Ctrl-C and
//! SIGTERM put the motors into damping before the process exits. Its own binary: the ONNX
//! runtime (tract) and DDS stay out of `vms`'s build.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use clap::{Parser, ValueEnum};
use vms_robot::Robot;
use vms_runtime::{
    ControlConfig, Controller, OnnxPolicy, Phase, RobotIo, SimRobot, UnitreeDds, UnitreeDdsConfig,
};
use vms_sim::env::Reference;

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Backend {
    /// The project's engine, in process.
    Sim,
    /// Unitree SDK2 over DDS: the real G1, Unitree's MuJoCo simulator, any SDK2 peer.
    Unitree,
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
    /// Stop after this long [s] from the first state (default: the ramp and the clip, then one
    /// second of hold); the wait for the robot's (or the simulator's) first state does not
    /// count, so a slow start does not eat the time of the ramp or the clip.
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
    /// With `unitree`: the DDS domain id (the G1: 0; Unitree's MuJoCo simulator: 1).
    #[arg(long, default_value_t = 0)]
    domain: u16,
    /// With `unitree`: the network DDS uses, as the local interface's name (e.g. `enp3s0`, the
    /// one on the robot's 192.168.123.0/24) or address (`127.0.0.1` for a local simulator).
    /// Default: every interface.
    #[arg(long)]
    network: Option<String>,
    /// With `unitree`: also read `rt/sportmodestate` for the root's position and velocity (a
    /// simulator or state estimator publishes it; a teacher's observation needs it).
    #[arg(long)]
    sport_state: bool,
    /// With `unitree`: lockstep with a simulator that advances one control period per command;
    /// each tick waits up to this long for the next state [ms].
    #[arg(long)]
    lockstep_ms: Option<u64>,
}

/// The local address of `--network` (an address, or an interface's name).
fn network(name: &str) -> anyhow::Result<std::net::IpAddr> {
    if let Ok(a) = name.parse() {
        return Ok(a);
    }
    let ifs = netdev::get_interfaces();
    let i = ifs.iter().find(|i| i.name == name).with_context(|| {
        let names: Vec<&str> = ifs.iter().map(|i| i.name.as_str()).collect();
        format!(
            "--network {name}: no such interface (here: {})",
            names.join(", ")
        )
    })?;
    let a = i
        .ipv4
        .first()
        .with_context(|| format!("--network {name}: the interface has no IPv4 address"))?;
    Ok(std::net::IpAddr::V4(a.addr()))
}

enum Io {
    Sim(Box<SimRobot>),
    Unitree(Box<UnitreeDds>),
}

impl RobotIo for Io {
    fn read(&mut self) -> Result<Option<vms_runtime::RobotState>, vms_runtime::RuntimeError> {
        match self {
            Io::Sim(r) => r.read(),
            Io::Unitree(r) => r.read(),
        }
    }
    fn send(&mut self, c: &vms_runtime::JointCommand) -> Result<(), vms_runtime::RuntimeError> {
        match self {
            Io::Sim(r) => r.send(c),
            Io::Unitree(r) => r.send(c),
        }
    }
    fn now(&self) -> Duration {
        match self {
            Io::Sim(r) => r.now(),
            Io::Unitree(r) => r.now(),
        }
    }
}

fn clip(motion: &str, robot: &'static Robot) -> anyhow::Result<Reference> {
    let clip = vms_motion::open_clip(motion, &Default::default(), robot)?;
    Ok(Reference::new(clip, robot))
}

fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("VMS_LOG")
                // rustdds logs its discovery chatter at info and warn: errors only unless asked.
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info,rustdds=error")),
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
        Backend::Sim => Io::Sim(Box::new(SimRobot::at_reference(
            robot,
            &env,
            &reference,
            a.start_frame,
        ))),
        Backend::Unitree => {
            let networks = a
                .network
                .as_deref()
                .map(network)
                .transpose()?
                .map(|n| vec![n]);
            Io::Unitree(Box::new(UnitreeDds::new(
                robot,
                UnitreeDdsConfig {
                    domain_id: a.domain,
                    networks,
                    sport_state: a.sport_state,
                    lockstep: a.lockstep_ms.map(Duration::from_millis),
                    ..UnitreeDdsConfig::default()
                },
            )?))
        }
    };
    // A robot runs at the policy's rate; a lockstep simulator paces itself.
    let realtime = a.realtime || (a.backend == Backend::Unitree && a.lockstep_ms.is_none());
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
    let mut since_first_state = 0u64;
    for k in 0u64.. {
        if since_first_state >= ticks {
            break;
        }
        if stop.load(Ordering::SeqCst) {
            tracing::info!("stopping: damping");
            break;
        }
        let t = ctl.tick(&mut io, &mut policy)?;
        if since_first_state > 0 || t.phase != Phase::Waiting {
            since_first_state += 1;
        }
        if std::mem::discriminant(&t.phase) != std::mem::discriminant(&last) {
            tracing::info!("tick {k}: {:?} (frame {})", t.phase, t.frame);
            last = t.phase.clone();
        }
        if realtime {
            let next = start + period.mul_f64((k + 1) as f64);
            std::thread::sleep(next.saturating_duration_since(Instant::now()));
        }
    }
    ctl.stop(&mut io)?;
    if let Io::Unitree(r) = &io {
        // The damping command goes out on DDS's own thread: give it time before the process
        // (and the participant) ends.
        std::thread::sleep(Duration::from_millis(100));
        let s = r.stats();
        tracing::info!(
            "unitree: {} states ({} dropped for a wrong CRC), {} commands",
            s.states,
            s.bad_crc,
            s.commands
        );
    }
    tracing::info!("done: {:?}", ctl.phase());
    Ok(())
}
