//! `vms`: every role and every user command of VMS as subcommands.

mod analyze_cmd;
mod bench_cmd;
mod bench_e2e;
mod bench_inference;
mod bench_learner;
mod bench_peak;
mod bench_scale;
mod bench_train;
mod client_cmd;
mod coordinator_conn;
mod cpu;
mod curate_cmd;
mod distill_cmd;
mod eval_cmd;
mod export_cmd;
mod local_cmd;
mod many_teacher_cmd;
mod motion_cmd;
mod plot_cmd;
mod process_tuning;
mod render_cmd;
mod robot_cmd;
mod role_cmd;
mod router_cmd;
mod runtime_cmd;
mod sim2sim_cmd;
mod sim_cmd;
mod train_cmd;
mod view_cmd;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "vms",
    version,
    about = "VMS: versatile humanoid motion skills for the Unitree G1"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The G1 robot model: show it, run forward kinematics.
    #[command(subcommand)]
    Robot(robot_cmd::RobotCmd),
    /// Motion clips and datasets: inspect, import, list, built-in set.
    #[command(subcommand)]
    Motion(motion_cmd::MotionCmd),
    /// The G1 in the simulator (the articulated engine, or rapier): kinematic playback, hold.
    #[command(subcommand)]
    Sim(sim_cmd::SimCmd),
    /// Train the PPO teacher in one process (`--preset smoke|default` or `--config FILE`).
    Train(train_cmd::TrainArgs),
    /// Distil the deployable student from a teacher checkpoint by DAgger, in one process.
    Distill(distill_cmd::DistillArgs),
    /// The whole service on this machine over loopback (coordinator, learner, N actors).
    Local(local_cmd::LocalArgs),
    /// Role: the gRPC coordinator (job store, leases, artifacts).
    Coordinator(role_cmd::CoordinatorArgs),
    /// Role: a stateless actor (simulates rollouts, streams chunks over zenoh).
    Actor(role_cmd::ActorArgs),
    /// Role: the learner (PPO updates from the actors' chunks, publishes weights).
    Learner(role_cmd::LearnerArgs),
    /// Role: a zenoh router where actors, learner and subscribers on other hosts meet.
    Router(router_cmd::RouterArgs),
    /// Submit a job to a coordinator.
    #[command(subcommand)]
    Submit(client_cmd::SubmitCmd),
    /// List the coordinator's jobs.
    Jobs(client_cmd::JobsArgs),
    /// Follow a job until it ends (exit 0 when it succeeds).
    Watch(client_cmd::JobArgs),
    /// Cancel a job.
    Cancel(client_cmd::JobArgs),
    /// Upload a dataset to the coordinator (jobs use it as `artifact:NAME`).
    PushDataset(client_cmd::PushArgs),
    /// Download a job's artifacts (checkpoints, metrics).
    Fetch(client_cmd::FetchArgs),
    /// Evaluate a checkpoint on motion clips with the paper's metrics (success, E_mpkpe, …).
    Eval(eval_cmd::EvalArgs),
    /// Analyses of a trained policy (`experts`: expert usage per clip, PCA of the features).
    #[command(subcommand)]
    Analyze(analyze_cmd::AnalyzeCmd),
    /// Export a checkpoint's policy as ONNX (normalization in the graph, metadata for a runtime).
    Export(export_cmd::ExportArgs),
    /// A checkpoint in the project's engine and, exported, in MuJoCo: per-clip success, frames
    /// and E_mpkpe side by side (needs `pip install -r bench/sim2sim-requirements.txt`).
    Sim2sim(sim2sim_cmd::Sim2SimArgs),
    /// The deployable loop: an exported policy driving a G1 (the engine, or Unitree SDK2 over
    /// DDS); runs the `vms-runtime` binary (`cargo build --release -p vms-runtime`).
    Runtime(runtime_cmd::RuntimeArgs),
    /// Curate a dataset: static filters, then an oracle policy on every clip; writes the kept clips.
    Curate(curate_cmd::CurateArgs),
    /// Plot columns of a metrics CSV against the iteration (PNG).
    Plot(plot_cmd::PlotArgs),
    /// Draw a clip's rollout, the robot beside its reference ghost, as a GIF or PNG contact sheet.
    Render(render_cmd::RenderArgs),
    /// Watch rollouts in the browser: the robot beside its reference ghost, frame by frame.
    View(view_cmd::ViewArgs),
    /// Benchmarks that print throughput figures.
    #[command(subcommand)]
    Bench(bench_cmd::BenchCmd),
}

fn main() -> std::process::ExitCode {
    process_tuning::tune_allocator();
    process_tuning::flush_subnormals();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("VMS_LOG")
                .unwrap_or_else(|_| "info,zenoh=warn,zenoh_transport=warn".into()),
        )
        .with_writer(std::io::stderr)
        .with_target(false)
        .init();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Robot(c) => robot_cmd::run(c),
        Command::Motion(c) => motion_cmd::run(c),
        Command::Sim(c) => sim_cmd::run(c),
        Command::Train(a) => train_cmd::run(a),
        Command::Distill(a) => distill_cmd::run(a),
        Command::Local(a) => local_cmd::run(a),
        Command::Coordinator(a) => role_cmd::coordinator(a),
        Command::Actor(a) => role_cmd::actor(a),
        Command::Learner(a) => role_cmd::learner(a),
        Command::Router(a) => router_cmd::router(a),
        Command::Submit(c) => client_cmd::submit(c),
        Command::Jobs(a) => client_cmd::jobs(a),
        Command::Watch(a) => client_cmd::watch(a),
        Command::Cancel(a) => client_cmd::cancel(a),
        Command::Fetch(a) => client_cmd::fetch(a),
        Command::PushDataset(a) => client_cmd::push_dataset(a),
        Command::Eval(a) => eval_cmd::run(a),
        Command::Curate(a) => curate_cmd::run(a),
        Command::Export(a) => export_cmd::run(a),
        Command::Sim2sim(a) => sim2sim_cmd::run(a),
        Command::Runtime(a) => runtime_cmd::run(a),
        Command::Analyze(c) => analyze_cmd::run(c),
        Command::Plot(a) => plot_cmd::run(a),
        Command::Render(a) => render_cmd::run(a),
        Command::View(a) => view_cmd::run(a),
        Command::Bench(c) => bench_cmd::run(c),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
