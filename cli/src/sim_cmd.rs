//! `vms sim hold`: PD holds the default pose with zero actions.

use clap::Subcommand;
use serde_json::json;
use vms_robot::Robot;
use vms_sim::{hold, stand_gains, Engine, Gains, WorldConfig};

#[derive(Subcommand)]
pub enum SimCmd {
    /// Kinematic playback of a motion (file, or `builtin:NAME`): the robot is set to the
    /// reference each frame; reports the reward terms and tracking errors (≈ max and ≈ 0).
    Replay {
        motion: String,
        #[arg(long, default_value = "xyzw")]
        quat_order: vms_motion::QuatOrder,
        /// Tracking mode of the rewards: segment, stepwise or global.
        #[arg(long, default_value = "segment")]
        mode: vms_sim::reward::TrackingMode,
        #[arg(long)]
        json: bool,
    },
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
        /// Physics engine: articulated (default) or rapier.
        #[arg(long, default_value_t = Engine::default())]
        engine: Engine,
        #[arg(long)]
        json: bool,
    },
}

fn load_reference(
    motion: &str,
    quat_order: vms_motion::QuatOrder,
    robot: &'static Robot,
) -> anyhow::Result<vms_motion::MotionClip> {
    let options = vms_motion::ReadOptions {
        quat_order,
        ..Default::default()
    };
    Ok(vms_motion::open_clip(motion, &options, robot)?)
}

fn replay(
    motion: &str,
    quat_order: vms_motion::QuatOrder,
    mode: vms_sim::reward::TrackingMode,
    as_json: bool,
) -> anyhow::Result<()> {
    use vms_sim::reward::{RewardConfig, RewardTerms};
    let robot = Robot::g1();
    let clip = load_reference(motion, quat_order, robot)?;
    let reference = vms_sim::env::Reference::new(clip, robot);
    let cfg = RewardConfig {
        mode,
        ..RewardConfig::default()
    };
    let out = vms_sim::replay::replay(robot, &reference, &cfg, 5);
    let n = out.len() as f64;
    let mut mean_terms = [0.0; 12];
    let (mut mean_e, mut max_e) = ([0.0f64; 4], [0.0f64; 4]);
    let mut mean_reward = 0.0;
    for (terms, e) in &out {
        for (a, v) in mean_terms.iter_mut().zip(terms.values()) {
            *a += v / n;
        }
        mean_reward += terms.total(&cfg) / n;
        for (k, v) in [e.mpkpe_mm, e.mpjpe_rad, e.pos_mm, e.vel]
            .into_iter()
            .enumerate()
        {
            mean_e[k] += v / n;
            max_e[k] = max_e[k].max(v);
        }
    }
    let names = ["mpkpe_mm", "mpjpe_rad", "pos_mm", "vel"];
    if as_json {
        let terms: serde_json::Map<String, serde_json::Value> = RewardTerms::NAMES
            .iter()
            .zip(mean_terms)
            .map(|(k, v)| (k.to_string(), json!(v)))
            .collect();
        let me: serde_json::Map<String, serde_json::Value> = names
            .iter()
            .zip(mean_e)
            .map(|(k, v)| (k.to_string(), json!(v)))
            .collect();
        let xe: serde_json::Map<String, serde_json::Value> = names
            .iter()
            .zip(max_e)
            .map(|(k, v)| (k.to_string(), json!(v)))
            .collect();
        println!(
            "{}",
            json!({"frames": out.len(), "mean_reward": mean_reward, "mean_terms": terms, "mean_errors": me, "max_errors": xe})
        );
    } else {
        println!("{} frames, mean reward {mean_reward:.3}", out.len());
        for (k, v) in RewardTerms::NAMES.iter().zip(mean_terms).take(6) {
            println!("  {k:<12} {v:.4}");
        }
        for k in 0..4 {
            println!(
                "  E_{:<10} mean {:.4}  max {:.4}",
                names[k], mean_e[k], max_e[k]
            );
        }
    }
    Ok(())
}

pub fn run(cmd: SimCmd) -> anyhow::Result<()> {
    match cmd {
        SimCmd::Replay {
            motion,
            quat_order,
            mode,
            json,
        } => replay(&motion, quat_order, mode, json),
        SimCmd::Hold {
            seconds,
            kp_scale,
            stand_gains: stiff,
            engine,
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
            let config = WorldConfig {
                engine,
                ..WorldConfig::default()
            };
            let r = hold(robot, gains, seconds, &config);
            if as_json {
                println!(
                    "{}",
                    json!({
                        "gains": label, "engine": engine.to_string(), "seconds": seconds, "start_pelvis_height": r.start_pelvis_height,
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
