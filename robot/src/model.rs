//! The kinematic tree as plain data: links (inertia, collision primitives) and joints (origin,
//! axis, limits), in topological order so that every parent comes before its children.

use nalgebra::{Isometry3, Matrix3, Vector3};

/// Mass properties of one link, in the link frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Inertial {
    /// Mass m [kg].
    pub mass: f64,
    /// Centre of mass c in the link frame [m].
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, expressed in the link frame [kg m²]
    /// (the URDF's inertial `rpy` is already applied: I_link = R I Rᵀ).
    pub inertia: Matrix3<f64>,
}

impl Default for Inertial {
    fn default() -> Self {
        Self {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }
}

/// A collision primitive. Capsules and cylinders run along their local z axis.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    Sphere {
        radius: f64,
    },
    /// `length` is the distance between the two hemisphere centres.
    Capsule {
        radius: f64,
        length: f64,
    },
    Cylinder {
        radius: f64,
        length: f64,
    },
    /// Full side lengths.
    Box {
        size: Vector3<f64>,
    },
    /// A mesh reference (public URDFs); it has no geometry inside VMS.
    Mesh {
        filename: String,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Collision {
    /// Pose of the shape in the link frame.
    pub origin: Isometry3<f64>,
    pub shape: Shape,
}

impl Collision {
    /// Lowest world z of this primitive when its link is at `link_pose` (meshes: the origin).
    pub fn lowest_z(&self, link_pose: &Isometry3<f64>) -> f64 {
        let pose = link_pose * self.origin;
        let c = pose.translation.vector;
        let r = pose.rotation.to_rotation_matrix();
        let m = r.matrix();
        match &self.shape {
            Shape::Sphere { radius } => c.z - radius,
            Shape::Capsule { radius, length } => c.z - (m[(2, 2)] * length * 0.5).abs() - radius,
            Shape::Cylinder { radius, length } => {
                let az = m[(2, 2)];
                let radial = (1.0 - az * az).max(0.0).sqrt();
                c.z - (az * length * 0.5).abs() - radial * radius
            }
            Shape::Box { size } => {
                let h = size * 0.5;
                c.z - (m[(2, 0)].abs() * h.x + m[(2, 1)].abs() * h.y + m[(2, 2)].abs() * h.z)
            }
            Shape::Mesh { .. } => c.z,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    pub name: String,
    pub inertial: Inertial,
    pub collisions: Vec<Collision>,
    /// The joint whose child this link is (`None` for the root).
    pub parent_joint: Option<usize>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
}

impl JointKind {
    pub fn is_movable(self) -> bool {
        !matches!(self, JointKind::Fixed)
    }
}

/// Joint limits as the URDF gives them: position [rad or m], effort [N m], velocity [rad/s].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimit {
    pub lower: f64,
    pub upper: f64,
    pub effort: f64,
    pub velocity: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    /// Index of the parent link.
    pub parent: usize,
    /// Index of the child link.
    pub child: usize,
    /// Pose of the joint frame in the parent link frame (the URDF `origin`).
    pub origin: Isometry3<f64>,
    /// Unit axis in the joint frame.
    pub axis: Vector3<f64>,
    pub limit: JointLimit,
    /// Position of this joint in the generalized coordinates q (movable joints only).
    pub dof: Option<usize>,
}

/// A robot as a tree of links rooted at a floating base (`links[0]`).
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    pub name: String,
    /// Topological order: `links[0]` is the root; a parent always comes before its children.
    pub links: Vec<Link>,
    /// Ordered like `links[1..]`: joint `j` has child link `j + 1`.
    pub joints: Vec<Joint>,
    /// `dof_joints[i]` is the joint index of generalized coordinate q_i.
    pub dof_joints: Vec<usize>,
}

impl RobotModel {
    /// Number of generalized joint coordinates n (the floating root adds 6 more).
    pub fn dof(&self) -> usize {
        self.dof_joints.len()
    }

    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    pub fn link(&self, name: &str) -> Result<usize, crate::RobotError> {
        self.link_index(name)
            .ok_or_else(|| crate::RobotError::UnknownLink(name.to_string()))
    }

    /// Names of the generalized coordinates, in q order.
    pub fn dof_names(&self) -> Vec<&str> {
        self.dof_joints
            .iter()
            .map(|&j| self.joints[j].name.as_str())
            .collect()
    }

    /// The joint of generalized coordinate `i`.
    pub fn dof_joint(&self, i: usize) -> &Joint {
        &self.joints[self.dof_joints[i]]
    }

    /// Total mass Σ m [kg].
    pub fn total_mass(&self) -> f64 {
        self.links.iter().map(|l| l.inertial.mass).sum()
    }

    /// Reorders the generalized coordinates to `names` (every movable joint exactly once).
    pub fn with_dof_order(mut self, names: &[&str]) -> Result<Self, crate::RobotError> {
        let movable = self.joints.iter().filter(|j| j.kind.is_movable()).count();
        if names.len() != movable {
            return Err(crate::RobotError::DofMismatch {
                expected: movable,
                found: names.len(),
            });
        }
        let mut order = Vec::with_capacity(names.len());
        for n in names {
            let j = self
                .joint_index(n)
                .ok_or_else(|| crate::RobotError::UnknownJoint(n.to_string()))?;
            if !self.joints[j].kind.is_movable() {
                return Err(crate::RobotError::UnknownJoint(format!("{n} (fixed)")));
            }
            order.push(j);
        }
        for j in &mut self.joints {
            j.dof = None;
        }
        for (i, &j) in order.iter().enumerate() {
            self.joints[j].dof = Some(i);
        }
        self.dof_joints = order;
        Ok(self)
    }

    /// Indices of the links on the path from the root to `link` (inclusive), root first.
    pub fn chain(&self, link: usize) -> Vec<usize> {
        let mut path = vec![link];
        let mut l = link;
        while let Some(j) = self.links[l].parent_joint {
            l = self.joints[j].parent;
            path.push(l);
        }
        path.reverse();
        path
    }
}
