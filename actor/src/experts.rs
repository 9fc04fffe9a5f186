//! Expert analysis (paper Figs. 3–4): how a mixture actor uses its experts on each clip. One
//! deterministic rollout per clip (nominal physics, from frame 0) records, at every step, the
//! router weights α and the mixed expert feature z = Σ α_i v_i; per clip the mean α is its
//! activation profile, and a 2-D PCA of the z of every step (eigenvectors of their covariance,
//! faer's self-adjoint eigendecomposition) shows how the clips separate in feature space.

use std::sync::{Arc, Mutex};

use serde::Serialize;
use vms_sim::env::Reference;

use crate::error::ActorError;
use crate::evaluate::{evaluate, Driver, EvalOptions};
use crate::loaded::{observation_of, LoadedPolicy};

/// One clip's expert usage.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClipExperts {
    pub name: String,
    /// Steps recorded (the rollout's length).
    pub steps: usize,
    /// Mean router weight of each expert over the rollout (sums to 1).
    pub mean_weights: Vec<f64>,
}

/// The analysis of every clip.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExpertReport {
    pub experts: usize,
    pub clips: Vec<ClipExperts>,
    /// (clip index, first and second principal component) of every recorded step.
    pub pca_points: Vec<(usize, [f64; 2])>,
    /// Fraction of the feature variance on each of the two components.
    pub pca_explained: [f64; 2],
}

/// Rolls out `loaded` on every clip of `refs` and analyses its experts.
pub fn analyze(
    loaded: &LoadedPolicy,
    refs: Arc<Vec<Reference>>,
) -> Result<ExpertReport, ActorError> {
    let opts = EvalOptions {
        env: loaded.config.env.clone(),
        rollouts: 1,
        randomize: false,
        seed: 0,
        batch: 1,
    };
    let mut clips = Vec::with_capacity(refs.len());
    let mut rows: Vec<(usize, Vec<f32>)> = Vec::new();
    let mut experts = 0;
    for c in 0..refs.len() {
        // Σ α over the rollout's steps, and the feature row of every step.
        let record: Mutex<(Vec<f64>, Vec<Vec<f32>>)> = Mutex::new((Vec::new(), Vec::new()));
        let act = |obs: &[f32], n: usize| -> Result<Vec<f32>, ActorError> {
            let Some(a) = loaded.policy.expert_activity(obs, n)? else {
                return Err(ActorError::Config(
                    "the checkpoint's actor is an MLP: it has no experts to analyse".into(),
                ));
            };
            let m = a.alpha.len() / n.max(1);
            let d = a.features.len() / n.max(1);
            let mut r = record.lock().expect("record lock");
            if r.0.is_empty() {
                r.0 = vec![0.0; m];
            }
            for row in a.alpha.chunks_exact(m) {
                for (s, &w) in r.0.iter_mut().zip(row) {
                    *s += w as f64;
                }
            }
            r.1.extend(a.features.chunks_exact(d).map(|x| x.to_vec()));
            Ok(a.means)
        };
        let driver = Driver::Policy {
            observation: observation_of(loaded),
            act: &act,
        };
        evaluate(
            vms_robot::Robot::g1(),
            refs.clone(),
            &[c],
            &opts,
            &driver,
            &mut |_| true,
        )?;
        let (sums, z) = record.into_inner().expect("record lock");
        let steps = z.len();
        experts = sums.len();
        clips.push(ClipExperts {
            name: refs[c].clip.name.clone(),
            steps,
            mean_weights: sums.iter().map(|s| s / steps.max(1) as f64).collect(),
        });
        rows.extend(z.into_iter().map(|x| (c, x)));
    }
    let (pca_points, pca_explained) = pca2(&rows);
    Ok(ExpertReport {
        experts,
        clips,
        pca_points,
        pca_explained,
    })
}

/// The first two principal components of the rows (centred), and their explained variance.
fn pca2(rows: &[(usize, Vec<f32>)]) -> (Vec<(usize, [f64; 2])>, [f64; 2]) {
    let Some(d) = rows.first().map(|r| r.1.len()) else {
        return (Vec::new(), [0.0; 2]);
    };
    let n = rows.len() as f64;
    let mean: Vec<f64> = (0..d)
        .map(|j| rows.iter().map(|r| r.1[j] as f64).sum::<f64>() / n)
        .collect();
    let cov = faer::Mat::<f64>::from_fn(d, d, |i, j| {
        rows.iter()
            .map(|r| (r.1[i] as f64 - mean[i]) * (r.1[j] as f64 - mean[j]))
            .sum::<f64>()
            / n
    });
    let Ok(evd) = cov.self_adjoint_eigen(faer::Side::Lower) else {
        return (Vec::new(), [0.0; 2]);
    };
    let u = evd.U();
    let s = evd.S();
    let total: f64 = (0..d).map(|i| s[i].max(0.0)).sum::<f64>().max(1e-30);
    // Eigenvalues ascend: the last two columns are the leading components.
    let cols = [d - 1, d.saturating_sub(2)];
    let points = rows
        .iter()
        .map(|(c, x)| {
            let p = cols.map(|k| (0..d).map(|j| (x[j] as f64 - mean[j]) * u[(j, k)]).sum());
            (*c, p)
        })
        .collect();
    (points, cols.map(|k| s[k].max(0.0) / total))
}
