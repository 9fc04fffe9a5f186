//! The built-in procedural motion set: physically plausible G1 clips generated from the robot
//! model so that a fresh machine has data with no download. Each clip is planned as a pelvis
//! trajectory, two foot (ankle-roll frame) trajectories with contact flags, and upper-body joint
//! curves; the leg joints come from the project's IK (`vms_robot::ik`) so that stance feet stay
//! exactly planted and flat on the ground.

use std::f64::consts::PI;
use std::path::Path;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use vms_robot::ik::{self, IkOptions, IkTarget};
use vms_robot::{forward_kinematics, Robot, RobotError, G1_DOF};

use crate::clip::{MotionClip, MotionFormat, POLICY_FPS};
use crate::import::from_clip;
use crate::loaded::LoadedMotion;

/// What a built-in clip does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Stand,
    Squat,
    ArmWave,
    ArmSwing,
    TorsoTwist,
    WeightShift,
    MarchInPlace,
    WalkForward,
    TurnInPlace,
    Kick,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BuiltinSpec {
    pub name: &'static str,
    pub kind: Kind,
    /// Duration [s].
    pub duration: f64,
    /// Both feet stay planted for the whole clip (the CoM must stay over the support region).
    pub is_static: bool,
}

const CATALOG: [BuiltinSpec; 10] = [
    BuiltinSpec {
        name: "stand",
        kind: Kind::Stand,
        duration: 6.0,
        is_static: true,
    },
    BuiltinSpec {
        name: "squat",
        kind: Kind::Squat,
        duration: 8.0,
        is_static: true,
    },
    BuiltinSpec {
        name: "arm_wave",
        kind: Kind::ArmWave,
        duration: 8.0,
        is_static: true,
    },
    BuiltinSpec {
        name: "arm_swing",
        kind: Kind::ArmSwing,
        duration: 8.0,
        is_static: true,
    },
    BuiltinSpec {
        name: "torso_twist",
        kind: Kind::TorsoTwist,
        duration: 8.0,
        is_static: true,
    },
    BuiltinSpec {
        name: "weight_shift",
        kind: Kind::WeightShift,
        duration: 8.0,
        is_static: true,
    },
    BuiltinSpec {
        name: "march_in_place",
        kind: Kind::MarchInPlace,
        duration: 10.0,
        is_static: false,
    },
    BuiltinSpec {
        name: "walk_forward",
        kind: Kind::WalkForward,
        duration: 10.4,
        is_static: false,
    },
    BuiltinSpec {
        name: "turn_in_place",
        kind: Kind::TurnInPlace,
        duration: 10.4,
        is_static: false,
    },
    BuiltinSpec {
        name: "kick",
        kind: Kind::Kick,
        duration: 6.0,
        is_static: false,
    },
];

/// The built-in clips.
pub fn catalog() -> &'static [BuiltinSpec] {
    &CATALOG
}

/// A name that is not one of the built-in clips.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown built-in motion `{name}` (one of: {})", catalog().iter().map(|s| s.name).collect::<Vec<_>>().join(", "))]
pub struct UnknownBuiltin {
    pub name: String,
}

/// The built-in clip called `name` (as in `builtin:NAME`).
pub fn find(name: &str) -> Result<&'static BuiltinSpec, UnknownBuiltin> {
    catalog()
        .iter()
        .find(|s| s.name == name)
        .ok_or_else(|| UnknownBuiltin { name: name.into() })
}

/// Height of the sole (box bottom) below the ankle-roll frame [m].
fn sole_depth(robot: &Robot) -> f64 {
    let foot = &robot.model.links[robot.feet[0]];
    foot.collisions
        .iter()
        .map(|c| -c.lowest_z(&Isometry3::identity()))
        .fold(0.0, f64::max)
}

/// Standing geometry from the model at its default pose.
struct Stance {
    /// Pelvis height with both soles on the ground at the default pose [m].
    height: f64,
    /// Ankle frame position in the pelvis frame at the default pose, per foot.
    foot: [Vector3<f64>; 2],
    sole: f64,
}

