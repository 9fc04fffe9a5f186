//! TLS end to end, with a CA and certificates made at test time (rcgen): the coordinator serves
//! gRPC over TLS and checks the bearer token, the learner's zenoh listener and the actors speak
//! mutual TLS, a job succeeds; a client with the wrong CA, plain HTTP, or no token is refused;
//! a zenoh session with the wrong CA never sees the job's weights; a coordinator with a client
//! CA (mutual TLS) refuses a client without a certificate.

use std::time::Duration;

use vms_e2e::{certs, free_port, progress, submit, train_spec, Cluster, TINY};
use vms_proto::net::TlsFiles;
use vms_proto::*;

const HOSTS: &[&str] = &["127.0.0.1", "localhost"];

async fn up(c: &mut vms_proto::net::Client) -> bool {
    for _ in 0..300 {
        if c.list_jobs(ListJobsRequest {}).await.is_ok() {
            return true;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    false
}

fn ca_only(ca: &std::path::Path) -> TlsFiles {
    TlsFiles {
        ca: Some(ca.to_path_buf()),
        ..Default::default()
    }
}

/// Whether a zenoh session with `tls` files, connecting to `endpoint`, receives anything on
/// `key` within `wait` (a session whose handshake fails never opens).
async fn zenoh_sees(endpoint: &str, tls: &TlsFiles, key: &str, wait: Duration) -> bool {
    let cfg = vms_proto::net::zenoh_config(
        vms_proto::net::ZenohMode::Member,
        &[],
        &[endpoint.to_string()],
        tls,
    )
    .unwrap();
    let stop = vms_worker::CancellationToken::new();
    let timer = {
        let stop = stop.clone();
        tokio::spawn(async move {
            tokio::time::sleep(wait).await;
            stop.cancel();
        })
    };
    let Some(s) = vms_worker::open_session(cfg, &stop).await.unwrap() else {
        return false;
    };
    let sub = s.declare_subscriber(key).await.unwrap();
    let got = tokio::time::timeout(wait, sub.recv_async())
        .await
        .is_ok_and(|r| r.is_ok());
    timer.abort();
    drop(sub);
    s.close().await.unwrap();
    got
}

#[test]
fn tls_with_tokens_works_and_wrong_ca_plain_http_or_no_token_are_refused() {
    let _serial = vms_e2e::one_at_a_time();
    let mut cl = Cluster::new(3000);
    let dir = cl.path().to_path_buf();
    let good = certs::make(&dir, "good", HOSTS);
    let evil = certs::make(&dir, "evil", HOSTS);
    let token = dir.join("token");
    std::fs::write(&token, "s3cret\n").unwrap();
    cl.token_file = Some(token);
    cl.tls = Some(good.clone());
    cl.start_coordinator();
    cl.start_learner();
    cl.start_actor("actor-a");
    cl.start_actor("actor-b");
    let rt = tokio::runtime::Runtime::new().unwrap();
    rt.block_on(async {
        let mut c = cl.ready(Some("s3cret")).await;

        // The right CA without a token: refused by the interceptor.
        let mut none = cl.client(None);
        let e = none.list_jobs(ListJobsRequest {}).await.unwrap_err();
        assert_eq!(e.code(), tonic::Code::Unauthenticated, "{e:?}");
        // The wrong CA (the server's certificate does not verify): the handshake fails.
        let url = cl.url();
        let mut wrong =
            vms_proto::net::client(&url, Some("s3cret".into()), &ca_only(&evil.ca)).unwrap();
        let e = wrong.list_jobs(ListJobsRequest {}).await.unwrap_err();
        assert_ne!(e.code(), tonic::Code::Ok);
        assert_ne!(e.code(), tonic::Code::Unauthenticated, "{e:?}");
        // Plain HTTP/2 to the TLS port: no answer.
        let mut plain = vms_proto::net::client(
            &url.replace("https://", "http://"),
            Some("s3cret".into()),
            &TlsFiles::default(),
        )
        .unwrap();
        assert!(plain.list_jobs(ListJobsRequest {}).await.is_err());

        // A job over TLS everywhere (gRPC, zenoh with mutual TLS) succeeds.
        // Long enough (about 15 s) to look at the weights while it runs.
        let job = submit(&mut c, train_spec(TINY, 300, 2)).await;
        cl.wait_iteration(&mut c, &job.id, 2).await;
        // While it runs: a zenoh session with the deployment's files sees the weights, one
        // with a foreign CA and certificate does not.
        let key = vms_proto::policy_key(&job.id);
        let ep = cl.zenoh_endpoint();
        let files = |t: &vms_e2e::TlsPaths| TlsFiles {
            cert: Some(t.cert.clone()),
            key: Some(t.key.clone()),
            ca: Some(t.ca.clone()),
        };
        assert!(
            zenoh_sees(&ep, &files(&good), &key, Duration::from_secs(10)).await,
            "no weights over zenoh TLS\n{}",
            cl.all_logs()
        );
        assert!(!zenoh_sees(&ep, &files(&evil), &key, Duration::from_secs(3)).await);
        let done = cl.wait_success(&mut c, &job.id, 180).await;
        assert_eq!(progress(&done).chunks_consumed, 600);
    });
    drop(cl);

    // Mutual TLS on gRPC: a coordinator with a client CA refuses a client without a
    // certificate and serves one with a certificate the CA signed.
    let mut m = Cluster::new(3000);
    let dir = m.path().to_path_buf();
    let t = certs::make(&dir, "m", HOSTS);
    let grpc = free_port();
    m.spawn_in(
        "mtls-coordinator",
        &[],
        vec![
            "coordinator".into(),
            "--listen".into(),
            format!("127.0.0.1:{grpc}"),
            "--db".into(),
            dir.join("m.db").to_string_lossy().into(),
            "--artifacts".into(),
            dir.join("a").to_string_lossy().into(),
            "--tls-cert".into(),
            t.cert.to_string_lossy().into(),
            "--tls-key".into(),
            t.key.to_string_lossy().into(),
            "--tls-ca".into(),
            t.ca.to_string_lossy().into(),
        ],
    );
    let url = format!("https://localhost:{grpc}");
    rt.block_on(async {
        let with_cert = TlsFiles {
            cert: Some(t.cert.clone()),
            key: Some(t.key.clone()),
            ca: Some(t.ca.clone()),
        };
        let mut ok = vms_proto::net::client(&url, None, &with_cert).unwrap();
        assert!(
            up(&mut ok).await,
            "mTLS coordinator not up\n{}",
            m.all_logs()
        );
        let mut anon = vms_proto::net::client(&url, None, &ca_only(&t.ca)).unwrap();
        assert!(anon.list_jobs(ListJobsRequest {}).await.is_err());
    });
}
