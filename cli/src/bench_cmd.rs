//! `vms bench motion`: motion import throughput (parse, check, resample, FK tracks, warnings;
//! and a full import with dataset writes) and forward-kinematics evaluations per second.
//! `vms bench sim`: tracking-environment throughput. `vms bench learner`: see `bench_learner`;
//! `vms bench inference`: see `bench_inference`; `vms bench train`: see `bench_train`;
//! `vms bench peak`: see `bench_peak`.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::Subcommand;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde_json::json;
use vms_motion::import::{collect_inputs, import_paths};
use vms_motion::{builtin, load_file, QuatOrder, ReadOptions};
use vms_robot::{forward_kinematics_into, Robot, G1_DOF};

#[derive(Subcommand)]
pub enum BenchCmd {
    /// Motion import throughput and FK evaluations per second (one thread).
    Motion {
        /// Motion files or directories to import (default: the built-in set written as CSV).
        #[arg(long)]
        path: Vec<PathBuf>,
        /// Seconds to spend on each measurement.
        #[arg(long, default_value_t = 3.0)]
        seconds: f64,
        #[arg(long)]
        json: bool,
    },
    /// Throughput of N tracking environments over T threads (physics / reward / observation split).
    Sim(SimBench),
    /// PPO update throughput of the paper-sized networks (transitions per second).
    Learner(crate::bench_learner::LearnerBench),
    /// The actor's forward pass and sampling for one batch of envs: fused kernels beside candle.
    Inference(crate::bench_inference::InferenceBench),
    /// The cost model of training a config in one process: samples/s, µs per sample by phase,
    /// FLOP/s of the network passes against the CPU's peak.
    Train(crate::bench_train::TrainBench),
    /// Training throughput through the service (`vms local`) against the in-process loop.
    E2e(crate::bench_e2e::E2eBench),
    /// One learner and 8-512 actor hosts on paper, from rates measured here.
    Scale(crate::bench_scale::ScaleBench),
    /// The f32 multiply-add throughput this CPU reaches (the ceiling of the network passes).
    Peak(crate::bench_peak::PeakBench),
}

/// `vms bench sim` arguments.
#[derive(clap::Args)]
pub struct SimBench {
    #[arg(long, default_value_t = 1)]
    envs: usize,
    #[arg(long, default_value_t = 5.0)]
    seconds: f64,
    /// Run exactly this many steps per env (physics steps with `--standing`, rounded up to
    /// whole 200-step chunks; env steps otherwise) instead of `--seconds`: the same work on
    /// every run, for instruction counts (callgrind) side by side.
    #[arg(long)]
    steps: Option<usize>,
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Measure robots standing still under PD (no episodes, resets or falls) instead.
    #[arg(long)]
    standing: bool,
    /// Step the articulated engine in its baseline x86-64 build even where the CPU has AVX2 +
    /// FMA (the comparison of the two builds in one binary).
    #[arg(long)]
    portable: bool,
    /// Physics engine: articulated (default) or rapier.
    #[arg(long, default_value_t = vms_sim::Engine::default())]
    engine: vms_sim::Engine,
    #[arg(long)]
    json: bool,
}

pub fn run(cmd: BenchCmd) -> anyhow::Result<()> {
    match cmd {
        BenchCmd::Motion {
            path,
            seconds,
            json,
        } => motion(path, seconds, json),
        BenchCmd::Sim(b) => {
            anyhow::ensure!(
                b.envs > 0 && b.threads > 0,
                "--envs and --threads must be at least 1"
            );
            anyhow::ensure!(
                b.seconds.is_finite() && b.seconds > 0.0,
                "--seconds must be positive"
            );
            vms_sim::articulated::dispatch::force_portable(b.portable);
            if b.standing {
                standing(&b)
            } else {
                sim(&b)
            }
        }
        BenchCmd::Learner(b) => crate::bench_learner::run(b),
        BenchCmd::Inference(b) => crate::bench_inference::run(b),
        BenchCmd::Train(b) => crate::bench_train::run(b),
        BenchCmd::E2e(b) => crate::bench_e2e::run(b),
        BenchCmd::Scale(b) => crate::bench_scale::run(b),
        BenchCmd::Peak(b) => crate::bench_peak::run(b),
    }
}

impl SimBench {
    /// Whether a run started at `start` that has done `done` steps over all envs goes on: up
    /// to `--steps` per env where given, else for `--seconds`.
    fn more(&self, start: Instant, done: usize) -> bool {
        match self.steps {
            Some(n) => done < n * self.envs,
            None => start.elapsed() < Duration::from_secs_f64(self.seconds),
        }
    }
}

