//! Contact points between the robot's primitives and the ground plane z = 0. Against a plane
//! every primitive the robot uses has an exact, closed-form contact set: a sphere touches at its
//! lowest point, a capsule at the lowest points of its two end spheres, a box at its corners, a
//! cylinder at the lowest rim point of each cap. Points within `margin` above the ground are kept
//! too (speculative contacts: the solver lets them close the gap, no more).

use nalgebra::{Isometry3, Vector3};
use vms_robot::Shape;

/// One candidate contact point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundContact {
    /// World position of the point on the body [m].
    pub point: Vector3<f64>,
    /// Signed distance φ to the ground (negative: penetration) [m].
    pub distance: f64,
    /// Which point of its collider (stable from step to step, for warm starting).
    pub feature: u8,
}

/// Appends the contact points of a primitive at world pose `pose` within `margin` of the ground.
#[inline(always)]
pub fn ground_contacts(
    shape: &Shape,
    pose: &Isometry3<f64>,
    margin: f64,
    out: &mut Vec<GroundContact>,
) {
    let c = pose.translation.vector;
    let mut add = |point: Vector3<f64>, feature: u8| {
        if point.z < margin {
            out.push(GroundContact {
                point,
                distance: point.z,
                feature,
            });
        }
    };
    match shape {
        Shape::Sphere { radius } => add(c - Vector3::z() * *radius, 0),
        Shape::Capsule { radius, length } => {
            let u = pose.rotation * Vector3::z() * (0.5 * length);
            add(c + u - Vector3::z() * *radius, 0);
            add(c - u - Vector3::z() * *radius, 1);
        }
        Shape::Box { size } => {
            let r = pose.rotation.to_rotation_matrix();
            let h = size * 0.5;
            // Only the 8 corners can be lowest against a plane; skip the top four quickly.
            for k in 0..8u8 {
                let s = Vector3::new(
                    if k & 1 == 0 { -h.x } else { h.x },
                    if k & 2 == 0 { -h.y } else { h.y },
                    if k & 4 == 0 { -h.z } else { h.z },
                );
                add(c + r * s, k);
            }
        }
        Shape::Cylinder { radius, length } => {
            let u = pose.rotation * Vector3::z();
            // Lowest rim direction of a cap: −z projected on the cap plane.
            let d = -Vector3::z() + u * u.z;
            let rim = if d.norm() > 1e-9 {
                d.normalize() * *radius
            } else {
                Vector3::zeros()
            };
            add(c + u * (0.5 * length) + rim, 0);
            add(c - u * (0.5 * length) + rim, 1);
        }
        Shape::Mesh { .. } => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn lowest(shape: &Shape, pose: &Isometry3<f64>) -> f64 {
        let mut v = Vec::new();
        ground_contacts(shape, pose, f64::INFINITY, &mut v);
        v.iter().map(|c| c.distance).fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn lowest_points_match_the_model() {
        let shapes = [
            Shape::Sphere { radius: 0.07 },
            Shape::Capsule {
                radius: 0.03,
                length: 0.2,
            },
            Shape::Box {
                size: Vector3::new(0.2, 0.07, 0.02),
            },
            Shape::Cylinder {
                radius: 0.05,
                length: 0.1,
            },
        ];
        for (k, shape) in shapes.iter().enumerate() {
            for t in 0..5 {
                let pose = Isometry3::from_parts(
                    Translation3::new(0.1, -0.3, 0.4),
                    UnitQuaternion::from_euler_angles(0.3 * t as f64, -0.7 + k as f64 * 0.2, 0.5),
                );
                let c = vms_robot::Collision {
                    origin: Isometry3::identity(),
                    shape: shape.clone(),
                };
                let want = c.lowest_z(&pose);
                let got = lowest(shape, &pose);
                assert!((want - got).abs() < 1e-12, "{shape:?}: {got} vs {want}");
            }
        }
    }

    #[test]
    fn a_flat_box_touches_at_four_corners() {
        let pose = Isometry3::translation(0.0, 0.0, 0.01);
        let mut v = Vec::new();
        ground_contacts(
            &Shape::Box {
                size: Vector3::new(0.2, 0.07, 0.02),
            },
            &pose,
            0.005,
            &mut v,
        );
        assert_eq!(v.len(), 4);
        assert!(v.iter().all(|c| c.distance.abs() < 1e-12));
    }
}
