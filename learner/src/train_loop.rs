//! The on-policy loop, once for every transport: publish version v → gather one chunk per
//! work unit acted by v (within the lag) → update → v + 1, until the iteration budget is spent
//! or the stop signal is raised. `vms train` runs it with the collector in the same process
//! ([`Transport`] calls `collect` when asked for a chunk); the learner service runs it over
//! zenoh. Nothing else differs.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use vms_proto::{PolicyWeights, TrajectoryChunk};

use crate::batch::BatchAssembler;
use crate::error::LearnerError;
use crate::learn::Learn;
use crate::runner::IterationStats;

/// What arrives from the actors.
#[derive(Debug)]
pub enum Incoming {
    Chunk(Box<TrajectoryChunk>),
    /// Bytes on a rollout key that are no chunk (counted and dropped).
    Garbage(String),
}

/// How weights reach the actors and chunks the learner.
pub trait Transport {
    fn publish(&mut self, weights: &PolicyWeights) -> Result<(), LearnerError>;
    /// The next incoming message, or None when nothing came within `timeout`.
    fn next(&mut self, timeout: Duration) -> Result<Option<Incoming>, LearnerError>;
}

/// What the caller does with each iteration (metrics, checkpoints, progress reports).
pub trait Hooks {
    fn on_iteration(
        &mut self,
        stats: &IterationStats,
        learn: &Learn,
        batches: &BatchAssembler,
    ) -> Result<(), LearnerError>;
    /// A chunk was refused (for logging).
    fn on_refused(&mut self, _why: &str) {}
    /// Called while waiting for chunks; true stops the loop.
    fn idle(&mut self, _learn: &Learn, _batches: &BatchAssembler) -> bool {
        false
    }
}

/// How the loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ended {
    /// The iteration budget is spent.
    Done,
    /// The stop signal or a hook stopped it.
    Stopped,
}

/// Runs iterations until `learn.iteration == iterations` or a stop.
pub fn run(
    learn: &mut Learn,
    batches: &mut BatchAssembler,
    transport: &mut dyn Transport,
    hooks: &mut dyn Hooks,
    job_id: &str,
    iterations: usize,
    stop: &AtomicBool,
) -> Result<Ended, LearnerError> {
    let lag = batches.max_lag as u32;
    while learn.iteration < iterations {
        let t0 = Instant::now();
        transport.publish(&learn.weights(job_id, lag, false)?)?;
        let batch = loop {
            if stop.load(Ordering::SeqCst) || hooks.idle(learn, batches) {
                return Ok(Ended::Stopped);
            }
            match transport.next(Duration::from_millis(200))? {
                Some(Incoming::Chunk(c)) => {
                    if let Err(why) = batches.offer(*c, learn.version()) {
                        hooks.on_refused(&why.to_string());
                    }
                }
                Some(Incoming::Garbage(why)) => {
                    batches.count_garbage();
                    hooks.on_refused(&format!("rejected: {why}"));
                }
                None => {}
            }
            if let Some(b) = batches.take(learn.version()) {
                break b;
            }
        };
        let collect_s = t0.elapsed().as_secs_f64();
        let mut stats = learn.update(&batch)?;
        batches.advance(learn.version());
        let transitions: u64 = batch.iter().map(|c| (c.num_envs * c.steps) as u64).sum();
        stats.collect_s = collect_s;
        stats.samples_per_s = transitions as f64 / t0.elapsed().as_secs_f64();
        hooks.on_iteration(&stats, learn, batches)?;
    }
    transport.publish(&learn.weights(job_id, lag, true)?)?;
    Ok(Ended::Done)
}
