//! The DAgger student as a job of the service, end to end with real processes (a
//! coordinator, a learner, two actors on 127.0.0.1): TRAIN_TEACHER (tiny, with the history
//! encoder: the chunks carry the histories, the broadcasts the encoder), then
//! DISTILL_STUDENT from its checkpoint over both actors (each rolls out its share of the envs
//! under the β-mixed student, the job's teacher labelling every state; the learner regresses
//! the student), the same with a teachers file of two clusters (the many-teacher route), then
//! EVALUATE of the student checkpoint. Bad distillation requests are
//! refused with the field named; a student given as the teacher fails the job with the reason.

use std::time::Duration;

use serde_json::Value;
use vms_e2e::{progress, state, submit, train_spec, Cluster, TINY};
use vms_proto::*;

fn rt() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .unwrap()
}

/// A distillation small enough for the test machine: 8 envs over 2 units, 4 iterations,
/// β from 1 to 0 over the first 2.
const TINY_DISTILL: &str = r#"
iterations = 4
num_envs = 8
steps_per_env = 8
epochs = 2
minibatches = 2
save_every = 2
[beta]
start = 1.0
end = 0.0
decay = 2
"#;

async fn artifact_json(c: &mut vms_proto::net::Client, job: &str, name: &str) -> Value {
    let bytes = vms_proto::net::get_artifact(c, job, name).await.unwrap();
    serde_json::from_slice(&bytes).unwrap()
}

fn distill_spec(teacher: &str, config: &str, units: i64) -> JobSpec {
    JobSpec {
        kind: JobKind::DistillStudent as i32,
        checkpoint: teacher.into(),
        config_toml: config.into(),
        work_units: units,
        ..JobSpec::default()
    }
}

