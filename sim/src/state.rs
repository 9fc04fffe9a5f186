//! Kinematic state of a humanoid at one instant, as the rewards, observations and tracking
//! errors read it: the same struct describes the simulated robot and a reference frame.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use vms_motion::{MotionClip, MotionTrack};
use vms_robot::{forward_kinematics_into, Robot, G1_DOF};

#[derive(Debug, Clone, PartialEq)]
pub struct KinState {
    /// Root position p (world) [m].
    pub root_pos: Vector3<f64>,
    /// Root rotation r (world).
    pub root_rot: UnitQuaternion<f64>,
    /// Root linear velocity v (world) [m/s].
    pub root_lin_vel: Vector3<f64>,
    /// Root angular velocity ω (world) [rad/s].
    pub root_ang_vel: Vector3<f64>,
    pub q: [f64; G1_DOF],
    pub q_vel: [f64; G1_DOF],
    /// Keybody positions p^K (world).
    pub keybody_pos: Vec<Vector3<f64>>,
    /// Keybody rotations r^K (world).
    pub keybody_rot: Vec<UnitQuaternion<f64>>,
    /// Keybody linear velocities (world).
    pub keybody_lin_vel: Vec<Vector3<f64>>,
    /// Keybody positions relative to the root, in the root frame.
    pub keybody_pos_local: Vec<Vector3<f64>>,
    /// Keybody rotations relative to the root.
    pub keybody_rot_local: Vec<UnitQuaternion<f64>>,
}

impl KinState {
    /// Reference frame `t` of a clip (clamped to the last frame).
    pub fn from_reference(clip: &MotionClip, track: &MotionTrack, t: usize) -> KinState {
        let t = t.min(clip.frames() - 1);
        KinState {
            root_pos: clip.root_pos[t],
            root_rot: clip.root_rot[t],
            root_lin_vel: track.root_lin_vel[t],
            root_ang_vel: track.root_ang_vel[t],
            q: clip.q[t],
            q_vel: track.q_vel[t],
            keybody_pos: track.keybody_pos[t].clone(),
            keybody_rot: track.keybody_rot[t].clone(),
            keybody_lin_vel: track.keybody_lin_vel[t].clone(),
            keybody_pos_local: track.keybody_pos_local[t].clone(),
            keybody_rot_local: track.keybody_rot_local[t].clone(),
        }
    }

    /// Raises the state by `dz` [m]: the root and the world keybody positions (relative
    /// quantities, rotations and velocities do not change).
    pub fn lift(&mut self, dz: f64) {
        if dz == 0.0 {
            return;
        }
        self.root_pos.z += dz;
        for p in &mut self.keybody_pos {
            p.z += dz;
        }
    }

    /// The robot's state from its root pose and twist (world; v is the root-origin velocity) and
    /// joints; keybody velocities from the keybody Jacobians. `buf` holds one pose per link.
    pub fn from_robot(
        robot: &Robot,
        root: &Isometry3<f64>,
        root_lin_vel: Vector3<f64>,
        root_ang_vel: Vector3<f64>,
        q: [f64; G1_DOF],
        q_vel: [f64; G1_DOF],
        buf: &mut [Isometry3<f64>],
    ) -> KinState {
        forward_kinematics_into(&robot.model, root, &q, buf).expect("23 joints");
        let gen: Vec<f64> = root_lin_vel
            .iter()
            .chain(root_ang_vel.iter())
            .copied()
            .chain(q_vel.iter().copied())
            .collect();
        let gen = nalgebra::DVector::from_vec(gen);
        let inv = root.inverse();
        let n = robot.keybodies.len();
        let mut s = KinState {
            root_pos: root.translation.vector,
            root_rot: root.rotation,
            root_lin_vel,
            root_ang_vel,
            q,
            q_vel,
            keybody_pos: Vec::with_capacity(n),
            keybody_rot: Vec::with_capacity(n),
            keybody_lin_vel: Vec::with_capacity(n),
            keybody_pos_local: Vec::with_capacity(n),
            keybody_rot_local: Vec::with_capacity(n),
        };
        for k in 0..n {
            let pose = buf[robot.keybodies[k].link];
            let jv = robot.keybody_jacobian(buf, k) * &gen;
            s.keybody_pos.push(pose.translation.vector);
            s.keybody_rot.push(pose.rotation);
            s.keybody_lin_vel.push(Vector3::new(jv[0], jv[1], jv[2]));
            s.keybody_pos_local
                .push((inv * Point3::from(pose.translation.vector)).coords);
            s.keybody_rot_local
                .push(root.rotation.inverse() * pose.rotation);
        }
        s
    }

    pub fn root_pose(&self) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::from(self.root_pos), self.root_rot)
    }
    /// The root twist [v; ω] in the world, as `G1World::set_state` takes it.
    pub fn root_twist6(&self) -> [f64; 6] {
        let (v, w) = (self.root_lin_vel, self.root_ang_vel);
        [v.x, v.y, v.z, w.x, w.y, w.z]
    }
}

/// The 6-D rotation representation: the first two columns of the rotation matrix.
pub fn rot6d(r: &UnitQuaternion<f64>) -> [f64; 6] {
    let m = r.to_rotation_matrix();
    let m = m.matrix();
    [
        m[(0, 0)],
        m[(1, 0)],
        m[(2, 0)],
        m[(0, 1)],
        m[(1, 1)],
        m[(2, 1)],
    ]
}
