//! `vms sim hold`: PD holds the default pose with zero actions.

use clap::Subcommand;
use serde_json::json;
use vms_robot::Robot;
use vms_sim::{hold, stand_gains, Gains, WorldConfig};

#[derive(Subcommand)]
pub enum SimCmd {
    /// Hold the default pose with zero actions and report whether the robot stays upright.
    Hold {
        #[arg(long, default_value_t = 20.0)]
        seconds: f64,
        /// Scale the training gains (kp and kd) by this factor.
        #[arg(long, conflicts_with = "stand_gains")]
        kp_scale: Option<f64>,
        /// Use gains stiff enough to stand passively (legs and waist kp 300).
        #[arg(long)]
        stand_gains: bool,
        #[arg(long)]
        json: bool,
    },
}

pub fn run(cmd: SimCmd) -> anyhow::Result<()> {
    match cmd {
        SimCmd::Hold {
            seconds,
            kp_scale,
            stand_gains: stiff,
            json: as_json,
        } => {
            anyhow::ensure!(
                seconds.is_finite() && seconds > 0.0,
                "--seconds must be a positive number, got {seconds}"
            );
            let robot = Robot::g1();
            let (gains, label) = if stiff {
                (stand_gains(robot), "stand gains".to_string())
            } else {
                let s = kp_scale.unwrap_or(1.0);
                anyhow::ensure!(
                    s.is_finite() && s >= 0.0,
                    "--kp-scale must be a non-negative number, got {s}"
                );
                (
                    Gains::from_robot(robot).scaled(s),
                    format!("training gains x {s}"),
                )
            };
            let r = hold(robot, gains, seconds, &WorldConfig::default());
            if as_json {
                println!(
                    "{}",
                    json!({
                        "gains": label, "seconds": seconds, "start_pelvis_height": r.start_pelvis_height,
                        "min_pelvis_height": r.min_pelvis_height, "max_tilt_deg": r.max_tilt_deg,
                        "fell": r.fell, "seconds_upright": r.seconds_upright, "physics_steps": r.physics_steps,
                    })
                );
            } else {
                println!(
                    "{label}: {} after {:.2} s; pelvis {:.3} m → min {:.3} m, max tilt {:.1}°",
                    if r.fell { "fell" } else { "upright" },
                    r.seconds_upright,
                    r.start_pelvis_height,
                    r.min_pelvis_height,
                    r.max_tilt_deg
                );
            }
            Ok(())
        }
    }
}
