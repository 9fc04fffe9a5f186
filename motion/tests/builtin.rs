//! The built-in procedural motions are feasible for the G1: within joint limits, stance feet
//! planted (no penetration, no sliding), and for the static clips the CoM stays over the feet.

use nalgebra::{Isometry3, Point3, Translation3, Vector2};
use vms_motion::builtin::{catalog, generate};
use vms_robot::{center_of_mass, forward_kinematics, Robot, Shape};

/// Convex hull (Andrew's monotone chain), counter-clockwise.
fn hull(mut pts: Vec<Vector2<f64>>) -> Vec<Vector2<f64>> {
    pts.sort_by(|a, b| {
        a.x.partial_cmp(&b.x)
            .unwrap()
            .then(a.y.partial_cmp(&b.y).unwrap())
    });
    let cross = |o: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>| {
        (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
    };
    let mut h: Vec<Vector2<f64>> = Vec::new();
    for pass in 0..2 {
        let start = h.len();
        let iter: Box<dyn Iterator<Item = &Vector2<f64>>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for p in iter {
            while h.len() >= start + 2 && cross(&h[h.len() - 2], &h[h.len() - 1], p) <= 0.0 {
                h.pop();
            }
            h.push(*p);
        }
        h.pop();
    }
    h
}

/// Signed distance inside a CCW convex polygon (positive inside).
fn inside_margin(poly: &[Vector2<f64>], p: &Vector2<f64>) -> f64 {
    (0..poly.len())
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            let e = b - a;
            (e.x * (p.y - a.y) - e.y * (p.x - a.x)) / e.norm()
        })
        .fold(f64::INFINITY, f64::min)
}

fn sole_corners(robot: &Robot, foot_pose: &Isometry3<f64>) -> Vec<Vector2<f64>> {
    let foot = &robot.model.links[robot.feet[0]];
    let c = &foot.collisions[0];
    let Shape::Box { size } = c.shape else {
        panic!("box sole")
    };
    let h = size * 0.5;
    let mut out = Vec::new();
    for (sx, sy) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
        let p = foot_pose * c.origin * Point3::new(sx * h.x, sy * h.y, -h.z);
        out.push(Vector2::new(p.x, p.y));
    }
    out
}

#[test]
fn catalog_covers_the_required_skills() {
    let names: Vec<&str> = catalog().iter().map(|s| s.name).collect();
    assert!(names.len() >= 8);
    for n in [
        "stand",
        "squat",
        "arm_wave",
        "arm_swing",
        "torso_twist",
        "weight_shift",
        "march_in_place",
        "walk_forward",
        "turn_in_place",
        "kick",
    ] {
        assert!(names.contains(&n), "missing {n}");
    }
}

#[test]
fn builtin_clips_are_feasible() {
    let robot = Robot::g1();
    let (lo, hi) = robot.joint_limits();
    for spec in catalog() {
        let clip = generate(spec, robot).unwrap();
        let d = clip.duration();
        assert!((5.0..=20.0).contains(&d), "{}: {d} s", spec.name);
        assert_eq!(clip.fps, 50.0);
        let contacts = clip.contacts.as_ref().unwrap();
        let mut prev: Option<[Isometry3<f64>; 2]> = None;
        let mut min_margin = f64::INFINITY;
        let mut lifted = 0;
        for t in 0..clip.frames() {
            for j in 0..23 {
                assert!(
                    clip.q[t][j] >= lo[j] - 1e-9 && clip.q[t][j] <= hi[j] + 1e-9,
                    "{} frame {t} joint {j}",
                    spec.name
                );
            }
            let root =
                Isometry3::from_parts(Translation3::from(clip.root_pos[t]), clip.root_rot[t]);
            let poses = forward_kinematics(&robot.model, &root, &clip.q[t]).unwrap();
            let feet = [poses[robot.feet[0]], poses[robot.feet[1]]];
            for f in 0..2 {
                let low = robot.model.links[robot.feet[f]].collisions[0].lowest_z(&feet[f]);
                assert!(
                    low > -0.005,
                    "{} frame {t} foot {f} penetrates: {low}",
                    spec.name
                );
                if contacts[t][f] {
                    assert!(
                        low < 0.005,
                        "{} frame {t}: stance foot {f} is {low} m above the ground",
                        spec.name
                    );
                    if let Some(p) = &prev {
                        if contacts[t - 1][f] {
                            let slide =
                                (feet[f].translation.vector - p[f].translation.vector).norm();
                            assert!(
                                slide < 0.005,
                                "{} frame {t} foot {f} slides {slide} m",
                                spec.name
                            );
                        }
                    }
                } else {
                    lifted += 1;
                }
            }
            if spec.is_static {
                assert!(contacts[t][0] && contacts[t][1]);
                let mut corners = sole_corners(robot, &feet[0]);
                corners.extend(sole_corners(robot, &feet[1]));
                let com = center_of_mass(&robot.model, &poses);
                min_margin =
                    min_margin.min(inside_margin(&hull(corners), &Vector2::new(com.x, com.y)));
            }
            prev = Some(feet);
        }
        if spec.is_static {
            assert!(
                min_margin > 0.01,
                "{}: CoM leaves the support region (margin {min_margin} m)",
                spec.name
            );
        } else {
            assert!(
                lifted > 0,
                "{}: a stepping motion must lift a foot",
                spec.name
            );
        }
    }
}

#[test]
fn walk_moves_forward_and_turn_turns() {
    let robot = Robot::g1();
    let by = |n: &str| generate(catalog().iter().find(|s| s.name == n).unwrap(), robot).unwrap();
    let walk = by("walk_forward");
    let dx = walk.root_pos.last().unwrap().x - walk.root_pos[0].x;
    assert!(dx > 0.8, "walked {dx} m");
    let turn = by("turn_in_place");
    let yaw = turn.root_rot.last().unwrap().euler_angles().2 - turn.root_rot[0].euler_angles().2;
    assert!(yaw.abs() > 1.0, "turned {yaw} rad");
    let kick = by("kick");
    let peak = kick.q.iter().map(|q| -q[6]).fold(f64::MIN, f64::max); // right hip pitch flexion
    assert!(peak > 0.6, "kick hip flexion {peak}");
}
