//! `vms sim2sim`: a checkpoint trained here runs in the project's engine and, exported, in MuJoCo
//! (`bench/sim2sim_mujoco.py`, which rebuilds the observation from the export's `vms.obs_spec`
//! alone). From the same start state the first observation and action agree to float precision
//! (a drift of the layout, a frame or a sign would show here), for a teacher and a student; the
//! teacher's rollouts agree within a band (the engines differ in contact details, so later steps
//! are compared by their outcome). Where mujoco or onnxruntime is not installed the test is
//! skipped with a printed reason, except under CI (`CI` set), where that is a failure.

use serde_json::Value;

use crate::cli::{train_tiny, vms};

#[test]
fn sim2sim_agrees_with_the_project_engine_on_the_first_step_and_within_a_band_after() {
    let dir = tempfile::tempdir().unwrap();
    let ckpt = train_tiny(dir.path()).join("model_1");
    let out = dir.path().join("s2s");
    let o = vms(&[
        "sim2sim",
        ckpt.to_str().unwrap(),
        "--motions",
        "builtin:stand",
        "builtin:squat",
        "builtin:walk_forward",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    if !o.status.success() && err.contains("sim2sim-requirements.txt") {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must run the MuJoCo comparison: {err}"
        );
        println!("SKIP: MuJoCo sim2sim ({})", err.trim());
        return;
    }
    assert!(o.status.success(), "{err}");
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["engines"][1].as_str().unwrap().starts_with("mujoco"));
    let clips = v["clips"].as_array().unwrap();
    assert_eq!(clips.len(), 3);
    for c in clips {
        let name = c["name"].as_str().unwrap();
        let obs0 = c["obs_max_diff"][0].as_f64().unwrap();
        let act0 = c["action_max_diff"][0].as_f64().unwrap();
        assert!(obs0 < 1e-4, "{name}: first observation differs by {obs0}");
        assert!(act0 < 1e-4, "{name}: first action differs by {act0}");
        assert_eq!(c["action_max_diff"].as_array().unwrap().len(), 4, "{name}");
        // The same policy falls (or not) at about the same frame in both engines.
        let (fv, fm) = (
            c["vms"]["scored_frames"].as_i64().unwrap(),
            c["mujoco"]["scored_frames"].as_i64().unwrap(),
        );
        assert!(fv > 0 && fm > 0, "{name}: {fv} / {fm} frames");
        assert!(
            (fm - fv).abs() <= 5 + fv / 10,
            "{name}: {fv} frames in vms, {fm} in MuJoCo"
        );
        let (ev, em) = (
            c["vms"]["e_mpkpe_mm"].as_f64().unwrap(),
            c["mujoco"]["e_mpkpe_mm"].as_f64().unwrap(),
        );
        assert!(
            (em - ev).abs() <= 5.0 + 0.1 * ev,
            "{name}: E_mpkpe {ev:.1} mm in vms, {em:.1} in MuJoCo"
        );
    }
    // The MuJoCo report has `vms eval --json`'s keys.
    for key in [
        "success_rate",
        "e_mpkpe_mm",
        "e_mpjpe_rad",
        "scored_frames",
        "terminations",
    ] {
        assert!(v["mujoco"].get(key).is_some(), "{key}");
        assert!(v["vms"].get(key).is_some(), "{key}");
    }
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(table.contains("| squat |"), "{table}");
    assert!(out.join("sim2sim.json").is_file());
    // `vms eval --out DIR --sim2sim` records the same comparison beside its report.
    let ev = dir.path().join("eval");
    let o = vms(&[
        "eval",
        ckpt.to_str().unwrap(),
        "--motions",
        "builtin:stand",
        "--out",
        ev.to_str().unwrap(),
        "--sim2sim",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(ev.join("sim2sim/sim2sim.json")).unwrap())
            .unwrap();
    assert_eq!(s["clips"][0]["name"], "stand");
    assert!(s["clips"][0]["action_max_diff"][0].as_f64().unwrap() < 1e-4);
    assert!(ev.join("eval.json").is_file() && ev.join("sim2sim/table.md").is_file());
    // A student (the history block, what a robot runs) rebuilds as well.
    let st = dir.path().join("student");
    let o = vms(&[
        "distill",
        "--teacher",
        ckpt.to_str().unwrap(),
        "--iterations",
        "1",
        "--num-envs",
        "4",
        "--threads",
        "1",
        "--out",
        st.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = vms(&[
        "sim2sim",
        st.join("model_1").to_str().unwrap(),
        "--motions",
        "builtin:squat",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["mujoco"]["policy_kind"], "student");
    let c = &v["clips"][0];
    for key in ["obs_max_diff", "action_max_diff"] {
        let d = c[key][0].as_f64().unwrap();
        assert!(d < 1e-4, "student, squat: first {key} {d}");
    }
    // A checkpoint that is not there is named.
    let o = vms(&["sim2sim", dir.path().join("nope").to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("nope"));
}
