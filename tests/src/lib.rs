//! A harness for the end-to-end tests: real `vms coordinator`, `vms learner` and `vms actor`
//! processes on 127.0.0.1 with free ports, logs in a temporary directory, every process killed
//! and waited for when the harness is dropped (also when a test fails).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

pub mod broken;
pub mod certs;
pub mod netns;

use vms_proto::net::Client;
use vms_proto::{
    GetJobRequest, Job, JobKind, JobSpec, JobState, ListJobsRequest, SubmitJobRequest,
};
use vms_worker::supervisor::Children;

/// Held by every end-to-end test for its whole run: the tests share one test binary, and each
/// starts a cluster of processes that should have the machine's cores to itself (as when every
/// file was its own binary, run one after the other). A test that failed while holding it does
/// not stop the others.
pub fn one_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// The `vms` binary built beside this test (`target/<profile>/vms`).
pub fn vms_bin() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable");
    let dir = exe
        .parent()
        .and_then(|d| d.parent())
        .expect("target/<profile>");
    let bin = dir.join("vms");
    assert!(
        bin.exists(),
        "{} not built (run `cargo test --workspace`)",
        bin.display()
    );
    bin
}

/// A free TCP port on 127.0.0.1 for a child process to listen on.
///
/// Ports come from 20000–31999, below the kernel's ephemeral range (32768–60999 by default):
/// a port the kernel hands out for `bind(0)` or for another process's outgoing connection can be
/// taken again before the child binds it (seen: a metrics listener's "Address already in use"),
/// while these are never allocated implicitly. This process hands each out once; test binaries
/// start at different offsets (by pid).
pub fn free_port() -> u16 {
    use std::sync::atomic::{AtomicU32, Ordering};
    const LOW: u32 = 20_000;
    const SPAN: u32 = 12_000;
    static NEXT: AtomicU32 = AtomicU32::new(0);
    let offset = (std::process::id() % 97) * 120;
    for _ in 0..SPAN {
        let k = NEXT.fetch_add(1, Ordering::Relaxed);
        let port = (LOW + (offset + k) % SPAN) as u16;
        if std::net::TcpListener::bind(("127.0.0.1", port)).is_ok() {
            return port;
        }
    }
    panic!("no free port in {LOW}–{}", LOW + SPAN - 1)
}

/// A tiny TRAIN_TEACHER config: seconds per job on 2 cores.
pub const TINY: &str = r#"
num_envs = 8
motions = ["builtin:stand"]
[runner]
steps_per_env = 8
iterations = 6
save_every = 2
[actor]
experts = 2
expert_hidden = [32]
feature_dim = 16
router_hidden = [16]
head_hidden = [16]
init_std = 0.3
output_init_scale = 0.01
[ppo]
critic_hidden = [32]
epochs = 1
minibatches = 2
[env.randomization]
enabled = false
"#;

/// PEM files of a test deployment: one CA, one certificate (for 127.0.0.1 and localhost) that
/// every process uses.
#[derive(Debug, Clone)]
pub struct TlsPaths {
    pub ca: PathBuf,
    pub cert: PathBuf,
    pub key: PathBuf,
}

pub struct Cluster {
    pub dir: tempfile::TempDir,
    pub grpc: u16,
    pub zenoh: u16,
    pub lease_ttl_ms: u64,
    pub token_file: Option<PathBuf>,
    /// TLS on gRPC (server certificate) and zenoh (mutual) for every process.
    pub tls: Option<TlsPaths>,
    /// Whether the learner and the actors meet at a `vms router` (on port `zenoh`) instead of
    /// the actors connecting to the learner.
    pub router: bool,
    /// The metrics port of each process, by name (every process serves `--metrics`).
    pub metrics: Vec<(String, u16)>,
    /// Every process (SIGTERMed, then killed, when the cluster drops).
    procs: Children,
    spawned: usize,
}

impl Cluster {
    pub fn new(lease_ttl_ms: u64) -> Cluster {
        let dir = tempfile::tempdir().expect("temp dir");
        std::fs::create_dir_all(dir.path().join("tmp")).expect("cluster temp dir");
        Cluster {
            dir,
            grpc: free_port(),
            zenoh: free_port(),
            lease_ttl_ms,
            token_file: None,
            tls: None,
            router: false,
            metrics: Vec::new(),
            procs: Children::default(),
            spawned: 0,
        }
    }

