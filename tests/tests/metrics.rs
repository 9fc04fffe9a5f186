//! Every role's `/metrics` during a job, scraped and parsed: a router in the middle (the
//! learner and both actors connect to it), the figures an operator watches non-zero.

use std::time::Duration;

use vms_e2e::{metric, scrape, submit, train_spec, Cluster, TINY};
use vms_proto::*;

#[test]
fn every_role_serves_prometheus_metrics_with_live_values_during_a_job() {
    let _serial = vms_e2e::one_at_a_time();
    let mut cl = Cluster::new(3000);
    cl.start_router();
    cl.start_coordinator();
    cl.start_learner();
    cl.start_actor("actor-a");
    cl.start_actor("actor-b");
    let rt = tokio::runtime::Runtime::new().unwrap();
    rt.block_on(async {
        let mut c = cl.ready(None).await;
        let job = submit(&mut c, train_spec(TINY, 400, 2)).await;
        cl.wait_iteration(&mut c, &job.id, 3).await;
        // The coordinator refreshes its figures twice a second.
        tokio::time::sleep(Duration::from_millis(800)).await;
        let at = |name: &str| format!("127.0.0.1:{}", cl.metrics_port(name));
        let want_positive = |role: &str, samples: &[(String, f64)], names: &[&str]| {
            for n in names {
                let v = metric(samples, n)
                    .unwrap_or_else(|| panic!("{role}: no sample {n} in {samples:?}"));
                assert!(v > 0.0, "{role}: {n} = {v}");
            }
        };

        let coord = scrape(&at("coordinator"));
        want_positive(
            "coordinator",
            &coord,
            &[
                "vms_coordinator_jobs{state=\"running\"}",
                "vms_coordinator_leases_active",
                "vms_coordinator_workers",
            ],
        );
        assert_eq!(
            metric(&coord, "vms_coordinator_leases_active"),
            Some(3.0),
            "learner + 2 actors"
        );
        assert!(metric(&coord, "vms_coordinator_leases_expired_total").is_some());

        let learner = scrape(&at("learner"));
        want_positive(
            "learner",
            &learner,
            &[
                "vms_learner_samples_total",
                "vms_learner_samples_per_second",
                "vms_learner_env_steps_per_second",
                "vms_learner_chunks_received_total",
                "vms_learner_chunks_consumed_total",
                "vms_learner_received_bytes_total",
                "vms_learner_update_seconds_count",
                "vms_learner_update_seconds_sum",
                "vms_learner_policy_lag_count",
                "vms_learner_iterations_total",
                "vms_learner_policy_version",
            ],
        );
        for n in [
            "vms_learner_chunks_duplicated_total",
            "vms_learner_chunks_dropped_total{reason=\"stale\"}",
            "vms_learner_chunks_dropped_total{reason=\"rejected\"}",
        ] {
            assert!(metric(&learner, n).is_some(), "learner: no {n}");
        }
        // Every consumed chunk was received; a chunk is 4 envs (8 over 2 units) x 8 steps.
        let consumed = metric(&learner, "vms_learner_chunks_consumed_total").unwrap();
        assert!(metric(&learner, "vms_learner_chunks_received_total").unwrap() >= consumed);
        assert_eq!(
            metric(&learner, "vms_learner_samples_total").unwrap(),
            consumed * 32.0
        );

        for a in ["actor-a", "actor-b"] {
            let s = scrape(&at(a));
            want_positive(
                a,
                &s,
                &[
                    "vms_actor_env_steps_total",
                    "vms_actor_env_steps_per_second",
                    "vms_actor_chunks_sent_total",
                    "vms_actor_sent_bytes_total",
                    "vms_actor_collect_seconds_count",
                    "vms_actor_leases_active",
                    "vms_actor_leases_taken_total",
                ],
            );
        }

        let router = scrape(&at("router"));
        assert_eq!(
            metric(&router, "vms_router_sessions{mode=\"client\"}"),
            Some(3.0),
            "learner + 2 actors at the router: {router:?}"
        );
        for k in ["rollout", "policy"] {
            for m in ["vms_router_messages_total", "vms_router_bytes_total"] {
                let n = format!("{m}{{kind=\"{k}\"}}");
                assert!(
                    metric(&router, &n).unwrap_or(0.0) > 0.0,
                    "router: {n} in {router:?}"
                );
            }
        }
        c.cancel_job(CancelJobRequest {
            job_id: job.id.clone(),
            reason: "test over".into(),
        })
        .await
        .unwrap();
    });
}
