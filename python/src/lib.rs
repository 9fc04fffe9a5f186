//! `vms._native`: the Rust side of the Python package `vms` (pyo3, abi3). The G1 tracking
//! environment of `vms train` as a batch of N envs ([`Env`], over `vms_sim::vec_env::VecEnv`:
//! the same observations, rewards, terminations, randomization and adaptive starts), the motion
//! readers of `vms motion inspect` ([`load_motion`]) and the robot's forward kinematics
//! ([`fk`]). Python's `vms.TrackingEnv` wraps [`Env`] as a `gymnasium.vector.VectorEnv`.
//!
//! Arrays cross as numpy arrays: actions in (N × 23 f32, read in place), each output made by
//! one copy from the envs' rows. Every call that steps the envs releases the GIL and runs on
//! the env's own rayon pool (`threads`). Errors are Python exceptions carrying the Rust message
//! (`ValueError` for a bad config, naming its field, or a wrong array shape; `OSError` for an
//! unreadable file).

use std::sync::{Arc, Mutex};

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use numpy::{
    IntoPyArray, PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use vms_config::eval::FallCauses;
use vms_config::TrainConfig;
use vms_robot::{Robot, G1_DOF};
use vms_sim::env::{Reference, TrackingErrors};
use vms_sim::reward::RewardTerms;
use vms_sim::vec_env::VecEnv;

/// The envs and what a reset needs to rebuild them.
struct Inner {
    cfg: TrainConfig,
    refs: Arc<Vec<Reference>>,
    env: VecEnv,
    pool: rayon::ThreadPool,
    /// The curricula's current values: penalty factor s, assist scale, termination slack.
    curricula: [f64; 3],
    /// Whether steps keep the finished envs' final observations.
    keep_final: bool,
}

impl Inner {
    fn build(&mut self, seed: u64) {
        let (robot, refs, cfg, n) = (
            Robot::g1(),
            self.refs.clone(),
            self.cfg.env.clone(),
            self.env.len(),
        );
        self.env = self.pool.install(|| VecEnv::new(robot, refs, cfg, n, seed));
        self.apply_curricula();
    }

    fn apply_curricula(&mut self) {
        self.env.set_keep_final_obs(self.keep_final);
        let [p, a, s] = self.curricula;
        self.env.set_penalty_scale(p);
        self.env.set_assist_scale(a);
        self.env.set_termination_slack(s);
    }
}

/// N G1 tracking envs of a `vms train` config, stepped together with auto-reset (an env whose
/// episode ended starts its next one within the same step).
#[pyclass(module = "vms._native")]
struct Env {
    inner: Mutex<Inner>,
    actor_dim: usize,
    critic_dim: usize,
    num_envs: usize,
}

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

impl Env {
    /// Runs `f` on the envs with the GIL released: the lock is waited for and held only while
    /// detached, so that a second Python thread calling in blocks without the GIL (no deadlock
    /// with a step in flight) and Python runs on meanwhile.
    fn with<R: Send>(&self, py: Python<'_>, f: impl FnOnce(&mut Inner) -> R + Send) -> PyResult<R> {
        py.detach(|| match self.inner.lock() {
            Ok(mut g) => Ok(f(&mut g)),
            Err(_) => Err(PyRuntimeError::new_err(
                "the env was poisoned by an earlier panic",
            )),
        })
    }
}

/// A flat f32 vector as a numpy array of `rows` × `cols`.
fn matrix<'py, T: numpy::Element>(
    py: Python<'py>,
    v: Vec<T>,
    rows: usize,
    cols: usize,
) -> PyResult<Bound<'py, PyAny>> {
    Ok(v.into_pyarray(py).reshape([rows, cols])?.into_any())
}

