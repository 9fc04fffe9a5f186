//! Evaluation rollouts: exact frame alignment (replaying the reference scores zero error and
//! full success; a one-frame shift scores exactly the errors between consecutive frames), seeds
//! independent of batching, and the errors for bad requests.

use std::sync::Arc;

use vms_actor::evaluate::{evaluate, Driver, EvalOptions, ObservationKind};
use vms_actor::ActorError;
use vms_config::eval::{Metrics, TerminationCounts};
use vms_config::TrainConfig;
use vms_robot::{Robot, G1_DOF};
use vms_sim::env::{Reference, TrackingErrors};

fn refs(names: &[&str]) -> Arc<Vec<Reference>> {
    let robot = Robot::g1();
    Arc::new(
        names
            .iter()
            .map(|n| {
                let spec = vms_motion::builtin::catalog()
                    .iter()
                    .find(|s| s.name == *n)
                    .unwrap();
                Reference::new(vms_motion::builtin::generate(spec, robot).unwrap(), robot)
            })
            .collect(),
    )
}

fn opts(randomize: bool, batch: usize, rollouts: usize) -> EvalOptions {
    EvalOptions {
        env: TrainConfig::preset("smoke").unwrap().env,
        rollouts,
        randomize,
        seed: 11,
        batch,
    }
}

#[test]
fn replaying_the_reference_scores_zero_error_and_full_success() {
    let refs = refs(&["walk_forward", "arm_wave"]);
    let mut calls = 0;
    let res = evaluate(
        Robot::g1(),
        refs.clone(),
        &[0, 1],
        &opts(false, 4, 2),
        &Driver::Replay { shift: 0 },
        &mut |_| {
            calls += 1;
            true
        },
    )
    .unwrap();
    assert!(calls >= 1);
    assert_eq!(res.len(), 2);
    for (c, r) in res.iter().zip(refs.iter()) {
        assert_eq!(c.name, r.clip.name);
        assert_eq!(c.frames, r.clip.frames());
        assert_eq!(c.rollouts.len(), 2);
        let m = Metrics::of(&c.rollouts);
        assert_eq!(m.success_rate, 1.0, "{}", c.name);
        // A completed rollout names no termination threshold.
        assert_eq!(m.terminations, TerminationCounts::default(), "{}", c.name);
        // Every frame 1 … F−1 is scored.
        assert_eq!(m.scored_frames, 2 * (c.frames - 1));
        assert!(m.e_mpkpe_mm < 1e-6, "{}: {}", c.name, m.e_mpkpe_mm);
        assert!(m.e_mpjpe_rad < 1e-9, "{}: {}", c.name, m.e_mpjpe_rad);
        assert!(m.e_pos_mm < 1e-6, "{}: {}", c.name, m.e_pos_mm);
        assert!(m.e_vel_mps < 1e-9, "{}: {}", c.name, m.e_vel_mps);
    }
}

#[test]
fn an_off_by_one_replay_scores_the_errors_between_consecutive_frames() {
    let refs = refs(&["walk_forward"]);
    let res = evaluate(
        Robot::g1(),
        refs.clone(),
        &[0],
        &opts(false, 1, 1),
        &Driver::Replay { shift: 1 },
        &mut |_| true,
    )
    .unwrap();
    let m = Metrics::of(&res[0].rollouts);
    // Expected, straight from the reference: robot at frame t+1 (the clip's last frame at the
    // end), compared with frame t, for t = 1 … F−1.
    let r = &refs[0];
    let f = r.clip.frames();
    let mut e = [0.0f64; 4];
    for t in 1..f {
        let x = TrackingErrors::between(&r.frame((t + 1).min(f - 1)), &r.frame(t));
        e[0] += x.mpkpe_mm;
        e[1] += x.mpjpe_rad;
        e[2] += x.pos_mm;
        e[3] += x.vel;
    }
    let n = (f - 1) as f64;
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * b.abs().max(1.0);
    assert!(
        close(m.e_mpkpe_mm, e[0] / n),
        "{} vs {}",
        m.e_mpkpe_mm,
        e[0] / n
    );
    assert!(close(m.e_mpjpe_rad, e[1] / n));
    assert!(
        close(m.e_pos_mm, e[2] / n),
        "{} vs {}",
        m.e_pos_mm,
        e[2] / n
    );
    assert!(close(m.e_vel_mps, e[3] / n));
    // Walking forward at ~0.2 m/s moves the root ~4 mm per 20 ms frame: a shift is visible.
    assert!(m.e_pos_mm > 2.0, "{}", m.e_pos_mm);
    assert!(m.e_mpjpe_rad > 1e-3, "{}", m.e_mpjpe_rad);
    assert_eq!(m.success_rate, 1.0);
}