    /// A coordinator, a learner and the named actors, started.
    pub fn started(lease_ttl_ms: u64, actors: &[&str]) -> Cluster {
        let mut c = Cluster::new(lease_ttl_ms);
        c.start_coordinator();
        c.start_learner();
        for a in actors {
            c.start_actor(a);
        }
        c
    }

    pub fn url(&self) -> String {
        match self.tls {
            Some(_) => format!("https://127.0.0.1:{}", self.grpc),
            None => format!("http://127.0.0.1:{}", self.grpc),
        }
    }

    pub fn zenoh_endpoint(&self) -> String {
        match self.tls {
            Some(_) => format!("tls/127.0.0.1:{}", self.zenoh),
            None => format!("tcp/127.0.0.1:{}", self.zenoh),
        }
    }

    /// `--tls-cert/--tls-key` (and `--tls-ca` when `ca`) of the cluster's TLS files.
    fn tls_args(&self, ca: bool) -> Vec<String> {
        let Some(t) = &self.tls else {
            return Vec::new();
        };
        let mut v = vec![
            "--tls-cert".to_string(),
            t.cert.to_string_lossy().into(),
            "--tls-key".into(),
            t.key.to_string_lossy().into(),
        ];
        if ca {
            v.push("--tls-ca".into());
            v.push(t.ca.to_string_lossy().into());
        }
        v
    }

    /// The metrics port of process `name`.
    pub fn metrics_port(&self, name: &str) -> u16 {
        self.metrics
            .iter()
            .rev()
            .find(|(n, _)| n == name)
            .map(|(_, p)| *p)
            .expect("process by name")
    }

    pub fn log(&self, name: &str) -> PathBuf {
        self.dir.path().join(format!("{name}.log"))
    }

    /// The processes' `TMPDIR` (inside the cluster's directory).
    pub fn tmp(&self) -> PathBuf {
        self.dir.path().join("tmp")
    }

    /// The text of a process's log ("" when it has none yet).
    pub fn log_text(&self, name: &str) -> String {
        std::fs::read_to_string(self.log(name)).unwrap_or_default()
    }

    /// Starts `vms ARGS` as process `name` with `--metrics` on a free loopback port.
    fn spawn(&mut self, name: &str, mut args: Vec<String>) {
        let port = free_port();
        args.push("--metrics".into());
        args.push(format!("127.0.0.1:{port}"));
        self.metrics.push((name.to_string(), port));
        self.spawn_in(name, &[], args);
    }

    /// Starts `PREFIX… vms ARGS` (e.g. `ip netns exec NS`) as process `name`, its output in
    /// `name.log`.
    pub fn spawn_in(&mut self, name: &str, prefix: &[String], args: Vec<String>) {
        self.spawned += 1;
        let bin = vms_bin().to_string_lossy().to_string();
        let mut argv: Vec<String> = prefix.to_vec();
        argv.push(bin);
        argv.extend(args);
        // Each process's temporary files (an actor's cache) inside the cluster's directory, so
        // that even a killed process leaves nothing behind.
        let mut cmd = Command::new(&argv[0]);
        cmd.args(&argv[1..])
            .env("VMS_LOG", "info,zenoh=warn,zenoh_transport=warn")
            .env("TMPDIR", self.tmp());
        self.procs
            .spawn(name, cmd, &self.log(name))
            .expect("spawn vms");
    }

    pub fn start_coordinator(&mut self) {
        let d = self.dir.path();
        let mut args = vec![
            "coordinator".to_string(),
            "--listen".into(),
            format!("127.0.0.1:{}", self.grpc),
            "--db".into(),
            d.join("vms.db").to_string_lossy().into(),
            "--artifacts".into(),
            d.join("artifacts").to_string_lossy().into(),
            "--lease-ttl-ms".into(),
            self.lease_ttl_ms.to_string(),
        ];
        if let Some(t) = &self.token_file {
            args.push("--token-file".into());
            args.push(t.to_string_lossy().into());
        }
        args.extend(self.tls_args(false));
        self.spawn("coordinator", args);
    }

