//! How much each randomized physics field changes what the history encoder reads (paper
//! §III-D: E estimates z = [μ, Δm, k_τ, Δq₀] from the K-step proprioceptive history h): for
//! each field, two envs with the field at the low and at the high end of its range and every
//! other field at the middle of its own start from the same seed (same clip, start frame,
//! start noise and pushes) in the same state and are driven open-loop for K steps by the same
//! actions — those that PD-track the reference with the nominal default pose in a third env
//! at the middle of every range (the reference action, no feedback: what the physics alone
//! does to h). The window after
//! those K steps holds nothing but their common start and the physics; the figure is the RMS
//! over episodes of (h_hi − h_lo) / σ per feature group, σ the spread of each feature over
//! every window (what E's normalizer divides by): how far the whole range of the field moves
//! the normalized window. Longer open-loop runs would measure how the two trajectories
//! diverge (a fall, earlier in one of them) rather than what a window reveals. A field whose
//! figure is near 0 leaves h unchanged, and no estimator of it from h can beat the constant
//! predictor.

use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::Serialize;
use vms_config::obs::PHYSICS_FIELDS;
use vms_config::EnvConfig;
use vms_robot::{Robot, G1_DOF};

use crate::env::{Reference, TrackingEnv};
use crate::error::SimError;

/// Added to σ so that a value that never varies (and so never differs) divides safely.
const EPS: f64 = 1e-8;

/// One physics field's effect on the normalized history window.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FieldSensitivity {
    /// `friction`, `base_mass_offset`, `motor_strength` or `default_pos_offset`.
    pub field: String,
    /// The two ends of the field's range compared (every joint at once for the per-joint ones).
    pub low: f64,
    pub high: f64,
    /// RMS of (h_hi − h_lo) / σ over the feature group's values and the compared steps, per
    /// group (`q`, `q_vel`, `root_ang_vel`, `root_rot_error6d`, `action`).
    pub groups: Vec<(String, f64)>,
    /// The same over the whole window.
    pub window: f64,
    /// Episodes compared (both envs of the pair alive after K steps).
    pub episodes: usize,
}

/// The range of field `i` of [`PHYSICS_FIELDS`] in `r`.
fn range_of(r: &vms_config::env::Randomization, i: usize) -> [f64; 2] {
    match i {
        0 => r.friction,
        1 => r.base_mass,
        2 => r.motor_strength,
        _ => r.default_pos,
    }
}

fn set_range(r: &mut vms_config::env::Randomization, i: usize, v: [f64; 2]) {
    match i {
        0 => r.friction = v,
        1 => r.base_mass = v,
        2 => r.motor_strength = v,
        _ => r.default_pos = v,
    }
}

/// The sensitivity of the K-step history window to each physics field of
/// `config.randomization` (its ranges, pushes and action mode; K = `config.history`), over
/// `episodes` starts (seeds 0, 1, …) on `refs`.
pub fn physics_sensitivity(
    robot: &'static Robot,
    refs: Arc<Vec<Reference>>,
    config: &EnvConfig,
    episodes: usize,
) -> Result<Vec<FieldSensitivity>, SimError> {
    if refs.is_empty() {
        return Err(SimError::Request("no reference motion given".into()));
    }
    if episodes == 0 {
        return Err(SimError::Request(
            "the sensitivity needs at least one episode".into(),
        ));
    }
    let mut mid = config.clone();
    mid.randomization.enabled = true;
    for i in 0..PHYSICS_FIELDS.len() {
        let [a, b] = range_of(&config.randomization, i);
        let m = 0.5 * (a + b);
        set_range(&mut mid.randomization, i, [m, m]);
    }
    let pair = |i: usize, end: usize| {
        let mut c = mid.clone();
        let v = range_of(&config.randomization, i)[end];
        set_range(&mut c.randomization, i, [v, v]);
        c
    };
    let layout = crate::env::layouts(config, robot).student_state;
    let k = config.history.max(1);
    let f = layout.dim() / k;
    // Feature group of each of the F values of one step (the newest step's blocks, "t/q" → "q").
    let group_of: Vec<String> = layout
        .fields
        .iter()
        .filter(|fd| fd.name.starts_with("t/"))
        .flat_map(|fd| {
            let g = fd.name.rsplit('/').next().unwrap_or(&fd.name).to_string();
            std::iter::repeat_n(g, fd.dim)
        })
        .collect();
    let mut groups: Vec<String> = Vec::new();
    for g in &group_of {
        if !groups.contains(g) {
            groups.push(g.clone());
        }
    }
    let fields = PHYSICS_FIELDS.len();
    // Per field: Σ (h_hi − h_lo)² per window value, and the episodes compared.
    let mut diff = vec![vec![0.0f64; k * f]; fields];
    let mut compared = vec![0usize; fields];
    // Spread of every window value over all windows seen.
    let (mut sum, mut sq, mut seen) = (vec![0.0f64; k * f], vec![0.0f64; k * f], 0usize);
    let (mut h_lo, mut h_hi) = (Vec::new(), Vec::new());
    for e in 0..episodes as u64 {
        let mut driver = TrackingEnv::new(robot, refs.clone(), mid.clone(), e);
        let mut envs: Vec<[TrackingEnv; 2]> = (0..fields)
            .map(|i| [0, 1].map(|end| TrackingEnv::new(robot, refs.clone(), pair(i, end), e)))
            .collect();
        let mut alive = vec![true; fields];
        for _ in 0..k {
            let a = nominal_reference_action(&driver);
            driver.step(&a);
            for (i, p) in envs.iter_mut().enumerate() {
                if alive[i] {
                    let (r0, r1) = (p[0].step(&a), p[1].step(&a));
                    alive[i] =
                        !(r0.terminated() || r1.terminated() || r0.truncated || r1.truncated);
                }
            }
        }
        for (i, p) in envs.iter().enumerate() {
            if !alive[i] {
                continue;
            }
            p[0].history_obs(&mut h_lo);
            p[1].history_obs(&mut h_hi);
            for (j, (&x, &y)) in h_lo.iter().zip(&h_hi).enumerate() {
                let d = (y - x) as f64;
                diff[i][j] += d * d;
                for v in [x as f64, y as f64] {
                    sum[j] += v;
                    sq[j] += v * v;
                }
            }
            seen += 2;
            compared[i] += 1;
        }
    }
    let n = seen.max(1) as f64;
    let sigma: Vec<f64> = (0..k * f)
        .map(|j| {
            let m = sum[j] / n;
            (sq[j] / n - m * m).max(0.0).sqrt() + EPS
        })
        .collect();
    Ok((0..fields)
        .map(|i| {
            let count = compared[i].max(1) as f64;
            let rms = |pick: &dyn Fn(usize) -> bool| {
                let (mut s, mut c) = (0.0, 0usize);
                for j in (0..k * f).filter(|&j| pick(j % f)) {
                    s += diff[i][j] / count / (sigma[j] * sigma[j]);
                    c += 1;
                }
                (s / c.max(1) as f64).sqrt()
            };
            let [low, high] = range_of(&config.randomization, i);
            FieldSensitivity {
                field: PHYSICS_FIELDS[i].to_string(),
                low,
                high,
                groups: groups
                    .iter()
                    .map(|g| (g.clone(), rms(&|x| &group_of[x] == g)))
                    .collect(),
                window: rms(&|_| true),
                episodes: compared[i],
            }
        })
        .collect())
}

