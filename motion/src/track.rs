//! Quantities derived from a clip by finite differences and forward kinematics: root linear and
//! angular velocity, joint velocities, and keybody positions, rotations and velocities in the
//! world and relative to the root. Velocities use central differences (one-sided at the ends).

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use vms_robot::{forward_kinematics_into, Robot, G1_DOF};

use crate::clip::MotionClip;

/// Per-frame derived tracks of a clip (frames × …), indices into keybodies follow `Robot::keybodies`.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionTrack {
    /// Root linear velocity v in the world [m/s].
    pub root_lin_vel: Vec<Vector3<f64>>,
    /// Root angular velocity ω in the world [rad/s].
    pub root_ang_vel: Vec<Vector3<f64>>,
    /// Joint velocities q̇ [rad/s].
    pub q_vel: Vec<[f64; G1_DOF]>,
    /// Keybody positions p^K in the world [m].
    pub keybody_pos: Vec<Vec<Vector3<f64>>>,
    /// Keybody rotations r^K in the world.
    pub keybody_rot: Vec<Vec<UnitQuaternion<f64>>>,
    /// Keybody linear velocities in the world [m/s].
    pub keybody_lin_vel: Vec<Vec<Vector3<f64>>>,
    /// Keybody angular velocities in the world [rad/s].
    pub keybody_ang_vel: Vec<Vec<Vector3<f64>>>,
    /// Keybody positions relative to the root, in the root frame: rᵀ(p^K − p) [m].
    pub keybody_pos_local: Vec<Vec<Vector3<f64>>>,
    /// Keybody rotations relative to the root: r⁻¹ r^K.
    pub keybody_rot_local: Vec<Vec<UnitQuaternion<f64>>>,
    /// Height of the lowest point of any collision primitive [m].
    pub lowest_z: Vec<f64>,
    /// Height of each sole, the lowest point of the foot link's collision primitives
    /// [left, right] [m] (`Robot::feet`).
    pub sole_z: Vec<[f64; 2]>,
    /// Speed of each foot link's origin in the world [left, right] [m/s].
    pub foot_speed: Vec<[f64; 2]>,
}

/// Central difference of a series, one-sided at the ends.
fn diff<T: Clone>(
    n: usize,
    dt: f64,
    mut f: impl FnMut(usize, usize) -> T,
    scale: impl Fn(T, f64) -> T,
) -> Vec<T> {
    (0..n)
        .map(|t| {
            let (a, b) = if t == 0 {
                (0, 1.min(n - 1))
            } else if t + 1 == n {
                (t - 1, t)
            } else {
                (t - 1, t + 1)
            };
            scale(f(a, b), (b - a).max(1) as f64 * dt)
        })
        .collect()
}

fn ang_vel(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> Vector3<f64> {
    (b * a.inverse()).scaled_axis()
}

impl MotionTrack {
    pub fn new(clip: &MotionClip, robot: &Robot) -> MotionTrack {
        let n = clip.frames();
        let dt = 1.0 / clip.fps;
        let model = &robot.model;
        let k = robot.keybodies.len();
        let mut poses = vec![Isometry3::identity(); model.links.len()];
        let mut keybody_pos = Vec::with_capacity(n);
        let mut keybody_rot = Vec::with_capacity(n);
        let mut keybody_pos_local = Vec::with_capacity(n);
        let mut keybody_rot_local = Vec::with_capacity(n);
        let mut lowest_z = Vec::with_capacity(n);
        let mut sole_z = Vec::with_capacity(n);
        let mut foot_pos: Vec<[Vector3<f64>; 2]> = Vec::with_capacity(n);
        for t in 0..n {
            let root =
                Isometry3::from_parts(Translation3::from(clip.root_pos[t]), clip.root_rot[t]);
            forward_kinematics_into(model, &root, &clip.q[t], &mut poses).expect("23 joints");
            let mut pos = Vec::with_capacity(k);
            let mut rot = Vec::with_capacity(k);
            for kb in &robot.keybodies {
                pos.push(poses[kb.link].translation.vector);
                rot.push(poses[kb.link].rotation);
            }
            let inv = root.inverse();
            keybody_pos_local.push(
                pos.iter()
                    .map(|p| (inv * Point3::from(*p)).coords)
                    .collect(),
            );
            keybody_rot_local.push(rot.iter().map(|r| root.rotation.inverse() * r).collect());
            keybody_pos.push(pos);
            keybody_rot.push(rot);
            lowest_z.push(vms_robot::lowest_point_z(model, &poses));
            sole_z.push(robot.feet.map(|f| {
                let low = model.links[f]
                    .collisions
                    .iter()
                    .map(|c| c.lowest_z(&poses[f]))
                    .fold(f64::INFINITY, f64::min);
                if low.is_finite() {
                    low
                } else {
                    poses[f].translation.vector.z
                }
            }));
            foot_pos.push(robot.feet.map(|f| poses[f].translation.vector));
        }
        let foot_speed = diff(
            n,
            dt,
            |a, b| -> [f64; 2] {
                std::array::from_fn(|i| (foot_pos[b][i] - foot_pos[a][i]).norm())
            },
            |v, h| v.map(|x| x / h),
        );
        let scale_v = |v: Vector3<f64>, h: f64| v / h;
        let root_lin_vel = diff(n, dt, |a, b| clip.root_pos[b] - clip.root_pos[a], scale_v);
        let root_ang_vel = diff(
            n,
            dt,
            |a, b| ang_vel(&clip.root_rot[a], &clip.root_rot[b]),
            scale_v,
        );
        let q_vel = diff(
            n,
            dt,
            |a, b| -> [f64; G1_DOF] { std::array::from_fn(|j| clip.q[b][j] - clip.q[a][j]) },
            |v, h| v.map(|x| x / h),
        );
        let keybody_lin_vel = diff(
            n,
            dt,
            |a, b| {
                (0..k)
                    .map(|i| keybody_pos[b][i] - keybody_pos[a][i])
                    .collect::<Vec<_>>()
            },
            |v, h| v.into_iter().map(|x| x / h).collect(),
        )
        .into_iter()
        .collect();
        let keybody_ang_vel = diff(
            n,
            dt,
            |a, b| {
                (0..k)
                    .map(|i| ang_vel(&keybody_rot[a][i], &keybody_rot[b][i]))
                    .collect::<Vec<_>>()
            },
            |v, h| v.into_iter().map(|x| x / h).collect(),
        );
        MotionTrack {
            root_lin_vel,
            root_ang_vel,
            q_vel,
            keybody_pos,
            keybody_rot,
            keybody_lin_vel,
            keybody_ang_vel,
            keybody_pos_local,
            keybody_rot_local,
            lowest_z,
            sole_z,
            foot_speed,
        }
    }
}
