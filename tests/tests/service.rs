//! The service end to end: real processes on 127.0.0.1, each test with its own ports and
//! temporary directory, every process killed when the test ends. Tests run one at a time (a
//! lock) so that each gets the machine's two cores.

use std::time::Duration;

use prost::Message;
use vms_e2e::{progress, state, Cluster, TINY};
use vms_proto::*;
use zenoh::Wait;

fn rt() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .unwrap()
}

use vms_e2e::{submit, train_spec as spec};

#[test]
fn a_job_with_two_actors_succeeds_with_versions_checkpoints_and_both_actors_chunks() {
    let _serial = vms_e2e::one_at_a_time();
    let cl = Cluster::started(3000, &["actor-a", "actor-b"]);
    rt().block_on(async {
        let mut c = cl.ready(None).await;
        let job = submit(&mut c, spec(TINY, 6, 2)).await;
        let done = cl.wait_success(&mut c, &job.id, 120).await;
        let p = progress(&done);
        assert!(p.policy_version >= 3, "versions: {p:?}");
        assert_eq!(p.iteration, 6);
        // One chunk per unit and iteration, none counted twice.
        assert_eq!(p.chunks_consumed, 12, "{p:?}");
        assert_eq!(p.samples, 6 * 8 * 8);
        assert!(
            p.mean_reward.is_finite(),
            "the final report keeps the last figures: {p:?}"
        );
        let names: Vec<&str> = done.artifacts.iter().map(|a| a.name.as_str()).collect();
        for n in [
            "model_2.json",
            "model_2.safetensors",
            "model_6.json",
            "model_6.optim.safetensors",
            "metrics.csv",
        ] {
            assert!(names.contains(&n), "{n} missing from {names:?}");
        }
        // Both actors leased a unit of the job and ended it with the learner's last version.
        for a in ["actor-a", "actor-b"] {
            let log = cl.log_text(a);
            assert!(log.contains("unit leased"), "{a}: {log}");
            assert!(log.contains("last version"), "{a}: {log}");
        }
        // A checkpoint comes back through GetArtifact byte for byte.
        let mut s = c
            .get_artifact(GetArtifactRequest {
                job_id: job.id.clone(),
                name: "model_6.json".into(),
            })
            .await
            .unwrap()
            .into_inner();
        let mut data = Vec::new();
        while let Some(m) = s.message().await.unwrap() {
            data.extend(m.data);
        }
        let local = std::fs::read(
            cl.path()
                .join("artifacts/jobs")
                .join(&job.id)
                .join("model_6.json"),
        )
        .unwrap();
        assert_eq!(data, local);
    });
}

/// With `max_lag = 1` each actor acts one version ahead while the learner updates, by the
/// count rule: every chunk is taken (one per unit and iteration), none arrives stale or
/// beyond what the assembler holds.
#[test]
fn a_job_with_lag_one_takes_every_chunk_of_both_actors() {
    let _serial = vms_e2e::one_at_a_time();
    let cl = Cluster::started(3000, &["actor-a", "actor-b"]);
    rt().block_on(async {
        let mut c = cl.ready(None).await;
        let job = submit(
            &mut c,
            JobSpec {
                max_lag: 1,
                ..spec(TINY, 8, 2)
            },
        )
        .await;
        let done = cl.wait_success(&mut c, &job.id, 120).await;
        let p = progress(&done);
        assert_eq!(p.iteration, 8);
        assert_eq!(
            (
                p.chunks_consumed,
                p.chunks_stale,
                p.chunks_duplicate,
                p.chunks_rejected
            ),
            (16, 0, 0, 0),
            "{p:?}"
        );
    });
}

