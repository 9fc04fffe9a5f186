//! Inverse kinematics by damped least squares (Levenberg–Marquardt) over stacked link-pose
//! targets: Δx = (JᵀWJ + λ²I)⁻¹ JᵀW e, solved with faer's Cholesky factorization, with joint
//! limits enforced by clamping after every step. The root can be fixed or free.

use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::kinematics::{forward_kinematics_into, point_jacobian};
use crate::model::RobotModel;
use crate::RobotError;

/// A desired world pose for a point fixed to a link (the link origin displaced by `offset`).
#[derive(Debug, Clone)]
pub struct IkTarget {
    pub link: usize,
    /// Point in the link frame whose world position should reach `position`.
    pub offset: Vector3<f64>,
    pub position: Vector3<f64>,
    /// Desired link orientation, if constrained.
    pub rotation: Option<UnitQuaternion<f64>>,
    pub position_weight: f64,
    pub rotation_weight: f64,
}

impl IkTarget {
    /// A full 6-D pose target for a link origin.
    pub fn pose(link: usize, pose: &Isometry3<f64>) -> Self {
        Self {
            link,
            offset: Vector3::zeros(),
            position: pose.translation.vector,
            rotation: Some(pose.rotation),
            position_weight: 1.0,
            rotation_weight: 1.0,
        }
    }
}

#[derive(Debug, Clone)]
pub struct IkOptions {
    pub max_iterations: usize,
    /// λ of the damped least squares.
    pub damping: f64,
    /// Stop when the weighted error norm falls below this.
    pub tolerance: f64,
    /// Optimize the root pose too.
    pub free_root: bool,
    /// Joints (indices into q) the solver may move; `None` = all.
    pub active: Option<Vec<usize>>,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            damping: 1e-4,
            tolerance: 1e-10,
            free_root: false,
            active: None,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkReport {
    pub iterations: usize,
    /// Largest position error over the targets [m].
    pub max_position_error: f64,
    /// Largest rotation error over the targets [rad].
    pub max_rotation_error: f64,
}

/// Solves for q (and the root, if free) in place, starting from the given values.
pub fn solve(
    model: &RobotModel,
    root: &mut Isometry3<f64>,
    q: &mut [f64],
    targets: &[IkTarget],
    options: &IkOptions,
) -> Result<IkReport, RobotError> {
    let n = model.dof();
    if q.len() != n {
        return Err(RobotError::DofMismatch {
            expected: n,
            found: q.len(),
        });
    }
    if targets.iter().any(|t| t.link >= model.links.len()) {
        return Err(RobotError::Ik("target link index out of range".into()));
    }
    let mut cols: Vec<usize> = if options.free_root {
        (0..6).collect()
    } else {
        Vec::new()
    };
    match &options.active {
        Some(a) => {
            if a.iter().any(|&i| i >= n) {
                return Err(RobotError::Ik("active joint index out of range".into()));
            }
            cols.extend(a.iter().map(|&i| 6 + i));
        }
        None => cols.extend(6..6 + n),
    }
    let m = cols.len();
    let rows = 6 * targets.len();
    let mut poses = vec![Isometry3::identity(); model.links.len()];
    let mut report = IkReport {
        iterations: 0,
        max_position_error: f64::INFINITY,
        max_rotation_error: f64::INFINITY,
    };
    for it in 0..=options.max_iterations {
        forward_kinematics_into(model, root, q, &mut poses)?;
        let mut err = vec![0.0; rows];
        let mut jac = Mat::<f64>::zeros(rows, m);
        let (mut max_p, mut max_r) = (0.0f64, 0.0f64);
        for (ti, t) in targets.iter().enumerate() {
            let pose = &poses[t.link];
            let p = pose * nalgebra::Point3::from(t.offset);
            let ep = t.position - p.coords;
            max_p = max_p.max(ep.norm());
            let er = match t.rotation {
                Some(r) => (r * pose.rotation.inverse()).scaled_axis(),
                None => Vector3::zeros(),
            };
            max_r = max_r.max(er.norm());
            let wr = if t.rotation.is_some() {
                t.rotation_weight
            } else {
                0.0
            };
            let j = point_jacobian(model, &poses, t.link, &p.coords);
            for k in 0..3 {
                err[6 * ti + k] = t.position_weight * ep[k];
                err[6 * ti + 3 + k] = wr * er[k];
                for (c, &col) in cols.iter().enumerate() {
                    jac[(6 * ti + k, c)] = t.position_weight * j[(k, col)];
                    jac[(6 * ti + 3 + k, c)] = wr * j[(3 + k, col)];
                }
            }
        }
        report = IkReport {
            iterations: it,
            max_position_error: max_p,
            max_rotation_error: max_r,
        };
        let enorm: f64 = err.iter().map(|e| e * e).sum::<f64>().sqrt();
        if enorm < options.tolerance || it == options.max_iterations {
            break;
        }
        // (JᵀJ + λ²I) Δ = Jᵀe
        let e = Mat::<f64>::from_fn(rows, 1, |i, _| err[i]);
        let mut lhs = jac.transpose() * &jac;
        for d in 0..m {
            lhs[(d, d)] += options.damping * options.damping + 1e-12;
        }
        let rhs = jac.transpose() * &e;
        let llt = lhs.llt(Side::Lower).map_err(|e| {
            RobotError::Ik(format!("normal equations not positive definite: {e:?}"))
        })?;
        let delta = llt.solve(&rhs);
        for (c, &col) in cols.iter().enumerate() {
            let d = delta[(c, 0)];
            if !d.is_finite() {
                return Err(RobotError::Ik("non-finite step".into()));
            }
            if col >= 6 {
                let i = col - 6;
                let lim = model.dof_joint(i).limit;
                q[i] = (q[i] + d).clamp(lim.lower, lim.upper);
            }
        }
        if options.free_root {
            let dv = Vector3::new(delta[(0, 0)], delta[(1, 0)], delta[(2, 0)]);
            let dw = Vector3::new(delta[(3, 0)], delta[(4, 0)], delta[(5, 0)]);
            *root = Isometry3::from_parts(
                Translation3::from(root.translation.vector + dv),
                UnitQuaternion::from_scaled_axis(dw) * root.rotation,
            );
        }
    }
    Ok(report)
}