#[pymethods]
impl Env {
    /// `Env(config=None, preset=None, num_envs=None, threads=None, seed=None)`: the envs of the
    /// TOML config at `config` or of the built-in `preset` (exactly one), `num_envs` of them
    /// (default: the config's `num_envs`), seeded by `seed` (default: `runner.seed`), stepped on
    /// `threads` threads (default: all cores).
    #[new]
    #[pyo3(signature = (config=None, preset=None, num_envs=None, threads=None, seed=None))]
    fn new(
        config: Option<String>,
        preset: Option<String>,
        num_envs: Option<usize>,
        threads: Option<usize>,
        seed: Option<u64>,
    ) -> PyResult<Env> {
        let text = match &config {
            Some(path) => Some(
                std::fs::read_to_string(path)
                    .map_err(|e| PyOSError::new_err(format!("config {path}: {e}")))?,
            ),
            None => None,
        };
        let cfg = TrainConfig::resolve(preset.as_deref(), text.as_deref(), None).map_err(|e| {
            value_error(match &config {
                Some(path) => format!("config {path}: {e}"),
                None => e.to_string(),
            })
        })?;
        let n = num_envs.unwrap_or(cfg.num_envs);
        if n == 0 {
            return Err(value_error("num_envs: must be at least 1"));
        }
        if threads == Some(0) {
            return Err(value_error("threads: must be at least 1"));
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.unwrap_or(0))
            .build()
            .map_err(|e| PyRuntimeError::new_err(format!("thread pool: {e}")))?;
        let robot = Robot::g1();
        let refs = Arc::new(
            vms_sim::motions::references(&cfg.motions, robot, &|_| None).map_err(value_error)?,
        );
        let seed = seed.unwrap_or(cfg.runner.seed);
        let env = pool.install(|| VecEnv::new(robot, refs.clone(), cfg.env.clone(), n, seed));
        let layouts = env.envs[0].layouts();
        let (actor_dim, critic_dim) = (layouts.teacher_dim(), layouts.critic_dim());
        // The curricula start where `vms train`'s learner starts them.
        let curricula = cfg.runner.initial_curricula();
        let mut inner = Inner {
            cfg,
            refs,
            env,
            pool,
            curricula,
            keep_final: false,
        };
        inner.apply_curricula();
        Ok(Env {
            inner: Mutex::new(inner),
            actor_dim,
            critic_dim,
            num_envs: n,
        })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.num_envs
    }
    /// |s_tea| + |g_tea|: the actor's observation (the critic row's prefix).
    #[getter]
    fn actor_dim(&self) -> usize {
        self.actor_dim
    }
    /// The critic's (privileged) observation: the actor's, then the randomized physics, root
    /// height and foot contacts.
    #[getter]
    fn critic_dim(&self) -> usize {
        self.critic_dim
    }
    #[getter]
    fn action_dim(&self) -> usize {
        G1_DOF
    }
    /// The policy step Δt [s] (50 Hz: 0.02).
    #[getter]
    fn dt(&self, py: Python<'_>) -> PyResult<f64> {
        self.with(py, |i| i.cfg.env.policy_dt())
    }
    /// The layer widths of the config's actor as an MLP ([input, w, w/2, w/4, 23], w chosen so
    /// that its parameter count matches the configured mixture's: `actor.kind = "mlp"`).
    #[getter]
    fn actor_mlp_dims(&self, py: Python<'_>) -> PyResult<Vec<usize>> {
        let d = self.actor_dim;
        self.with(py, |i| i.cfg.actor.mlp_dims(d, G1_DOF))
    }
    /// The config as TOML (every default filled in).
    #[getter]
    fn config_toml(&self, py: Python<'_>) -> PyResult<String> {
        self.with(py, |i| toml::to_string_pretty(&i.cfg))?
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }
    /// The observation layout: `(block name, start, end)` of the critic row, the actor's blocks
    /// first (`teacher_state/…`, `teacher_goal/…`, then `privileged/…`).
    #[getter]
    fn layout(&self, py: Python<'_>) -> PyResult<Vec<(String, usize, usize)>> {
        let l = self.with(py, |i| i.env.envs[0].layouts().clone())?;
        let mut out = Vec::new();
        let mut at = 0;
        for layout in [&l.teacher_state, &l.teacher_goal, &l.critic_privileged] {
            for f in &layout.fields {
                out.push((
                    format!("{}/{}", layout.name, f.name),
                    at + f.offset,
                    at + f.offset + f.dim,
                ));
            }
            at += layout.dim();
        }
        Ok(out)
    }
    /// The hash of the observation layouts (as checkpoints and `vms.obs_spec` record it).
    #[getter]
    fn layout_hash(&self, py: Python<'_>) -> PyResult<String> {
        self.with(py, |i| i.env.envs[0].layouts().hash())
    }
    /// Names of the reward terms, the columns of `step`'s terms.
    #[getter]
    fn term_names(&self) -> Vec<&'static str> {
        RewardTerms::NAMES.to_vec()
    }
    /// Names of the tracking errors, the columns of `step`'s errors (E_mpkpe in mm, E_mpjpe in
    /// rad, E_pos in mm, E_vel in m/s).
    #[getter]
    fn error_names(&self) -> Vec<&'static str> {
        TrackingErrors::NAMES.to_vec()
    }
    /// Names of the termination causes, the columns of `step`'s causes.
    #[getter]
    fn cause_names(&self) -> Vec<&'static str> {
        FallCauses::NAMES.to_vec()
    }
    /// The clips the envs track, in order.
    #[getter]
    fn motion_names(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        self.with(py, |i| i.refs.iter().map(|r| r.clip.name.clone()).collect())
    }

    /// Rebuilds every env from `seed` (default: the config's `runner.seed`), as `vms train`
    /// builds them; returns (actor observations N × actor_dim, critic observations N ×
    /// critic_dim).
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let (obs, critic) = self.with(py, |inner| {
            inner.build(seed.unwrap_or(inner.cfg.runner.seed));
            (inner.env.teacher_obs(), inner.env.critic_obs())
        })?;
        let n = self.num_envs;
        Ok((
            matrix(py, obs, n, self.actor_dim)?,
            matrix(py, critic, n, self.critic_dim)?,
        ))
    }

    /// The current observations without stepping: (actor N × actor_dim, critic N × critic_dim).
    fn observations<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let (obs, critic) = self.with(py, |i| (i.env.teacher_obs(), i.env.critic_obs()))?;
        let n = self.num_envs;
        Ok((
            matrix(py, obs, n, self.actor_dim)?,
            matrix(py, critic, n, self.critic_dim)?,
        ))
    }

    /// Steps every env with its row of `actions` (N × 23, float32: the policy's actions a, as
    /// `vms train`'s actors send them) and auto-resets the finished ones. Returns (actor obs,
    /// critic obs, rewards N, terminated N, truncated N, reward terms N × 12, tracking errors
    /// N × 4, termination causes N × 5, the finished envs' indices K, their final critic
    /// observations K × critic_dim); the observations of a finished env are its next
    /// episode's first, its last state's is among the finals where `keep_final_obs` is on.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
        let shape = actions.shape();
        let n = self.num_envs;
        if shape != [n, G1_DOF] {
            return Err(value_error(format!(
                "actions: expected shape ({n}, {G1_DOF}), got {shape:?}"
            )));
        }
        // Copied before the GIL is released: Python may write the array meanwhile.
        let a = actions.as_slice().map_err(value_error)?.to_vec();
        if let Some(i) = a.iter().position(|x| !x.is_finite()) {
            return Err(value_error(format!(
                "actions: non-finite value {} at env {}, joint {}",
                a[i],
                i / G1_DOF,
                i % G1_DOF
            )));
        }
        let out = self.with(py, |inner| {
            let Inner { env, pool, .. } = inner;
            pool.install(|| env.step(&a));
            let errors: Vec<f32> = env
                .last
                .iter()
                .flat_map(|r| r.errors.values().map(|v| v as f32))
                .collect();
            let causes: Vec<bool> = env.last.iter().flat_map(|r| r.fall.flags()).collect();
            let (mut idx, mut fin) = (Vec::new(), Vec::new());
            for (i, row) in env.final_obs().iter().enumerate() {
                if let Some(row) = row {
                    idx.push(i as i64);
                    fin.extend_from_slice(row);
                }
            }
            (
                (idx, fin),
                env.teacher_obs(),
                env.critic_obs(),
                env.rewards(),
                env.terminated(),
                env.truncated(),
                env.terms(),
                errors,
                causes,
            )
        })?;
        let ((idx, fin), obs, critic, rew, term, trunc, terms, errors, causes) = out;
        let k = idx.len();
        let items: Vec<Bound<'py, PyAny>> = vec![
            matrix(py, obs, n, self.actor_dim)?,
            matrix(py, critic, n, self.critic_dim)?,
            rew.into_pyarray(py).into_any(),
            term.into_pyarray(py).into_any(),
            trunc.into_pyarray(py).into_any(),
            matrix(py, terms, n, RewardTerms::NAMES.len())?,
            matrix(py, errors, n, TrackingErrors::NAMES.len())?,
            matrix(py, causes, n, FallCauses::NAMES.len())?,
            idx.into_pyarray(py).into_any(),
            matrix(py, fin, k, self.critic_dim)?,
        ];
        pyo3::types::PyTuple::new(py, items)
    }

    /// Benchmark only (`bench/python_env_step.py`): `steps` steps driven from Rust with uniform
    /// random actions in [-0.1, 0.1] (seeded by `seed`), each followed by the actor and critic
    /// batches as `step` builds them, no Python in between; returns the seconds they took. The
    /// same envs stepped this way and through `step` in alternating blocks give the Python
    /// boundary's cost free of the machine's drift.
    fn step_in_rust(&self, py: Python<'_>, steps: usize, seed: u64) -> PyResult<f64> {
        let n = self.num_envs;
        self.with(py, |inner| {
            let Inner { env, pool, .. } = inner;
            let mut s = seed;
            let t0 = std::time::Instant::now();
            for _ in 0..steps {
                let a = vms_sim::vec_env::benchmark_actions(&mut s, n * G1_DOF);
                pool.install(|| env.step(&a));
                std::hint::black_box((env.teacher_obs(), env.critic_obs()));
            }
            t0.elapsed().as_secs_f64()
        })
    }

    /// Every env's reference action (the joint targets that replay the clip), N × 23: the
    /// imitation term's target.
    fn reference_actions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let a = self.with(py, |i| i.env.reference_actions())?;
        matrix(py, a, self.num_envs, G1_DOF)
    }

    /// Whether `step` returns the critic observation of each finished env's last state (off by
    /// default: one more observation per finished episode).
    #[setter]
    fn set_keep_final_obs(&self, py: Python<'_>, on: bool) -> PyResult<()> {
        self.with(py, |i| {
            i.keep_final = on;
            i.env.set_keep_final_obs(on)
        })
    }

    /// Per clip, the probability that an episode starts in it (the adaptive law, or uniform).
    fn sampling(&self, py: Python<'_>) -> PyResult<Vec<(String, f64)>> {
        self.with(py, |i| i.env.sampling_weights())
    }

    /// The curricula's current values: (penalty factor s, assist scale, termination slack).
    #[getter]
    fn curricula(&self, py: Python<'_>) -> PyResult<(f64, f64, f64)> {
        let [p, a, s] = self.with(py, |i| i.curricula)?;
        Ok((p, a, s))
    }

    /// Advances the config's three curricula by one training iteration whose finished episodes
    /// timed out in `timeout_fraction` of the cases, as `vms train`'s learner does after each
    /// update, and applies them to every env; returns the new values.
    fn advance_curricula(
        &self,
        py: Python<'_>,
        timeout_fraction: f64,
    ) -> PyResult<(f64, f64, f64)> {
        if !timeout_fraction.is_finite() {
            return Err(value_error(format!(
                "timeout_fraction: must be finite, got {timeout_fraction}"
            )));
        }
        let [p, a, s] = self.with(py, |inner| {
            let [p, a, s] = inner.curricula;
            let r = &inner.cfg.runner;
            inner.curricula = [
                r.penalty_curriculum.next(p, timeout_fraction),
                r.assist.next(a, timeout_fraction),
                r.termination_curriculum.next(s, timeout_fraction),
            ];
            inner.apply_curricula();
            inner.curricula
        })?;
        Ok((p, a, s))
    }
}

