//! ONNX export of a policy's deterministic action μ(ŝ): one graph from the raw observation to
//! the action mean, with the observation normalization inside it (x̂ = clip((x − μ) / (σ + ε),
//! ±c)), the MLP layers as MatMul + Add + Elu, and for the mixtures the M experts, the
//! Gram–Schmidt of eq. 6 (OMoE; v̂_i = v_i / √(‖v_i‖² + ε)), the softmax router and Σ α_i v̂_i
//! before the shared head. With a history encoder the K-step history is sliced out of the same
//! input row, normalized with its own statistics, embedded per step (MatMul + Add + Elu),
//! transposed to channels × time, convolved (Conv + Elu), flattened and mapped to ẑ, which is
//! concatenated behind x̂ before the actor. Opset 17, IR version 8; the caller's key/value pairs go into
//! `metadata_props` (the observation layout, joint order, gains… so that a robot runtime needs
//! nothing else).

use candle_nn::Linear;
use prost::Message;

use crate::actor::Actor;
use crate::encoder::HistoryEncoder;
use crate::error::PolicyError;
use crate::gram_schmidt::GS_EPS;
use crate::mlp::Mlp;
use crate::normalizer::Normalizer;
use crate::onnx_pb::*;
use crate::policy::Policy;

/// Name of the graph's input (raw observations, N × obs_dim) and output (N × action_dim).
pub const INPUT: &str = "obs";
pub const OUTPUT: &str = "action_mean";
pub const OPSET: i64 = 17;

struct Graph {
    nodes: Vec<NodeProto>,
    inits: Vec<TensorProto>,
    next: usize,
}

