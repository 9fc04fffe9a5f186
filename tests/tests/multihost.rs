//! The service across hosts: four network namespaces made by the test (hub: router and
//! coordinator; learner; actor host A; actor host B), joined through a bridge, addresses in
//! 198.18.0.0/24. A TRAIN_TEACHER job succeeds with chunks from both actor hosts; then, in a
//! second job, host A's link is cut mid-job and the job still succeeds once A's lease has
//! expired and a spare actor on host B has taken the unit. Skipped, with the reason, where
//! namespaces cannot be made (not root). Run alone:
//! `cargo test -p vms-e2e --test e2e multihost:: -- --nocapture` (as root).

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use vms_e2e::netns::Hosts;
use vms_e2e::{vms_bin, Cluster, TINY};

const TTL_MS: u64 = 2000;

/// `vms ARGS --json` on `host`, its stdout parsed.
fn vms_json(hosts: &Hosts, host: &str, args: &[&str]) -> serde_json::Value {
    let mut argv = hosts.exec(host);
    argv.push(vms_bin().to_string_lossy().into());
    argv.extend(args.iter().map(|s| s.to_string()));
    argv.push("--json".into());
    let out = Command::new(&argv[0])
        .args(&argv[1..])
        .output()
        .expect("run vms");
    assert!(
        out.status.success(),
        "{argv:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON from vms")
}

struct Ops<'a> {
    hosts: &'a Hosts,
    url: String,
    config: &'a Path,
}

impl Ops<'_> {
    fn submit(&self, iterations: i64) -> String {
        let it = iterations.to_string();
        let j = vms_json(
            self.hosts,
            "hub",
            &[
                "submit",
                "train-teacher",
                "--coordinator",
                &self.url,
                "--config",
                &self.config.to_string_lossy(),
                "--iterations",
                &it,
                "--work-units",
                "2",
            ],
        );
        j["id"].as_str().expect("job id").to_string()
    }

    fn job(&self, id: &str) -> serde_json::Value {
        let all = vms_json(self.hosts, "hub", &["jobs", "--coordinator", &self.url]);
        all.as_array()
            .and_then(|a| a.iter().find(|j| j["id"] == id))
            .cloned()
            .expect("the job in the list")
    }

    /// Polls the job until `f` holds; panics with the logs on a terminal state or timeout.
    fn wait(
        &self,
        cl: &Cluster,
        id: &str,
        what: &str,
        f: impl Fn(&serde_json::Value) -> bool,
    ) -> serde_json::Value {
        let t0 = Instant::now();
        loop {
            let j = self.job(id);
            if f(&j) {
                return j;
            }
            let s = j["state"].as_str().unwrap_or_default();
            if matches!(s, "SUCCEEDED" | "FAILED" | "CANCELLED") {
                panic!("job {s} while waiting for {what}: {j}\n{}", cl.all_logs());
            }
            if t0.elapsed() > Duration::from_secs(240) {
                panic!("timed out waiting for {what}: {j}\n{}", cl.all_logs());
            }
            std::thread::sleep(Duration::from_millis(300));
        }
    }
}

fn iteration(j: &serde_json::Value) -> u64 {
    j["progress"]["iteration"].as_u64().unwrap_or(0)
}

fn succeeded(j: &serde_json::Value) -> bool {
    j["state"] == "SUCCEEDED"
}

#[test]
fn a_job_spans_four_hosts_and_survives_a_cut_actor_link() {
    let _serial = vms_e2e::one_at_a_time();
    let hosts = match Hosts::create(&["hub", "learner", "host-a", "host-b"]) {
        Ok(h) => h,
        Err(why) => {
            println!("SKIPPED: network namespaces cannot be made here ({why}); run as root");
            return;
        }
    };
    let mut cl = Cluster::new(TTL_MS);
    let dir = cl.path().to_path_buf();
    let hub = hosts.addr("hub");
    let url = format!("http://{hub}:50051");
    let router = format!("tcp/{hub}:7447");
    let config = dir.join("job.toml");
    std::fs::write(&config, TINY).unwrap();
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<String>>();
    cl.spawn_in(
        "router",
        &hosts.exec("hub"),
        s(&["router", "--listen", &router]),
    );
    cl.spawn_in(
        "coordinator",
        &hosts.exec("hub"),
        s(&[
            "coordinator",
            "--listen",
            &format!("{hub}:50051"),
            "--db",
            &dir.join("vms.db").to_string_lossy(),
            "--artifacts",
            &dir.join("artifacts").to_string_lossy(),
            "--lease-ttl-ms",
            &TTL_MS.to_string(),
        ]),
    );
    cl.spawn_in(
        "learner",
        &hosts.exec("learner"),
        s(&[
            "learner",
            "--coordinator",
            &url,
            "--zenoh-connect",
            &router,
            "--work-dir",
            &dir.join("learner").to_string_lossy(),
        ]),
    );
    let actor = |cl: &mut Cluster, name: &str, host: &str| {
        cl.spawn_in(
            name,
            &hosts.exec(host),
            s(&[
                "actor",
                "--coordinator",
                &url,
                "--zenoh-connect",
                &router,
                "--threads",
                "1",
            ]),
        );
    };
    actor(&mut cl, "actor-a", "host-a");
    actor(&mut cl, "actor-b", "host-b");
    let ops = Ops {
        hosts: &hosts,
        url: url.clone(),
        config: &config,
    };
    // The coordinator answers from the hub.
    let t0 = Instant::now();
    let first = loop {
        let mut argv = hosts.exec("hub");
        argv.push(vms_bin().to_string_lossy().into());
        argv.extend(s(&["jobs", "--coordinator", &url]));
        let ok = Command::new(&argv[0])
            .args(&argv[1..])
            .output()
            .is_ok_and(|o| o.status.success());
        if ok {
            break ops.submit(6);
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "coordinator not up\n{}",
            cl.all_logs()
        );
        std::thread::sleep(Duration::from_millis(200));
    };

    // 1. Both actor hosts contribute: two units (never two of a job on one worker), one chunk
    // each per iteration.
    let done = ops.wait(&cl, &first, "the first job's success", succeeded);
    assert_eq!(done["progress"]["chunks_consumed"], 12, "{done}");
    for a in ["actor-a", "actor-b"] {
        let log = cl.log_text(a);
        assert!(
            log.contains("unit leased") && log.contains(&first),
            "{a} did not work on {first}:\n{log}"
        );
    }

    // 2. Cut host A mid-job: its lease expires, a spare actor on host B takes the unit.
    let second = ops.submit(400);
    ops.wait(&cl, &second, "20 iterations", |j| iteration(j) >= 20);
    actor(&mut cl, "actor-b2", "host-b");
    std::thread::sleep(Duration::from_millis(500));
    let before = iteration(&ops.job(&second));
    hosts.cut("host-a").expect("cut host A's link");
    println!("host A cut at iteration {before}");
    let done = ops.wait(&cl, &second, "the second job's success", succeeded);
    assert_eq!(
        done["progress"]["chunks_consumed"], 800,
        "every iteration had one chunk per unit, none counted twice: {done}"
    );
    assert!(
        cl.log_text("actor-b2").contains(&second),
        "the spare on host B never took the unit:\n{}",
        cl.all_logs()
    );
    assert!(
        cl.log_text("coordinator").contains("lease expired"),
        "host A's lease did not expire:\n{}",
        cl.log_text("coordinator")
    );
    drop(cl);
    drop(hosts);
}
