//! Reading a [`PolicyWeights`] broadcast into a local [`Policy`]: the parameters by name and
//! shape, the normalizer statistics and the version. A weight set for another observation layout
//! or with misshapen parameters is an error, never a silent reshape.

use vms_policy::{NamedParam, Normalizer, Policy};
use vms_proto::{NormalizerState, PolicyWeights};

use crate::error::ActorError;

fn normalizer(
    state: Option<&NormalizerState>,
    dim: usize,
    what: &str,
) -> Result<Normalizer, ActorError> {
    let s = state.ok_or_else(|| ActorError::Weights(format!("no {what} normalizer")))?;
    if s.mean.len() != dim || s.var.len() != dim {
        return Err(ActorError::Weights(format!(
            "{what} normalizer has {} / {} values, the policy takes {dim} inputs",
            s.mean.len(),
            s.var.len()
        )));
    }
    let mut n = Normalizer::new(dim);
    n.mean.clone_from(&s.mean);
    n.var.clone_from(&s.var);
    n.count = s.count;
    n.clip = s.clip;
    // Acting never moves the statistics: the learner owns them.
    n.frozen = true;
    Ok(n)
}

/// Loads `w` into `policy` (whose networks were built for `layout_hash`).
pub fn apply(policy: &mut Policy, w: &PolicyWeights, layout_hash: &str) -> Result<(), ActorError> {
    if w.layout_hash != layout_hash {
        return Err(ActorError::Weights(format!(
            "policy version {} is for observation layout {}, this actor's envs have {layout_hash}",
            w.version, w.layout_hash
        )));
    }
    let params: Vec<NamedParam> = w
        .tensors
        .iter()
        .map(|t| {
            (
                t.name.clone(),
                t.shape.iter().map(|&d| d as usize).collect(),
                t.data.clone(),
            )
        })
        .collect();
    let actor_norm = normalizer(w.actor_normalizer.as_ref(), policy.shape.actor_dim, "actor")?;
    let critic_norm = normalizer(
        w.critic_normalizer.as_ref(),
        policy.shape.critic_dim,
        "critic",
    )?;
    let history_norm = match &policy.shape.encoder {
        Some(e) => Some(normalizer(
            w.history_normalizer.as_ref(),
            e.history_dim(),
            "history",
        )?),
        None => None,
    };
    policy.set_params(&params)?;
    policy.actor_norm = actor_norm;
    policy.critic_norm = critic_norm;
    if let Some(h) = history_norm {
        policy.history_norm = h;
    }
    policy.version = w.version;
    Ok(())
}