fn floats(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn to_f32(t: &candle_core::Tensor) -> Result<Vec<f32>, PolicyError> {
    Ok(t.flatten_all()?.to_vec1::<f32>()?)
}

impl Graph {
    fn name(&mut self, hint: &str) -> String {
        self.next += 1;
        format!("{hint}_{}", self.next)
    }

    fn constant(&mut self, hint: &str, dims: &[i64], values: &[f32]) -> String {
        let name = self.name(hint);
        self.inits.push(TensorProto {
            dims: dims.to_vec(),
            data_type: FLOAT,
            name: name.clone(),
            raw_data: floats(values),
        });
        name
    }

    fn int64s(&mut self, hint: &str, values: &[i64]) -> String {
        let name = self.name(hint);
        self.inits.push(TensorProto {
            dims: vec![values.len() as i64],
            data_type: INT64,
            name: name.clone(),
            raw_data: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
        });
        name
    }

    fn op(&mut self, op: &str, inputs: &[&str], attrs: Vec<AttributeProto>) -> String {
        let out = self.name(&op.to_lowercase());
        self.nodes.push(NodeProto {
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: vec![out.clone()],
            name: format!("{op}_{}", self.next),
            op_type: op.to_string(),
            attribute: attrs,
            domain: String::new(),
        });
        out
    }

    fn normalize(&mut self, x: &str, n: &Normalizer) -> String {
        let d = n.dim() as i64;
        let mean: Vec<f32> = n.mean.iter().map(|&m| m as f32).collect();
        let den: Vec<f32> = n
            .var
            .iter()
            .map(|&v| (v.sqrt() + Normalizer::EPS) as f32)
            .collect();
        let mean = self.constant("obs_mean", &[1, d], &mean);
        let den = self.constant("obs_std_eps", &[1, d], &den);
        let lo = self.constant("clip_lo", &[], &[-(n.clip as f32)]);
        let hi = self.constant("clip_hi", &[], &[n.clip as f32]);
        let c = self.op("Sub", &[x, &mean], vec![]);
        let s = self.op("Div", &[&c, &den], vec![]);
        self.op("Clip", &[&s, &lo, &hi], vec![])
    }

    fn linear(&mut self, x: &str, l: &Linear) -> Result<String, PolicyError> {
        let w = l.weight(); // (out, in)
        let (out, inp) = w.dims2()?;
        let wt = to_f32(&w.t()?.contiguous()?)?;
        let w = self.constant("weight", &[inp as i64, out as i64], &wt);
        let h = self.op("MatMul", &[x, &w], vec![]);
        Ok(match l.bias() {
            Some(b) => {
                let b = self.constant("bias", &[out as i64], &to_f32(b)?);
                self.op("Add", &[&h, &b], vec![])
            }
            None => h,
        })
    }

    fn mlp(&mut self, x: &str, m: &Mlp) -> Result<String, PolicyError> {
        let n = m.layers().len();
        let mut h = x.to_string();
        for (i, l) in m.layers().iter().enumerate() {
            h = self.linear(&h, l)?;
            if i + 1 < n || m.activates_last() {
                h = self.op("Elu", &[&h], vec![attr_f("alpha", 1.0)]);
            }
        }
        Ok(h)
    }

    /// Columns [from, to) of a (B × w) value.
    fn columns(&mut self, x: &str, from: usize, to: usize) -> String {
        let starts = self.int64s("starts", &[from as i64]);
        let ends = self.int64s("ends", &[to as i64]);
        let axes = self.int64s("axes", &[1]);
        self.op("Slice", &[x, &starts, &ends, &axes], vec![])
    }

    /// ẑ = E(ĥ) for normalized histories ĥ (B × K·F).
    fn encoder(&mut self, h: &str, e: &HistoryEncoder) -> Result<String, PolicyError> {
        let s = &e.shape;
        let shape = self.int64s("shape", &[-1, s.steps as i64, s.features as i64]);
        let x = self.op("Reshape", &[h, &shape], vec![]);
        let x = self.linear(&x, &e.embed)?; // B × K × C
        let x = self.op("Elu", &[&x], vec![attr_f("alpha", 1.0)]);
        let x = self.op("Transpose", &[&x], vec![attr_ints("perm", &[0, 2, 1])]);
        let w = e.conv.weight();
        let dims: Vec<i64> = w.dims().iter().map(|&d| d as i64).collect();
        let w = self.constant("conv_weight", &dims, &to_f32(w)?);
        let b = match e.conv.bias() {
            Some(b) => to_f32(b)?,
            None => vec![0.0; dims[0] as usize],
        };
        let b = self.constant("conv_bias", &[dims[0]], &b);
        let x = self.op(
            "Conv",
            &[&x, &w, &b],
            vec![
                attr_ints("kernel_shape", &[s.config.kernel as i64]),
                attr_ints("strides", &[s.config.stride as i64]),
            ],
        );
        let x = self.op("Elu", &[&x], vec![attr_f("alpha", 1.0)]);
        let x = self.op("Flatten", &[&x], vec![attr_i("axis", 1)]);
        self.linear(&x, &e.out)
    }

    fn actor(&mut self, x: &str, a: &Actor) -> Result<String, PolicyError> {
        match a {
            Actor::Mlp(m) => self.mlp(x, m),
            Actor::Mixture {
                experts,
                router,
                head,
                orthogonal,
            } => {
                let axes = self.int64s("axes", &[1]);
                let eps = self.constant("gs_eps", &[], &[GS_EPS as f32]);
                let mut v: Vec<String> = Vec::with_capacity(experts.len());
                for e in experts {
                    let u = self.mlp(x, e)?;
                    if !*orthogonal {
                        v.push(u);
                        continue;
                    }
                    // v_i = u_i − Σ_{j<i} ⟨v̂_j, u_i⟩ v̂_j; v̂_i = v_i / √(‖v_i‖² + ε).
                    let mut vi = u.clone();
                    for vj in v.clone() {
                        let prod = self.op("Mul", &[&vj, &u], vec![]);
                        let proj =
                            self.op("ReduceSum", &[&prod, &axes], vec![attr_i("keepdims", 1)]);
                        let along = self.op("Mul", &[&vj, &proj], vec![]);
                        vi = self.op("Sub", &[&vi, &along], vec![]);
                    }
                    let sq = self.op("Mul", &[&vi, &vi], vec![]);
                    let ss = self.op("ReduceSum", &[&sq, &axes], vec![attr_i("keepdims", 1)]);
                    let ss = self.op("Add", &[&ss, &eps], vec![]);
                    let norm = self.op("Sqrt", &[&ss], vec![]);
                    v.push(self.op("Div", &[&vi, &norm], vec![]));
                }
                let logits = self.mlp(x, router)?;
                let alpha = self.op("Softmax", &[&logits], vec![attr_i("axis", -1)]);
                let mut terms = Vec::with_capacity(v.len());
                for (i, vi) in v.iter().enumerate() {
                    let idx = self.int64s("expert", &[i as i64]);
                    let ai = self.op("Gather", &[&alpha, &idx], vec![attr_i("axis", 1)]);
                    terms.push(self.op("Mul", &[vi, &ai], vec![]));
                }
                let refs: Vec<&str> = terms.iter().map(String::as_str).collect();
                let z = self.op("Sum", &refs, vec![]);
                self.mlp(&z, head)
            }
        }
    }
}

fn attr_f(name: &str, f: f32) -> AttributeProto {
    AttributeProto {
        name: name.into(),
        f,
        r#type: ATTR_FLOAT,
        ..Default::default()
    }
}

fn attr_ints(name: &str, ints: &[i64]) -> AttributeProto {
    AttributeProto {
        name: name.into(),
        ints: ints.to_vec(),
        r#type: ATTR_INTS,
        ..Default::default()
    }
}

fn attr_i(name: &str, i: i64) -> AttributeProto {
    AttributeProto {
        name: name.into(),
        i,
        r#type: ATTR_INT,
        ..Default::default()
    }
}

fn value_info(name: &str, dim: usize) -> ValueInfoProto {
    ValueInfoProto {
        name: name.into(),
        r#type: Some(TypeProto {
            tensor_type: Some(TypeTensor {
                elem_type: FLOAT,
                shape: Some(TensorShapeProto {
                    dim: vec![
                        Dimension {
                            dim_value: None,
                            dim_param: Some("batch".into()),
                        },
                        Dimension {
                            dim_value: Some(dim as i64),
                            dim_param: None,
                        },
                    ],
                }),
            }),
        }),
    }
}

