//! Evaluation and curation as jobs of the service, end to end with real processes (a
//! coordinator, a learner, two actors on 127.0.0.1): TRAIN_TEACHER (tiny), then CURATE_DATASET
//! on the built-in motions plus two deliberately broken clips (a 1 m root teleport; joints far
//! past their limits), which the report excludes with their reasons, then EVALUATE of the
//! teacher on the curated set. The service's reports equal those of `vms curate` and
//! `vms eval` in one process on the same data (the same rollouts, sharded or not).

use std::path::Path;
use std::process::Command;

use serde_json::Value;
use vms_e2e::{submit, train_spec, vms_bin, Cluster, TINY};
use vms_proto::*;

fn rt() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .unwrap()
}

fn vms(args: &[&str]) -> String {
    let o = Command::new(vms_bin())
        .args(args)
        .output()
        .expect("run vms");
    assert!(
        o.status.success(),
        "vms {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).to_string()
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

async fn artifact_json(c: &mut vms_proto::net::Client, job: &str, name: &str) -> Value {
    let bytes = vms_proto::net::get_artifact(c, job, name).await.unwrap();
    serde_json::from_slice(&bytes).unwrap()
}

#[test]
fn train_curate_with_broken_clips_then_evaluate_the_curated_set() {
    let _serial = vms_e2e::one_at_a_time();
    let cl = Cluster::started(3000, &["actor-a", "actor-b"]);
    let dir = cl.path().to_path_buf();
    let ds = dir.join("source");
    vms(&["motion", "builtin", "--out", p(&ds)]);
    let broken = vms_e2e::broken::write_broken_clips(&dir);
    vms(&[
        "motion",
        "import",
        p(&broken[0]),
        p(&broken[1]),
        "--out",
        p(&ds),
    ]);
    let url = cl.url();
    vms(&[
        "push-dataset",
        p(&ds),
        "--name",
        "src",
        "--coordinator",
        &url,
    ]);
    rt().block_on(async {
        let mut c = cl.ready(None).await;
        let train = submit(&mut c, train_spec(TINY, 2, 2)).await;
        cl.wait_success(&mut c, &train.id, 120).await;
        let ckpt = format!("{}/model_2", train.id);

        // Bad requests are refused with the field named.
        let e = c
            .submit_job(SubmitJobRequest {
                spec: Some(JobSpec {
                    kind: JobKind::Evaluate as i32,
                    checkpoint: format!("{}/model_99", train.id),
                    ..JobSpec::default()
                }),
            })
            .await
            .unwrap_err();
        assert_eq!(e.code(), tonic::Code::InvalidArgument);
        assert!(e.message().contains("spec.checkpoint"), "{}", e.message());
        let curate = |output: &str| JobSpec {
            kind: JobKind::CurateDataset as i32,
            checkpoint: ckpt.clone(),
            motions: vec!["artifact:src".into()],
            output: output.into(),
            min_success: 0.0,
            work_units: 2,
            ..JobSpec::default()
        };
        let e = c
            .submit_job(SubmitJobRequest {
                spec: Some(JobSpec {
                    motions: vec!["builtin:stand".into()],
                    ..curate("x")
                }),
            })
            .await
            .unwrap_err();
        assert!(e.message().contains("artifact:NAME"), "{}", e.message());

        // CURATE_DATASET over both actors.
        let job = submit(&mut c, curate("curated")).await;
        let done = cl.wait_success(&mut c, &job.id, 180).await;
        let names: Vec<&str> = done.artifacts.iter().map(|a| a.name.as_str()).collect();
        for n in [
            "shard_0.json",
            "shard_1.json",
            "eval.json",
            "curation_report.json",
        ] {
            assert!(names.contains(&n), "{n} missing from {names:?}");
        }
        let report = artifact_json(&mut c, &job.id, "curation_report.json").await;
        assert_eq!(report["clips_in"], 12);
        assert_eq!(report["clips_kept"], 10);
        let excluded = report["excluded"].as_array().unwrap();
        let reason = |clip: &str| {
            excluded
                .iter()
                .find(|e| e["clip"] == clip)
                .map(|e| e["reason"].as_str().unwrap().to_string())
        };
        assert_eq!(reason("teleport").as_deref(), Some("root_jump"), "{report}");
        assert_eq!(
            reason("over_limits").as_deref(),
            Some("joint_limit"),
            "{report}"
        );
        // The oracle rolled out the 10 clips that passed the static filters.
        let oracle = artifact_json(&mut c, &job.id, "eval.json").await;
        assert_eq!(oracle["clips"].as_array().unwrap().len(), 10);
        // The curated dataset: the source's entries verbatim, without the broken ones.
        let src = artifact_json(&mut c, "", "src/manifest.json").await;
        let cur = artifact_json(&mut c, "", "curated/manifest.json").await;
        let kept: Vec<&Value> = src["clips"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|e| e["name"] != "teleport" && e["name"] != "over_limits")
            .collect();
        assert_eq!(
            cur["clips"].as_array().unwrap().iter().collect::<Vec<_>>(),
            kept
        );
        // An existing output is not overwritten.
        let e = c
            .submit_job(SubmitJobRequest {
                spec: Some(curate("curated")),
            })
            .await
            .unwrap_err();
        assert_eq!(e.code(), tonic::Code::AlreadyExists);

        // EVALUATE the teacher on the curated set, over both actors.
        let eval = submit(
            &mut c,
            JobSpec {
                kind: JobKind::Evaluate as i32,
                checkpoint: ckpt.clone(),
                motions: vec!["artifact:curated".into()],
                rollouts: 2,
                randomize: true,
                seed: 5,
                work_units: 2,
                ..JobSpec::default()
            },
        )
        .await;
        let done = cl.wait_success(&mut c, &eval.id, 180).await;
        assert!(done.reason.contains("10 clips"), "{}", done.reason);
        let service = artifact_json(&mut c, &eval.id, "eval.json").await;
        assert_eq!(service["rollouts"], 20);
        for k in [
            "success_rate",
            "e_mpkpe_mm",
            "e_mpjpe_rad",
            "e_pos_mm",
            "e_vel_mps",
        ] {
            assert!(service[k].is_number(), "{k}: {service}");
        }
        for a in ["actor-a", "actor-b"] {
            assert!(
                cl.log_text(a).contains("clips evaluated"),
                "{a} evaluated no shard"
            );
        }

        // The same in one process gives the same figures.
        let local_ckpt = dir.join("ckpt");
        vms(&[
            "fetch",
            &train.id,
            "--out",
            p(&local_ckpt),
            "--coordinator",
            &url,
        ]);
        let ck = local_ckpt.join("model_2");
        let local_cur = dir.join("local_curated");
        let local: Value = serde_json::from_str(&vms(&[
            "curate",
            p(&ds),
            "--oracle",
            p(&ck),
            "--out",
            p(&local_cur),
            "--min-success",
            "0",
            "--json",
        ]))
        .unwrap();
        assert_eq!(local["clips_kept"], report["clips_kept"]);
        assert_eq!(local["excluded"], report["excluded"]);
        let local: Value = serde_json::from_str(&vms(&[
            "eval",
            p(&ck),
            "--motions",
            p(&local_cur),
            "--rollouts",
            "2",
            "--randomize",
            "on",
            "--seed",
            "5",
            "--json",
        ]))
        .unwrap();
        // Frames and successes match exactly; the errors to float rounding (a batched policy
        // call over 10 or 20 rows rounds its sums in another order).
        let close = |a: &Value, b: &Value, k: &str| {
            let (x, y) = (a[k].as_f64().unwrap(), b[k].as_f64().unwrap());
            assert!((x - y).abs() <= 1e-6 * y.abs().max(1.0), "{k}: {x} vs {y}");
        };
        let (lc, sc) = (
            local["clips"].as_array().unwrap(),
            service["clips"].as_array().unwrap(),
        );
        assert_eq!(lc.len(), sc.len());
        for (l, s) in lc.iter().zip(sc).chain([(&local, &service)]) {
            assert_eq!(l["name"], s["name"]);
            assert_eq!(l["scored_frames"], s["scored_frames"]);
            assert_eq!(l["success_rate"], s["success_rate"]);
            for k in ["e_mpkpe_mm", "e_mpjpe_rad", "e_pos_mm", "e_vel_mps"] {
                close(l, s, k);
            }
        }
    });
}