    fn token_args(&self) -> Vec<String> {
        match &self.token_file {
            Some(t) => vec!["--token-file".into(), t.to_string_lossy().into()],
            None => Vec::new(),
        }
    }

    /// A `vms router` listening on the cluster's zenoh endpoint; the learner started after it
    /// connects to it.
    pub fn start_router(&mut self) {
        self.router = true;
        let mut args = vec![
            "router".to_string(),
            "--listen".into(),
            self.zenoh_endpoint(),
        ];
        args.extend(self.tls_args(true));
        self.spawn("router", args);
    }

    pub fn start_learner(&mut self) {
        let zenoh_flag = if self.router {
            "--zenoh-connect"
        } else {
            "--zenoh-listen"
        };
        let mut args = vec![
            "learner".to_string(),
            "--coordinator".into(),
            self.url(),
            zenoh_flag.into(),
            self.zenoh_endpoint(),
            "--work-dir".into(),
            self.dir.path().join("learner").to_string_lossy().into(),
        ];
        args.extend(self.token_args());
        args.extend(self.tls_args(true));
        self.spawn("learner", args);
    }

    pub fn start_actor(&mut self, name: &str) {
        let mut args = vec![
            "actor".to_string(),
            "--coordinator".into(),
            self.url(),
            "--zenoh-connect".into(),
            self.zenoh_endpoint(),
            "--threads".into(),
            "1".into(),
        ];
        args.extend(self.token_args());
        args.extend(self.tls_args(true));
        self.spawn(name, args);
    }

    /// SIGKILL (or SIGTERM) the process `name` and wait for it.
    pub fn signal(&mut self, name: &str, sig: i32) -> std::process::ExitStatus {
        self.procs
            .signal(name, sig)
            .unwrap_or_else(|| panic!("no process {name}"))
    }

    /// Whether the process `name` still runs.
    pub fn running(&mut self, name: &str) -> bool {
        self.procs.running(name)
    }

    pub fn client(&self, token: Option<&str>) -> Client {
        let tls = vms_proto::net::TlsFiles {
            ca: self.tls.as_ref().map(|t| t.ca.clone()),
            ..Default::default()
        };
        vms_proto::net::client(&self.url(), token.map(String::from), &tls).expect("client")
    }