/// `load_motion(spec, ground=False)`: the clips `spec` names (a motion file in any format `vms
/// motion import` reads, a stored clip, or `builtin:NAME`), each as a dict of numpy arrays at
/// 50 Hz: `root_pos` (T × 3, m), `root_quat_xyzw` (T × 4), `dof_pos` (T × 23, rad),
/// `root_lin_vel`, `root_ang_vel`, `dof_vel`, `keybody_pos` (T × K × 3, world), `lowest_z`, and
/// `name`, `fps`, `format`, `source_fps`, `source_frames`, `warnings`.
#[pyfunction]
#[pyo3(signature = (spec, ground=false))]
fn load_motion<'py>(
    py: Python<'py>,
    spec: &str,
    ground: bool,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let robot = Robot::g1();
    let options = vms_motion::ReadOptions {
        ground,
        ..Default::default()
    };
    let motions = py
        .detach(|| vms_motion::open(spec, &options, robot))
        .map_err(value_error)?;
    let mut out = Vec::new();
    for m in motions {
        let c = &m.clip;
        let t = c.frames();
        let d = PyDict::new(py);
        let v3 =
            |v: &[Vector3<f64>]| -> Vec<f64> { v.iter().flat_map(|x| [x.x, x.y, x.z]).collect() };
        d.set_item("name", &c.name)?;
        d.set_item("fps", c.fps)?;
        d.set_item("format", m.format.as_str())?;
        d.set_item("source_fps", m.source_fps)?;
        d.set_item("source_frames", m.source_frames)?;
        d.set_item(
            "warnings",
            m.warnings.iter().map(|w| w.to_string()).collect::<Vec<_>>(),
        )?;
        d.set_item("root_pos", matrix(py, v3(&c.root_pos), t, 3)?)?;
        let quats: Vec<f64> = c
            .root_rot
            .iter()
            .flat_map(|q| [q.i, q.j, q.k, q.w])
            .collect();
        d.set_item("root_quat_xyzw", matrix(py, quats, t, 4)?)?;
        d.set_item("dof_pos", matrix(py, c.q.concat(), t, G1_DOF)?)?;
        d.set_item("root_lin_vel", matrix(py, v3(&m.track.root_lin_vel), t, 3)?)?;
        d.set_item("root_ang_vel", matrix(py, v3(&m.track.root_ang_vel), t, 3)?)?;
        d.set_item("dof_vel", matrix(py, m.track.q_vel.concat(), t, G1_DOF)?)?;
        let k = robot.keybodies.len();
        let kp: Vec<f64> = m.track.keybody_pos.iter().flat_map(|f| v3(f)).collect();
        d.set_item(
            "keybody_pos",
            kp.into_pyarray(py).reshape([t, k, 3])?.into_any(),
        )?;
        d.set_item("lowest_z", m.track.lowest_z.clone().into_pyarray(py))?;
        out.push(d);
    }
    Ok(out)
}

