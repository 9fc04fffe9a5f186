//! The static curation filters: every built-in clip passes them; a root teleport and joints far
//! past their limits are excluded with their reasons and figures.

use vms_config::curate::StaticFilters;
use vms_motion::curate::{check, figures};
use vms_motion::{MotionClip, MotionTrack};
use vms_robot::Robot;

fn builtin(name: &str) -> MotionClip {
    let robot = Robot::g1();
    let spec = vms_motion::builtin::catalog()
        .iter()
        .find(|s| s.name == name)
        .unwrap();
    vms_motion::builtin::generate(spec, robot).unwrap()
}

#[test]
fn built_in_clips_pass_the_default_filters() {
    let robot = Robot::g1();
    for spec in vms_motion::builtin::catalog() {
        let clip = vms_motion::builtin::generate(spec, robot).unwrap();
        let track = MotionTrack::new(&clip, robot);
        let ex = check(&clip, &track, robot, &StaticFilters::default());
        assert!(ex.is_none(), "{}: {ex:?}", spec.name);
    }
}

#[test]
fn a_teleport_and_joints_past_their_limits_are_excluded() {
    let robot = Robot::g1();
    let f = StaticFilters::default();
    // A 1 m root teleport halfway through.
    let mut clip = builtin("walk_forward");
    clip.name = "teleport".into();
    let half = clip.frames() / 2;
    for p in &mut clip.root_pos[half..] {
        p.x += 1.0;
    }
    let track = MotionTrack::new(&clip, robot);
    let ex = check(&clip, &track, robot, &f).expect("excluded");
    assert_eq!(ex.reason, "root_jump");
    assert_eq!(ex.clip, "teleport");
    assert!(ex.value > 1.0 && ex.value < 1.05, "{}", ex.value);
    assert_eq!(ex.threshold, f.root_jump_m);
    // Joints 1.5 rad past their upper limits for a second.
    let mut clip = builtin("stand");
    clip.name = "over_limits".into();
    let (_, hi) = robot.joint_limits();
    for q in &mut clip.q[100..150] {
        for j in 0..4 {
            q[j] = hi[j] + 1.5;
        }
    }
    let track = MotionTrack::new(&clip, robot);
    let figs = figures(&clip, &track, robot);
    assert!((figs.joint_limit_rad - 1.5).abs() < 1e-9, "{figs:?}");
    let ex = check(&clip, &track, robot, &f).expect("excluded");
    assert_eq!(ex.reason, "joint_limit");
    assert!((ex.value - 1.5).abs() < 1e-9);
    // The message names every broken filter (the jump into the limit breaks joint_jump too).
    assert!(
        ex.message.contains("joint_limit") && ex.message.contains("joint_jump"),
        "{}",
        ex.message
    );
    // Thresholds are the user's: a loose filter lets it through.
    let loose = StaticFilters {
        joint_limit_rad: 2.0,
        joint_jump_rad: 10.0,
        velocity_spike_frames: 1000,
        ..f.clone()
    };
    assert!(check(&clip, &track, robot, &loose).is_none());
    // Too short to evaluate.
    let mut clip = builtin("stand");
    clip.root_pos.truncate(5);
    clip.root_rot.truncate(5);
    clip.q.truncate(5);
    let track = MotionTrack::new(&clip, robot);
    let ex = check(&clip, &track, robot, &f).expect("excluded");
    assert_eq!(
        (ex.reason.as_str(), ex.value, ex.threshold),
        ("too_short", 5.0, 10.0)
    );
}
