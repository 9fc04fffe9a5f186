//! The built-in Unitree G1 (23 DoF, wrists locked): the project's URDF (`robot/g1_23dof.urdf`)
//! and its actuation/tracking config (`robot/g1_23dof.toml`), both compiled into the binary.

use std::sync::OnceLock;

use serde::{Deserialize, Serialize};

use crate::model::RobotModel;
use crate::urdf::load_urdf_str;
use crate::RobotError;

/// Number of controlled joints n of the G1 in VMS.
pub const G1_DOF: usize = 23;

/// The 23-DoF joint order used everywhere inside VMS (PBHC / ASAP / GMT order):
/// 29-DoF indices 0–18 then 22–25.
pub const G1_JOINT_NAMES: [&str; G1_DOF] = [
    "left_hip_pitch_joint",
    "left_hip_roll_joint",
    "left_hip_yaw_joint",
    "left_knee_joint",
    "left_ankle_pitch_joint",
    "left_ankle_roll_joint",
    "right_hip_pitch_joint",
    "right_hip_roll_joint",
    "right_hip_yaw_joint",
    "right_knee_joint",
    "right_ankle_pitch_joint",
    "right_ankle_roll_joint",
    "waist_yaw_joint",
    "waist_roll_joint",
    "waist_pitch_joint",
    "left_shoulder_pitch_joint",
    "left_shoulder_roll_joint",
    "left_shoulder_yaw_joint",
    "left_elbow_joint",
    "right_shoulder_pitch_joint",
    "right_shoulder_roll_joint",
    "right_shoulder_yaw_joint",
    "right_elbow_joint",
];

/// The six wrist joints that 29-DoF sources carry and VMS drops (29-DoF indices 19–21, 26–28).
pub const G1_WRIST_JOINT_NAMES: [&str; 6] = [
    "left_wrist_roll_joint",
    "left_wrist_pitch_joint",
    "left_wrist_yaw_joint",
    "right_wrist_roll_joint",
    "right_wrist_pitch_joint",
    "right_wrist_yaw_joint",
];

/// For each of the 23 VMS joints, its column in the 29-DoF Unitree/MJCF order
/// (LAFAN1-G1 CSV columns 7..36 minus 7).
pub const G1_29_TO_23: [usize; G1_DOF] = [
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 22, 23, 24, 25,
];

/// For each of the 23 VMS joints, its column in the 29-DoF Isaac Lab articulation order
/// (breadth-first over the tree), used by BeyondMimic `.npz` files.
pub const G1_ISAACLAB29_TO_23: [usize; G1_DOF] = [
    0, 3, 6, 9, 13, 17, 1, 4, 7, 10, 14, 18, 2, 5, 8, 11, 15, 19, 21, 12, 16, 20, 22,
];

/// The G1 URDF (23 DoF, wrists locked) the project simulates and exports policies for.
pub const G1_URDF: &str = include_str!("../g1_23dof.urdf");
const G1_CONFIG: &str = include_str!("../g1_23dof.toml");

/// Per-joint actuation: default pose q_default [rad], PD gains kp [N m/rad], kd [N m s/rad], armature [kg m²].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointActuation {
    pub name: String,
    pub default_pos: f64,
    pub kp: f64,
    pub kd: f64,
    pub armature: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KeybodySpec {
    pub name: String,
    pub link: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FeetSpec {
    pub left: String,
    pub right: String,
}

/// The config beside the URDF (`g1_23dof.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct G1Config {
    /// Action scale: q* = q_default + scale · a.
    pub action_scale: f64,
    /// Root height used when a robot is spawned in its default pose [m].
    pub root_init_height: f64,
    pub joint: Vec<JointActuation>,
    pub keybody: Vec<KeybodySpec>,
    pub feet: FeetSpec,
}

/// A keybody k ∈ K: a named tracking frame fixed to a link.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Keybody {
    pub name: String,
    pub link: usize,
}

/// The robot VMS controls: kinematic model in the 23-DoF order plus its config.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    pub model: RobotModel,
    pub config: G1Config,
    /// Keybodies K in config order (head, hands, elbows, knees, ankles).
    pub keybodies: Vec<Keybody>,
    /// Foot (contact) links [left, right].
    pub feet: [usize; 2],
}

