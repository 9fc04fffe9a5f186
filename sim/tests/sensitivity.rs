//! What the randomized physics does to the history window (`vms_sim::sensitivity`): a field
//! held at one value moves nothing, the others move it, and the offline dataset carries each
//! episode's own physics beside windows of the history's width.

use std::sync::Arc;

use vms_motion::builtin;
use vms_robot::{Robot, G1_DOF};
use vms_sim::env::{EnvConfig, Reference};
use vms_sim::sensitivity::{physics_dataset, physics_sensitivity, DatasetOptions};

fn refs() -> Arc<Vec<Reference>> {
    let robot = Robot::g1();
    Arc::new(
        ["stand", "squat"]
            .iter()
            .map(|n| {
                let spec = builtin::catalog().iter().find(|s| &s.name == n).unwrap();
                Reference::new(builtin::generate(spec, robot).unwrap(), robot)
            })
            .collect(),
    )
}

#[test]
fn a_field_held_at_one_value_moves_nothing_and_the_others_move_the_window() {
    let mut c = EnvConfig::default();
    c.randomization.friction = [0.8, 0.8];
    let r = physics_sensitivity(Robot::g1(), refs(), &c, 12).unwrap();
    let names: Vec<&str> = r.iter().map(|f| f.field.as_str()).collect();
    assert_eq!(names, vms_config::obs::PHYSICS_FIELDS);
    let groups: Vec<&str> = r[0].groups.iter().map(|(g, _)| g.as_str()).collect();
    assert_eq!(
        groups,
        ["q", "q_vel", "root_ang_vel", "root_rot_error6d", "action"]
    );
    for f in &r {
        assert!(f.episodes > 6, "{f:?}");
        // Both envs of a pair get the same actions.
        assert_eq!(f.groups[4].1, 0.0, "{f:?}");
    }
    assert_eq!(r[0].window, 0.0, "friction held at 0.8: {:?}", r[0]);
    for f in &r[1..] {
        assert!(f.window > 0.01, "{f:?}");
    }
    // ±10 % motor strength is felt in the joint velocities first.
    assert!(r[2].groups[1].1 > r[2].groups[0].1, "{:?}", r[2]);
    assert!(physics_sensitivity(Robot::g1(), refs(), &c, 0).is_err());
}

/// Six episodes of at most 30 steps, a window every 5th.
fn options(action_noise: f64) -> DatasetOptions {
    DatasetOptions {
        episodes: 6,
        steps: 30,
        every: 5,
        action_noise,
    }
}

#[test]
fn the_dataset_pairs_windows_with_their_episodes_physics() {
    let c = EnvConfig::default();
    let d = physics_dataset(Robot::g1(), refs(), &c, options(0.0), &|| {}).unwrap();
    let rows = d.episode.len();
    assert!(rows >= 6, "{rows} rows");
    assert_eq!(d.history_dim, c.history * 78);
    assert_eq!(d.histories.len(), rows * d.history_dim);
    let p = 2 + 2 * G1_DOF;
    assert_eq!(d.physics.len(), rows * p);
    let r = &c.randomization;
    for (row, z) in d.physics.chunks_exact(p).enumerate() {
        let within = |v: f32, [a, b]: [f64; 2]| (a as f32..=b as f32).contains(&v);
        assert!(
            within(z[0], r.friction) && within(z[1], r.base_mass),
            "row {row}: {z:?}"
        );
        assert!(z[2..2 + G1_DOF]
            .iter()
            .all(|&k| within(k, r.motor_strength)));
        assert!(z[2 + G1_DOF..].iter().all(|&o| within(o, r.default_pos)));
        // One physics per episode, a new draw in the next.
        if row > 0 && d.episode[row] == d.episode[row - 1] {
            assert_eq!(z, &d.physics[(row - 1) * p..row * p]);
        } else if row > 0 {
            assert_ne!(z[0], d.physics[(row - 1) * p]);
        }
    }
    assert!(d.histories.iter().all(|x| x.is_finite()));
    // Exploration noise reaches the window's actions; a negative σ is refused.
    let noisy = physics_dataset(Robot::g1(), refs(), &c, options(0.3), &|| {}).unwrap();
    assert_eq!(noisy.physics[..p], d.physics[..p]);
    assert_ne!(
        noisy.histories[..d.history_dim],
        d.histories[..d.history_dim]
    );
    assert!(physics_dataset(Robot::g1(), refs(), &c, options(-1.0), &|| {}).is_err());
}
