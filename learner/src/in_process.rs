//! The in-process transport of the training loop: the acting side (a
//! [`vms_proto::acting::Acting`], `vms_actor::acting`'s teacher or student) lives in the same
//! process. `vms train`, `vms distill` and the benches run the loop with it; the learner service
//! runs the same loop over zenoh.
//!
//! On-policy (σ = `max_lag` = 0) the loop's thread collects a chunk when asked for one, after
//! the version is applied. With σ ≥ 1 the acting side runs on a thread of its own and follows
//! the actor service's count rule ([`vms_proto::acting::version_for_chunk`]): chunk k + 1 is
//! acted by version k while the learner updates on chunk k, so that collection and update
//! overlap, and every chunk is taken (none arrives older than σ). The versions are applied in
//! order, each exactly when the count rule needs it, so a run is as reproducible as an
//! on-policy one: the same seed gives the same chunks whatever the timing.

use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Duration;

use vms_proto::acting::{version_for_chunk, Acting};
use vms_proto::PolicyWeights;

use crate::error::LearnerError;
use crate::train_loop::{Incoming, Transport};

/// One acting side, followed in process.
pub struct InProcess<A: Acting> {
    acting: Arc<Mutex<A>>,
    mode: Mode<A::Chunk>,
}

enum Mode<C> {
    /// σ = 0: a chunk is collected on `next` after each published version.
    Inline { fresh: bool },
    /// σ ≥ 1: the acting thread and its two channels.
    Overlapped {
        weights: Option<mpsc::Sender<PolicyWeights>>,
        chunks: Receiver<Result<C, String>>,
        thread: Option<JoinHandle<()>>,
    },
}

fn acting_error(e: impl std::fmt::Display) -> LearnerError {
    LearnerError::Batch(format!("acting: {e}"))
}

/// The lock of the acting side (a thread that panicked left it as it was).
fn lock<A>(a: &Mutex<A>) -> MutexGuard<'_, A> {
    a.lock().unwrap_or_else(|p| p.into_inner())
}

impl<A: Acting + Send + 'static> InProcess<A>
where
    A::Chunk: Send + 'static,
{
    /// Follows `acting` with the policy lag σ = `max_lag` (0: on-policy; ≥ 1: collection
    /// overlaps the update, on a thread and a rayon pool of its own with as many threads as
    /// the caller's pool).
    pub fn new(acting: A, max_lag: u64) -> InProcess<A> {
        let acting = Arc::new(Mutex::new(acting));
        if max_lag == 0 {
            return InProcess {
                acting,
                mode: Mode::Inline { fresh: false },
            };
        }
        let (weights, weights_rx) = mpsc::channel();
        // The thread is at most σ chunks ahead: they fit without blocking it.
        let (chunks_tx, chunks) = mpsc::sync_channel(max_lag as usize);
        let shared = acting.clone();
        // The acting side gets a rayon pool of its own, as large as the caller's: each side's
        // waits then block only its own threads, and while both compute the OS shares the
        // cores between them.
        // (Measured on 2 cores: one acting thread beside a 2-thread learner is slower.)
        let threads = rayon::current_num_threads();
        let thread = std::thread::Builder::new()
            .name("acting".into())
            .spawn(move || {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .thread_name(|i| format!("acting-{i}"))
                    .build();
                match pool {
                    Ok(pool) => {
                        pool.install(move || act(&shared, max_lag, &weights_rx, &chunks_tx))
                    }
                    Err(e) => {
                        let _ = chunks_tx.send(Err(format!("the acting threads: {e}")));
                    }
                }
            })
            .expect("spawning the acting thread");
        InProcess {
            acting,
            mode: Mode::Overlapped {
                weights: Some(weights),
                chunks,
                thread: Some(thread),
            },
        }
    }
}

impl<A: Acting> InProcess<A> {
    /// The acting side, shared with its thread (for the loop's hooks, which cannot borrow the
    /// transport the loop drives).
    pub fn shared(&self) -> Shared<A> {
        Shared(self.acting.clone())
    }
}

/// A handle on the acting side of an [`InProcess`].
pub struct Shared<A>(Arc<Mutex<A>>);

impl<A> Shared<A> {
    /// Runs `f` on the acting side (between two of its chunks).
    pub fn with<R>(&self, f: impl FnOnce(&mut A) -> R) -> R {
        f(&mut lock(&self.0))
    }
}

/// The acting thread: applies the published versions in order, each when the count rule
/// needs it, and sends every chunk; ends at the last version or when the loop is gone.
fn act<A: Acting>(
    acting: &Mutex<A>,
    max_lag: u64,
    weights: &Receiver<PolicyWeights>,
    chunks: &SyncSender<Result<A::Chunk, String>>,
) {
    let (mut first, mut sent, mut applied): (Option<u64>, u64, u64) = (None, 0, 0);
    loop {
        while first.is_none_or(|f| applied < version_for_chunk(f, sent, max_lag)) {
            let Ok(w) = weights.recv() else { return };
            if w.last {
                return;
            }
            if let Err(e) = lock(acting).apply(&w) {
                let _ = chunks.send(Err(e.to_string()));
                return;
            }
            applied = w.version;
            first = Some(first.unwrap_or(applied));
        }
        let chunk = lock(acting).collect().map_err(|e| e.to_string());
        let failed = chunk.is_err();
        if chunks.send(chunk).is_err() || failed {
            return;
        }
        sent += 1;
    }
}

impl<A: Acting> Transport<A::Chunk> for InProcess<A> {
    fn publish(&mut self, w: &PolicyWeights) -> Result<(), LearnerError> {
        match &mut self.mode {
            Mode::Inline { fresh } => {
                lock(&self.acting).apply(w).map_err(acting_error)?;
                *fresh = true;
            }
            Mode::Overlapped { weights, .. } => {
                let gone = match weights {
                    Some(tx) => tx.send(w.clone()).is_err(),
                    None => true,
                };
                // A thread that ended on an error has sent it: `next` reports it.
                if gone && !w.last {
                    tracing::debug!("the acting thread has ended");
                }
            }
        }
        Ok(())
    }

    fn next(&mut self, timeout: Duration) -> Result<Option<Incoming<A::Chunk>>, LearnerError> {
        let chunk = match &mut self.mode {
            Mode::Inline { fresh } => {
                if !std::mem::take(fresh) {
                    return Ok(None);
                }
                lock(&self.acting).collect().map_err(acting_error)?
            }
            Mode::Overlapped { chunks, .. } => match chunks.recv_timeout(timeout) {
                Ok(c) => c.map_err(acting_error)?,
                Err(RecvTimeoutError::Timeout) => return Ok(None),
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(acting_error("the acting thread ended"))
                }
            },
        };
        Ok(Some(Incoming::Chunk(Box::new(chunk))))
    }
}

impl<A: Acting> Drop for InProcess<A> {
    /// Stops the acting thread (after the chunk it is collecting) and waits for it.
    fn drop(&mut self) {
        if let Mode::Overlapped {
            weights,
            chunks,
            thread,
        } = &mut self.mode
        {
            weights.take();
            if let Some(t) = thread.take() {
                // A thread blocked on sending a chunk ends once the channel has room.
                while !t.is_finished() {
                    let _ = chunks.recv_timeout(Duration::from_millis(10));
                }
                let _ = t.join();
            }
        }
    }
}