/// The ONNX model of `policy`'s action mean, with `metadata` as its `metadata_props`. Its
/// input is the row `Policy::act` reads (`PolicyShape::row_dim` wide).
pub fn export(policy: &Policy, metadata: &[(String, String)]) -> Result<Vec<u8>, PolicyError> {
    let mut g = Graph {
        nodes: Vec::new(),
        inits: Vec::new(),
        next: 0,
    };
    let (ad, w) = (policy.shape.actor_dim, policy.shape.row_dim());
    let obs = match w > ad {
        true => g.columns(INPUT, 0, ad),
        false => INPUT.to_string(),
    };
    let mut x = g.normalize(&obs, &policy.actor_norm);
    if let Some(e) = &policy.encoder {
        let s = &e.shape;
        let h = g.columns(INPUT, s.offset, s.offset + s.history_dim());
        let h = g.normalize(&h, &policy.history_norm);
        let z = g.encoder(&h, e)?;
        x = g.op("Concat", &[&x, &z], vec![attr_i("axis", 1)]);
    }
    let y = g.actor(&x, &policy.actor.actor)?;
    // The graph's output under its public name.
    g.nodes.push(NodeProto {
        input: vec![y],
        output: vec![OUTPUT.into()],
        name: "output".into(),
        op_type: "Identity".into(),
        attribute: vec![],
        domain: String::new(),
    });
    let model = ModelProto {
        ir_version: 8,
        producer_name: "vms".into(),
        producer_version: env!("CARGO_PKG_VERSION").into(),
        domain: "vms".into(),
        model_version: policy.version as i64,
        doc_string:
            "VMS whole-body tracking policy for the Unitree G1: raw observation → action mean"
                .into(),
        graph: Some(GraphProto {
            node: g.nodes,
            name: "vms_policy".into(),
            initializer: g.inits,
            doc_string: String::new(),
            input: vec![value_info(INPUT, w)],
            output: vec![value_info(OUTPUT, policy.shape.action_dim)],
        }),
        opset_import: vec![OperatorSetIdProto {
            domain: String::new(),
            version: OPSET,
        }],
        metadata_props: metadata
            .iter()
            .map(|(k, v)| StringStringEntryProto {
                key: k.clone(),
                value: v.clone(),
            })
            .collect(),
    };
    Ok(model.encode_to_vec())
}

/// The `metadata_props` of an exported file (to check one, or for a runtime written in Rust).
pub fn read_metadata(bytes: &[u8]) -> Result<Vec<(String, String)>, PolicyError> {
    let m = ModelProto::decode(bytes)
        .map_err(|e| PolicyError::Config(format!("not an ONNX model: {e}")))?;
    Ok(m.metadata_props
        .into_iter()
        .map(|e| (e.key, e.value))
        .collect())
}
