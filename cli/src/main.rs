//! `vms`: every role and every user command of VMS as subcommands.

mod bench_cmd;
mod motion_cmd;
mod robot_cmd;
mod sim_cmd;
mod train_cmd;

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
    /// The G1 in the rapier simulator.
    #[command(subcommand)]
    Sim(sim_cmd::SimCmd),
    /// Train the PPO teacher in one process (`--preset smoke|default` or `--config FILE`).
    Train(train_cmd::TrainArgs),
    /// Benchmarks that print throughput figures.
    #[command(subcommand)]
    Bench(bench_cmd::BenchCmd),
}

fn main() -> std::process::ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("VMS_LOG")
                .unwrap_or_else(|_| "info".into()),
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