#[test]
fn a_killed_actor_loses_its_lease_and_its_unit_is_re_leased() {
    let _serial = vms_e2e::one_at_a_time();
    let mut cl = Cluster::started(1500, &["actor-a", "actor-b"]);
    rt().block_on(async {
        let mut c = cl.ready(None).await;
        let job = submit(&mut c, spec(TINY, 40, 2)).await;
        cl.wait_iteration(&mut c, &job.id, 3).await;
        cl.signal("actor-a", libc::SIGKILL);
        let before = progress(
            &cl.wait_job(&mut c, &job.id, Duration::from_secs(5), "job", |_| true)
                .await,
        )
        .iteration;
        cl.start_actor("actor-c");
        let done = cl.wait_success(&mut c, &job.id, 180).await;
        let p = progress(&done);
        assert!(
            before < 40,
            "the job must still be running when the actor dies ({before})"
        );
        assert_eq!(
            p.chunks_consumed, 80,
            "every unit counted once per iteration: {p:?}"
        );
        assert!(
            cl.log_text("coordinator").contains("lease expired"),
            "{}",
            cl.log_text("coordinator")
        );
        assert!(
            cl.log_text("actor-c").contains("unit leased"),
            "{}",
            cl.log_text("actor-c")
        );
    });
}

#[test]
fn a_restarted_coordinator_keeps_the_job_and_the_workers_reconnect() {
    let _serial = vms_e2e::one_at_a_time();
    let mut cl = Cluster::started(5000, &["actor-a", "actor-b"]);
    rt().block_on(async {
        let mut c = cl.ready(None).await;
        let job = submit(&mut c, spec(TINY, 40, 2)).await;
        let mid = cl.wait_iteration(&mut c, &job.id, 3).await;
        cl.signal("coordinator", libc::SIGKILL);
        tokio::time::sleep(Duration::from_millis(500)).await;
        cl.start_coordinator();
        let mut c = cl.ready(None).await;
        let after = c
            .get_job(GetJobRequest {
                job_id: job.id.clone(),
            })
            .await
            .unwrap()
            .into_inner();
        // Kept: still running, or already done where the learner finished its 40 iterations
        // while the coordinator was down (a fast machine) — never lost or failed.
        assert!(
            matches!(state(&after), JobState::Running | JobState::Succeeded),
            "after the restart: {:?}",
            state(&after)
        );
        assert!(
            progress(&after).iteration >= progress(&mid).iteration,
            "progress survives the restart"
        );
        let done = cl.wait_success(&mut c, &job.id, 180).await;
        assert_eq!(progress(&done).iteration, 40);
    });
}

#[test]
fn workers_register_again_with_a_coordinator_that_lost_its_database() {
    let _serial = vms_e2e::one_at_a_time();
    let mut cl = Cluster::started(3000, &["actor-a"]);
    rt().block_on(async {
        cl.ready(None).await;
        let t0 = std::time::Instant::now();
        while !(cl.log_text("learner").contains("registered")
            && cl.log_text("actor-a").contains("registered"))
        {
            assert!(t0.elapsed() < Duration::from_secs(60), "{}", cl.all_logs());
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        cl.signal("coordinator", libc::SIGKILL);
        for f in ["vms.db", "vms.db-wal", "vms.db-shm"] {
            let _ = std::fs::remove_file(cl.path().join(f));
        }
        cl.start_coordinator();
        let mut c = cl.ready(None).await;
        // A job on the new database runs: both workers found out they were forgotten and
        // registered again under their ids.
        let job = submit(&mut c, spec(TINY, 3, 1)).await;
        let done = cl.wait_success(&mut c, &job.id, 120).await;
        assert_eq!(progress(&done).iteration, 3);
        for role in ["learner", "actor-a"] {
            let log = cl.log_text(role);
            assert!(log.contains("registering again"), "{role}: {log}");
        }
    });
}

#[test]
fn every_role_stops_cleanly_on_sigterm_and_leaves_nothing_listening() {
    let _serial = vms_e2e::one_at_a_time();
    let mut cl = Cluster::started(3000, &["actor-a"]);
    rt().block_on(async {
        let mut c = cl.ready(None).await;
        // Mid-job: the learner and the actor hold leases when the signal comes.
        let job = submit(&mut c, spec(TINY, 100_000, 1)).await;
        cl.wait_iteration(&mut c, &job.id, 2).await;
    });
    let listening = |port: u16| std::net::TcpStream::connect(("127.0.0.1", port)).is_ok();
    for role in ["actor-a", "learner", "coordinator"] {
        let metrics = cl.metrics_port(role);
        assert!(listening(metrics), "{role}'s metrics are served");
        let t0 = std::time::Instant::now();
        let status = cl.signal(role, libc::SIGTERM);
        assert!(status.success(), "{role}: {status}\n{}", cl.all_logs());
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "{role} took {:?}",
            t0.elapsed()
        );
        assert!(!listening(metrics), "{role} still serves its metrics");
        assert!(cl.log_text(role).contains("stopping (signal)"), "{role}");
    }
    assert!(!listening(cl.grpc), "the coordinator still listens");
}