impl Robot {
    /// The built-in G1 (parsed once).
    pub fn g1() -> &'static Robot {
        static G1: OnceLock<Robot> = OnceLock::new();
        G1.get_or_init(|| {
            Robot::from_strs(
                G1_URDF,
                "robot/g1_23dof.urdf",
                G1_CONFIG,
                "robot/g1_23dof.toml",
            )
            .expect("built-in G1 description is valid")
        })
    }

    /// The URDF text of the built-in G1.
    pub fn g1_urdf() -> &'static str {
        G1_URDF
    }

    /// Builds a robot from URDF and config text (names the sources in errors).
    pub fn from_strs(
        urdf: &str,
        urdf_origin: &str,
        config: &str,
        config_origin: &str,
    ) -> Result<Robot, RobotError> {
        let cfg_err = |message: String| RobotError::Config {
            origin: config_origin.to_string(),
            message,
        };
        let config: G1Config = toml::from_str(config).map_err(|e| cfg_err(e.to_string()))?;
        let names: Vec<&str> = config.joint.iter().map(|j| j.name.as_str()).collect();
        if names != G1_JOINT_NAMES {
            return Err(cfg_err(format!(
                "joints must be the 23 VMS joints in order {G1_JOINT_NAMES:?}, found {names:?}"
            )));
        }
        for j in &config.joint {
            for (field, v) in [
                ("default_pos", j.default_pos),
                ("kp", j.kp),
                ("kd", j.kd),
                ("armature", j.armature),
            ] {
                if !v.is_finite() || (field != "default_pos" && v < 0.0) {
                    return Err(cfg_err(format!(
                        "joint `{}`: field `{field}` = {v} is not a finite non-negative number",
                        j.name
                    )));
                }
            }
        }
        let model = load_urdf_str(urdf, urdf_origin)?.with_dof_order(&G1_JOINT_NAMES)?;
        for (j, a) in config.joint.iter().enumerate() {
            let lim = model.dof_joint(j).limit;
            if a.default_pos < lim.lower || a.default_pos > lim.upper {
                return Err(cfg_err(format!(
                    "joint `{}`: default_pos {} outside limits [{}, {}]",
                    a.name, a.default_pos, lim.lower, lim.upper
                )));
            }
        }
        let keybodies = config
            .keybody
            .iter()
            .map(|k| {
                model
                    .link_index(&k.link)
                    .map(|link| Keybody {
                        name: k.name.clone(),
                        link,
                    })
                    .ok_or_else(|| {
                        cfg_err(format!("keybody `{}`: unknown link `{}`", k.name, k.link))
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let foot = |n: &str| {
            model
                .link_index(n)
                .ok_or_else(|| cfg_err(format!("feet: unknown link `{n}`")))
        };
        let feet = [foot(&config.feet.left)?, foot(&config.feet.right)?];
        Ok(Robot {
            model,
            config,
            keybodies,
            feet,
        })
    }

    /// q_default, the default joint pose.
    pub fn default_pose(&self) -> [f64; G1_DOF] {
        std::array::from_fn(|i| self.config.joint[i].default_pos)
    }

    /// Lower and upper joint position limits.
    pub fn joint_limits(&self) -> ([f64; G1_DOF], [f64; G1_DOF]) {
        (
            std::array::from_fn(|i| self.model.dof_joint(i).limit.lower),
            std::array::from_fn(|i| self.model.dof_joint(i).limit.upper),
        )
    }

    /// Jacobian J_k (6 × (6 + 23)) of keybody `k` at FK `poses`: `[ṗ_k; ω_k] = J_k [v; ω; q̇]`
    /// (see [`crate::point_jacobian`]).
    pub fn keybody_jacobian(
        &self,
        poses: &[nalgebra::Isometry3<f64>],
        k: usize,
    ) -> nalgebra::DMatrix<f64> {
        let link = self.keybodies[k].link;
        crate::kinematics::point_jacobian(&self.model, poses, link, &poses[link].translation.vector)
    }

    pub fn keybody_names(&self) -> Vec<&str> {
        self.keybodies.iter().map(|k| k.name.as_str()).collect()
    }
}