    /// A client (with `token`) once the coordinator answers; panics with the logs after 30 s.
    pub async fn ready(&self, token: Option<&str>) -> Client {
        let mut c = self.client(token);
        for _ in 0..300 {
            if c.list_jobs(ListJobsRequest {}).await.is_ok() {
                return c;
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        panic!("coordinator not up\n{}", self.all_logs());
    }

    /// Waits until the job has succeeded, at most `secs` seconds.
    pub async fn wait_success(&self, client: &mut Client, id: &str, secs: u64) -> Job {
        self.wait_job(client, id, Duration::from_secs(secs), "success", |j| {
            state(j) == JobState::Succeeded
        })
        .await
    }

    /// Waits until the job has done `n` iterations.
    pub async fn wait_iteration(&self, client: &mut Client, id: &str, n: u64) -> Job {
        self.wait_job(
            client,
            id,
            Duration::from_secs(120),
            &format!("iteration {n}"),
            |j| progress(j).iteration >= n,
        )
        .await
    }

    /// Waits until `f(job)` holds (polling GetJob), or panics with the logs after `timeout`.
    pub async fn wait_job(
        &self,
        client: &mut Client,
        id: &str,
        timeout: Duration,
        what: &str,
        f: impl Fn(&Job) -> bool,
    ) -> Job {
        let t0 = Instant::now();
        loop {
            if let Ok(r) = client
                .get_job(GetJobRequest {
                    job_id: id.to_string(),
                })
                .await
            {
                let j = r.into_inner();
                if f(&j) {
                    return j;
                }
                let terminal = matches!(
                    JobState::try_from(j.state),
                    Ok(JobState::Failed | JobState::Cancelled | JobState::Succeeded)
                );
                if terminal && !f(&j) {
                    panic!(
                        "job ended {:?} ({}) while waiting for {what}\n{}",
                        JobState::try_from(j.state),
                        j.reason,
                        self.all_logs()
                    );
                }
            }
            if t0.elapsed() > timeout {
                panic!("timed out waiting for {what}\n{}", self.all_logs());
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }

    pub fn all_logs(&self) -> String {
        let mut out = String::new();
        if let Ok(rd) = std::fs::read_dir(self.dir.path()) {
            for e in rd.flatten() {
                let p = e.path();
                if p.extension().is_some_and(|x| x == "log") {
                    let t = std::fs::read_to_string(&p).unwrap_or_default();
                    let tail: Vec<&str> = t.lines().rev().take(30).collect();
                    out += &format!(
                        "== {}\n{}\n",
                        p.display(),
                        tail.into_iter().rev().collect::<Vec<_>>().join("\n")
                    );
                }
            }
        }
        out
    }

    pub fn path(&self) -> &Path {
        self.dir.path()
    }
}

/// `GET /metrics` from 127.0.0.1:`port`: the samples as (name with labels, value); panics
/// on a line that is not the Prometheus/OpenMetrics text format.
pub fn scrape(addr: &str) -> Vec<(String, f64)> {
    use std::io::{Read, Write};
    let mut s = std::net::TcpStream::connect(addr).expect("metrics endpoint");
    s.set_read_timeout(Some(Duration::from_secs(5))).ok();
    write!(s, "GET /metrics HTTP/1.0\r\nHost: {addr}\r\n\r\n").expect("request");
    let mut text = String::new();
    s.read_to_string(&mut text).expect("response");
    let (head, body) = text.split_once("\r\n\r\n").expect("an HTTP response");
    assert!(
        head.starts_with("HTTP/1.") && head.contains(" 200 "),
        "{head}"
    );
    parse_metrics(body)
}

/// Parses the text exposition format: `# HELP`, `# TYPE`, `# EOF` and `name{labels} value`.
pub fn parse_metrics(body: &str) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    for line in body.lines().filter(|l| !l.is_empty()) {
        if let Some(c) = line.strip_prefix("# ") {
            assert!(
                c.starts_with("HELP ")
                    || c.starts_with("TYPE ")
                    || c == "EOF"
                    || c.starts_with("UNIT "),
                "bad comment line: {line}"
            );
            continue;
        }
        let (name, value) = line
            .rsplit_once(' ')
            .unwrap_or_else(|| panic!("bad sample line: {line}"));
        let base = name.split('{').next().unwrap_or_default();
        assert!(
            !base.is_empty()
                && base
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == ':'),
            "bad metric name in: {line}"
        );
        if name.contains('{') {
            assert!(name.ends_with('}'), "bad labels in: {line}");
        }
        let v: f64 = match value {
            "+Inf" => f64::INFINITY,
            "-Inf" => f64::NEG_INFINITY,
            v => v.parse().unwrap_or_else(|_| panic!("bad value in: {line}")),
        };
        out.push((name.to_string(), v));
    }
    out
}

/// The value of sample `name` (exact, labels included) in a scrape.
pub fn metric(samples: &[(String, f64)], name: &str) -> Option<f64> {
    samples.iter().find(|(n, _)| n == name).map(|(_, v)| *v)
}

/// A TRAIN_TEACHER spec: `config` (TOML) for `iterations` over `units` work units.
pub fn train_spec(config: &str, iterations: i64, units: i64) -> JobSpec {
    JobSpec {
        kind: JobKind::TrainTeacher as i32,
        config_toml: config.to_string(),
        iterations,
        work_units: units,
        ..JobSpec::default()
    }
}

/// Submits `spec`; panics when the coordinator refuses it.
pub async fn submit(c: &mut Client, spec: JobSpec) -> Job {
    c.submit_job(SubmitJobRequest { spec: Some(spec) })
        .await
        .expect("submit")
        .into_inner()
}

pub fn progress(j: &Job) -> vms_proto::Progress {
    j.progress.unwrap_or_default()
}

pub fn state(j: &Job) -> JobState {
    JobState::try_from(j.state).unwrap_or(JobState::Unspecified)
}