impl Stance {
    fn new(robot: &Robot) -> Stance {
        let poses = forward_kinematics(&robot.model, &Isometry3::identity(), &robot.default_pose())
            .expect("23 joints");
        let foot = [
            poses[robot.feet[0]].translation.vector,
            poses[robot.feet[1]].translation.vector,
        ];
        let sole = sole_depth(robot);
        Stance {
            height: -foot[0].z + sole,
            foot,
            sole,
        }
    }
}

/// 3s² − 2s³ on [0, 1], clamped.
fn smooth(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// A 0 → 1 → 0 envelope that eases in over the first and out over the last `edge` seconds.
fn envelope(t: f64, duration: f64, edge: f64) -> f64 {
    smooth(t / edge).min(smooth((duration - t) / edge))
}

/// A planar foot placement: ankle position on the ground plane and yaw.
#[derive(Debug, Clone, Copy)]
struct Place {
    x: f64,
    y: f64,
    yaw: f64,
}

/// One footstep: the `swing` foot (0 left, 1 right) moves `from` → `to` during [t0, t0 + dur].
#[derive(Debug, Clone, Copy)]
struct Step {
    swing: usize,
    t0: f64,
    dur: f64,
    from: Place,
    to: Place,
    lift: f64,
    /// Kick: the foot goes out and back to `from` with this forward reach [m] instead of stepping.
    kick: Option<f64>,
}

/// What the plan asks for at one instant.
struct FramePlan {
    pelvis: Isometry3<f64>,
    feet: [Isometry3<f64>; 2],
    contacts: [bool; 2],
    /// Joints 12..23: waist yaw/roll/pitch, left arm (4), right arm (4).
    upper: [f64; 11],
}

fn default_upper(robot: &Robot) -> [f64; 11] {
    let d = robot.default_pose();
    std::array::from_fn(|i| d[12 + i])
}

/// Footstep timing: weight shift 25 %, swing 50 %, settle 25 % of each step.
const SHIFT: f64 = 0.25;

struct Gait {
    start: [Place; 2],
    steps: Vec<Step>,
    /// How far the pelvis moves toward the stance foot during a swing (fraction of the half stance width).
    shift: f64,
}

impl Gait {
    fn feet(&self, t: f64, st: &Stance) -> ([Isometry3<f64>; 2], [bool; 2]) {
        let mut place = self.start;
        let mut z = [0.0; 2];
        let mut contact = [true; 2];
        let mut extra = [Vector3::zeros(); 2];
        for s in &self.steps {
            let (a, b) = (s.t0 + SHIFT * s.dur, s.t0 + (1.0 - SHIFT) * s.dur);
            if t >= b {
                place[s.swing] = s.to;
            } else if t > a {
                let u = (t - a) / (b - a);
                contact[s.swing] = false;
                match s.kick {
                    None => {
                        let k = smooth(u);
                        place[s.swing] = Place {
                            x: s.from.x + k * (s.to.x - s.from.x),
                            y: s.from.y + k * (s.to.y - s.from.y),
                            yaw: s.from.yaw + k * (s.to.yaw - s.from.yaw),
                        };
                        z[s.swing] = s.lift * (PI * u).sin();
                    }
                    Some(reach) => {
                        let e = (PI * u).sin();
                        let fwd = Vector3::new(s.from.yaw.cos(), s.from.yaw.sin(), 0.0);
                        extra[s.swing] = fwd * reach * e * e;
                        z[s.swing] = s.lift * e;
                    }
                }
            }
        }
        let pose = |i: usize| {
            let p = place[i];
            Isometry3::from_parts(
                Translation3::from(Vector3::new(p.x, p.y, st.sole + z[i]) + extra[i]),
                UnitQuaternion::from_euler_angles(0.0, 0.0, p.yaw),
            )
        };
        ([pose(0), pose(1)], contact)
    }

    /// Lateral weight w ∈ [−1, 1] toward the stance foot (+1: over the left foot).
    fn weight(&self, t: f64) -> f64 {
        for s in &self.steps {
            if t >= s.t0 && t <= s.t0 + s.dur {
                let u = (t - s.t0) / s.dur;
                let w = smooth(u / SHIFT).min(smooth((1.0 - u) / SHIFT));
                return if s.swing == 1 { w } else { -w };
            }
        }
        0.0
    }

    /// Progress of the current swing for arm counter-swing: +1 right leg forward, −1 left.
    fn swing_phase(&self, t: f64) -> f64 {
        for s in &self.steps {
            if t >= s.t0 && t <= s.t0 + s.dur && s.kick.is_none() {
                let u = (t - s.t0) / s.dur;
                let k = (PI * u).sin();
                return if s.swing == 1 { k } else { -k };
            }
        }
        0.0
    }

    fn pelvis(&self, t: f64, feet: &[Isometry3<f64>; 2], height: f64) -> Isometry3<f64> {
        let (l, r) = (feet[0].translation.vector, feet[1].translation.vector);
        let mid = (l + r) * 0.5;
        let w = self.weight(t) * self.shift;
        let toward = if w >= 0.0 { l } else { r };
        let xy = mid + (toward - mid) * w.abs();
        let (yl, yr) = (
            feet[0].rotation.euler_angles().2,
            feet[1].rotation.euler_angles().2,
        );
        let yaw = (yl + yr) * 0.5;
        Isometry3::from_parts(
            Translation3::new(xy.x, xy.y, height),
            UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
        )
    }
}

fn standing_places(st: &Stance) -> [Place; 2] {
    [
        Place {
            x: st.foot[0].x,
            y: st.foot[0].y,
            yaw: 0.0,
        },
        Place {
            x: st.foot[1].x,
            y: st.foot[1].y,
            yaw: 0.0,
        },
    ]
}

fn gait_for(kind: Kind, st: &Stance, duration: f64) -> Option<Gait> {
    let start = standing_places(st);
    let mut steps = Vec::new();
    let mut cur = start;
    let (t_begin, t_end) = (1.0, duration - 1.0);
    match kind {
        Kind::MarchInPlace => {
            let dur = 1.0;
            let n = ((t_end - t_begin) / dur).floor() as usize;
            for i in 0..n {
                let sw = (i + 1) % 2; // right foot first
                steps.push(Step {
                    swing: sw,
                    t0: t_begin + i as f64 * dur,
                    dur,
                    from: cur[sw],
                    to: cur[sw],
                    lift: 0.08,
                    kick: None,
                });
            }
            Some(Gait {
                start,
                steps,
                shift: 0.75,
            })
        }
        Kind::WalkForward => {
            let (dur, len) = (0.8, 0.12);
            let n = ((t_end - t_begin) / dur).floor() as usize;
            for i in 0..n {
                let sw = (i + 1) % 2;
                let other = cur[1 - sw];
                // advance one step length past the other foot; the last step closes the feet together
                let x = if i + 1 == n { other.x } else { other.x + len };
                let to = Place {
                    x,
                    y: start[sw].y,
                    yaw: 0.0,
                };
                steps.push(Step {
                    swing: sw,
                    t0: t_begin + i as f64 * dur,
                    dur,
                    from: cur[sw],
                    to,
                    lift: 0.06,
                    kick: None,
                });
                cur[sw] = to;
            }
            Some(Gait {
                start,
                steps,
                shift: 0.75,
            })
        }
        Kind::TurnInPlace => {
            let dur = 0.8;
            let dyaw = PI / 12.0;
            let n = ((t_end - t_begin) / dur).floor() as usize;
            let n = n - n % 2; // whole left+right pairs so the feet end together
            let mut yaw = 0.0;
            for i in 0..n {
                let sw = i % 2; // left foot leads a left (counter-clockwise) turn
                if sw == 0 {
                    yaw += dyaw;
                }
                let (c, s) = (yaw.cos(), yaw.sin());
                let p = st.foot[sw];
                let to = Place {
                    x: c * p.x - s * p.y,
                    y: s * p.x + c * p.y,
                    yaw,
                };
                steps.push(Step {
                    swing: sw,
                    t0: t_begin + i as f64 * dur,
                    dur,
                    from: cur[sw],
                    to,
                    lift: 0.05,
                    kick: None,
                });
                cur[sw] = to;
            }
            Some(Gait {
                start,
                steps,
                shift: 0.6,
            })
        }
        Kind::Kick => {
            let dur = 3.0;
            steps.push(Step {
                swing: 1,
                t0: 1.5,
                dur,
                from: cur[1],
                to: cur[1],
                lift: 0.22,
                kick: Some(0.3),
            });
            Some(Gait {
                start,
                steps,
                shift: 0.95,
            })
        }
        _ => None,
    }
}

fn plan(spec: &BuiltinSpec, robot: &Robot, st: &Stance, gait: Option<&Gait>, t: f64) -> FramePlan {
    let d = spec.duration;
    let mut up = default_upper(robot);
    let places = standing_places(st);
    let flat = |p: Place| {
        Isometry3::from_parts(
            Translation3::new(p.x, p.y, st.sole),
            UnitQuaternion::from_euler_angles(0.0, 0.0, p.yaw),
        )
    };
    let planted = [flat(places[0]), flat(places[1])];
    let pelvis_at = |x: f64, y: f64, z: f64| {
        Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::identity())
    };
    let standing = |pelvis: Isometry3<f64>, upper: [f64; 11]| FramePlan {
        pelvis,
        feet: planted,
        contacts: [true; 2],
        upper,
    };
    let env = envelope(t, d, 1.0);
    let h = st.height;
    match spec.kind {
        Kind::Stand => {
            let b = 0.004 * (1.0 - (2.0 * PI * t / 3.0).cos()) * 0.5;
            standing(pelvis_at(0.0, 0.0, h - b), up)
        }
        Kind::Squat => {
            let s = (1.0 - (2.0 * PI * t / 4.0).cos()) * 0.5 * env;
            up[3] = 0.2 - 0.9 * s;
            up[7] = 0.2 - 0.9 * s;
            up[14 - 12] = 0.15 * s; // lean the torso forward a little
            standing(pelvis_at(-0.04 * s, 0.0, h - 0.2 * s), up)
        }
        Kind::ArmWave => {
            let e = env;
            up[8] = -0.2 - 1.3 * e; // right shoulder roll: arm out and up
            up[9] = 0.0;
            up[10] = 0.9 + 0.45 * e * (2.0 * PI * 1.25 * t).sin(); // right elbow waves
            up[7] = 0.2 - 0.6 * e;
            standing(pelvis_at(0.0, 0.0, h), up)
        }
        Kind::ArmSwing => {
            let s = (2.0 * PI * t / 1.6).sin() * env;
            up[3] = 0.2 + 0.7 * s;
            up[7] = 0.2 - 0.7 * s;
            up[6] = 0.9 - 0.3 * s;
            up[10] = 0.9 + 0.3 * s;
            standing(pelvis_at(0.0, 0.0, h), up)
        }
        Kind::TorsoTwist => {
            let s = (2.0 * PI * t / 4.0).sin() * env;
            up[0] = 0.7 * s;
            up[4] = 0.2 + 0.4 * env;
            up[8] = -0.2 - 0.4 * env;
            standing(pelvis_at(0.0, 0.0, h - 0.01 * env), up)
        }
        Kind::WeightShift => {
            let s = (2.0 * PI * t / 4.0).sin() * env;
            up[1] = -0.08 * s; // waist roll keeps the torso upright over the shifted pelvis
            standing(pelvis_at(0.0, 0.06 * s, h - 0.02 * env), up)
        }
        Kind::MarchInPlace | Kind::WalkForward | Kind::TurnInPlace | Kind::Kick => {
            let g = gait.expect("stepping motions have a gait");
            let (feet, contacts) = g.feet(t, st);
            let crouch = if spec.kind == Kind::Kick { 0.04 } else { 0.03 };
            let pelvis = g.pelvis(t, &feet, h - crouch * env);
            let ph = g.swing_phase(t);
            up[3] = 0.2 + 0.35 * ph; // left arm swings with the right leg
            up[7] = 0.2 - 0.35 * ph;
            if spec.kind == Kind::Kick {
                let w = g.weight(t).abs();
                up[4] = 0.2 + 0.5 * w; // arms out for balance
                up[8] = -0.2 - 0.5 * w;
                up[2] = -0.1 * w; // lean back a little
            }
            FramePlan {
                pelvis,
                feet,
                contacts,
                upper: up,
            }
        }
    }
}

