//! The `vms` command-line contracts that other tools and tests rely on.

use std::io::Write;
use std::path::Path;
use std::process::{Command, Output, Stdio};

use serde_json::Value;

pub(crate) fn vms(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vms"))
        .args(args)
        .output()
        .expect("run vms")
}

fn vms_stdin(args: &[&str], input: &str) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_vms"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    child.wait_with_output().unwrap()
}

fn stdout_json(o: &Output) -> Value {
    assert!(
        o.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("JSON on stdout")
}

#[test]
fn robot_show_json() {
    let v = stdout_json(&vms(&["robot", "show", "--json"]));
    assert!((v["total_mass"].as_f64().unwrap() - 33.34).abs() < 0.005);
    let joints = v["joints"].as_array().unwrap();
    assert_eq!(joints.len(), 23);
    assert_eq!(joints[3]["name"], "left_knee_joint");
    assert_eq!(joints[3]["kp"], 150.0);
    assert_eq!(v["keybodies"].as_array().unwrap().len(), 9);
    assert!(vms(&["robot", "show"]).status.success());
}

#[test]
fn robot_fk_json_lines() {
    let q = vec![0.0; 23];
    let line = serde_json::json!({"root_pos": [0.1, 0.2, 1.0], "root_quat_xyzw": [0.0, 0.0, 0.0, 1.0], "q": q}).to_string();
    let o = vms_stdin(&["robot", "fk"], &format!("{line}\n{line}\n"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let lines: Vec<Value> = String::from_utf8(o.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2);
    let b = &lines[0]["bodies"];
    assert_eq!(b["pelvis"]["pos"], serde_json::json!([0.1, 0.2, 1.0]));
    for name in [
        "left_ankle_roll_link",
        "torso_link",
        "head_keybody",
        "head",
        "left_hand",
        "right_ankle",
    ] {
        assert!(
            b[name]["pos"].is_array() && b[name]["quat_xyzw"].as_array().unwrap().len() == 4,
            "{name}"
        );
    }
    // zero pose: the head keybody is 0.42 m above the torso frame
    let dz = b["head"]["pos"][2].as_f64().unwrap() - b["torso_link"]["pos"][2].as_f64().unwrap();
    assert!((dz - 0.42).abs() < 1e-9);
    let bad = vms_stdin(
        &["robot", "fk"],
        "{\"root_pos\":[0,0,1],\"root_quat_xyzw\":[0,0,0,1],\"q\":[0,0]}\n",
    );
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("field q"));
}

#[test]
fn motion_inspect_json_contract() {
    let Some(p) =
        vms_testutil::reference("motions/zixuan417_humanoid-general-motion-tracking/squat.pkl")
    else {
        return;
    };
    let v = stdout_json(&vms(&["motion", "inspect", p.to_str().unwrap(), "--json"]));
    assert_eq!(v["format"], "pkl_gmt");
    assert_eq!(v["source_frames"], 304);
    assert_eq!(v["source_dof"], 23);
    assert_eq!(v["fps"], 50.0);
    assert_eq!(v["frames"], 253);
    assert!((v["duration_s"].as_f64().unwrap() - 5.04).abs() < 1e-9);
    assert_eq!(v["root_pos"].as_array().unwrap().len(), 253);
    assert_eq!(v["root_quat_xyzw"][0].as_array().unwrap().len(), 4);
    assert_eq!(v["q"][0].as_array().unwrap().len(), 23);
    assert!(v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .any(|w| w["kind"] == "quat_renormalized"));
    let lowest = |v: &serde_json::Value| {
        v["lowest_z"]
            .as_array()
            .unwrap()
            .iter()
            .map(|z| z.as_f64().unwrap())
            .fold(f64::INFINITY, f64::min)
    };
    assert_eq!(v["lowest_z"].as_array().unwrap().len(), 253);
    assert!(lowest(&v) < -0.02, "this clip's feet go under the floor");
    let g = stdout_json(&vms(&[
        "motion",
        "inspect",
        p.to_str().unwrap(),
        "--json",
        "--ground",
    ]));
    // Grounded by the feet's stance level (`vms_motion::floor`), not by the deepest frame: the
    // grounded clip's own floor is at z = 0 (grounding it again would not move it), its median
    // lowest point on the floor, and the dips that remain are shallower than before.
    let floor = |v: &serde_json::Value, k: &str| v["floor"][k].as_f64().unwrap();
    assert!(floor(&v, "offset_m") > 0.0, "{}", v["floor"]);
    assert!(
        floor(&g, "offset_m").abs() < 2e-3,
        "grounded: {}",
        g["floor"]
    );
    assert!(
        floor(&g, "lowest_p50_m").abs() < 5e-3,
        "grounded: {}",
        g["floor"]
    );
    assert!(lowest(&g) > lowest(&v), "grounded: {}", lowest(&g));
    assert_eq!(floor(&g, "frame0_drop_m"), 0.0);
    // The floor's per-frame series: f(t) of the clip as it came (the offset the grounding
    // removes, up to its drift) and which frames are flight frames (those the report counts
    // out of the stance fraction).
    let f: Vec<f64> = v["floor_z"]
        .as_array()
        .unwrap()
        .iter()
        .map(|z| z.as_f64().unwrap())
        .collect();
    assert_eq!(f.len(), 253);
    let drift = floor(&v, "drift_m");
    assert!(
        f.iter()
            .all(|z| (z + floor(&v, "offset_m")).abs() <= drift + 1e-9),
        "{:?}",
        &f[..5]
    );
    let flight = v["flight"].as_array().unwrap();
    assert_eq!(flight.len(), 253);
    let in_flight = flight.iter().filter(|x| **x == true).count() as f64;
    assert!(
        (in_flight - (1.0 - floor(&v, "stance_fraction")) * 253.0).abs() < 1e-6,
        "{in_flight} flight frames, {}",
        v["floor"]
    );
    let kinds: Vec<&str> = g["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["kind"].as_str().unwrap())
        .collect();
    assert!(kinds.contains(&"grounded"), "{kinds:?}");
    let Some(k) =
        vms_testutil::reference("motions/NVlabs_ProtoMotions/g1_kimodo_generated/output_high5.csv")
    else {
        return;
    };
    let v = stdout_json(&vms(&[
        "motion",
        "inspect",
        k.to_str().unwrap(),
        "--quat-order",
        "wxyz",
        "--json",
    ]));
    assert!(v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .all(|w| w["kind"] != "quat_order"));
}

#[test]
fn motion_inspect_bad_input_fails_with_stderr() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.csv");
    std::fs::write(&p, "1,2,3\n").unwrap();
    let o = vms(&["motion", "inspect", p.to_str().unwrap(), "--json"]);
    assert!(!o.status.success());
    assert!(o.stdout.is_empty());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bad.csv") && err.contains("row 1"), "{err}");
    assert!(!vms(&["motion", "inspect", "/nonexistent/x.pkl"])
        .status
        .success());
    assert!(!vms(&[
        "motion",
        "inspect",
        p.to_str().unwrap(),
        "--quat-order",
        "zyxw"
    ])
    .status
    .success());
}

#[test]
fn builtin_import_and_list() {
    let dir = tempfile::tempdir().unwrap();
    let ds = dir.path().join("builtin");
    let o = vms(&["motion", "builtin", "--out", ds.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let clips = stdout_json(&vms(&["motion", "list", ds.to_str().unwrap(), "--json"]));
    assert_eq!(clips.as_array().unwrap().len(), 10);
    let list = vms(&["motion", "list", ds.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&list.stdout).contains("walk_forward"));
    // `inspect` reads a built-in clip by name and a dataset's own clip file: the same series.
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(ds.join("manifest.json")).unwrap()).unwrap();
    let entry = manifest["clips"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "squat")
        .unwrap();
    let stored = ds.join(entry["file"].as_str().unwrap());
    let a = stdout_json(&vms(&["motion", "inspect", "builtin:squat", "--json"]));
    let b = stdout_json(&vms(&[
        "motion",
        "inspect",
        stored.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(a["frames"], 401);
    assert_eq!(a["format"], b["format"]);
    for key in ["frames", "fps", "name"] {
        assert_eq!(a[key], b[key], "{key}");
    }
    let close = |x: &Value, y: &Value| {
        let (x, y) = (x.as_array().unwrap(), y.as_array().unwrap());
        x.len() == y.len()
            && x.iter().zip(y).all(|(u, v)| {
                let (u, v) = (u.as_array().unwrap(), v.as_array().unwrap());
                u.iter()
                    .zip(v)
                    .all(|(p, q)| (p.as_f64().unwrap() - q.as_f64().unwrap()).abs() < 1e-6)
            })
    };
    for key in ["root_pos", "root_quat_xyzw", "q"] {
        assert!(
            close(&a[key], &b[key]),
            "{key}: builtin and stored clip differ"
        );
    }
    let o = vms(&["motion", "inspect", "builtin:nope"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("nope") && err.contains("squat"),
        "{err}"
    );
    let loose = dir.path().join("loose.safetensors");
    std::fs::copy(&stored, &loose).unwrap();
    let o = vms(&["motion", "inspect", loose.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("loose.safetensors"),
        "{err}"
    );
    // import real clips; a bad file fails the whole import
    let Some(src) = vms_testutil::reference("motions/TeleHuman_PBHC") else {
        return;
    };
    let out = dir.path().join("pbhc");
    let o = vms(&[
        "motion",
        "import",
        src.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // 4 pickles and the 4 CSVs derived from them: one clip per motion, the twins listed
    let clips = stdout_json(&vms(&["motion", "list", out.to_str().unwrap(), "--json"]));
    assert_eq!(clips.as_array().unwrap().len(), 4);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.matches("near-duplicate, skipped").count(), 4, "{err}");
    assert!(String::from_utf8_lossy(&o.stdout).contains("4 near-duplicates"));
    let kept = dir.path().join("pbhc-all");
    let o = vms(&[
        "motion",
        "import",
        src.to_str().unwrap(),
        "--out",
        kept.to_str().unwrap(),
        "--keep-near-duplicates",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let clips = stdout_json(&vms(&["motion", "list", kept.to_str().unwrap(), "--json"]));
    assert_eq!(clips.as_array().unwrap().len(), 8);
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "oops\n").unwrap();
    let out2 = dir.path().join("mixed");
    let o = vms(&[
        "motion",
        "import",
        src.to_str().unwrap(),
        bad.to_str().unwrap(),
        "--out",
        out2.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("bad.csv"));
    assert!(!out2.exists());
    let o = vms(&[
        "motion",
        "import",
        src.to_str().unwrap(),
        bad.to_str().unwrap(),
        "--out",
        out2.to_str().unwrap(),
        "--skip-invalid",
    ]);
    assert!(o.status.success());
}

#[test]
fn bench_motion_prints_figures() {
    let v = stdout_json(&vms(&["bench", "motion", "--seconds", "0.2", "--json"]));
    assert!(v["import_frames_per_s"].as_f64().unwrap() > 0.0);
    assert!(v["fk_evals_per_s"].as_f64().unwrap() > 0.0);
}

#[test]
fn bench_peak_measures_the_vector_unit_it_detects() {
    let v = stdout_json(&vms(&[
        "bench",
        "peak",
        "--threads",
        "2",
        "--rounds",
        "1",
        "--json",
    ]));
    let lanes = v["f32_lanes"].as_u64().unwrap();
    match v["vector"].as_str().unwrap() {
        "avx512f" => assert_eq!(lanes, 16),
        "avx2+fma" => assert_eq!(lanes, 8),
        other => assert_eq!((other, lanes), ("sse", 1)),
    }
    assert_eq!(v["threads"], 2);
    let one = v["gflops_one_thread"].as_f64().unwrap();
    let all = v["gflops_all_threads"].as_f64().unwrap();
    assert!(one > 0.0 && all > 0.0, "{v}");
    // FLOPs counted right: one thread's rate is that of a core at a real clock (2 FMA units).
    let ghz = v["effective_ghz_one_thread"].as_f64().unwrap();
    if lanes > 1 {
        assert!(ghz > 0.05 && ghz < 6.5, "{ghz} GHz: {v}");
    }
    // The bf16 ceiling where the CPU has the instruction (32 multiply-adds per `vdpbf16ps`, at
    // most two per cycle at that clock; 3 leaves room for a slowed f32 round), null where it
    // has not.
    let has_bf16 =
        std::fs::read_to_string("/proc/cpuinfo").is_ok_and(|c| c.contains("avx512_bf16"));
    match v["bf16_gflops_one_thread"].as_f64() {
        Some(b) => {
            assert!(has_bf16, "{v}");
            assert!(b > 0.0 && b / 64.0 / ghz <= 3.0, "{b} GFLOP/s: {v}");
            assert!(v["bf16_gflops_all_threads"].as_f64().unwrap() > 0.0);
        }
        None => {
            assert!(v["bf16_gflops_one_thread"].is_null(), "{v}");
            eprintln!("no avx512_bf16 on this CPU: the bf16 ceiling is null, as it should be");
        }
    }
    let o = vms(&["bench", "peak", "--threads", "0"]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--threads and --rounds must be at least 1")
    );
}

#[test]
fn bench_learner_json_contract_for_both_backends() {
    for backend in ["fused", "autodiff"] {
        let v = stdout_json(&vms(&[
            "bench",
            "learner",
            "--arch",
            "moe",
            "--envs",
            "32",
            "--steps",
            "4",
            "--epochs",
            "1",
            "--minibatch",
            "64",
            "--backend",
            backend,
            "--json",
        ]));
        assert_eq!(v["backend"], backend);
        assert_eq!(v["batch_transitions"], 128);
        assert_eq!(v["gradient_steps"], 2);
        assert!(v["transitions_per_s"].as_f64().unwrap() > 0.0);
    }
    let o = vms(&["bench", "learner", "--backend", "tape"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown PPO backend `tape`"));
}

#[test]
fn bench_train_splits_each_sample_into_its_phases() {
    let v = stdout_json(&vms(&[
        "bench",
        "train",
        "--preset",
        "smoke",
        "--iterations",
        "2",
        "--warmup",
        "1",
        "--threads",
        "1",
        "--max-lag",
        "1",
        "--json",
    ]));
    assert_eq!(v["threads"], 1);
    // Collection overlapping the update (the collection's parts are those of what it collected).
    assert_eq!(v["max_lag"], 1);
    assert!(v["samples_per_s_median"].as_f64().unwrap() > 0.0);
    let p = &v["per_sample_us"];
    let f = |k: &str| p[k].as_f64().unwrap();
    // The collection's parts add up to it, the learning's parts to at most it.
    let parts = f("physics_and_reward") + f("observations") + f("inference") + f("gather");
    assert!(
        (parts - f("collection")).abs() < 1e-6 * f("collection").max(1.0),
        "{p}"
    );
    assert!(
        f("storage") + f("ppo") <= f("learning") * (1.0 + 1e-9),
        "{p}"
    );
    assert!(
        f("physics_and_reward") > 0.0 && f("inference") > 0.0 && f("ppo") > 0.0,
        "{p}"
    );
    // The smoke actor: 4 experts [800 → 128 → 64], router [64] over 4, head [64] → 23 actions.
    let w = v["weights"]["actor"].as_u64().unwrap();
    assert!((490_000..510_000).contains(&w), "{w}");
    // Their first layers read the 800-value teacher row: 4 × 800 × 128 + 800 × 64.
    assert_eq!(v["weights"]["actor_first_layers"], 460_800);
    assert!(v["gflops"]["update"].as_f64().unwrap() > 0.0);
}

#[test]
fn sim_hold_json_contract() {
    let v = stdout_json(&vms(&[
        "sim",
        "hold",
        "--seconds",
        "3",
        "--stand-gains",
        "--json",
    ]));
    for k in [
        "min_pelvis_height",
        "max_tilt_deg",
        "fell",
        "seconds_upright",
    ] {
        assert!(!v[k].is_null(), "{k}");
    }
    assert_eq!(v["fell"], false);
    let v = stdout_json(&vms(&[
        "sim",
        "hold",
        "--seconds",
        "3",
        "--kp-scale",
        "0",
        "--json",
    ]));
    assert_eq!(v["fell"], true);
    assert!(v["seconds_upright"].as_f64().unwrap() < 3.0);
    assert_eq!(v["engine"], "articulated");
    assert!(!vms(&["sim", "hold", "--seconds", "-1"]).status.success());
    // The rapier engine stands too; an unknown engine is refused by name.
    let v = stdout_json(&vms(&[
        "sim",
        "hold",
        "--seconds",
        "1",
        "--stand-gains",
        "--engine",
        "rapier",
        "--json",
    ]));
    assert_eq!(
        (v["engine"].as_str(), v["fell"].as_bool()),
        (Some("rapier"), Some(false))
    );
    let o = vms(&["sim", "hold", "--engine", "mujoco"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown physics engine \"mujoco\""));
}

#[test]
fn bench_sim_json_contract() {
    let v = stdout_json(&vms(&[
        "bench",
        "sim",
        "--envs",
        "2",
        "--threads",
        "2",
        "--seconds",
        "0.3",
        "--json",
    ]));
    assert!(v["physics_steps_per_s"].as_f64().unwrap() > 0.0);
    assert!(v["env_steps_per_s"].as_f64().unwrap() > 0.0);
    assert_eq!(v["threads"], 2);
    assert_eq!(v["engine"], "articulated");
    let v = stdout_json(&vms(&[
        "bench",
        "sim",
        "--standing",
        "--engine",
        "rapier",
        "--seconds",
        "0.3",
        "--json",
    ]));
    assert_eq!(v["engine"], "rapier");
    assert!(v["us_per_physics_step"].as_f64().unwrap() > 0.0);
}

#[test]
fn sim_replay_scores_a_kinematic_playback() {
    let v = stdout_json(&vms(&["sim", "replay", "builtin:turn_in_place", "--json"]));
    assert_eq!(v["frames"], 521);
    for k in [
        "root_pos",
        "root_vel",
        "root_rot",
        "keybody_pos",
        "keybody_vel",
        "keybody_rot",
    ] {
        assert!(v["mean_terms"][k].as_f64().unwrap() > 0.99, "{k}");
    }
    assert!(v["max_errors"]["mpkpe_mm"].as_f64().unwrap() < 1.0);
    assert!(!vms(&["sim", "replay", "builtin:nope"]).status.success());
    let Some(p) = vms_testutil::reference("motions/TeleHuman_PBHC/Side_kick.pkl") else {
        return;
    };
    let v = stdout_json(&vms(&[
        "sim",
        "replay",
        p.to_str().unwrap(),
        "--mode",
        "stepwise",
        "--json",
    ]));
    assert!(v["max_errors"]["vel"].as_f64().unwrap() < 1e-3);
}

/// A training config that runs in seconds.
/// A one-iteration `vms train` of the TINY config into `DIR/run` (its `model_1`).
pub(crate) fn train_tiny(dir: &std::path::Path) -> std::path::PathBuf {
    let cfg = dir.join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let run = dir.join("run");
    let o = vms(&[
        "train",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--iterations",
        "1",
        "--threads",
        "1",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    run
}

/// `vms export CKPT --onnx FILE`, then the file's `metadata_props`.
fn export_props(
    ckpt: &std::path::Path,
    onnx: &std::path::Path,
) -> std::collections::HashMap<String, String> {
    let o = vms(&[
        "export",
        ckpt.to_str().unwrap(),
        "--onnx",
        onnx.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    vms_policy::onnx::read_metadata(&std::fs::read(onnx).unwrap())
        .unwrap()
        .into_iter()
        .collect()
}

const TINY: &str = r#"
num_envs = 4
motions = ["builtin:stand"]
[runner]
steps_per_env = 8
iterations = 2
save_every = 1
[actor]
kind = "omoe"
experts = 2
expert_hidden = [16]
feature_dim = 8
router_hidden = [8]
head_hidden = [8]
[ppo]
critic_hidden = [16]
epochs = 2
minibatches = 2
"#;

#[test]
fn train_writes_metrics_and_checkpoints_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let out = dir.path().join("run");
    let o = vms(&[
        "train",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "1",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert!(
        lines[0].starts_with("iteration,mean_reward,mean_episode_length,samples_per_s"),
        "{}",
        lines[0]
    );
    assert_eq!(lines.len(), 3);
    assert!(out.join("model_2.safetensors").exists() && out.join("model_2.json").exists());
    let meta: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("model_2.json")).unwrap()).unwrap();
    assert_eq!(meta["training_step"], 2);
    assert_eq!(meta["policy_version"], 2);
    // resume to iteration 3: one more row, the CSV keeps its header; the resumed config starts
    // its penalty curriculum elsewhere, but the checkpoint's trainer state wins
    let resumed_cfg = dir.path().join("tiny_resumed.toml");
    let text = std::fs::read_to_string(&cfg).unwrap();
    std::fs::write(
        &resumed_cfg,
        format!("{text}[runner.penalty_curriculum]\ninitial = 0.9\n"),
    )
    .unwrap();
    let o = vms(&[
        "train",
        "--config",
        resumed_cfg.to_str().unwrap(),
        "--iterations",
        "3",
        "--out",
        out.to_str().unwrap(),
        // the run's folder: its latest checkpoint, model_2
        "--resume",
        out.to_str().unwrap(),
        "--threads",
        "1",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4);
    assert!(csv.lines().last().unwrap().starts_with("3,"));
    // the resumed run used the penalty scale saved with model_2 (the trainer state travels)
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "penalty_scale").unwrap();
    let row3: f64 = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .nth(col)
        .unwrap()
        .parse()
        .unwrap();
    let saved = meta["penalty_scale"].as_f64().unwrap();
    assert!(
        (row3 - saved).abs() < 1e-5 && saved < 0.5,
        "{row3} vs {saved}"
    );
    assert!(meta["learning_rate"].as_f64().unwrap() > 0.0);
    // the tracking errors of the training rollouts, every iteration: an untrained policy is off
    // its reference by centimetres (not 0, not a fall's metres)
    for (name, lo, hi) in [
        ("error_mpkpe_mm", 1.0, 500.0),
        ("error_mpjpe_rad", 1e-3, 1.0),
        ("error_pos_mm", 1.0, 1000.0),
        ("error_vel_mps", 1e-3, 3.0),
    ] {
        let col = header.iter().position(|h| *h == name).expect(name);
        for row in csv.lines().skip(1) {
            let v: f64 = row.split(',').nth(col).unwrap().parse().unwrap();
            assert!(v > lo && v < hi, "{name} = {v}");
        }
    }
    // TensorBoard: one event file per run, the scalars of every iteration, CRCs valid
    let mut events: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("events.out.tfevents.")
        })
        .collect();
    events.sort();
    assert_eq!(events.len(), 2, "{events:?}");
    let mut steps: Vec<i64> = events
        .iter()
        .flat_map(|p| vms_learner::tensorboard::read_scalars(p).unwrap())
        .filter(|(tag, _, _)| tag == "Train/mean_reward")
        .map(|(_, step, _)| step)
        .collect();
    steps.sort();
    assert_eq!(steps, vec![1, 2, 3]);
    let mpkpe = events
        .iter()
        .flat_map(|p| vms_learner::tensorboard::read_scalars(p).unwrap())
        .filter(|(tag, _, _)| tag == "Metrics/error_mpkpe_mm")
        .count();
    assert_eq!(mpkpe, 3);
    // the curve, where a TrueType font exists to label it
    if std::path::Path::new("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf").exists() {
        let png = std::fs::read(out.join("curve.png")).unwrap();
        assert_eq!(&png[..4], b"\x89PNG");
    } else {
        eprintln!("SKIP: curve.png check, no DejaVuSans.ttf on this machine");
    }
    // a config with an unknown field is refused, naming the file; a wrongly typed value names
    // the file, the dotted field and the line
    let refused = |text: &str| {
        std::fs::write(&cfg, text).unwrap();
        let o = vms(&[
            "train",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(!o.status.success());
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    assert!(refused("num_envz = 3\n").contains("tiny.toml"));
    let err = refused("num_envs = 4\n[runner]\niterations = -5\n");
    assert!(
        err.contains("tiny.toml") && err.contains("runner.iterations: line 3, column 14"),
        "{err}"
    );
    // `vms plot` names a missing column and the columns it has
    let o = vms(&[
        "plot",
        "--csv",
        out.join("metrics.csv").to_str().unwrap(),
        "--out",
        dir.path().join("x.png").to_str().unwrap(),
        "--columns",
        "no_such_column",
    ]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("no_such_column") && e.contains("mean_episode_length"),
        "{e}"
    );
    // another x axis: a campaign's history against its cumulative samples
    let history = dir.path().join("history.csv");
    std::fs::write(
        &history,
        "continuation,samples,success_rate,e_mpkpe_mm\n1,7185408,0.0,64.5\n2,9793536,0.1,61.0\n",
    )
    .unwrap();
    let png = dir.path().join("history.png");
    let plot = |x: &str| {
        vms(&[
            "plot",
            "--csv",
            history.to_str().unwrap(),
            "--out",
            png.to_str().unwrap(),
            "--x",
            x,
            "--columns",
            "success_rate,e_mpkpe_mm",
        ])
    };
    let o = plot("iteration");
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no column `iteration`"));
    if std::path::Path::new("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf").exists() {
        let o = plot("samples");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(&std::fs::read(&png).unwrap()[..4], b"\x89PNG");
    }
}

/// A campaign model as `models/` holds it (models/bank.sh): the config and one whole
/// checkpoint with its Adam moments, in a folder of its own.
fn bank_tiny(dir: &std::path::Path) -> std::path::PathBuf {
    let run = train_tiny(dir);
    let m = dir.join("models").join("tiny");
    std::fs::create_dir_all(&m).unwrap();
    std::fs::copy(run.join("config.toml"), m.join("config.toml")).unwrap();
    for ext in ["safetensors", "optim.safetensors", "json"] {
        std::fs::copy(
            run.join(format!("model_1.{ext}")),
            m.join(format!("model_1.{ext}")),
        )
        .unwrap();
    }
    m
}

#[test]
fn a_banked_model_continues_the_same_on_every_clone_and_evaluates() {
    let dir = tempfile::tempdir().unwrap();
    let m = bank_tiny(dir.path());
    // Two continuations from the same banked state (as two fresh clones run them).
    let cont = |name: &str| {
        let out = dir.path().join(name);
        let o = vms(&[
            "train",
            "--config",
            m.join("config.toml").to_str().unwrap(),
            "--resume",
            m.to_str().unwrap(),
            "--iterations",
            "3",
            "--out",
            out.to_str().unwrap(),
            "--threads",
            "1",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    };
    let (a, b) = (cont("a"), cont("b"));
    for f in ["model_3.safetensors", "model_3.optim.safetensors"] {
        assert!(
            std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(),
            "{f} differs between two continuations of the same state"
        );
    }
    let meta = |d: &std::path::Path| -> Value {
        serde_json::from_str(&std::fs::read_to_string(d.join("model_3.json")).unwrap()).unwrap()
    };
    assert_eq!(meta(&a)["training_step"], 3);
    assert_eq!(meta(&a)["trainer"], meta(&b)["trainer"]);
    // The learning columns of metrics.csv agree too (the timing columns may not).
    let rows = |d: &std::path::Path| -> Vec<Vec<String>> {
        let text = std::fs::read_to_string(d.join("metrics.csv")).unwrap();
        let header: Vec<String> = text
            .lines()
            .next()
            .unwrap()
            .split(',')
            .map(String::from)
            .collect();
        let keep: Vec<usize> = [
            "iteration",
            "mean_reward",
            "value_loss",
            "surrogate_loss",
            "learning_rate",
        ]
        .iter()
        .filter_map(|c| header.iter().position(|h| h == c))
        .collect();
        assert!(keep.len() >= 3, "{header:?}");
        text.lines()
            .skip(1)
            .map(|l| {
                let cells: Vec<&str> = l.split(',').collect();
                keep.iter().map(|&i| cells[i].to_string()).collect()
            })
            .collect()
    };
    assert_eq!(rows(&a), rows(&b));
    assert_eq!(rows(&a).len(), 2);
    // The folder is a checkpoint to `vms eval` and `vms export` as any other.
    let o = vms(&[
        "eval",
        m.to_str().unwrap(),
        "--rollouts",
        "1",
        "--out",
        dir.path().join("eval").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(dir.path().join("eval").join("eval.json").is_file());
    let props = export_props(&m, &dir.path().join("tiny.onnx"));
    assert_eq!(props["vms.policy_version"], "1");
    // `--urdf` writes the robot model the spec's kinematics refer to.
    let urdf = dir.path().join("g1.urdf");
    let o = vms(&[
        "export",
        m.to_str().unwrap(),
        "--onnx",
        dir.path().join("tiny2.onnx").to_str().unwrap(),
        "--urdf",
        urdf.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(&urdf).unwrap(),
        vms_robot::g1::G1_URDF
    );
}

#[test]
fn eval_reports_the_paper_metrics_of_a_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let run = train_tiny(dir.path());
    let ckpt = run.join("model_1");
    let out = dir.path().join("eval");
    let args = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = [
            "eval",
            ckpt.to_str().unwrap(),
            "--motions",
            "builtin:stand",
            "builtin:squat",
            "--rollouts",
            "2",
            "--randomize",
            "on",
            "--seed",
            "3",
            "--threads",
            "1",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let a = args(&["--json", "--out", out.to_str().unwrap()]);
    let o = vms(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v = stdout_json(&o);
    for k in [
        "success_rate",
        "e_mpkpe_mm",
        "e_mpjpe_rad",
        "e_pos_mm",
        "e_vel_mps",
        "checkpoint",
    ] {
        assert!(v.get(k).is_some(), "no `{k}` in {v}");
    }
    assert_eq!(v["policy_version"], 1);
    assert_eq!(v["rollouts"], 4);
    let clips = v["clips"].as_array().unwrap();
    assert_eq!(clips.len(), 2);
    assert_eq!(clips[0]["name"], "stand");
    assert_eq!(clips[1]["name"], "squat");
    // An untrained policy falls or drifts: errors are measured, not zero.
    assert!(v["e_mpkpe_mm"].as_f64().unwrap() > 0.0);
    // The files, the same report in each.
    let saved: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("eval.json")).unwrap()).unwrap();
    assert_eq!(saved, v);
    let csv = std::fs::read_to_string(out.join("clips.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3);
    let md = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(
        md.contains("| **all 2 clips** |") && md.contains("| squat |"),
        "{md}"
    );
    if std::path::Path::new("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf").exists() {
        for png in ["errors_vs_duration.png", "success.png"] {
            assert_eq!(&std::fs::read(out.join(png)).unwrap()[..4], b"\x89PNG");
        }
    }
    // Deterministic: the same command gives the same report.
    let a = args(&["--json"]);
    let again = stdout_json(&vms(&a.iter().map(String::as_str).collect::<Vec<_>>()));
    assert_eq!(again, v);
    // Replaying the reference scores zero error and full success (frame alignment).
    let o = vms(&[
        "eval",
        "--replay",
        "--motions",
        "builtin:walk_forward",
        "--json",
    ]);
    let r = stdout_json(&o);
    assert_eq!(r["success_rate"], 1.0);
    assert!(r["e_mpkpe_mm"].as_f64().unwrap() < 1e-6 && r["e_pos_mm"].as_f64().unwrap() < 1e-6);
    let o = vms(&[
        "eval",
        "--replay",
        "--replay-shift",
        "1",
        "--motions",
        "builtin:walk_forward",
        "--json",
    ]);
    assert!(stdout_json(&o)["e_pos_mm"].as_f64().unwrap() > 2.0);
    // The PD baseline under the checkpoint's env config: a report of its own kind.
    let o = vms(&[
        "eval",
        ckpt.to_str().unwrap(),
        "--pd-baseline",
        "--motions",
        "builtin:arm_wave",
        "--json",
    ]);
    let b = stdout_json(&o);
    assert_eq!(b["policy_kind"], "pd-baseline");
    assert!(b["checkpoint"]
        .as_str()
        .unwrap()
        .starts_with("pd baseline (env of"));
    assert!(b["scored_frames"].as_u64().unwrap() >= 1);
    assert!(b["e_mpjpe_rad"].as_f64().unwrap() > 0.0);
    // Export: an ONNX file with the runtime's metadata.
    let props = export_props(&ckpt, &dir.path().join("policy.onnx"));
    assert_eq!(props["vms.policy_version"], "1");
    assert_eq!(props["vms.action_dim"], "23");
    // Expert analysis: per clip the mean router weights (they sum to 1).
    let ex = dir.path().join("experts");
    let o = vms(&[
        "analyze",
        "experts",
        ckpt.to_str().unwrap(),
        "--motions",
        "builtin:stand",
        "builtin:squat",
        "--out",
        ex.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rep: Value =
        serde_json::from_str(&std::fs::read_to_string(ex.join("experts.json")).unwrap()).unwrap();
    assert_eq!(rep["experts"], 2);
    for c in rep["clips"].as_array().unwrap() {
        let w: f64 = c["mean_weights"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .sum();
        assert!((w - 1.0).abs() < 1e-4, "{c}");
        assert!(c["steps"].as_u64().unwrap() >= 1);
    }
    assert!(!rep["pca_points"].as_array().unwrap().is_empty());
    // Bad input names what is wrong.
    let o = vms(&["eval", dir.path().join("nope").to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("nope.json"));
    let meta = run.join("model_1.json");
    let text = std::fs::read_to_string(&meta).unwrap();
    let mut j: Value = serde_json::from_str(&text).unwrap();
    j["layout_hash"] = Value::from("0000");
    std::fs::write(&meta, j.to_string()).unwrap();
    let o = vms(&["eval", ckpt.to_str().unwrap(), "--motions", "builtin:stand"]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("0000"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = vms(&["eval", "--replay", "--motions", "builtin:no_such"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no_such"));
}

#[test]
fn distill_writes_a_student_that_eval_and_export_read_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let run = train_tiny(dir.path());
    let dcfg = dir.path().join("distill.toml");
    std::fs::write(
        &dcfg,
        "num_envs = 4\nsteps_per_env = 6\nepochs = 2\nminibatches = 2\nsave_every = 1\n[beta]\nstart = 1.0\nend = 0.0\ndecay = 2\n",
    )
    .unwrap();
    let student = dir.path().join("student");
    let distill = |iterations: &str, resume: Option<&str>| {
        let teacher = run.join("model_1");
        let mut a: Vec<String> = [
            "distill",
            "--teacher",
            teacher.to_str().unwrap(),
            "--config",
            dcfg.to_str().unwrap(),
            "--iterations",
            iterations,
            "--out",
            student.to_str().unwrap(),
            "--threads",
            "1",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        if let Some(r) = resume {
            a.extend(["--resume".to_string(), r.to_string()]);
        }
        vms(&a.iter().map(String::as_str).collect::<Vec<_>>())
    };
    let o = distill("2", None);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(student.join("metrics.csv")).unwrap();
    assert!(csv.starts_with("iteration,transitions,beta,teacher_fraction,action_mse"));
    assert_eq!(csv.lines().count(), 3, "{csv}");
    let ckpt = student.join("model_2");
    let meta: Value =
        serde_json::from_str(&std::fs::read_to_string(ckpt.with_extension("json")).unwrap())
            .unwrap();
    assert_eq!(meta["kind"], "student");
    assert_eq!(meta["policy_version"], 2);
    // Resume continues the iterations and the metrics file.
    let resume = ckpt.to_str().unwrap().to_string();
    let o = distill("3", Some(&resume));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(student.join("metrics.csv"))
            .unwrap()
            .lines()
            .count(),
        4
    );
    let ckpt = student.join("model_3");
    // `vms eval` reads the student's kind and observation.
    let o = vms(&[
        "eval",
        ckpt.to_str().unwrap(),
        "--motions",
        "builtin:stand",
        "--json",
        "--threads",
        "1",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v = stdout_json(&o);
    assert_eq!(v["policy_kind"], "student");
    assert_eq!(v["policy_version"], 3);
    assert!(v["scored_frames"].as_u64().unwrap() > 0);
    // `vms export` writes the student's graph on the student observation.
    let props = export_props(&ckpt, &dir.path().join("student.onnx"));
    assert_eq!(props["vms.policy_kind"], "student");
    assert_eq!(props["vms.obs_dim"], "1280");
    // A student is no teacher to distil from; a bad setting is named.
    let o = vms(&[
        "distill",
        "--teacher",
        ckpt.to_str().unwrap(),
        "--out",
        dir.path().join("x").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("student checkpoint"));
    std::fs::write(&dcfg, "epochs = 0\n").unwrap();
    let o = distill("1", None);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("distill.epochs"));
}

#[test]
fn vms_runtime_runs_the_runtime_binary_or_says_how_to_build_it() {
    let out = vms(&["runtime", "--version"]);
    let beside = Path::new(env!("CARGO_BIN_EXE_vms"))
        .with_file_name("vms-runtime")
        .is_file();
    if out.status.success() {
        // Found (`cargo test --workspace` builds it beside vms): the arguments reach it.
        assert!(
            String::from_utf8_lossy(&out.stdout).starts_with("vms-runtime "),
            "{out:?}"
        );
    } else {
        assert!(
            !beside,
            "vms-runtime is beside vms but did not run: {out:?}"
        );
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("cargo build --release -p vms-runtime"),
            "{out:?}"
        );
    }
}
