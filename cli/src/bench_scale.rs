//! `vms bench scale`: one learner and 8–512 actor hosts, on paper. It measures on this machine,
//! for the preset's networks and observation layout, what one core of an actor simulates per
//! second (acting included), the bytes of a trajectory chunk per transition, the bytes of one
//! weight broadcast, and the PPO update time per transition; then models a synchronous
//! on-policy iteration of the paper's batch (4096 envs × 24 steps) over N actor hosts:
//!
//!   collect = B / (N · cores · r),  wire_in = B · b / L,  broadcast = N · W / L,
//!   sync (lag 0):      T = broadcast + max(collect, wire_in) + update
//!   pipelined (lag 1): T = max(broadcast + max(collect, wire_in), update)
//!
//! and says where the learner saturates (its update time is the longest stage), the lag that
//! results, and the wire rate the router carries ((B · b + N · W) / T).

use std::sync::Arc;
use std::time::Instant;

use prost::Message;
use vms_actor::acting::{Seeds, TeacherActing};
use vms_actor::collect::ChunkSource;
use vms_learner::ppo_stage::PpoStage;
use vms_learner::Stage;
use vms_proto::acting::Acting;
use vms_robot::Robot;

#[derive(clap::Args)]
pub struct ScaleBench {
    /// The networks and layout to measure (a preset).
    #[arg(long, default_value = "default")]
    preset: String,
    /// Cores per actor host.
    #[arg(long, default_value_t = 16)]
    actor_cores: usize,
    /// Envs in the paper's batch, and steps per env per iteration.
    #[arg(long, default_value_t = 4096)]
    batch_envs: usize,
    #[arg(long, default_value_t = 24)]
    steps: usize,
    /// Link bandwidth of the learner's and the router's hosts [Gbit/s].
    #[arg(long, default_value_t = 10.0)]
    link_gbps: f64,
    /// The learner's update time for the whole batch on a GPU [s] (not measured here: no GPU
    /// in the tests; the default is an assumption, say what yours measures).
    #[arg(long, default_value_t = 1.0)]
    gpu_update_s: f64,
    /// The CPU learner's update time for the whole batch [s], instead of the one measured
    /// here on `--measure-envs` (e.g. from `vms bench learner --envs 4096`).
    #[arg(long)]
    cpu_update_s: Option<f64>,
    /// Envs used to measure the rates (one thread).
    #[arg(long, default_value_t = 256)]
    measure_envs: usize,
    #[arg(long)]
    json: bool,
}

/// The figures measured on this machine.
struct Measured {
    /// Env steps per second of one core (stepping and acting).
    per_core: f64,
    /// Encoded chunk bytes per transition.
    chunk_b: f64,
    /// Encoded weights per broadcast [bytes].
    weights_b: f64,
    /// PPO update seconds per transition (this machine's CPU).
    update_s_per_t: f64,
}

fn measure(b: &ScaleBench) -> anyhow::Result<Measured> {
    let mut cfg = vms_config::TrainConfig::preset(&b.preset)?;
    cfg.num_envs = b.measure_envs;
    let robot = Robot::g1();
    let refs = Arc::new(vms_actor::motions::references(
        &cfg.motions,
        robot,
        &|_: &str| None,
    )?);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let mut learn = PpoStage::from_config(&cfg)?;
    let weights = learn.weights("scale", 0, false)?;
    let weights_b = weights.encode_to_vec().len() as f64;
    cfg.runner.steps_per_env = b.steps;
    let mut acting = TeacherActing::new(
        &cfg,
        refs,
        b.measure_envs,
        Seeds::of(1, 0),
        ChunkSource::in_process("scale"),
    )?;
    acting.apply(&weights).map_err(|e| anyhow::anyhow!("{e}"))?;
    let (warm, chunk, collect_s) = pool.install(|| -> anyhow::Result<_> {
        let warm = acting.collect().map_err(|e| anyhow::anyhow!("{e}"))?;
        let t0 = Instant::now();
        let c = acting.collect().map_err(|e| anyhow::anyhow!("{e}"))?;
        Ok((warm, c, t0.elapsed().as_secs_f64()))
    })?;
    let transitions = (b.measure_envs * b.steps) as f64;
    let chunk_b = chunk.encode_to_vec().len() as f64 / transitions;
    // The first update allocates its buffers: time the second.
    learn.update(&[warm])?;
    let t0 = Instant::now();
    learn.update(&[chunk])?;
    let update_s = t0.elapsed().as_secs_f64();
    Ok(Measured {
        per_core: transitions / collect_s,
        chunk_b,
        weights_b,
        update_s_per_t: update_s / transitions,
    })
}

/// One row of the model.
struct Row {
    hosts: usize,
    collect: f64,
    wire_in: f64,
    broadcast: f64,
    sync_t: f64,
    pipe_t: f64,
    learner_busy: f64,
    router_gbps: f64,
}

