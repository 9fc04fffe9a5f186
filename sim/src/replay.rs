//! Kinematic playback: the simulated robot is set to the reference state every frame (no
//! dynamics), then read back and scored like a policy step. Errors must be ≈ 0 and every
//! tracking term ≈ its maximum: the check that world, state readback, rewards and metrics agree.

use nalgebra::Isometry3;
use vms_robot::Robot;

use crate::env::{Reference, TrackingErrors};
use crate::reward::{tracking_terms, RewardConfig, RewardTerms};
use crate::state::KinState;
use crate::world::{G1World, WorldConfig};

/// Per-frame tracking terms and errors of a kinematic playback of `reference`.
pub fn replay(
    robot: &Robot,
    reference: &Reference,
    reward: &RewardConfig,
    horizon: usize,
) -> Vec<(RewardTerms, TrackingErrors)> {
    let mut world = G1World::new(robot, &WorldConfig::default());
    let mut buf = vec![Isometry3::identity(); robot.model.links.len()];
    let frames = reference.clip.frames();
    (0..frames)
        .map(|t| {
            let r = reference.frame(t);
            let v = r.root_twist6();
            world.set_state(&r.root_pose(), &r.q, &v, &r.q_vel);
            let root = world.root_pose();
            let (lin, ang) = world.root_twist();
            let (q, qd) = world.joint_state();
            let s = KinState::from_robot(robot, &root, lin, ang, q, qd, &mut buf);
            let window: Vec<KinState> = (0..=horizon).map(|tau| reference.frame(t + tau)).collect();
            (
                tracking_terms(reward, &s, &window),
                TrackingErrors::between(&s, &r),
            )
        })
        .collect()
}
