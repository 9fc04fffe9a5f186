//! Chaos: during one TRAIN_TEACHER job, actors are SIGKILLed and restarted on a schedule drawn
//! from a seed, and the learner once. Afterwards the job has succeeded, no chunk was counted
//! twice, and every policy version is accounted for: the resumed learner's versions continue
//! past every version it had published, one per iteration, without a gap.
//!
//! The short version runs with the tests; the long one is
//! `VMS_CHAOS_SEED=7 cargo test -p vms-e2e --test e2e chaos:: -- --ignored --nocapture`.

use std::time::{Duration, Instant};

use vms_e2e::{progress, state, submit, train_spec, Cluster, TINY};
use vms_proto::*;

/// splitmix64: the schedule's random numbers.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    fn range(&mut self, lo: u64, hi: u64) -> u64 {
        lo + self.next() % (hi - lo)
    }
}

/// The log text without terminal colour codes.
fn plain(log: &str) -> String {
    let mut out = String::with_capacity(log.len());
    let mut esc = false;
    for c in log.chars() {
        match (esc, c) {
            (false, '\u{1b}') => esc = true,
            (true, 'm') => esc = false,
            (true, _) => {}
            (false, c) => out.push(c),
        }
    }
    out
}

/// (iteration, version) of the learner's last "resumed from checkpoint" line.
fn resumed(log: &str) -> Option<(u64, u64)> {
    let line = plain(log)
        .lines()
        .rev()
        .find(|l| l.contains("resumed from checkpoint"))?
        .to_string();
    let num = |after: &str| -> Option<u64> {
        let rest = &line[line.find(after)? + after.len()..];
        rest.trim_start()
            .split(|c: char| !c.is_ascii_digit())
            .next()?
            .parse()
            .ok()
    };
    Some((num("iteration")?, num("version")?))
}

fn chaos(seed: u64, iterations: i64, actors: usize) {
    const UNITS: i64 = 2;
    let names: Vec<String> = (0..actors).map(|i| format!("actor-{i}")).collect();
    let refs: Vec<&str> = names.iter().map(|s| s.as_str()).collect();
    let mut cl = Cluster::started(1500, &refs);
    let mut rng = Rng(seed);
    let rt = tokio::runtime::Runtime::new().unwrap();
    let mut faults: Vec<String> = Vec::new();
    rt.block_on(async {
        let mut c = cl.ready(None).await;
        let job = submit(&mut c, train_spec(TINY, iterations, UNITS)).await;
        let t0 = Instant::now();
        // The learner dies once, when the job is a third to a half done.
        let learner_at = rng.range(iterations as u64 / 3, iterations as u64 / 2);
        let mut learner_killed_at_version = None;
        let mut next_fault = Instant::now() + Duration::from_millis(rng.range(800, 2000));
        loop {
            let j = c
                .get_job(GetJobRequest {
                    job_id: job.id.clone(),
                })
                .await
                .map(|r| r.into_inner());
            if let Ok(j) = &j {
                match state(j) {
                    JobState::Succeeded => break,
                    JobState::Failed | JobState::Cancelled => {
                        panic!("job ended {:?}: {}\n{}", state(j), j.reason, cl.all_logs())
                    }
                    _ => {}
                }
                let p = progress(j);
                if learner_killed_at_version.is_none() && p.iteration >= learner_at {
                    cl.signal("learner", libc::SIGKILL);
                    faults.push(format!(
                        "{:>6.1} s  SIGKILL learner at iteration {} (version {})",
                        t0.elapsed().as_secs_f64(),
                        p.iteration,
                        p.policy_version
                    ));
                    learner_killed_at_version = Some(p.policy_version);
                    tokio::time::sleep(Duration::from_millis(rng.range(200, 1500))).await;
                    cl.start_learner();
                    faults.push(format!(
                        "{:>6.1} s  learner restarted",
                        t0.elapsed().as_secs_f64()
                    ));
                }
            }
            if Instant::now() >= next_fault {
                let victim = names[rng.range(0, actors as u64) as usize].clone();
                cl.signal(&victim, libc::SIGKILL);
                let down = rng.range(0, 2500);
                faults.push(format!(
                    "{:>6.1} s  SIGKILL {victim}, back in {down} ms",
                    t0.elapsed().as_secs_f64()
                ));
                tokio::time::sleep(Duration::from_millis(down)).await;
                cl.start_actor(&victim);
                next_fault = Instant::now() + Duration::from_millis(rng.range(1500, 4000));
            }
            assert!(
                t0.elapsed() < Duration::from_secs(600),
                "the job did not finish under chaos\n{}",
                cl.all_logs()
            );
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        let done = c
            .get_job(GetJobRequest {
                job_id: job.id.clone(),
            })
            .await
            .unwrap()
            .into_inner();
        let p = progress(&done);
        println!(
            "chaos seed {seed}: {} faults injected and survived in {:.1} s",
            faults.len(),
            t0.elapsed().as_secs_f64()
        );
        for f in &faults {
            println!("  {f}");
        }
        assert_eq!(p.iteration, iterations as u64, "{p:?}");
        // Counted once: the resumed learner took exactly one chunk per unit per iteration it
        // ran, and dropped every duplicate it was offered.
        let (k, v) = resumed(&cl.log_text("learner"))
            .unwrap_or_else(|| panic!("the learner never resumed\n{}", cl.all_logs()));
        println!(
            "  resumed at iteration {k}, version {v}; final version {}; consumed {}, stale {}, duplicate {}, rejected {}",
            p.policy_version, p.chunks_consumed, p.chunks_stale, p.chunks_duplicate, p.chunks_rejected
        );
        assert_eq!(
            p.chunks_consumed,
            UNITS as u64 * (iterations as u64 - k),
            "{p:?}"
        );
        assert_eq!(p.chunks_rejected, 0, "{p:?}");
        // Every version accounted for: after the resume one version per iteration, all past
        // the versions published before the kill.
        let killed_at = learner_killed_at_version.expect("the learner was killed");
        assert!(v > killed_at, "resumed at version {v}, had published {killed_at}");
        assert_eq!(p.policy_version, v + (iterations as u64 - k), "{p:?}");
    });
}

#[test]
fn chaos_short_actors_and_the_learner_killed_on_a_seeded_schedule() {
    let _serial = vms_e2e::one_at_a_time();
    chaos(11, 150, 3);
}

#[test]
#[ignore = "long: minutes; see the module docs for the command"]
fn chaos_long() {
    let _serial = vms_e2e::one_at_a_time();
    let seed = std::env::var("VMS_CHAOS_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(7);
    chaos(seed, 1500, 4);
}