#[test]
fn policy_rollouts_are_deterministic_and_independent_of_batching() {
    let refs = refs(&["stand", "squat"]);
    let zero =
        |_obs: &[f32], n: usize| -> Result<Vec<f32>, ActorError> { Ok(vec![0.0; n * G1_DOF]) };
    let driver = Driver::Policy {
        observation: ObservationKind::Teacher,
        act: &zero,
    };
    let run = |batch: usize| {
        evaluate(
            Robot::g1(),
            refs.clone(),
            &[1, 0],
            &opts(true, batch, 3),
            &driver,
            &mut |_| true,
        )
        .unwrap()
    };
    let a = run(6);
    let b = run(2);
    assert_eq!(a, b);
    // Randomized rollouts of one clip differ (the smoke config trains without randomization:
    // `randomize` turns it on).
    assert_ne!(a[0].rollouts[0].errors, a[0].rollouts[1].errors);
    // Input order is kept; seeds differ between rollouts; success means the last frame.
    assert_eq!(a[0].name, refs[1].clip.name);
    let seeds: std::collections::HashSet<u64> = a
        .iter()
        .flat_map(|c| c.rollouts.iter().map(|r| r.seed))
        .collect();
    assert_eq!(seeds.len(), 6);
    for c in &a {
        for r in &c.rollouts {
            assert!(r.frames < c.frames);
            assert_eq!(r.success, r.frames == c.frames - 1);
        }
    }
    // The student observation is served too (a wrong action count is refused).
    let short = |_obs: &[f32], _n: usize| -> Result<Vec<f32>, ActorError> { Ok(vec![0.0; 3]) };
    let e = evaluate(
        Robot::g1(),
        refs.clone(),
        &[0],
        &opts(false, 1, 1),
        &Driver::Policy {
            observation: ObservationKind::Student,
            act: &short,
        },
        &mut |_| true,
    )
    .unwrap_err();
    assert!(e.to_string().contains("3 action values"), "{e}");
}

#[test]
fn the_pd_baseline_tracks_the_reference_joints_better_than_holding_the_default_pose() {
    let refs = refs(&["arm_wave"]);
    let zero =
        |_obs: &[f32], n: usize| -> Result<Vec<f32>, ActorError> { Ok(vec![0.0; n * G1_DOF]) };
    // The hands' height test off (a hand held still while the reference waves ends a rollout
    // within a few frames): the rollouts run until the robot itself falls.
    let mut o = opts(false, 1, 1);
    o.env.termination.end_effector_height_dev = 10.0;
    let run = |driver: &Driver| {
        let r = evaluate(Robot::g1(), refs.clone(), &[0], &o, driver, &mut |_| true).unwrap();
        Metrics::of(&r[0].rollouts)
    };
    let pd = run(&Driver::PdBaseline);
    let hold = run(&Driver::Policy {
        observation: ObservationKind::Teacher,
        act: &zero,
    });
    assert!(pd.scored_frames > 0 && hold.scored_frames > 0);
    // Neither balances under the training gains: each rollout ends by a fall, and the report
    // says which threshold its last step exceeded (the root dropping, tipping over, or a foot
    // or hand leaving its reference height).
    for m in [&pd, &hold] {
        assert_eq!(m.success_rate, 0.0);
        assert_eq!(m.terminations.failed, m.rollouts);
        let t = &m.terminations;
        assert!(
            t.root_height + t.tilt + t.keybody + t.end_effector >= 1,
            "{:?}",
            m.terminations
        );
        assert_eq!(m.terminations.non_finite, 0);
    }
    // Waving arms: the PD targets follow the joints, a zero action holds the default pose.
    assert!(
        pd.e_mpjpe_rad < 0.5 * hold.e_mpjpe_rad,
        "pd {} vs hold {}",
        pd.e_mpjpe_rad,
        hold.e_mpjpe_rad
    );
    assert!(
        pd.e_mpkpe_mm < hold.e_mpkpe_mm,
        "pd {} vs hold {}",
        pd.e_mpkpe_mm,
        hold.e_mpkpe_mm
    );
}

#[test]
fn bad_requests_are_errors() {
    let refs = refs(&["stand"]);
    let replay = Driver::Replay { shift: 0 };
    let e = evaluate(
        Robot::g1(),
        refs.clone(),
        &[0],
        &opts(false, 1, 0),
        &replay,
        &mut |_| true,
    )
    .unwrap_err();
    assert!(e.to_string().contains("rollouts"), "{e}");
    let e = evaluate(
        Robot::g1(),
        refs,
        &[3],
        &opts(false, 1, 1),
        &replay,
        &mut |_| true,
    )
    .unwrap_err();
    assert!(e.to_string().contains("clip 3 of 1"), "{e}");
}
