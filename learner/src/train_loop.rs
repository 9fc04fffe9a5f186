//! The on-policy loop, once for every stage and transport: publish version v → gather one
//! chunk per work unit acted by v (within the lag) → update → v + 1, until the iteration budget
//! is spent or the stop signal is raised. The stage is the PPO teacher ([`PpoStage`], trajectory
//! chunks) or the DAgger student ([`crate::Distill`], labelled chunks). `vms train` and
//! `vms distill` run it with the collector in the same process ([`Transport`] collects when
//! asked for a chunk); the learner service runs it over zenoh. Nothing else differs.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use vms_proto::{PolicyWeights, TrajectoryChunk};
use vms_worker::CancellationToken;

use crate::batch::{BatchAssembler, Chunk};
use crate::error::LearnerError;

/// What one learning stage does with a batch.
pub trait Stage {
    type Chunk: Chunk;
    type Stats;
    /// Version of the policy the next batch must be acted by.
    fn version(&self) -> u64;
    /// Iterations done.
    fn iteration(&self) -> usize;
    /// What every chunk of the job must agree on.
    fn spec(&self) -> &<Self::Chunk as Chunk>::Spec;
    /// The acting policy's broadcast (`last`: the final one, actors stop).
    fn weights(
        &self,
        job_id: &str,
        max_lag: u32,
        last: bool,
    ) -> Result<PolicyWeights, LearnerError>;
    /// One iteration on a batch (version + 1).
    fn update(&mut self, batch: &[Self::Chunk]) -> Result<Self::Stats, LearnerError>;
    /// Records the wall time spent waiting for the batch and the samples per second of the
    /// whole iteration.
    fn timed(stats: &mut Self::Stats, collect_s: f64, samples_per_s: f64);
    /// Writes `dir/model_<iteration>`; its base and files (in the order to copy them, the JSON
    /// last).
    fn save(&self, dir: &Path) -> Result<(PathBuf, Vec<PathBuf>), LearnerError>;
    /// Continues from the checkpoint at `base` (without extension).
    fn resume(&mut self, base: &Path) -> Result<(), LearnerError>;
    /// Moves the version on (a resumed job continues past the last version it reported).
    fn set_version(&mut self, version: u64);
}

/// What arrives from the actors.
#[derive(Debug)]
pub enum Incoming<C = TrajectoryChunk> {
    Chunk(Box<C>),
    /// Bytes on a rollout key that are no chunk (counted and dropped).
    Garbage(String),
}

/// How weights reach the actors and chunks the learner.
pub trait Transport<C = TrajectoryChunk> {
    fn publish(&mut self, weights: &PolicyWeights) -> Result<(), LearnerError>;
    /// The next incoming message, or None when nothing came within `timeout`.
    fn next(&mut self, timeout: Duration) -> Result<Option<Incoming<C>>, LearnerError>;
}

/// What the caller does with each iteration (metrics, checkpoints, progress reports).
pub trait Hooks<S: Stage> {
    fn on_iteration(
        &mut self,
        stats: &S::Stats,
        stage: &S,
        batches: &BatchAssembler<S::Chunk>,
    ) -> Result<(), LearnerError>;
    /// A chunk was refused (for logging).
    fn on_refused(&mut self, _why: &str) {}
    /// Called while waiting for chunks.
    fn idle(&mut self, _stage: &S, _batches: &BatchAssembler<S::Chunk>) {}
}

/// How the loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ended {
    /// The iteration budget is spent.
    Done,
    /// The stop token was cancelled (a signal, a lost lease).
    Stopped,
}

/// Runs iterations until `learn.iteration() == iterations` or `stop` is cancelled.
pub fn run<S: Stage>(
    learn: &mut S,
    batches: &mut BatchAssembler<S::Chunk>,
    transport: &mut dyn Transport<S::Chunk>,
    hooks: &mut dyn Hooks<S>,
    job_id: &str,
    iterations: usize,
    stop: &CancellationToken,
) -> Result<Ended, LearnerError> {
    let lag = batches.max_lag as u32;
    while learn.iteration() < iterations {
        let t0 = Instant::now();
        transport.publish(&learn.weights(job_id, lag, false)?)?;
        let batch = loop {
            if stop.is_cancelled() {
                return Ok(Ended::Stopped);
            }
            hooks.idle(learn, batches);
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
        let transitions: u64 = batch.iter().map(Chunk::transitions).sum();
        S::timed(
            &mut stats,
            collect_s,
            transitions as f64 / t0.elapsed().as_secs_f64(),
        );
        hooks.on_iteration(&stats, learn, batches)?;
    }
    transport.publish(&learn.weights(job_id, lag, true)?)?;
    Ok(Ended::Done)
}
