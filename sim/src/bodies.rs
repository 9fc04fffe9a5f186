//! The robot as simulated bodies: URDF links joined by fixed joints (wrists, hands, head,
//! sensors, keybody frames) are merged into their movable parent, leaving 24 rigid bodies (the
//! pelvis and one per actuated joint), each with summed mass properties and its collision
//! primitives. Both physics engines build from this one description.

use nalgebra::{Isometry3, Matrix3, Point3, Vector3};
use vms_robot::{Robot, Shape, G1_DOF};

/// A collision primitive attached to a simulated body.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyCollider {
    /// Index of the body in [`BodyTree::bodies`].
    pub body: usize,
    /// Pose of the shape in the body frame.
    pub pose: Isometry3<f64>,
    pub shape: Shape,
}

/// One rigid body: the merged links' mass properties in its frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// URDF link whose frame is this body's frame.
    pub link: usize,
    /// Parent body (`None` for the pelvis).
    pub parent: Option<usize>,
    /// Mass m [kg].
    pub mass: f64,
    /// Centre of mass c in the body frame [m].
    pub com: Vector3<f64>,
    /// Rotational inertia about c, in the body frame [kg m²].
    pub inertia: Matrix3<f64>,
    /// The actuated joint (23-DoF index) that moves this body relative to its parent.
    pub joint: Option<usize>,
    /// Pose of the joint frame in the parent body frame (the child frame at q = 0).
    pub joint_origin: Isometry3<f64>,
    /// Joint axis â in this body's frame (unit).
    pub axis: Vector3<f64>,
}

/// The simulated bodies of a robot, parents before children.
#[derive(Debug, Clone)]
pub struct BodyTree {
    pub bodies: Vec<Body>,
    /// For each of the 23 joints: the body it moves.
    pub joint_body: [usize; G1_DOF],
    /// For each URDF link: the body it was merged into and its pose there.
    pub link_in_body: Vec<(usize, Isometry3<f64>)>,
    pub colliders: Vec<BodyCollider>,
}

impl BodyTree {
    pub fn new(robot: &Robot) -> BodyTree {
        let model = &robot.model;
        let mut link_in_body: Vec<(usize, Isometry3<f64>)> = Vec::with_capacity(model.links.len());
        let mut bodies: Vec<Body> = Vec::new();
        for (li, link) in model.links.iter().enumerate() {
            match link.parent_joint {
                None => {
                    link_in_body.push((bodies.len(), Isometry3::identity()));
                    bodies.push(Body::empty(li, None));
                }
                Some(ji) => {
                    let j = &model.joints[ji];
                    let (pb, pp) = link_in_body[j.parent];
                    if j.kind.is_movable() {
                        link_in_body.push((bodies.len(), Isometry3::identity()));
                        let mut b = Body::empty(li, Some(pb));
                        b.joint_origin = pp * j.origin;
                        b.axis = j.axis.normalize();
                        bodies.push(b);
                    } else {
                        link_in_body.push((pb, pp * j.origin));
                    }
                }
            }
        }
        // Mass properties per body: Σ over merged links (parallel-axis theorem).
        let mut mc = vec![Vector3::zeros(); bodies.len()];
        for (li, link) in model.links.iter().enumerate() {
            let (b, p) = link_in_body[li];
            bodies[b].mass += link.inertial.mass;
            mc[b] += link.inertial.mass * (p * Point3::from(link.inertial.com)).coords;
        }
        for (b, body) in bodies.iter_mut().enumerate() {
            if body.mass > 0.0 {
                body.com = mc[b] / body.mass;
            }
        }
        for (li, link) in model.links.iter().enumerate() {
            let (b, p) = link_in_body[li];
            let r = p.rotation.to_rotation_matrix();
            let d = (p * Point3::from(link.inertial.com)).coords - bodies[b].com;
            let m = link.inertial.mass;
            bodies[b].inertia += r.matrix() * link.inertial.inertia * r.matrix().transpose()
                + m * (Matrix3::identity() * d.norm_squared() - d * d.transpose());
        }
        let mut joint_body = [0usize; G1_DOF];
        for (i, jb) in joint_body.iter_mut().enumerate() {
            let j = model.dof_joint(i);
            *jb = link_in_body[j.child].0;
            bodies[*jb].joint = Some(i);
        }
        let colliders = model
            .links
            .iter()
            .enumerate()
            .flat_map(|(li, link)| {
                let (b, p) = link_in_body[li];
                link.collisions
                    .iter()
                    .filter(|c| !matches!(c.shape, Shape::Mesh { .. }))
                    .map(move |c| BodyCollider {
                        body: b,
                        pose: p * c.origin,
                        shape: c.shape.clone(),
                    })
            })
            .collect();
        BodyTree {
            bodies,
            joint_body,
            link_in_body,
            colliders,
        }
    }

    /// Total mass [kg].
    pub fn mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass).sum()
    }

    /// Mass, centre of mass and inertia of the pelvis with `delta` [kg] added (base-mass
    /// randomization): the inertia scales with the mass, which never drops below 10 % of its
    /// nominal value.
    pub fn base_mass_with_offset(&self, delta: f64) -> (f64, Vector3<f64>, Matrix3<f64>) {
        let b = &self.bodies[0];
        let m = (b.mass + delta).max(0.1 * b.mass);
        (m, b.com, b.inertia * (m / b.mass))
    }
}

impl Body {
    fn empty(link: usize, parent: Option<usize>) -> Body {
        Body {
            link,
            parent,
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
            joint: None,
            joint_origin: Isometry3::identity(),
            axis: Vector3::x(),
        }
    }
}