/// `fk(root_pos, root_quat_xyzw, dof_pos)`: world positions (L × 3) and orientations (L × 4,
/// xyzw) of every link of the G1 for one pose (root position 3, root quaternion 4 xyzw, 23 joint
/// angles in the VMS order).
#[pyfunction]
fn fk<'py>(
    py: Python<'py>,
    root_pos: PyReadonlyArray1<'py, f64>,
    root_quat_xyzw: PyReadonlyArray1<'py, f64>,
    dof_pos: PyReadonlyArray1<'py, f64>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let (p, q, j) = (
        root_pos.as_slice().map_err(value_error)?,
        root_quat_xyzw.as_slice().map_err(value_error)?,
        dof_pos.as_slice().map_err(value_error)?,
    );
    for (name, v, len) in [
        ("root_pos", p, 3),
        ("root_quat_xyzw", q, 4),
        ("dof_pos", j, G1_DOF),
    ] {
        if v.len() != len {
            return Err(value_error(format!(
                "{name}: expected {len} values, got {}",
                v.len()
            )));
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(value_error(format!("{name}: non-finite value")));
        }
    }
    let quat = Quaternion::new(q[3], q[0], q[1], q[2]);
    if quat.norm() < 1e-9 {
        return Err(value_error("root_quat_xyzw: zero quaternion"));
    }
    let root = Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_quaternion(quat),
    );
    let robot = Robot::g1();
    let poses =
        vms_robot::kinematics::forward_kinematics(&robot.model, &root, j).map_err(value_error)?;
    let l = poses.len();
    let pos: Vec<f64> = poses
        .iter()
        .flat_map(|t| [t.translation.x, t.translation.y, t.translation.z])
        .collect();
    let rot: Vec<f64> = poses
        .iter()
        .flat_map(|t| {
            let r = t.rotation;
            [r.i, r.j, r.k, r.w]
        })
        .collect();
    Ok((matrix(py, pos, l, 3)?, matrix(py, rot, l, 4)?))
}