#[test]
fn train_then_distill_over_two_actors_then_evaluate_the_student() {
    let _serial = vms_e2e::one_at_a_time();
    let cl = Cluster::started(3000, &["actor-a", "actor-b"]);
    rt().block_on(async {
        let mut c = cl.ready(None).await;
        let teacher_config = format!("{TINY}[encoder]\nenabled = true\n");
        let train = submit(&mut c, train_spec(&teacher_config, 2, 2)).await;
        cl.wait_success(&mut c, &train.id, 120).await;
        let teacher = format!("{}/model_2", train.id);
        // The teacher's checkpoint carries its encoder's history statistics; its metrics the
        // encoder's loss and per-field errors.
        let tmeta = artifact_json(&mut c, &train.id, "model_2.json").await;
        assert!(tmeta["history_normalizer"]["mean"].is_array(), "{tmeta}");
        let tcsv = vms_proto::net::get_artifact(&mut c, &train.id, "metrics.csv")
            .await
            .unwrap();
        let tcsv = String::from_utf8(tcsv).unwrap();
        assert!(
            tcsv.lines()
                .next()
                .unwrap()
                .contains("encoder_friction_relative_mse"),
            "{tcsv}"
        );

        let file = |second: &str, name: &str| {
            format!(
                "[[cluster]]\nname = \"stand\"\nteacher = \"{teacher}\"\nmotions = [\"builtin:stand\"]\n\
                 [[cluster]]\nname = \"{name}\"\nteacher = \"{second}\"\nmotions = [\"builtin:squat\"]\n"
            )
        };
        let teachers = file(&teacher, "squat");
        let many = |toml: &str| JobSpec {
            teachers_toml: toml.into(),
            ..distill_spec("", TINY_DISTILL, 2)
        };
        let missing = format!("{}/model_99", train.id);
        // Bad requests are refused with the field named, bad teachers files too.
        for (spec, field) in [
            (
                many(&file(&missing, "squat")),
                "spec.teachers_toml: cluster[1].teacher",
            ),
            (
                many(&file(&teacher, "stand")),
                "spec.teachers_toml: cluster[1].name",
            ),
            (
                JobSpec {
                    checkpoint: teacher.clone(),
                    ..many(&teachers)
                },
                "spec.teachers_toml",
            ),
            (distill_spec(&teacher, "epochs = 0", 2), "distill.epochs"),
            (distill_spec(&teacher, "epoch = 3", 2), "distill.epoch"),
            (
                distill_spec(&teacher, "[beta]\nstart = 2.0", 2),
                "distill.beta.start",
            ),
            (distill_spec(&teacher, TINY_DISTILL, 9), "spec.work_units"),
            (
                distill_spec(&missing, TINY_DISTILL, 2),
                "spec.checkpoint",
            ),
        ] {
            let e = c
                .submit_job(SubmitJobRequest { spec: Some(spec) })
                .await
                .unwrap_err();
            assert_eq!(e.code(), tonic::Code::InvalidArgument, "{}", e.message());
            assert!(e.message().contains(field), "{field}: {}", e.message());
        }

        let job = submit(&mut c, distill_spec(&teacher, TINY_DISTILL, 2)).await;
        let done = cl.wait_success(&mut c, &job.id, 240).await;
        let p = progress(&done);
        assert_eq!((p.iteration, p.total_iterations), (4, 4));
        assert_eq!(p.policy_version, 4, "one student version per iteration");
        assert_eq!(p.chunks_consumed, 8, "one chunk per unit and iteration");
        assert_eq!(p.samples, 4 * 8 * 8);
        assert!(p.mean_reward.is_nan(), "DAgger has no reward");
        assert!(p.action_mse.is_finite() && p.action_mse > 0.0, "{p:?}");
        let names: Vec<&str> = done.artifacts.iter().map(|a| a.name.as_str()).collect();
        for n in [
            "model_2.json",
            "model_2.safetensors",
            "model_4.json",
            "model_4.safetensors",
            "metrics.csv",
        ] {
            assert!(names.contains(&n), "{n} missing from {names:?}");
        }
        // Both actors rolled out a unit of the distillation.
        for a in ["actor-a", "actor-b"] {
            let log = cl.log_text(a);
            assert!(
                log.lines()
                    .any(|l| l.contains("unit leased") && l.contains(&job.id)),
                "{a} leased no unit of {}",
                job.id
            );
        }
        // A student checkpoint that names its teacher; the regression's figures per iteration.
        let meta = artifact_json(&mut c, &job.id, "model_4.json").await;
        assert_eq!(meta["kind"], "student");
        // The student reads the teacher's frozen encoder, statistics included.
        for k in ["mean", "var", "count"] {
            assert_eq!(
                meta["history_normalizer"][k], tmeta["history_normalizer"][k],
                "history_normalizer.{k}"
            );
        }
        assert_eq!(meta["trainer"]["teacher"], teacher.as_str());
        let csv = vms_proto::net::get_artifact(&mut c, &job.id, "metrics.csv")
            .await
            .unwrap();
        let csv = String::from_utf8(csv).unwrap();
        let rows: Vec<&str> = csv.lines().collect();
        assert!(rows[0].starts_with("iteration,transitions,beta"), "{csv}");
        assert_eq!(rows.len(), 5, "{csv}");
        let beta: Vec<f64> = rows[1..]
            .iter()
            .map(|r| r.split(',').nth(2).unwrap().parse().unwrap())
            .collect();
        assert_eq!(beta, [1.0, 0.5, 0.0, 0.0], "β follows the schedule: {csv}");

        // The many-teacher route: a teachers file of two clusters (here both of this
        // teacher's checkpoint), their clips the student's.
        let clustered = submit(&mut c, many(&teachers)).await;
        let done = cl.wait_success(&mut c, &clustered.id, 240).await;
        let p = progress(&done);
        assert_eq!((p.iteration, p.chunks_consumed), (4, 8), "{p:?}");
        let meta = artifact_json(&mut c, &clustered.id, "model_4.json").await;
        assert_eq!(meta["kind"], "student");
        assert_eq!(
            meta["config"]["motions"],
            serde_json::json!(["builtin:stand", "builtin:squat"]),
            "the student learns every cluster's clips"
        );
        assert_eq!(
            meta["trainer"]["teacher"],
            format!("stand={teacher}, squat={teacher}").as_str()
        );

        // EVALUATE reads the student's kind and drives it with the student observation.
        let eval = submit(
            &mut c,
            JobSpec {
                kind: JobKind::Evaluate as i32,
                checkpoint: format!("{}/model_4", job.id),
                work_units: 1,
                ..JobSpec::default()
            },
        )
        .await;
        cl.wait_success(&mut c, &eval.id, 180).await;
        let report = artifact_json(&mut c, &eval.id, "eval.json").await;
        assert_eq!(report["policy_kind"], "student", "{report}");
        assert!(report["e_mpkpe_mm"].is_number(), "{report}");

        // A student is no teacher: the job fails and says why.
        let wrong = submit(
            &mut c,
            distill_spec(&format!("{}/model_4", job.id), TINY_DISTILL, 1),
        )
        .await;
        let failed = cl
            .wait_job(
                &mut c,
                &wrong.id,
                Duration::from_secs(120),
                "failure",
                |j| state(j) == JobState::Failed,
            )
            .await;
        assert!(
            failed.reason.contains("distil from a teacher"),
            "{}",
            failed.reason
        );
    });
}

