//! A network as the fused update runs it: its parameters laid out in one flat vector θ (under
//! the same names as the candle `VarMap`), its activation buffers, and the stages of its forward
//! pass; the backward runs the stages in reverse. For the mixture actors the M experts' first
//! layers and the router's are stored side by side so that they run as one product
//! (B × in · in × (M·h₀ + r₀)), and the experts' features land as (B, M, d) rows.

use candle_core::{Device, Tensor};
use candle_nn::VarMap;

use crate::error::PolicyError;
use crate::ActorConfig;

use super::dense::{Dense, Slot, INPUT};
use super::gram_schmidt::{self, GsState};
use super::mixture::Mixture;

/// One named parameter tensor inside θ.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    pub name: String,
    pub offset: usize,
    pub shape: Vec<usize>,
}

impl Param {
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum Stage {
    Dense(Dense),
    /// Features u (M·d per row at slot `u`) → v̂ in buffer `v`; `state` indexes the saved norms.
    GramSchmidt {
        u: Slot,
        v: usize,
        m: usize,
        d: usize,
        state: usize,
    },
    Mixture(Mixture),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Program {
    pub params: Vec<Param>,
    pub n_params: usize,
    /// Width of each activation buffer; buffer 0 is the input.
    pub widths: Vec<usize>,
    pub stages: Vec<Stage>,
    /// The buffer holding the output (its rows are exactly the output width).
    pub output: usize,
    n_gs: usize,
    /// The number format of the dense layers' products (f32 unless set).
    pub precision: super::Precision,
}

/// Activations and their gradients for one minibatch.
#[derive(Debug, Default)]
pub struct Exec {
    pub bufs: Vec<Vec<f32>>,
    pub grads: Vec<Vec<f32>>,
    gs: Vec<GsState>,
    pub rows: usize,
}

struct Builder {
    params: Vec<Param>,
    n: usize,
    widths: Vec<usize>,
    stages: Vec<Stage>,
}

impl Builder {
    fn new(input: usize) -> Builder {
        Builder {
            params: Vec::new(),
            n: 0,
            widths: vec![input],
            stages: Vec::new(),
        }
    }
    fn param(&mut self, name: String, shape: Vec<usize>) -> usize {
        let offset = self.n;
        self.n += shape.iter().product::<usize>();
        self.params.push(Param {
            name,
            offset,
            shape,
        });
        offset
    }
    fn buf(&mut self, width: usize) -> usize {
        self.widths.push(width);
        self.widths.len() - 1
    }
    fn slot(&self, buf: usize, col: usize) -> Slot {
        Slot {
            buf,
            col,
            ld: self.widths[buf],
        }
    }
    /// Dense layers `dims` named `{prefix}.{i}.weight|bias` from `input` (ELU on all hidden
    /// layers, and on the last if `activate_last`); returns the output buffer.
    fn mlp(&mut self, prefix: &str, dims: &[usize], input: Slot, activate_last: bool) -> usize {
        self.mlp_from(prefix, dims, 0, input, activate_last)
    }
    fn mlp_from(
        &mut self,
        prefix: &str,
        dims: &[usize],
        first: usize,
        mut input: Slot,
        activate_last: bool,
    ) -> usize {
        let n = dims.len() - 1;
        let mut out = input.buf;
        for i in first..n {
            let w = self.param(format!("{prefix}.{i}.weight"), vec![dims[i + 1], dims[i]]);
            let b = self.param(format!("{prefix}.{i}.bias"), vec![dims[i + 1]]);
            out = self.buf(dims[i + 1]);
            let output = self.slot(out, 0);
            let elu = if i + 1 < n || activate_last {
                vec![(0, dims[i + 1])]
            } else {
                vec![]
            };
            self.stages.push(Stage::Dense(Dense {
                w,
                b,
                fan_in: dims[i],
                fan_out: dims[i + 1],
                input,
                output,
                elu,
            }));
            input = output;
        }
        out
    }
    fn finish(self, output: usize) -> Program {
        let n_gs = self
            .stages
            .iter()
            .filter(|s| matches!(s, Stage::GramSchmidt { .. }))
            .count();
        Program {
            params: self.params,
            n_params: self.n,
            widths: self.widths,
            stages: self.stages,
            output,
            n_gs,
            precision: super::Precision::Fp32,
        }
    }
}

impl Program {
    /// The same program with its dense products in `p`.
    pub fn with_precision(mut self, p: super::Precision) -> Program {
        self.precision = p;
        self
    }

    /// A plain MLP (the critic, the MLP actor): `{prefix}.{i}.*`, ELU between layers.
    pub fn mlp(prefix: &str, dims: &[usize]) -> Program {
        let mut b = Builder::new(dims[0]);
        let input = b.slot(INPUT, 0);
        let out = b.mlp(prefix, dims, input, false);
        b.finish(out)
    }

    /// The actor of `cfg` (parameters `actor.*`, as `crate::GaussianActor` names them);
    /// `actor.log_std` comes last in θ and is used only by the loss.
    pub fn actor(cfg: &ActorConfig, input: usize, output: usize) -> Program {
        let mut prog = match cfg.kind {
            crate::ActorKind::Mlp => Program::mlp("actor.mlp", &cfg.mlp_dims(input, output)),
            kind => Self::mixture(cfg, input, output, kind == crate::ActorKind::Omoe),
        };
        prog.params.push(Param {
            name: "actor.log_std".into(),
            offset: prog.n_params,
            shape: vec![output],
        });
        prog.n_params += output;
        prog
    }

    fn mixture(cfg: &ActorConfig, input: usize, output: usize, orthogonal: bool) -> Program {
        let m = cfg.experts;
        let d = cfg.feature_dim;
        let ed = [vec![input], cfg.expert_hidden.clone(), vec![d]].concat();
        let rd = [vec![input], cfg.router_hidden.clone(), vec![m]].concat();
        let hd = [vec![d], cfg.head_hidden.clone(), vec![output]].concat();
        let (h0, r0) = (ed[1], rd[1]);
        let mut b = Builder::new(input);
        // First layers, side by side: experts' weights then the router's, then the biases.
        let w0 = b.param("actor.experts.0.0.weight".into(), vec![h0, input]);
        for i in 1..m {
            b.param(format!("actor.experts.{i}.0.weight"), vec![h0, input]);
        }
        b.param("actor.router.0.weight".into(), vec![r0, input]);
        let b0 = b.param("actor.experts.0.0.bias".into(), vec![h0]);
        for i in 1..m {
            b.param(format!("actor.experts.{i}.0.bias"), vec![h0]);
        }
        b.param("actor.router.0.bias".into(), vec![r0]);
        let f = b.buf(m * h0 + r0);
        let mut elu = vec![(0, m * h0)];
        if rd.len() > 2 {
            elu.push((m * h0, m * h0 + r0));
        }
        let (input_slot, f_slot) = (b.slot(INPUT, 0), b.slot(f, 0));
        b.stages.push(Stage::Dense(Dense {
            w: w0,
            b: b0,
            fan_in: input,
            fan_out: m * h0 + r0,
            input: input_slot,
            output: f_slot,
            elu,
        }));
        // Later expert layers: expert i reads and writes column block i.
        let mut prev = f;
        for l in 1..ed.len() - 1 {
            let next = b.buf(m * ed[l + 1]);
            for i in 0..m {
                let w = b.param(
                    format!("actor.experts.{i}.{l}.weight"),
                    vec![ed[l + 1], ed[l]],
                );
                let bias = b.param(format!("actor.experts.{i}.{l}.bias"), vec![ed[l + 1]]);
                let (input, output) = (b.slot(prev, i * ed[l]), b.slot(next, i * ed[l + 1]));
                b.stages.push(Stage::Dense(Dense {
                    w,
                    b: bias,
                    fan_in: ed[l],
                    fan_out: ed[l + 1],
                    input,
                    output,
                    elu: vec![(0, ed[l + 1])],
                }));
            }
            prev = next;
        }
        let u = b.slot(prev, 0);
        // Later router layers.
        let router_in = b.slot(f, m * h0);
        let logits = if rd.len() > 2 {
            let out = b.mlp_from("actor.router", &rd, 1, router_in, false);
            b.slot(out, 0)
        } else {
            router_in
        };
        let feats = if orthogonal {
            let v = b.buf(m * d);
            b.stages.push(Stage::GramSchmidt {
                u,
                v,
                m,
                d,
                state: 0,
            });
            b.slot(v, 0)
        } else {
            u
        };
        let alpha = b.buf(m);
        let z = b.buf(d);
        b.stages.push(Stage::Mixture(Mixture {
            m,
            d,
            logits,
            feats,
            alpha,
            z,
        }));
        let z_slot = b.slot(z, 0);
        let out = b.mlp("actor.head", &hd, z_slot, false);
        b.finish(out)
    }

    /// Buffers for minibatches of `rows` rows (resized in place when the row count changes).
    pub fn prepare(&self, ex: &mut Exec, rows: usize) {
        ex.bufs.resize_with(self.widths.len(), Vec::new);
        ex.grads.resize_with(self.widths.len(), Vec::new);
        ex.gs.resize_with(self.n_gs, GsState::default);
        for (i, &w) in self.widths.iter().enumerate() {
            ex.bufs[i].resize(rows * w, 0.0);
            if i != INPUT {
                ex.grads[i].resize(rows * w, 0.0);
            }
        }
        ex.rows = rows;
    }

    /// Buffers for the forward pass alone over `rows` rows (no gradient buffers).
    pub fn prepare_forward(&self, ex: &mut Exec, rows: usize) {
        ex.bufs.resize_with(self.widths.len(), Vec::new);
        ex.gs.resize_with(self.n_gs, GsState::default);
        for (i, &w) in self.widths.iter().enumerate() {
            ex.bufs[i].resize(rows * w, 0.0);
        }
        ex.rows = rows;
    }

    /// Copies this program's parameters from the candle variables into θ (`n_params` long);
    /// an error names a parameter that is missing or has another shape.
    pub fn read(&self, vars: &VarMap, theta: &mut [f32]) -> Result<(), PolicyError> {
        let data = vars.data().lock().expect("var map lock");
        for p in &self.params {
            let var = data
                .get(&p.name)
                .ok_or_else(|| PolicyError::Config(format!("no parameter `{}`", p.name)))?;
            if var.dims() != p.shape.as_slice() {
                return Err(PolicyError::Config(format!(
                    "parameter `{}` has shape {:?}, the fused network expects {:?}",
                    p.name,
                    var.dims(),
                    p.shape
                )));
            }
            let v: Vec<f32> = var.as_tensor().flatten_all()?.to_vec1()?;
            theta[p.offset..p.offset + p.len()].copy_from_slice(&v);
        }
        Ok(())
    }

    /// Writes θ back into the candle variables (the inverse of [`Program::read`]).
    pub fn write(&self, theta: &[f32], vars: &VarMap) -> Result<(), PolicyError> {
        let data = vars.data().lock().expect("var map lock");
        for p in &self.params {
            let var = data
                .get(&p.name)
                .ok_or_else(|| PolicyError::Config(format!("no parameter `{}`", p.name)))?;
            let t = Tensor::from_slice(
                &theta[p.offset..p.offset + p.len()],
                p.shape.as_slice(),
                &Device::Cpu,
            )?;
            var.set(&t)?;
        }
        Ok(())
    }

    /// The forward pass; the input rows must be in `ex.bufs[0]`.
    pub fn forward(&self, theta: &[f32], ex: &mut Exec) {
        let rows = ex.rows;
        for stage in &self.stages {
            match stage {
                Stage::Dense(l) => l.forward(self.precision, theta, &mut ex.bufs, rows),
                Stage::GramSchmidt { u, v, m, d, state } => {
                    let mut out = std::mem::take(&mut ex.bufs[*v]);
                    gram_schmidt::forward(
                        &ex.bufs[u.buf],
                        u.col,
                        u.ld,
                        &mut out,
                        &mut ex.gs[*state],
                        rows,
                        *m,
                        *d,
                    );
                    ex.bufs[*v] = out;
                }
                Stage::Mixture(mx) => mx.forward(&mut ex.bufs),
            }
        }
    }

    /// The backward pass from dL/d(output) in `ex.grads[self.output]`; writes dL/dθ.
    pub fn backward(&self, theta: &[f32], dtheta: &mut [f32], ex: &mut Exec) {
        let rows = ex.rows;
        for stage in self.stages.iter().rev() {
            match stage {
                Stage::Dense(l) => {
                    l.backward(self.precision, theta, dtheta, &ex.bufs, &mut ex.grads, rows)
                }
                Stage::GramSchmidt { u, v, m, d, state } => {
                    let mut g = std::mem::take(&mut ex.grads[*v]);
                    let mut du = std::mem::take(&mut ex.grads[u.buf]);
                    gram_schmidt::backward(
                        &ex.bufs[u.buf],
                        &ex.bufs[*v],
                        &ex.gs[*state],
                        &mut g,
                        &mut du,
                        u.col,
                        u.ld,
                        *m,
                        *d,
                    );
                    ex.grads[*v] = g;
                    ex.grads[u.buf] = du;
                }
                Stage::Mixture(mx) => mx.backward(&ex.bufs, &mut ex.grads),
            }
        }
    }
}
