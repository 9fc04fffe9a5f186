//! What the viewer and the renderer draw: the G1's collision geometry per link (boxes,
//! capsules, cylinders, spheres from the project's URDF), and per recorded step a
//! [`ViewFrame`]: the robot's and the reference ghost's link poses by forward kinematics, the
//! reference keybody targets, the goal window of the hybrid objective (the reference's
//! root-relative keybody targets of frames t+1 … t+H, placed at the robot's root, as the policy
//! reads them), and the step's errors, reward terms and ending.

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};
use serde::Serialize;
use vms_config::eval::FallCauses;
use vms_robot::{forward_kinematics, Robot, Shape, G1_DOF};
use vms_sim::env::TrackingErrors;
use vms_sim::reward::RewardTerms;

use crate::recording::{ClipPoses, RecordedStep, Recording};

/// One collision primitive in its link's frame. Capsules and cylinders run along local z.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Primitive {
    /// `box`, `sphere`, `capsule` or `cylinder`.
    pub kind: &'static str,
    /// Box: full side lengths; otherwise [radius, length, 0] (length between the cap centres
    /// for a capsule).
    pub size: [f32; 3],
    /// Origin in the link frame: position [m] and quaternion (x, y, z, w).
    pub pos: [f32; 3],
    pub quat: [f32; 4],
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneLink {
    pub name: String,
    pub prims: Vec<Primitive>,
}

/// The robot's geometry and the names the frames' numbers go by.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scene {
    /// Every link of the model, in FK order (a frame's poses are indexed the same way).
    pub links: Vec<SceneLink>,
    pub keybodies: Vec<String>,
    pub error_names: [&'static str; 4],
    pub term_names: [&'static str; 12],
}

impl Scene {
    pub fn of(robot: &Robot) -> Scene {
        let prim = |c: &vms_robot::Collision| -> Option<Primitive> {
            let (kind, size) = match &c.shape {
                Shape::Box { size } => ("box", [size.x as f32, size.y as f32, size.z as f32]),
                Shape::Sphere { radius } => ("sphere", [*radius as f32, 0.0, 0.0]),
                Shape::Capsule { radius, length } => {
                    ("capsule", [*radius as f32, *length as f32, 0.0])
                }
                Shape::Cylinder { radius, length } => {
                    ("cylinder", [*radius as f32, *length as f32, 0.0])
                }
                Shape::Mesh { .. } => return None,
            };
            let (pos, quat) = pose7(&c.origin);
            Some(Primitive {
                kind,
                size,
                pos,
                quat,
            })
        };
        Scene {
            links: robot
                .model
                .links
                .iter()
                .map(|l| SceneLink {
                    name: l.name.clone(),
                    prims: l.collisions.iter().filter_map(prim).collect(),
                })
                .collect(),
            keybodies: robot.keybodies.iter().map(|k| k.name.clone()).collect(),
            error_names: TrackingErrors::NAMES,
            term_names: RewardTerms::NAMES,
        }
    }
}

fn pose7(p: &Isometry3<f64>) -> ([f32; 3], [f32; 4]) {
    let t = p.translation.vector;
    let q = p.rotation.coords;
    (
        [t.x as f32, t.y as f32, t.z as f32],
        [q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32],
    )
}

/// A root pose from (x, y, z) and (x, y, z, w); a zero quaternion becomes the identity.
pub fn root_pose(pos: &[f32; 3], quat: &[f32; 4]) -> Isometry3<f64> {
    let q = Quaternion::new(
        quat[3] as f64,
        quat[0] as f64,
        quat[1] as f64,
        quat[2] as f64,
    );
    let rot = if q.norm() > 1e-9 {
        UnitQuaternion::from_quaternion(q)
    } else {
        UnitQuaternion::identity()
    };
    Isometry3::from_parts(
        Translation3::new(pos[0] as f64, pos[1] as f64, pos[2] as f64),
        rot,
    )
}

/// World pose of every link for a root pose and joint angles.
pub fn link_poses(
    robot: &Robot,
    pos: &[f32; 3],
    quat: &[f32; 4],
    q: &[f32; G1_DOF],
) -> Vec<Isometry3<f64>> {
    let q: Vec<f64> = q.iter().map(|&v| v as f64).collect();
    forward_kinematics(&robot.model, &root_pose(pos, quat), &q).expect("23 joint angles")
}

/// What one recorded step looks like.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ViewFrame {
    /// Step index in the rollout (0: the reset state).
    pub step: usize,
    /// The reference frame t.
    pub ref_frame: u32,
    /// Frames of the clip.
    pub clip_frames: usize,
    /// Per link: position (x, y, z) and quaternion (x, y, z, w), world.
    pub robot: Vec<[f32; 7]>,
    /// The reference's links at frame t.
    pub ghost: Vec<[f32; 7]>,
    /// The reference keybody positions at frame t (world).
    pub targets: Vec<[f32; 3]>,
    /// The goal window: for h = 1 … H, the reference's keybodies of frame t + h relative to
    /// its root, placed at the robot's root (H·K points, h-major).
    pub window: Vec<[f32; 3]>,
    /// [E_mpkpe mm, E_mpjpe rad, E_pos mm, E_vel m/s] of this step.
    pub errors: [f32; 4],
    pub reward: f32,
    pub terms: [f32; 12],
    /// On the last step: `completed` or `fell: …` (the thresholds exceeded).
    pub ended: Option<String>,
}