/// The G1's facts the arrays are indexed by: joint names (23, the VMS order), link names (the
/// rows of `fk`), keybody names and their links.
#[pyfunction]
fn robot_info(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let robot = Robot::g1();
    let d = PyDict::new(py);
    d.set_item("joint_names", vms_robot::G1_JOINT_NAMES.to_vec())?;
    d.set_item(
        "link_names",
        robot
            .model
            .links
            .iter()
            .map(|l| l.name.clone())
            .collect::<Vec<_>>(),
    )?;
    d.set_item("keybody_names", robot.keybody_names())?;
    d.set_item(
        "keybody_links",
        robot.keybodies.iter().map(|k| k.link).collect::<Vec<_>>(),
    )?;
    let (lo, hi) = robot.joint_limits();
    d.set_item("joint_lower", PyArray1::from_slice(py, &lo))?;
    d.set_item("joint_upper", PyArray1::from_slice(py, &hi))?;
    d.set_item(
        "default_pose",
        PyArray1::from_slice(py, &robot.default_pose()),
    )?;
    Ok(d)
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Env>()?;
    m.add_function(wrap_pyfunction!(load_motion, m)?)?;
    m.add_function(wrap_pyfunction!(fk, m)?)?;
    m.add_function(wrap_pyfunction!(robot_info, m)?)?;
    Ok(())
}
