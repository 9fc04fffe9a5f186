//! Forward kinematics: world pose of every link from the floating root pose and the joint
//! angles q, the centre of mass, and geometric point Jacobians.

use nalgebra::{DMatrix, Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::model::{JointKind, RobotModel};
use crate::RobotError;

/// World pose ᵂT_l of every link l (indexed like `model.links`) for root pose ᵂT_root and q.
pub fn forward_kinematics(
    model: &RobotModel,
    root: &Isometry3<f64>,
    q: &[f64],
) -> Result<Vec<Isometry3<f64>>, RobotError> {
    let mut out = vec![Isometry3::identity(); model.links.len()];
    forward_kinematics_into(model, root, q, &mut out)?;
    Ok(out)
}

/// [`forward_kinematics`] into a caller-owned buffer (no allocation).
pub fn forward_kinematics_into(
    model: &RobotModel,
    root: &Isometry3<f64>,
    q: &[f64],
    out: &mut [Isometry3<f64>],
) -> Result<(), RobotError> {
    if q.len() != model.dof() {
        return Err(RobotError::DofMismatch {
            expected: model.dof(),
            found: q.len(),
        });
    }
    assert_eq!(
        out.len(),
        model.links.len(),
        "FK buffer must hold one pose per link"
    );
    out[0] = *root;
    for j in &model.joints {
        let motion = match (j.kind, j.dof) {
            (JointKind::Revolute | JointKind::Continuous, Some(i)) => Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_scaled_axis(j.axis * q[i]),
            ),
            (JointKind::Prismatic, Some(i)) => Isometry3::from_parts(
                Translation3::from(j.axis * q[i]),
                UnitQuaternion::identity(),
            ),
            _ => Isometry3::identity(),
        };
        out[j.child] = out[j.parent] * j.origin * motion;
    }
    Ok(())
}

/// Height of the lowest point of any collision primitive at FK `poses` (the root height where
/// the robot has no collision geometry).
pub fn lowest_point_z(model: &RobotModel, poses: &[Isometry3<f64>]) -> f64 {
    let low = model
        .links
        .iter()
        .zip(poses)
        .flat_map(|(l, p)| l.collisions.iter().map(move |c| c.lowest_z(p)))
        .fold(f64::INFINITY, f64::min);
    if low.is_finite() {
        low
    } else {
        poses[0].translation.vector.z
    }
}

/// Whole-body centre of mass c = Σ mᵢ cᵢ / Σ mᵢ in the world, from FK poses.
pub fn center_of_mass(model: &RobotModel, poses: &[Isometry3<f64>]) -> Vector3<f64> {
    let mut sum = Vector3::zeros();
    let mut mass = 0.0;
    for (l, p) in model.links.iter().zip(poses) {
        let m = l.inertial.mass;
        if m > 0.0 {
            sum += m * (p * Point3::from(l.inertial.com)).coords;
            mass += m;
        }
    }
    if mass > 0.0 {
        sum / mass
    } else {
        poses[0].translation.vector
    }
}

/// Geometric Jacobian J (6 × (6 + n)) of a point `point_w` rigidly attached to link `link`:
/// `[ṗ; ω_link] = J [v_root; ω_root; q̇]`, all in the world frame (rows 0..3 linear, 3..6 angular;
/// columns 0..3 root linear velocity, 3..6 root angular velocity, then one per generalized joint).
pub fn point_jacobian(
    model: &RobotModel,
    poses: &[Isometry3<f64>],
    link: usize,
    point_w: &Vector3<f64>,
) -> DMatrix<f64> {
    let n = model.dof();
    let mut jac = DMatrix::zeros(6, 6 + n);
    let root = poses[0].translation.vector;
    let r = point_w - root;
    for k in 0..3 {
        jac[(k, k)] = 1.0;
        jac[(3 + k, 3 + k)] = 1.0;
    }
    // v = ω × r  →  columns of -[r]×
    jac[(0, 4)] = r.z;
    jac[(0, 5)] = -r.y;
    jac[(1, 3)] = -r.z;
    jac[(1, 5)] = r.x;
    jac[(2, 3)] = r.y;
    jac[(2, 4)] = -r.x;
    let mut l = link;
    while let Some(ji) = model.links[l].parent_joint {
        let j = &model.joints[ji];
        if let Some(i) = j.dof {
            let frame = &poses[j.child];
            let axis_w = frame.rotation * j.axis;
            match j.kind {
                JointKind::Prismatic => {
                    jac.fixed_view_mut::<3, 1>(0, 6 + i).copy_from(&axis_w);
                }
                _ => {
                    let lin = axis_w.cross(&(point_w - frame.translation.vector));
                    jac.fixed_view_mut::<3, 1>(0, 6 + i).copy_from(&lin);
                    jac.fixed_view_mut::<3, 1>(3, 6 + i).copy_from(&axis_w);
                }
            }
        }
        l = j.parent;
    }
    jac
}
