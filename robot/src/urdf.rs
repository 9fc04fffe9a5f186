//! URDF loading (parsing by the `urdf-rs` crate) into a [`RobotModel`]: resolves the tree,
//! orders links topologically from the root, converts origins, axes, inertias and collision
//! primitives.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

use crate::model::{Collision, Inertial, Joint, JointKind, JointLimit, Link, RobotModel, Shape};
use crate::RobotError;

/// The URDF `origin` (xyz, fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)) as an isometry.
pub fn pose_from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    pose_from_xyz_rpy(*p.xyz, *p.rpy)
}

/// Loads a URDF file.
pub fn load_urdf_file(path: &Path) -> Result<RobotModel, RobotError> {
    let text = std::fs::read_to_string(path).map_err(|source| RobotError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    load_urdf_str(&text, &path.display().to_string())
}

/// Parses URDF text; `origin` names the source in errors.
pub fn load_urdf_str(text: &str, origin: &str) -> Result<RobotModel, RobotError> {
    let urdf = urdf_rs::read_from_string(text).map_err(|e| RobotError::Urdf {
        origin: origin.to_string(),
        message: e.to_string(),
    })?;
    from_urdf(&urdf, origin)
}

fn from_urdf(urdf: &urdf_rs::Robot, origin: &str) -> Result<RobotModel, RobotError> {
    let err = |message: String| RobotError::Urdf {
        origin: origin.to_string(),
        message,
    };
    let by_name: HashMap<&str, usize> = urdf
        .links
        .iter()
        .enumerate()
        .map(|(i, l)| (l.name.as_str(), i))
        .collect();
    if by_name.len() != urdf.links.len() {
        return Err(err("duplicate link names".into()));
    }
    let mut parent_of: HashMap<&str, usize> = HashMap::new();
    let mut children: HashMap<&str, Vec<usize>> = HashMap::new();
    for (ji, j) in urdf.joints.iter().enumerate() {
        for l in [&j.parent.link, &j.child.link] {
            if !by_name.contains_key(l.as_str()) {
                return Err(err(format!("joint `{}` names unknown link `{l}`", j.name)));
            }
        }
        if parent_of.insert(j.child.link.as_str(), ji).is_some() {
            return Err(err(format!(
                "link `{}` has two parent joints",
                j.child.link
            )));
        }
        children.entry(j.parent.link.as_str()).or_default().push(ji);
    }
    let roots: Vec<&str> = urdf
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|n| !parent_of.contains_key(n))
        .collect();
    if roots.len() != 1 {
        return Err(err(format!(
            "expected exactly one root link, found {}: {:?}",
            roots.len(),
            roots
        )));
    }
    // Depth-first from the root, children in file order: parents precede children.
    let mut order_links: Vec<&str> = Vec::new();
    let mut order_joints: Vec<usize> = Vec::new();
    let mut stack = vec![(roots[0], None::<usize>)];
    while let Some((name, via)) = stack.pop() {
        order_links.push(name);
        if let Some(j) = via {
            order_joints.push(j);
        }
        if let Some(ch) = children.get(name) {
            for &ji in ch.iter().rev() {
                stack.push((urdf.joints[ji].child.link.as_str(), Some(ji)));
            }
        }
    }
    if order_links.len() != urdf.links.len() {
        return Err(err(
            "the joints do not connect every link to the root".into()
        ));
    }
    let index: HashMap<&str, usize> = order_links
        .iter()
        .enumerate()
        .map(|(i, n)| (*n, i))
        .collect();
    let mut links = Vec::with_capacity(order_links.len());
    for (i, name) in order_links.iter().enumerate() {
        let l = &urdf.links[by_name[name]];
        let io = pose(&l.inertial.origin);
        let ii = &l.inertial.inertia;
        let i_local = Matrix3::new(
            ii.ixx, ii.ixy, ii.ixz, ii.ixy, ii.iyy, ii.iyz, ii.ixz, ii.iyz, ii.izz,
        );
        let r = io.rotation.to_rotation_matrix();
        let inertial = Inertial {
            mass: l.inertial.mass.value,
            com: io.translation.vector,
            inertia: r.matrix() * i_local * r.matrix().transpose(),
        };
        let collisions = l
            .collision
            .iter()
            .map(|c| Collision {
                origin: pose(&c.origin),
                shape: match &c.geometry {
                    urdf_rs::Geometry::Sphere { radius } => Shape::Sphere { radius: *radius },
                    urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule {
                        radius: *radius,
                        length: *length,
                    },
                    urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
                        radius: *radius,
                        length: *length,
                    },
                    urdf_rs::Geometry::Box { size } => Shape::Box {
                        size: Vector3::from(**size),
                    },
                    urdf_rs::Geometry::Mesh { filename, .. } => Shape::Mesh {
                        filename: filename.clone(),
                    },
                },
            })
            .collect();
        links.push(Link {
            name: name.to_string(),
            inertial,
            collisions,
            parent_joint: if i == 0 { None } else { Some(i - 1) },
        });
    }
    let mut joints = Vec::with_capacity(order_joints.len());
    let mut dof_joints = Vec::new();
    // Generalized coordinates follow the file order of the movable joints.
    let mut movable_file_order: Vec<usize> = Vec::new();
    for (k, &ji) in order_joints.iter().enumerate() {
        let j = &urdf.joints[ji];
        let kind = match j.joint_type {
            urdf_rs::JointType::Revolute => JointKind::Revolute,
            urdf_rs::JointType::Continuous => JointKind::Continuous,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            ref other => {
                return Err(err(format!(
                    "joint `{}`: unsupported type {other:?}",
                    j.name
                )))
            }
        };
        let axis = Vector3::from(*j.axis.xyz);
        let norm = axis.norm();
        if kind.is_movable() && !(norm > 1e-9 && norm.is_finite()) {
            return Err(err(format!("joint `{}`: zero or invalid axis", j.name)));
        }
        let limit = JointLimit {
            lower: if kind == JointKind::Continuous {
                f64::NEG_INFINITY
            } else {
                j.limit.lower
            },
            upper: if kind == JointKind::Continuous {
                f64::INFINITY
            } else {
                j.limit.upper
            },
            effort: j.limit.effort,
            velocity: j.limit.velocity,
        };
        if kind.is_movable() {
            movable_file_order.push(ji);
        }
        joints.push(Joint {
            name: j.name.clone(),
            kind,
            parent: index[j.parent.link.as_str()],
            child: k + 1,
            origin: pose(&j.origin),
            axis: if norm > 0.0 { axis / norm } else { axis },
            limit,
            dof: None,
        });
        debug_assert_eq!(index[j.child.link.as_str()], k + 1);
    }
    for ji in movable_file_order {
        let k = order_joints
            .iter()
            .position(|&o| o == ji)
            .expect("ordered joint");
        joints[k].dof = Some(dof_joints.len());
        dof_joints.push(k);
    }
    Ok(RobotModel {
        name: urdf.name.clone(),
        links,
        joints,
        dof_joints,
    })
}
