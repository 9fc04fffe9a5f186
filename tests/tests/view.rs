//! The live view of a training job: `vms local` runs a short smoke job (coordinator, learner,
//! one actor: the cluster's code paths), `vms view --job` follows its actor over zenoh, and its
//! event stream carries the actor's env 0 step by step, robot and reference, with nothing from
//! the learner. Every process stops on SIGTERM and nothing is left listening.

use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use vms_e2e::{free_port, one_at_a_time, vms_bin};

struct Kill(Child);
impl Drop for Kill {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn term(c: &mut Kill) -> std::process::ExitStatus {
    unsafe { libc::kill(c.0.id() as i32, libc::SIGTERM) };
    let t0 = Instant::now();
    loop {
        if let Some(s) = c.0.try_wait().unwrap() {
            return s;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "did not stop on SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn get(port: u16, path: &str) -> String {
    vms_testutil::http::get(&format!("127.0.0.1:{port}"), path).1
}

/// `vms view --job JOB` against the job's coordinator and zenoh endpoint, serving on `http`.
fn view_job(job: &str, grpc: u16, endpoint: &str, http: u16) -> Command {
    let mut c = Command::new(vms_bin());
    c.args([
        "view",
        "--job",
        job,
        "--coordinator",
        &format!("http://127.0.0.1:{grpc}"),
    ])
    .args([
        "--zenoh-connect",
        endpoint,
        "--listen",
        &format!("127.0.0.1:{http}"),
    ]);
    c
}

/// `n` frame events of the stream at `path` (read as they come).
fn stream_frames(port: u16, path: &str, n: usize, within: Duration) -> Vec<serde_json::Value> {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    write!(s, "GET {path} HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
    let mut r = BufReader::new(s);
    let (mut frames, mut event) = (Vec::new(), String::new());
    let t0 = Instant::now();
    let mut line = String::new();
    while frames.len() < n {
        assert!(
            t0.elapsed() < within,
            "{} frames within {within:?}",
            frames.len()
        );
        line.clear();
        match r.read_line(&mut line) {
            Ok(0) => panic!("the stream ended after {} frames", frames.len()),
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => continue,
            Err(e) => panic!("{e}"),
        }
        let l = line.trim_end();
        if let Some(v) = l.strip_prefix("event:") {
            event = v.trim().to_string();
        } else if let Some(v) = l.strip_prefix("data:") {
            if event == "frame" {
                frames.push(serde_json::from_str(v.trim_start()).unwrap());
            }
        }
    }
    frames
}

#[test]
fn the_live_view_follows_an_actor_of_a_running_job() {
    let _one = one_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let (grpc, zenoh, http) = (free_port(), free_port(), free_port());
    let endpoint = format!("tcp/127.0.0.1:{zenoh}");
    let mut local = Kill(
        Command::new(vms_bin())
            .args([
                "local",
                "--preset",
                "smoke",
                "--iterations",
                "500",
                "--actors",
                "1",
            ])
            .args(["--threads", "1", "--out"])
            .arg(dir.path().join("job"))
            .args([
                "--listen",
                &format!("127.0.0.1:{grpc}"),
                "--zenoh-listen",
                &endpoint,
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    // `vms local` names its job on stderr.
    let err = local.0.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for l in BufReader::new(err).lines().map_while(Result::ok) {
            if let Some(id) = l.strip_prefix("job: ") {
                let _ = tx.send(id.to_string());
            }
        }
    });
    let job = rx
        .recv_timeout(Duration::from_secs(120))
        .expect("vms local started a job");
    let mut view = Kill(
        view_job(&job, grpc, &endpoint, http)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let t0 = Instant::now();
    while TcpStream::connect(("127.0.0.1", http)).is_err() {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "vms view did not listen"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let frames = stream_frames(http, "/api/stream/0", 30, Duration::from_secs(180));
    let links = vms_robot::Robot::g1().model.links.len();
    for (i, f) in frames.iter().enumerate() {
        assert_eq!(f["step"], i);
        assert_eq!(f["robot"].as_array().unwrap().len(), links);
        assert_eq!(f["ghost"].as_array().unwrap().len(), links);
        assert!(f["errors"][0].as_f64().unwrap().is_finite());
    }
    // The env moves: its reference frames advance within an episode.
    let refs: Vec<u64> = frames
        .iter()
        .map(|f| f["ref_frame"].as_u64().unwrap())
        .collect();
    assert!(refs.windows(2).any(|w| w[1] == w[0] + 1), "{refs:?}");
    let clips = get(http, "/api/clips");
    assert!(
        clips.contains("\"live\"") && clips.contains("actor "),
        "{clips}"
    );
    // The page itself, in headless Chromium (driven over the DevTools protocol: a live stream
    // never ends, so no page-load deadline applies): it lists the actor and keeps receiving its
    // env's frames.
    if let Some(chromium) = vms_testutil::browser::chromium() {
        let url = format!("http://127.0.0.1:{http}/");
        let o = vms_testutil::browser::cdp_drive(&chromium, &url, dir.path(), true)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert!(r["error"].is_null(), "{r}");
        assert!(
            r["overlay"]
                .as_str()
                .unwrap()
                .contains("live: TRAIN_TEACHER job"),
            "{r}"
        );
        assert!(
            r["actors"][0].as_str().unwrap().starts_with("actor "),
            "{r}"
        );
        assert!(
            r["frames_b"].as_u64() > r["frames_a"].as_u64(),
            "frames keep coming: {r}"
        );
    }
    // An unknown job is refused by name.
    let o = view_job("no-such-job", grpc, &endpoint, free_port())
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("no-such-job"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        term(&mut view).success(),
        "vms view stops cleanly on SIGTERM"
    );
    term(&mut local);
    for port in [grpc, zenoh, http] {
        std::net::TcpListener::bind(("127.0.0.1", port))
            .unwrap_or_else(|e| panic!("port {port} still taken after the stop: {e}"));
    }
}