/// Throughput of N tracking environments on the built-in motions with small random actions:
/// physics (4 substeps per env step), reward/state (FK, Jacobians, terms) and observations
/// (building the rows, in the parallel step, plus gathering the batch).
fn sim(b: &SimBench) -> anyhow::Result<()> {
    use std::sync::Arc;
    use vms_sim::env::{EnvConfig, Reference};
    use vms_sim::vec_env::VecEnv;
    let (envs, threads, engine, as_json) = (b.envs, b.threads, b.engine, b.json);
    let robot = Robot::g1();
    let refs: Vec<Reference> = builtin::generate_all(robot)?
        .into_iter()
        .map(|c| Reference::new(c, robot))
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let (steps, wall, obs_time, physics, reward, physics_steps) =
        pool.install(|| -> anyhow::Result<_> {
            let config = EnvConfig {
                engine,
                ..EnvConfig::default()
            };
            let mut v = VecEnv::new(robot, Arc::new(refs), config, envs, 1);
            let mut seed = 7u64;
            let mut steps = 0usize;
            let mut obs_time = Duration::ZERO;
            let start = Instant::now();
            while b.more(start, steps) {
                let actions = vms_sim::vec_env::benchmark_actions(&mut seed, envs * G1_DOF);
                v.step(&actions);
                let t = Instant::now();
                let o = v.teacher_obs();
                let c = v.critic_obs();
                obs_time += t.elapsed();
                anyhow::ensure!(
                    o.iter().chain(&c).all(|x| x.is_finite()),
                    "non-finite observation"
                );
                steps += envs;
            }
            let wall = start.elapsed();
            let physics: Duration = v.envs.iter().map(|e| e.timing.physics).sum();
            let reward: Duration = v.envs.iter().map(|e| e.timing.reward).sum();
            let obs_build: Duration = v.envs.iter().map(|e| e.timing.observation).sum();
            let physics_steps: u64 = v.envs.iter().map(|e| e.timing.physics_steps).sum();
            Ok((
                steps,
                wall,
                obs_time + obs_build,
                physics,
                reward,
                physics_steps,
            ))
        })?;
    let t = wall.as_secs_f64();
    let us = |d: Duration, n: f64| d.as_secs_f64() * 1e6 / n;
    let build = vms_sim::articulated::dispatch::selected();
    let v = json!({
        "envs": envs, "threads": threads, "seconds": t, "engine": engine.to_string(),
        "articulated_build": build,
        "physics_steps_per_s": physics_steps as f64 / t,
        "env_steps_per_s": steps as f64 / t,
        "us_per_physics_step": us(physics, physics_steps as f64),
        "us_per_env_step_physics": us(physics, steps as f64),
        "us_per_env_step_reward": us(reward, steps as f64),
        "us_per_env_step_observation": us(obs_time, steps as f64),
        "decimation": 4,
    });
    if as_json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "{envs} envs ({engine}; articulated build {build}) on {threads} thread(s): {:.0} env steps/s, {:.0} physics steps/s; per env step: physics {:.0} µs (4 × {:.0} µs), reward/state {:.1} µs, observations {:.1} µs",
            steps as f64 / t,
            physics_steps as f64 / t,
            us(physics, steps as f64),
            us(physics, physics_steps as f64),
            us(reward, steps as f64),
            us(obs_time, steps as f64),
        );
    }
    Ok(())
}

/// Physics throughput of N robots standing under PD (stiff gains, both feet in contact).
fn standing(b: &SimBench) -> anyhow::Result<()> {
    use rayon::prelude::*;
    let (envs, threads, engine, as_json) = (b.envs, b.threads, b.engine, b.json);
    let robot = Robot::g1();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let mut sims: Vec<vms_sim::HoldSim> = (0..envs)
        .map(|_| {
            vms_sim::HoldSim::new(
                robot,
                vms_sim::stand_gains(robot),
                &vms_sim::WorldConfig {
                    engine,
                    ..Default::default()
                },
            )
        })
        .collect();
    // Steps per parallel dispatch: 1 s of simulated time, so that waking the pool is negligible.
    let chunk = 200;
    let mut steps = 0usize;
    let start = Instant::now();
    while b.more(start, steps) {
        pool.install(|| {
            sims.par_iter_mut()
                .for_each(|s| (0..chunk).for_each(|_| s.step()))
        });
        steps += envs * chunk;
    }
    let t = start.elapsed().as_secs_f64();
    let physics = steps as f64 / t;
    let us_per_step = 1e6 * t * threads.min(envs) as f64 / steps as f64;
    let build = vms_sim::articulated::dispatch::selected();
    let v = json!({
        "envs": envs, "threads": threads, "seconds": t, "standing": true, "engine": engine.to_string(),
        "articulated_build": build,
        "physics_steps_per_s": physics, "env_steps_per_s": physics / 4.0,
        "us_per_physics_step": us_per_step,
    });
    if as_json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("{envs} standing G1 worlds ({engine}; articulated build {build}) on {threads} thread(s): {physics:.0} physics steps/s ({:.0} env steps/s at decimation 4), {us_per_step:.0} µs per physics step", physics / 4.0);
    }
    Ok(())
}

