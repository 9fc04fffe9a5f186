//! The K-step histories of a [`TrajectoryChunk`], rebuilt from what it carries (its
//! `history_start` windows at step 0 and the newest step's features `history` at every step):
//! the window of step t is the window of step t − 1 shifted by one step with the newest
//! features behind, or, where the env's episode ended at step t − 1, K copies of the new
//! episode's first step (as `TrackingEnv` fills its history on reset). Exact: the windows are
//! those the actor's policy read (tested against the environment in `vms-actor`).

use vms_proto::{Headed, TrajectoryChunk};

/// History steps K and features F per step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HistorySpec {
    pub steps: usize,
    pub features: usize,
}

impl HistorySpec {
    /// K·F.
    pub fn dim(&self) -> usize {
        self.steps * self.features
    }
}

/// Walks a chunk's steps in order, holding every env's window (N × K·F).
pub struct HistoryReplay<'a> {
    chunk: &'a TrajectoryChunk,
    spec: HistorySpec,
    windows: Vec<f32>,
    /// The step `windows` is at (None before the first).
    at: Option<usize>,
}

impl<'a> HistoryReplay<'a> {
    /// The chunk's lengths must have been checked against `spec` ([`check`]).
    pub fn new(chunk: &'a TrajectoryChunk, spec: HistorySpec) -> HistoryReplay<'a> {
        HistoryReplay {
            chunk,
            spec,
            windows: Vec::new(),
            at: None,
        }
    }

    /// The windows of step t (N × K·F); steps go 0, 1, 2, … in order.
    pub fn step(&mut self, t: usize) -> &[f32] {
        let c = self.chunk;
        let n = c.head().num_envs as usize;
        let (f, hd) = (self.spec.features, self.spec.dim());
        match self.at {
            None => {
                debug_assert_eq!(t, 0);
                self.windows.clone_from(&c.history_start);
            }
            Some(prev) => {
                debug_assert_eq!(t, prev + 1);
                for e in 0..n {
                    let i = prev * n + e;
                    let newest = &c.history[(t * n + e) * f..(t * n + e + 1) * f];
                    let w = &mut self.windows[e * hd..(e + 1) * hd];
                    if c.terminated[i] != 0 || c.truncated[i] != 0 {
                        for s in w.chunks_exact_mut(f) {
                            s.copy_from_slice(newest);
                        }
                    } else {
                        w.copy_within(f.., 0);
                        w[hd - f..].copy_from_slice(newest);
                    }
                }
            }
        }
        self.at = Some(t);
        &self.windows
    }
}

/// The history fields' lengths and that every env's step-0 window ends with its step-0
/// features; the error names the field.
pub fn check(c: &TrajectoryChunk, spec: HistorySpec) -> Result<(), String> {
    let (n, t) = (c.head().num_envs as usize, c.head().steps as usize);
    let (f, hd) = (spec.features, spec.dim());
    if c.history.len() != n * t * f {
        return Err(format!(
            "history has {} values, expected {} ({t} steps × {n} envs × {f})",
            c.history.len(),
            n * t * f
        ));
    }
    if c.history_start.len() != n * hd {
        return Err(format!(
            "history_start has {} values, expected {} ({n} envs × {} steps × {f})",
            c.history_start.len(),
            n * hd,
            spec.steps
        ));
    }
    if t > 0 {
        for e in 0..n {
            if c.history_start[(e + 1) * hd - f..(e + 1) * hd] != c.history[e * f..(e + 1) * f] {
                return Err(format!(
                    "history_start of env {e} does not end with its step-0 features"
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One env, K = 3, F = 1: features 1, 2, … with an episode end after step 2.
    #[test]
    fn windows_shift_and_refill_after_an_episode_end() {
        let spec = HistorySpec {
            steps: 3,
            features: 1,
        };
        let c = TrajectoryChunk {
            header: Some(vms_proto::ChunkHeader {
                num_envs: 1,
                steps: 5,
                ..Default::default()
            }),
            history_start: vec![1.0, 1.0, 1.0],
            history: vec![1.0, 2.0, 3.0, 10.0, 11.0],
            terminated: vec![0, 0, 1, 0, 0],
            truncated: vec![0; 5],
            ..TrajectoryChunk::default()
        };
        check(&c, spec).unwrap();
        let mut r = HistoryReplay::new(&c, spec);
        let want: [[f32; 3]; 5] = [
            [1.0, 1.0, 1.0],
            [1.0, 1.0, 2.0],
            [1.0, 2.0, 3.0],
            [10.0, 10.0, 10.0],
            [10.0, 10.0, 11.0],
        ];
        for (t, w) in want.iter().enumerate() {
            assert_eq!(r.step(t), w, "step {t}");
        }
        let bad = TrajectoryChunk {
            history_start: vec![1.0, 1.0, 2.0],
            ..c.clone()
        };
        assert!(check(&bad, spec).unwrap_err().contains("env 0"));
        let short = TrajectoryChunk {
            history: vec![1.0],
            ..c
        };
        assert!(check(&short, spec)
            .unwrap_err()
            .starts_with("history has 1"));
    }
}