fn model(b: &ScaleBench, m: &Measured, update: f64, hosts: usize) -> Row {
    let batch = (b.batch_envs * b.steps) as f64;
    let link = b.link_gbps * 1e9 / 8.0;
    let collect = batch / (hosts as f64 * b.actor_cores as f64 * m.per_core);
    let wire_in = batch * m.chunk_b / link;
    let broadcast = hosts as f64 * m.weights_b / link;
    let gather = broadcast + collect.max(wire_in);
    let sync_t = gather + update;
    let pipe_t = gather.max(update);
    Row {
        hosts,
        collect,
        wire_in,
        broadcast,
        sync_t,
        pipe_t,
        learner_busy: update / pipe_t,
        router_gbps: (batch * m.chunk_b + hosts as f64 * m.weights_b) * 8.0 / pipe_t / 1e9,
    }
}

pub fn run(b: ScaleBench) -> anyhow::Result<()> {
    anyhow::ensure!(
        b.actor_cores > 0 && b.batch_envs > 0 && b.steps > 0 && b.link_gbps > 0.0,
        "--actor-cores, --batch-envs, --steps and --link-gbps must be positive"
    );
    let m = measure(&b)?;
    let batch = (b.batch_envs * b.steps) as f64;
    let hosts = [8usize, 16, 32, 64, 128, 256, 512];
    let learners = [("cpu", m.update_s_per_t * batch), ("gpu", b.gpu_update_s)];
    let mut out = Vec::new();
    for (name, update) in learners {
        let rows: Vec<Row> = hosts.iter().map(|&h| model(&b, &m, update, h)).collect();
        let saturated = rows
            .iter()
            .find(|r| r.broadcast + r.collect.max(r.wire_in) <= update)
            .map(|r| r.hosts);
        out.push((name, update, rows, saturated));
    }
    if b.json {
        let j = serde_json::json!({
            "preset": b.preset,
            "measured": {
                "env_steps_per_s_per_core": m.per_core,
                "chunk_bytes_per_transition": m.chunk_b,
                "weights_bytes": m.weights_b,
                "cpu_update_s_per_transition": m.update_s_per_t,
            },
            "batch_transitions": batch,
            "actor_cores": b.actor_cores,
            "link_gbps": b.link_gbps,
            "learners": out.iter().map(|(name, update, rows, sat)| serde_json::json!({
                "learner": name, "update_s": update, "saturates_at_hosts": sat,
                "rows": rows.iter().map(|r| serde_json::json!({
                    "hosts": r.hosts, "collect_s": r.collect, "wire_in_s": r.wire_in,
                    "broadcast_s": r.broadcast, "iteration_s_sync": r.sync_t,
                    "iteration_s_pipelined": r.pipe_t,
                    "samples_per_s_sync": batch / r.sync_t,
                    "samples_per_s_pipelined": batch / r.pipe_t,
                    "learner_busy": r.learner_busy, "router_gbps": r.router_gbps,
                })).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&j)?);
        return Ok(());
    }
    println!(
        "measured on this machine ({} preset, {} envs, one core): {:.0} env steps/s per core, {:.0} B per transition in chunks, {:.2} MB per weight broadcast, CPU update {:.1} µs per transition",
        b.preset,
        b.measure_envs,
        m.per_core,
        m.chunk_b,
        m.weights_b / 1e6,
        m.update_s_per_t * 1e6
    );
    println!(
        "model: batch {} envs x {} steps = {batch:.0} transitions, {} cores per actor host, {} Gbit/s links",
        b.batch_envs, b.steps, b.actor_cores, b.link_gbps
    );
    for (name, update, rows, sat) in &out {
        println!();
        println!(
            "learner: {name}, update {update:.2} s per batch{}",
            if *name == "gpu" {
                " (assumed: --gpu-update-s)"
            } else {
                " (measured, scaled to the batch)"
            }
        );
        println!(
            "| actor hosts | collect [s] | chunks in [s] | broadcast [s] | iteration lag 0 [s] | samples/s lag 0 | iteration lag 1 [s] | samples/s lag 1 | learner busy (lag 1) | router [Gbit/s] |"
        );
        println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
        for r in rows {
            println!(
                "| {} | {:.3} | {:.3} | {:.3} | {:.2} | {:.0} | {:.2} | {:.0} | {:.0} % | {:.2} |",
                r.hosts,
                r.collect,
                r.wire_in,
                r.broadcast,
                r.sync_t,
                batch / r.sync_t,
                r.pipe_t,
                batch / r.pipe_t,
                r.learner_busy * 100.0,
                r.router_gbps
            );
        }
        let even = batch / (b.actor_cores as f64 * m.per_core * update);
        println!(
            "collection takes as long as the update at {even:.1} actor hosts; weight broadcasts fill the link at {:.0} hosts (one {:.1} MB copy per actor per version)",
            b.link_gbps * 1e9 / 8.0 * update / m.weights_b,
            m.weights_b / 1e6
        );
        match sat {
            Some(h) => println!(
                "the {name} learner is saturated from {h} actor hosts of this table on: its update is the longest stage; with actors one version ahead (lag 1) it is busy all the time"
            ),
            None => println!("the {name} learner does not saturate up to 512 actor hosts: collection stays the longest stage"),
        }
    }
    Ok(())
}