/// The many-teacher route as a pipeline through the coordinator (`vms submit many-teacher`):
/// a TRAIN_TEACHER job per cluster, both at once over the two actors, then a DISTILL_STUDENT
/// job labelled by their final checkpoints; the student learns both clusters' clips.
#[test]
fn the_many_teacher_pipeline_trains_a_teacher_per_cluster_then_distils_them() {
    let _serial = vms_e2e::one_at_a_time();
    let cl = Cluster::started(3000, &["actor-a", "actor-b"]);
    let dir = cl.path().to_path_buf();
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_string_lossy().into_owned()
    };
    let clusters = write(
        "clusters.toml",
        "[[cluster]]\nname = \"stand\"\nmotions = [\"builtin:stand\"]\n\
         [[cluster]]\nname = \"squat\"\nmotions = [\"builtin:squat\"]\n",
    );
    let config = write("tiny.toml", TINY);
    let distill = write("distill.toml", TINY_DISTILL);
    let teachers_out = dir.join("teachers.toml");
    rt().block_on(async {
        cl.ready(None).await;
    });
    let out = std::process::Command::new(vms_e2e::vms_bin())
        .args(["submit", "many-teacher", "--coordinator", &cl.url()])
        .args([
            "--clusters",
            &clusters,
            "--config",
            &config,
            "--iterations",
            "2",
        ])
        .args(["--distill-config", &distill, "--work-units", "1"])
        .arg("--teachers-out")
        .arg(&teachers_out)
        .env("VMS_LOG", "warn")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{stdout}\n{}\n{}",
        String::from_utf8_lossy(&out.stderr),
        cl.all_logs()
    );
    let id_after = |prefix: &str| -> String {
        stdout
            .lines()
            .find_map(|l| l.strip_prefix(prefix))
            .unwrap_or_else(|| panic!("no `{prefix}` in {stdout}"))
            .trim()
            .to_string()
    };
    let (stand, squat) = (
        id_after("cluster stand: TRAIN_TEACHER "),
        id_after("cluster squat: TRAIN_TEACHER "),
    );
    let student = id_after("student ");
    let file =
        vms_config::TeachersFile::from_toml(&std::fs::read_to_string(&teachers_out).unwrap())
            .unwrap();
    let mapped: Vec<(&str, &str)> = file
        .cluster
        .iter()
        .map(|c| (c.name.as_str(), c.teacher.as_str()))
        .collect();
    let (ts, tq) = (format!("{stand}/model_2"), format!("{squat}/model_2"));
    assert_eq!(mapped, [("stand", ts.as_str()), ("squat", tq.as_str())]);
    rt().block_on(async {
        let mut c = cl.client(None);
        // Each teacher trained on its own cluster's clips.
        for (job, clip) in [(&stand, "builtin:stand"), (&squat, "builtin:squat")] {
            let m = artifact_json(&mut c, job, "model_2.json").await;
            assert_eq!(m["config"]["motions"], serde_json::json!([clip]), "{job}");
        }
        let (job, name) = student.split_once('/').unwrap();
        let meta = artifact_json(&mut c, job, &format!("{name}.json")).await;
        assert_eq!(meta["kind"], "student");
        assert_eq!(
            meta["config"]["motions"],
            serde_json::json!(["builtin:stand", "builtin:squat"])
        );
        assert_eq!(
            meta["trainer"]["teacher"],
            format!("stand={ts}, squat={tq}").as_str()
        );
    });
    // A clusters file that names a teacher is refused before anything is submitted.
    let named = write(
        "named.toml",
        "[[cluster]]\nname = \"stand\"\nteacher = \"x/model_1\"\nmotions = [\"builtin:stand\"]\n",
    );
    let out = std::process::Command::new(vms_e2e::vms_bin())
        .args(["submit", "many-teacher", "--coordinator", &cl.url()])
        .args(["--clusters", &named, "--config", &config])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cluster[0].teacher"), "{err}");
}