/// Writes the built-in clips as 23-DoF LAFAN-style CSV files (read back as 30 Hz sources).
fn builtin_csvs(dir: &std::path::Path, robot: &Robot) -> anyhow::Result<()> {
    for clip in builtin::generate_all(robot)? {
        let mut text = String::new();
        for t in 0..clip.frames() {
            let (p, r) = (clip.root_pos[t], clip.root_rot[t]);
            let mut v = vec![p.x, p.y, p.z, r.i, r.j, r.k, r.w];
            v.extend(clip.q[t]);
            text.push_str(
                &v.iter()
                    .map(|x| format!("{x:.8}"))
                    .collect::<Vec<_>>()
                    .join(","),
            );
            text.push('\n');
        }
        std::fs::write(dir.join(format!("{}.csv", clip.name)), text)?;
    }
    Ok(())
}

fn motion(paths: Vec<PathBuf>, seconds: f64, as_json: bool) -> anyhow::Result<()> {
    let robot = Robot::g1();
    let budget = Duration::from_secs_f64(seconds);
    let tmp = std::env::temp_dir().join(format!("vms-bench-{}", std::process::id()));
    std::fs::create_dir_all(&tmp)?;
    let inputs = if paths.is_empty() {
        let src = tmp.join("src");
        std::fs::create_dir_all(&src)?;
        builtin_csvs(&src, robot)?;
        vec![src]
    } else {
        paths
    };
    let files = collect_inputs(&inputs)?;
    let order_for = |f: &std::path::Path| {
        if f.to_string_lossy().contains("kimodo") {
            QuatOrder::Wxyz
        } else {
            QuatOrder::Xyzw
        }
    };
    // In-memory import: read, check, resample, derive.
    let (mut src_frames, mut out_frames, mut passes) = (0usize, 0usize, 0usize);
    let start = Instant::now();
    while start.elapsed() < budget || passes == 0 {
        for f in &files {
            for m in load_file(
                f,
                &ReadOptions {
                    quat_order: order_for(f),
                    ..ReadOptions::default()
                },
                robot,
            )
            .with_context(|| f.display().to_string())?
            {
                src_frames += m.source_frames;
                out_frames += m.clip.frames();
            }
        }
        passes += 1;
    }
    let t_import = start.elapsed().as_secs_f64();
    // Full import including the dataset writes (fresh directory each time).
    let mut written = 0usize;
    let mut n = 0;
    let start = Instant::now();
    while start.elapsed() < budget || n == 0 {
        let out = tmp.join(format!("ds{n}"));
        let rep = import_paths(&inputs, &out, &ReadOptions::default(), true, robot, |_| {})?;
        written += rep.summary.added.len();
        std::fs::remove_dir_all(&out)?;
        n += 1;
    }
    let t_write = start.elapsed().as_secs_f64();
    let frames_per_pass = src_frames / passes;
    // FK on pseudo-random poses.
    let model = &robot.model;
    let (lo, hi) = robot.joint_limits();
    let mut seed = 1u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let poses_in: Vec<(Isometry3<f64>, [f64; G1_DOF])> = (0..1024)
        .map(|_| {
            let q = std::array::from_fn(|i| lo[i] + (hi[i] - lo[i]) * rnd());
            (
                Isometry3::from_parts(
                    Translation3::new(rnd(), rnd(), 0.8),
                    UnitQuaternion::from_euler_angles(rnd(), rnd(), rnd()),
                ),
                q,
            )
        })
        .collect();
    let mut buf = vec![Isometry3::identity(); model.links.len()];
    let mut evals = 0usize;
    let mut check = 0.0;
    let start = Instant::now();
    while start.elapsed() < budget {
        for (root, q) in &poses_in {
            forward_kinematics_into(model, root, q, &mut buf)?;
            check += buf[buf.len() - 1].translation.x;
        }
        evals += poses_in.len();
    }
    let t_fk = start.elapsed().as_secs_f64();
    std::fs::remove_dir_all(&tmp).ok();
    let v = json!({
        "files": files.len(),
        "source_frames_per_pass": frames_per_pass,
        "import_frames_per_s": src_frames as f64 / t_import,
        "import_output_frames_per_s": out_frames as f64 / t_import,
        "import_with_write_frames_per_s": (frames_per_pass * n) as f64 / t_write,
        "import_with_write_clips": written / n.max(1),
        "fk_evals_per_s": evals as f64 / t_fk,
        "fk_us_per_eval": t_fk * 1e6 / evals as f64,
        "links": model.links.len(),
        "threads": 1,
    });
    if as_json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "motion import ({} files, {} source frames per pass, 1 thread):",
            files.len(),
            frames_per_pass
        );
        println!("  read + check + resample + FK tracks: {:>12.0} source frames/s ({:.0} output 50 Hz frames/s)", v["import_frames_per_s"].as_f64().unwrap_or(0.0), v["import_output_frames_per_s"].as_f64().unwrap_or(0.0));
        println!(
            "  full import with dataset writes:     {:>12.0} source frames/s",
            v["import_with_write_frames_per_s"].as_f64().unwrap_or(0.0)
        );
        println!(
            "forward kinematics ({} links): {:.0} evaluations/s ({:.2} µs each)",
            model.links.len(),
            v["fk_evals_per_s"].as_f64().unwrap_or(0.0),
            v["fk_us_per_eval"].as_f64().unwrap_or(0.0)
        );
    }
    tracing::debug!(check, "fk checksum");
    Ok(())
}
