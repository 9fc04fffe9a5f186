//! One network's forward pass over a batch, as acting and the rollout storage run it: a
//! [`Program`] over its own copy of the parameters θ, the batch split into blocks of rows run on
//! the pool's threads side by side, the activation buffers kept between calls.

use std::ops::Range;
use std::sync::Mutex;

use candle_nn::VarMap;
use rayon::prelude::*;

use super::program::{Exec, Program};
use crate::error::PolicyError;

/// The fewest rows a thread's block of the batch gets (smaller batches run as one block).
const MIN_ROWS_PER_BLOCK: usize = 16;

/// The row blocks of an n-row batch that acting runs side by side: one per pool thread, at
/// least `MIN_ROWS_PER_BLOCK` rows each (the fused networks' and candle's CPU path alike).
pub fn row_blocks(n: usize) -> Vec<Range<usize>> {
    let blocks = rayon::current_num_threads()
        .min(n / MIN_ROWS_PER_BLOCK)
        .max(1);
    let per = n.div_ceil(blocks).max(1);
    (0..n).step_by(per).map(|a| a..(a + per).min(n)).collect()
}

pub struct FusedNet {
    prog: Program,
    theta: Vec<f32>,
    inputs: usize,
    outputs: usize,
    /// Activation buffers of earlier calls, one per block running at once.
    execs: Mutex<Vec<Exec>>,
}

impl FusedNet {
    /// `prog` with its parameters read from `vars` (inputs `prog.widths[0]` wide).
    pub fn new(prog: Program, vars: &VarMap) -> Result<FusedNet, PolicyError> {
        let mut theta = vec![0.0; prog.n_params];
        prog.read(vars, &mut theta)?;
        Ok(FusedNet {
            inputs: prog.widths[0],
            outputs: prog.widths[prog.output],
            prog,
            theta,
            execs: Mutex::new(Vec::new()),
        })
    }

    /// θ, in the program's layout.
    pub fn theta(&self) -> &[f32] {
        &self.theta
    }

    pub fn outputs(&self) -> usize {
        self.outputs
    }

    /// Runs `f(rows, outputs of those rows)` for each block of the batch x (n × inputs), the
    /// blocks on the pool's threads side by side; an error if x is not n rows.
    pub fn forward_blocks(
        &self,
        x: &[f32],
        n: usize,
        f: impl Fn(Range<usize>, &[f32]) + Sync,
    ) -> Result<(), PolicyError> {
        if x.len() != n * self.inputs {
            return Err(PolicyError::Config(format!(
                "{} network input values for {n} rows of {}",
                x.len(),
                self.inputs
            )));
        }
        let one = |r: Range<usize>| {
            let pooled = self.execs.lock().expect("not poisoned").pop();
            let mut ex = pooled.unwrap_or_default();
            self.prog.prepare_forward(&mut ex, r.len());
            ex.bufs[0].copy_from_slice(&x[r.start * self.inputs..r.end * self.inputs]);
            self.prog.forward(&self.theta, &mut ex);
            f(r, &ex.bufs[self.prog.output]);
            self.execs.lock().expect("not poisoned").push(ex);
        };
        let blocks = row_blocks(n);
        if blocks.len() > 1 {
            blocks.into_par_iter().for_each(one);
        } else if n > 0 {
            one(0..n);
        }
        Ok(())
    }

    /// The outputs for n rows of x (n × inputs) → n × outputs.
    pub fn forward(&self, x: &[f32], n: usize) -> Result<Vec<f32>, PolicyError> {
        let o = self.outputs;
        let out = Mutex::new(vec![0.0f32; n * o]);
        self.forward_blocks(x, n, |r, y| {
            out.lock().expect("not poisoned")[r.start * o..r.end * o].copy_from_slice(y)
        })?;
        Ok(out.into_inner().expect("not poisoned"))
    }
}