/// Pairs (K-step history window, randomized physics) for fitting an estimator offline.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PhysicsDataset {
    /// Rows × K·F raw windows (oldest step first, as the encoder reads them).
    pub histories: Vec<f32>,
    /// Rows × |z| raw physics [μ, Δm, k_τ (23), Δq₀ (23)] of each row's episode.
    pub physics: Vec<f32>,
    /// The episode (seed) of each row: rows of one episode share their physics, so a held-out
    /// split goes by episode.
    pub episode: Vec<u64>,
    /// K·F.
    pub history_dim: usize,
}

/// The action that PD-tracks the next reference frame with the nominal default pose, whatever
/// this episode's default-joint offset δ (the reference action is offset by −δ_j / scale_j,
/// which would hand δ to the window's action features).
fn nominal_reference_action(env: &TrackingEnv) -> [f64; G1_DOF] {
    let a = env.reference_action();
    let (d, scale) = (&env.episode.default_pos_offset, env.action_scale());
    std::array::from_fn(|i| a[i] + d[i] / scale[i])
}

/// What [`physics_dataset`] rolls out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DatasetOptions {
    /// Episodes, seeds 0, 1, ….
    pub episodes: usize,
    /// Policy steps per episode at most (an episode also stops at a fall or the clip's end).
    pub steps: usize,
    /// A window after every this many steps, from step K on.
    pub every: usize,
    /// σ of the Gaussian noise added to every action per joint and step (a training rollout's
    /// exploration; the window holds the executed action).
    pub action_noise: f64,
}

/// Episodes under `config.randomization` as training draws it, each driven open-loop by the
/// nominal reference action (plus `o.action_noise`), and their windows with each episode's
/// physics. `done` is called after each episode (a progress bar).
pub fn physics_dataset(
    robot: &'static Robot,
    refs: Arc<Vec<Reference>>,
    config: &EnvConfig,
    o: DatasetOptions,
    done: &dyn Fn(),
) -> Result<PhysicsDataset, SimError> {
    let DatasetOptions {
        episodes,
        steps,
        every,
        action_noise,
    } = o;
    if refs.is_empty() {
        return Err(SimError::Request("no reference motion given".into()));
    }
    if episodes == 0 || every == 0 {
        return Err(SimError::Request(
            "the dataset needs at least one episode and a positive step interval".into(),
        ));
    }
    let bad_noise = || {
        SimError::Request(format!(
            "action noise {action_noise} is not a standard deviation"
        ))
    };
    if !(action_noise.is_finite() && action_noise >= 0.0) {
        return Err(bad_noise());
    }
    let noise = Normal::new(0.0, action_noise).map_err(|_| bad_noise())?;
    let k = config.history.max(1);
    let mut out = PhysicsDataset::default();
    let mut h = Vec::new();
    for e in 0..episodes as u64 {
        let mut env = TrackingEnv::new(robot, refs.clone(), config.clone(), e);
        let mut rng = ChaCha8Rng::seed_from_u64(e ^ 0x6e6f_6973_6500);
        for t in 1..=steps {
            let mut a = nominal_reference_action(&env);
            if action_noise > 0.0 {
                for x in &mut a {
                    *x += noise.sample(&mut rng);
                }
            }
            let r = env.step(&a);
            if r.terminated() || r.truncated {
                break;
            }
            if t >= k && (t - k).is_multiple_of(every) {
                env.history_obs(&mut h);
                out.history_dim = h.len();
                out.histories.extend_from_slice(&h);
                let p = &env.episode;
                out.physics.push(p.friction as f32);
                out.physics.push(p.base_mass_offset as f32);
                out.physics
                    .extend(p.motor_strength.iter().map(|&x| x as f32));
                out.physics
                    .extend(p.default_pos_offset.iter().map(|&x| x as f32));
                out.episode.push(e);
            }
        }
        done();
    }
    Ok(out)
}