#[test]
fn a_restarted_learner_resumes_from_its_checkpoint_with_increasing_versions() {
    let _serial = vms_e2e::one_at_a_time();
    let mut cl = Cluster::started(1500, &["actor-a", "actor-b"]);
    rt().block_on(async {
        let mut c = cl.ready(None).await;
        let job = submit(&mut c, spec(TINY, 40, 2)).await;
        let mid = cl
            .wait_job(
                &mut c,
                &job.id,
                Duration::from_secs(120),
                "a checkpoint",
                |j| {
                    progress(j).iteration >= 5
                        && j.artifacts.iter().any(|a| a.name == "model_4.json")
                },
            )
            .await;
        cl.signal("learner", libc::SIGKILL);
        let v_before = progress(&mid).policy_version;
        cl.start_learner();
        let done = cl.wait_success(&mut c, &job.id, 180).await;
        assert!(
            progress(&done).policy_version > v_before,
            "{} after {}",
            progress(&done).policy_version,
            v_before
        );
        let log = cl.log_text("learner");
        assert!(log.contains("resumed from checkpoint model_"), "{log}");
    });
}

#[test]
fn a_cancelled_job_stops_its_actors_and_learner_within_five_seconds() {
    let _serial = vms_e2e::one_at_a_time();
    let cl = Cluster::started(2000, &["actor-a", "actor-b"]);
    rt().block_on(async {
        let mut c = cl.ready(None).await;
        let job = submit(&mut c, spec(TINY, 100_000, 2)).await;
        cl.wait_iteration(&mut c, &job.id, 2).await;
        let t0 = std::time::Instant::now();
        let j = c
            .cancel_job(CancelJobRequest {
                job_id: job.id.clone(),
                reason: "test".into(),
            })
            .await
            .unwrap()
            .into_inner();
        assert_eq!(state(&j), JobState::Cancelled);
        loop {
            let lost = |role: &str| cl.log_text(role).contains("unit interrupted: lease lost");
            let stopped = lost("learner") && lost("actor-a") && lost("actor-b");
            if stopped {
                break;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(5),
                "not stopped in 5 s\n{}",
                cl.all_logs()
            );
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        // Cancelling again is refused, and the job stays cancelled.
        let e = c
            .cancel_job(CancelJobRequest {
                job_id: job.id.clone(),
                reason: String::new(),
            })
            .await
            .unwrap_err();
        assert_eq!(e.code(), tonic::Code::FailedPrecondition);
    });
}

#[test]
fn bad_requests_get_the_right_status_and_garbage_chunks_are_counted() {
    let _serial = vms_e2e::one_at_a_time();
    let mut cl = Cluster::new(3000);
    let token = cl.path().join("token");
    std::fs::write(&token, "s3cret\n").unwrap();
    cl.token_file = Some(token);
    cl.start_coordinator();
    cl.start_learner();
    cl.start_actor("actor-a");
    rt().block_on(async {
        // Tokens: none and wrong are refused, the right one works.
        let mut none = cl.client(None);
        let mut wrong = cl.client(Some("nope"));
        let mut c = cl.client(Some("s3cret"));
        for _ in 0..300 {
            if c.list_jobs(ListJobsRequest {}).await.is_ok() {
                break;
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        assert_eq!(
            none.list_jobs(ListJobsRequest {}).await.unwrap_err().code(),
            tonic::Code::Unauthenticated
        );
        assert_eq!(
            wrong
                .list_jobs(ListJobsRequest {})
                .await
                .unwrap_err()
                .code(),
            tonic::Code::Unauthenticated
        );
        let e = c
            .get_job(GetJobRequest {
                job_id: "job-nope".into(),
            })
            .await
            .unwrap_err();
        assert_eq!(e.code(), tonic::Code::NotFound);
        let bad = |config: &str, it: i64| SubmitJobRequest {
            spec: Some(spec(config, it, 1)),
        };
        for (req, field) in [
            (bad(TINY, -3), "iterations"),
            (bad("motions = [\"/no/such/dataset\"]", 0), "motions[0]"),
            (
                bad("[ppo]\nlearnin_rate = 1.0", 0),
                "spec.ppo.learnin_rate: line 2",
            ),
            (
                bad("[runner]\niterations = -5", 0),
                "spec.runner.iterations: line 2, column 14",
            ),
            (bad("num_envs = 0", 0), "num_envs"),
            (bad("motions = [\"artifact:nope\"]", 0), "motions[0]"),
            (
                bad("[encoder]\nenabled = true\nkernel = 20", 0),
                "encoder.kernel",
            ),
        ] {
            let e = c.submit_job(req).await.unwrap_err();
            assert_eq!(e.code(), tonic::Code::InvalidArgument, "{}", e.message());
            assert!(
                e.message().contains(field),
                "`{}` should name {field}",
                e.message()
            );
        }
        // A distillation needs its teacher, and takes a distillation config, not a preset.
        for (spec, field) in [
            (
                JobSpec {
                    kind: JobKind::DistillStudent as i32,
                    ..JobSpec::default()
                },
                "spec.checkpoint",
            ),
            (
                JobSpec {
                    kind: JobKind::DistillStudent as i32,
                    checkpoint: "job_nope/model_1".into(),
                    ..JobSpec::default()
                },
                "spec.checkpoint",
            ),
            (
                JobSpec {
                    kind: 99,
                    ..JobSpec::default()
                },
                "spec.kind",
            ),
        ] {
            let e = c
                .submit_job(SubmitJobRequest { spec: Some(spec) })
                .await
                .unwrap_err();
            assert_eq!(e.code(), tonic::Code::InvalidArgument, "{}", e.message());
            assert!(e.message().contains(field), "{}", e.message());
        }
        // The server still serves, and a real job runs while garbage arrives on its rollout key.
        let job = submit(&mut c, spec(TINY, 30, 1)).await;
        cl.wait_iteration(&mut c, &job.id, 1).await;
        let mut zc = zenoh::Config::default();
        zc.insert_json5("scouting/multicast/enabled", "false")
            .unwrap();
        zc.insert_json5(
            "connect/endpoints",
            &format!("[\"{}\"]", cl.zenoh_endpoint()),
        )
        .unwrap();
        let z = zenoh::open(zc).await.unwrap();
        let key = rollout_key(&job.id, "intruder");
        let publisher = z.declare_publisher(key).wait().unwrap();
        tokio::time::sleep(Duration::from_millis(500)).await;
        publisher
            .put(vec![0xffu8, 0x00, 0x13, 0x37])
            .wait()
            .unwrap();
        let foreign = TrajectoryChunk {
            header: Some(ChunkHeader {
                job_id: job.id.clone(),
                layout_hash: "foreign".into(),
                lease_id: "x".into(),
                ..ChunkHeader::default()
            }),
            ..TrajectoryChunk::default()
        };
        publisher.put(foreign.encode_to_vec()).wait().unwrap();
        let done = cl.wait_success(&mut c, &job.id, 180).await;
        assert!(
            progress(&done).chunks_rejected >= 2,
            "{:?}",
            progress(&done)
        );
        let log = cl.log_text("learner");
        assert!(
            log.contains("no TrajectoryChunk") && log.contains("observation layout foreign"),
            "{log}"
        );
        z.close().await.unwrap();
    });
}

#[test]
fn a_dataset_pushed_as_an_artifact_reaches_the_actors() {
    let _serial = vms_e2e::one_at_a_time();
    let mut cl = Cluster::started(3000, &["actor-a"]);
    let data = cl.path().join("builtin");
    let run = |args: &[&str]| {
        let out = std::process::Command::new(vms_e2e::vms_bin())
            .args(args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).to_string()
    };
    run(&["motion", "builtin", "--out", data.to_str().unwrap()]);
    rt().block_on(async {
        let mut c = cl.ready(None).await;
        // A manifest before its clips is refused, and clips without their manifest are no
        // dataset: a half-pushed dataset never reaches a job.
        let manifest = std::fs::read(data.join("manifest.json")).unwrap();
        let e = vms_proto::net::put_artifact(&mut c, "", "half/manifest.json", &manifest)
            .await
            .unwrap_err();
        assert_eq!(e.code(), tonic::Code::FailedPrecondition, "{}", e.message());
        assert!(
            e.message()
                .contains("10 clip file(s) not uploaded yet, first `half/clips/"),
            "{}",
            e.message()
        );
        let files = vms_proto::dataset_transfer::manifest_files(&manifest, "manifest").unwrap();
        let clip = std::fs::read(data.join(&files[0])).unwrap();
        vms_proto::net::put_artifact(&mut c, "", &format!("half/{}", files[0]), &clip)
            .await
            .unwrap();
        let half = TINY.replace(
            "motions = [\"builtin:stand\"]",
            "motions = [\"artifact:half\"]",
        );
        let e = c
            .submit_job(SubmitJobRequest {
                spec: Some(spec(&half, 3, 1)),
            })
            .await
            .unwrap_err();
        assert_eq!(e.code(), tonic::Code::InvalidArgument, "{}", e.message());
        assert!(
            e.message().contains("no dataset artifact `half`"),
            "{}",
            e.message()
        );
        let url = cl.url();
        let printed = run(&[
            "push-dataset",
            data.to_str().unwrap(),
            "--name",
            "builtin",
            "--coordinator",
            &url,
        ]);
        assert!(printed.contains("artifact:builtin (10 clips)"), "{printed}");
        let config = TINY.replace(
            "motions = [\"builtin:stand\"]",
            "motions = [\"artifact:builtin\"]",
        );
        let job = submit(&mut c, spec(&config, 3, 1)).await;
        cl.wait_success(&mut c, &job.id, 120).await;
    });
    // The actor fetched the dataset into its cache (in its TMPDIR); stopped, it removes it.
    let tmp = cl.tmp();
    let caches = || -> Vec<String> {
        std::fs::read_dir(&tmp)
            .unwrap()
            .filter_map(|e| e.ok()?.file_name().into_string().ok())
            .filter(|n| n.starts_with("vms-actor-"))
            .collect()
    };
    let held = caches();
    assert_eq!(held.len(), 1, "{held:?}");
    assert!(tmp.join(&held[0]).join("builtin").is_dir(), "{held:?}");
    let status = cl.signal("actor-a", libc::SIGTERM);
    assert!(status.success(), "{status}\n{}", cl.all_logs());
    assert_eq!(caches(), Vec::<String>::new(), "{}", cl.log_text("actor-a"));
}
