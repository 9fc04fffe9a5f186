//! The Python binding's test suite (`python/tests/test_*.py`, pytest) run from `cargo test`, with
//! the rows of the Rust env handed over: `vms_sim::VecEnv` of the smoke preset, stepped here
//! with known actions, must give the rows `vms.TrackingEnv` gives for the same seed and actions
//! (`test_rows_equal_the_rust_envs`). Needs the package installed (`pip install ./python`) and
//! pytest; elsewhere it prints why it skips, and under CI (`CI` set) it fails.

use std::path::Path;
use std::process::Command;
use std::sync::Arc;

use vms_config::TrainConfig;
use vms_robot::{Robot, G1_DOF};
use vms_sim::vec_env::VecEnv;

const PRESET: &str = "smoke";
const NUM_ENVS: usize = 4;
const STEPS: usize = 6;
const SEED: u64 = 11;

/// The critic rows after reset and after each of STEPS steps with a_ij = 0.1 · sin(t + i + j),
/// the curricula where `vms train`'s learner starts them.
fn rust_rows() -> Vec<f32> {
    let cfg = TrainConfig::preset(PRESET).unwrap();
    let robot = Robot::g1();
    let refs = Arc::new(vms_sim::motions::references(&cfg.motions, robot, &|_| None).unwrap());
    let mut env = VecEnv::new(robot, refs, cfg.env.clone(), NUM_ENVS, SEED);
    env.set_penalty_scale(cfg.runner.penalty_curriculum.initial);
    env.set_assist_scale(cfg.runner.assist.start());
    env.set_termination_slack(cfg.runner.termination_curriculum.start());
    let mut rows = env.critic_obs();
    for t in 0..STEPS {
        let a: Vec<f32> = (0..NUM_ENVS * G1_DOF)
            .map(|k| (0.1 * ((t + k / G1_DOF + k % G1_DOF) as f64).sin()) as f32)
            .collect();
        env.step(&a);
        rows.extend(env.critic_obs());
    }
    rows
}

#[test]
fn pytest_suite_passes_and_rows_equal_the_rust_envs() {
    let ci = std::env::var_os("CI").is_some();
    // Run from a scratch directory: from python/ `import vms` would find the sources (without
    // their compiled `_native`) instead of the installed package.
    let dir = tempfile::tempdir().unwrap();
    let probe = Command::new("python3")
        .args(["-c", "import vms, gymnasium, pytest"])
        .current_dir(dir.path())
        .output();
    match probe {
        Ok(o) if o.status.success() => {}
        other => {
            let why = match other {
                Ok(o) => String::from_utf8_lossy(&o.stderr).trim().to_string(),
                Err(e) => format!("python3: {e}"),
            };
            assert!(
                !ci,
                "the Python package is not installed (pip install ./python pytest): {why}"
            );
            eprintln!("skipped: the Python package or pytest is missing ({why}); pip install ./python pytest");
            return;
        }
    }
    let rows = dir.path().join("rows.f32");
    let bytes: Vec<u8> = rust_rows().iter().flat_map(|x| x.to_le_bytes()).collect();
    std::fs::write(&rows, bytes).unwrap();
    let tests = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests");
    let out = Command::new("python3")
        .args(["-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider"])
        .arg(&tests)
        .current_dir(dir.path())
        .env("VMS_RUST_ROWS", &rows)
        .env(
            "VMS_RUST_ROWS_SPEC",
            format!("preset={PRESET},num_envs={NUM_ENVS},steps={STEPS},seed={SEED}"),
        )
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("{text}");
    assert!(out.status.success(), "pytest failed:\n{text}");
    // `-rs` lists every skip with its reason: the rows test must not be among them.
    assert!(
        !text.contains("VMS_RUST_ROWS not set"),
        "the rows test must run here:\n{text}"
    );
}