/// `fell: root_height, tilt` for the exceeded thresholds.
pub fn ending(success: bool, fall: &FallCauses) -> String {
    if success {
        return "completed".into();
    }
    let mut c = Vec::new();
    for (on, name) in [
        (fall.root_height, "root_height"),
        (fall.tilt, "tilt"),
        (fall.keybody, "keybody"),
        (fall.end_effector, "end_effector"),
        (fall.non_finite, "non_finite"),
    ] {
        if on {
            c.push(name);
        }
    }
    if c.is_empty() {
        "stopped".into()
    } else {
        format!("fell: {}", c.join(", "))
    }
}

fn keybodies(robot: &Robot, links: &[Isometry3<f64>]) -> Vec<Point3<f64>> {
    robot
        .keybodies
        .iter()
        .map(|k| Point3::from(links[k.link].translation.vector))
        .collect()
}

fn p3(p: &Point3<f64>) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

fn pack(links: &[Isometry3<f64>]) -> Vec<[f32; 7]> {
    links
        .iter()
        .map(|l| {
            let (p, q) = pose7(l);
            [p[0], p[1], p[2], q[0], q[1], q[2], q[3]]
        })
        .collect()
}

/// A frame from the robot's and the ghost's link poses; the targets are the ghost's keybodies.
#[allow(clippy::too_many_arguments)]
pub fn pose_frame(
    robot: &Robot,
    step: usize,
    ref_frame: u32,
    clip_frames: usize,
    robot_links: &[Isometry3<f64>],
    ghost: &[Isometry3<f64>],
    window: Vec<[f32; 3]>,
    errors: [f32; 4],
    reward: f32,
    terms: [f32; 12],
    ended: Option<String>,
) -> ViewFrame {
    ViewFrame {
        step,
        ref_frame,
        clip_frames,
        robot: pack(robot_links),
        ghost: pack(ghost),
        targets: keybodies(robot, ghost).iter().map(p3).collect(),
        window,
        errors,
        reward,
        terms,
        ended,
    }
}

/// Builds frames for the steps of one clip's rollouts: the clip's FK is computed once.
pub struct FrameBuilder<'r> {
    robot: &'r Robot,
    /// Link poses of every clip frame.
    clip_links: Vec<Vec<Isometry3<f64>>>,
    horizon: usize,
}

impl<'r> FrameBuilder<'r> {
    pub fn new(robot: &'r Robot, clip: &ClipPoses, horizon: usize) -> FrameBuilder<'r> {
        let clip_links = (0..clip.frames())
            .map(|f| link_poses(robot, &clip.root_pos[f], &clip.root_quat[f], &clip.q[f]))
            .collect();
        FrameBuilder {
            robot,
            clip_links,
            horizon,
        }
    }

    pub fn clip_frames(&self) -> usize {
        self.clip_links.len()
    }

    /// The frame of `step` (index `i`); `ended` is set on a rollout's last step.
    pub fn frame(&self, i: usize, step: &RecordedStep, ended: Option<String>) -> ViewFrame {
        let last = self.clip_links.len().saturating_sub(1);
        let t = (step.ref_frame as usize).min(last);
        let robot_links = link_poses(self.robot, &step.root_pos, &step.root_quat, &step.q);
        let ghost = &self.clip_links[t];
        let robot_root = robot_links[0];
        let mut window = Vec::with_capacity(self.horizon * self.robot.keybodies.len());
        for h in 1..=self.horizon {
            let f = (t + h).min(last);
            let links = &self.clip_links[f];
            let inv = links[0].inverse();
            for p in keybodies(self.robot, links) {
                window.push(p3(&(robot_root * (inv * p))));
            }
        }
        pose_frame(
            self.robot,
            i,
            t as u32,
            self.clip_links.len(),
            &robot_links,
            ghost,
            window,
            step.errors,
            step.reward,
            step.terms,
            ended,
        )
    }

    /// Every frame of a recording, its ending on the last.
    pub fn frames(&self, rec: &Recording) -> Vec<ViewFrame> {
        let n = rec.steps.len();
        rec.steps
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let end = (i + 1 == n).then(|| ending(rec.meta.success, &rec.meta.terminated_by));
                self.frame(i, s, end)
            })
            .collect()
    }
}