/// Generates one built-in clip at 50 Hz.
pub fn generate(spec: &BuiltinSpec, robot: &Robot) -> Result<MotionClip, RobotError> {
    let st = Stance::new(robot);
    let gait = gait_for(spec.kind, &st, spec.duration);
    let frames = (spec.duration * POLICY_FPS).round() as usize + 1;
    let mut q = robot.default_pose();
    let opts = IkOptions {
        max_iterations: 60,
        damping: 1e-5,
        tolerance: 1e-11,
        free_root: false,
        active: Some((0..12).collect()),
    };
    let mut clip = MotionClip {
        name: spec.name.to_string(),
        fps: POLICY_FPS,
        root_pos: Vec::new(),
        root_rot: Vec::new(),
        q: Vec::new(),
        contacts: Some(Vec::new()),
    };
    for i in 0..frames {
        let t = i as f64 / POLICY_FPS;
        let p = plan(spec, robot, &st, gait.as_ref(), t);
        q[12..].copy_from_slice(&p.upper);
        let mut root = p.pelvis;
        let targets: Vec<IkTarget> = (0..2)
            .map(|f| {
                let mut t = IkTarget::pose(robot.feet[f], &p.feet[f]);
                if !p.contacts[f] {
                    t.rotation_weight = 0.2; // a swinging foot may tilt where the ankle cannot keep it flat
                }
                t
            })
            .collect();
        ik::solve(&robot.model, &mut root, &mut q, &targets, &opts)?;
        let poses = forward_kinematics(&robot.model, &root, &q)?;
        for f in 0..2 {
            let got = &poses[robot.feet[f]];
            let ep = (got.translation.vector - p.feet[f].translation.vector).norm();
            let er = got.rotation.angle_to(&p.feet[f].rotation);
            let (tol_p, tol_r) = if p.contacts[f] {
                (1e-6, 1e-6)
            } else {
                (5e-3, 0.5)
            };
            if ep > tol_p || er > tol_r {
                return Err(RobotError::Ik(format!("{}: frame {i}: foot {f} not reachable (position error {ep:.2e} m, rotation error {er:.2e} rad)", spec.name)));
            }
        }
        clip.root_pos.push(root.translation.vector);
        clip.root_rot.push(root.rotation);
        clip.q.push(q);
        clip.contacts.as_mut().expect("set above").push(p.contacts);
    }
    debug_assert!(clip.q.iter().all(|q| q.len() == G1_DOF));
    Ok(clip)
}

/// A generated clip with its derived tracks and physical checks, ready for a dataset.
pub fn to_loaded(clip: MotionClip, robot: &Robot) -> LoadedMotion {
    let frames = clip.frames();
    let name = format!("builtin:{}", clip.name);
    from_clip(
        Path::new(&name),
        MotionFormat::Builtin,
        POLICY_FPS,
        frames,
        G1_DOF,
        clip,
        Vec::new(),
        robot,
    )
}

/// Every built-in clip.
pub fn generate_all(robot: &Robot) -> Result<Vec<MotionClip>, RobotError> {
    catalog().iter().map(|s| generate(s, robot)).collect()
}
