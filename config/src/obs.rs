//! The one observation layout (DESIGN "Contracts"): names, offsets and dimensions of the teacher
//! state and goal, the critic observation and the student state (K-step history) and goal, and a
//! hash of the layout that travels with checkpoints and trajectory chunks.
//!
//! Teacher state  s_tea = [q, q̇, v, ω, p^K, r^K(6D), Δp, Δr(6D), a_{t−1}]     (v, ω, p^K, r^K, Δp in the root frame)
//! Teacher goal   g_tea = [q_ref, q̇_ref, p^K_ref, r^K_ref(6D)] for t+1 … t+H   (keybodies relative to the reference root)
//! Critic         [s_tea, g_tea, privileged]                                   (randomized physics, root height, contacts)
//! Student state  s_stu = [q, q̇, ω, Δr(6D), a] for the last K steps (oldest first)
//! Student goal   g_stu = [q_ref, q̇_ref, r^K_ref(6D)] for t+1 … t+H

use crate::G1_DOF;
use sha2::{Digest, Sha256};

/// One named block of an observation vector.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Field {
    pub name: String,
    pub offset: usize,
    pub dim: usize,
}

/// The layout of one observation vector.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    pub name: &'static str,
    pub fields: Vec<Field>,
}

impl Layout {
    fn new(name: &'static str, blocks: &[(String, usize)]) -> Layout {
        let mut offset = 0;
        let fields = blocks
            .iter()
            .map(|(n, d)| {
                let f = Field {
                    name: n.clone(),
                    offset,
                    dim: *d,
                };
                offset += d;
                f
            })
            .collect();
        Layout { name, fields }
    }
    pub fn dim(&self) -> usize {
        self.fields.last().map(|f| f.offset + f.dim).unwrap_or(0)
    }
    pub fn field(&self, name: &str) -> Option<&Field> {
        self.fields.iter().find(|f| f.name == name)
    }
}

/// Sizes that shape the layouts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LayoutParams {
    /// Future reference frames H in the goals (and the segment-reward window).
    pub horizon: usize,
    /// Past steps K in the student state.
    pub history: usize,
    /// Number of keybodies |K|.
    pub keybodies: usize,
}

/// Every observation layout of the environment and their joint hash.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ObsLayouts {
    pub params: LayoutParams,
    pub teacher_state: Layout,
    pub teacher_goal: Layout,
    pub critic_privileged: Layout,
    pub student_state: Layout,
    pub student_goal: Layout,
}

/// The randomized-physics fields that lead the critic's privileged block, in order: what the
/// history encoder's latent ẑ estimates (friction μ, base-mass offset Δm, motor strength k_τ,
/// default-joint offsets Δq₀).
pub const PHYSICS_FIELDS: [&str; 4] = [
    "friction",
    "base_mass_offset",
    "motor_strength",
    "default_pos_offset",
];

/// The dimension of each of [`PHYSICS_FIELDS`]: one friction, one mass offset, a strength and an
/// offset per joint.
pub const PHYSICS_DIMS: [usize; 4] = [1, 1, G1_DOF, G1_DOF];

/// (name, offset within ẑ, dim) of each physics field, in order.
pub fn physics_fields() -> Vec<(&'static str, usize, usize)> {
    let mut at = 0;
    PHYSICS_FIELDS
        .iter()
        .zip(PHYSICS_DIMS)
        .map(|(n, d)| {
            at += d;
            (*n, at - d, d)
        })
        .collect()
}

/// Dimension of the 6-D rotation representation (first two columns of R, Zhou et al. 2019).
pub const ROT6D: usize = 6;

impl ObsLayouts {
    pub fn new(params: LayoutParams) -> ObsLayouts {
        let n = G1_DOF;
        let k = params.keybodies;
        let teacher_state = Layout::new(
            "teacher_state",
            &[
                ("q".into(), n),
                ("q_vel".into(), n),
                ("root_lin_vel".into(), 3),
                ("root_ang_vel".into(), 3),
                ("keybody_pos".into(), 3 * k),
                ("keybody_rot6d".into(), ROT6D * k),
                ("root_pos_error".into(), 3),
                ("root_rot_error6d".into(), ROT6D),
                ("last_action".into(), n),
            ],
        );
        let mut goal = Vec::new();
        let mut sgoal = Vec::new();
        for h in 1..=params.horizon {
            goal.push((format!("t+{h}/q_ref"), n));
            goal.push((format!("t+{h}/q_vel_ref"), n));
            goal.push((format!("t+{h}/keybody_pos_ref"), 3 * k));
            goal.push((format!("t+{h}/keybody_rot6d_ref"), ROT6D * k));
            sgoal.push((format!("t+{h}/q_ref"), n));
            sgoal.push((format!("t+{h}/q_vel_ref"), n));
            sgoal.push((format!("t+{h}/keybody_rot6d_ref"), ROT6D * k));
        }
        let mut privileged: Vec<(String, usize)> = PHYSICS_FIELDS
            .iter()
            .zip(PHYSICS_DIMS)
            .map(|(f, d)| (f.to_string(), d))
            .collect();
        privileged.extend([("root_height".into(), 1), ("foot_contact".into(), 2)]);
        let critic_privileged = Layout::new("critic_privileged", &privileged);
        let mut hist = Vec::new();
        for s in (0..params.history).rev() {
            let tag = if s == 0 {
                "t".to_string()
            } else {
                format!("t-{s}")
            };
            hist.push((format!("{tag}/q"), n));
            hist.push((format!("{tag}/q_vel"), n));
            hist.push((format!("{tag}/root_ang_vel"), 3));
            hist.push((format!("{tag}/root_rot_error6d"), ROT6D));
            hist.push((format!("{tag}/action"), n));
        }
        ObsLayouts {
            params,
            teacher_state,
            teacher_goal: Layout::new("teacher_goal", &goal),
            critic_privileged,
            student_state: Layout::new("student_state", &hist),
            student_goal: Layout::new("student_goal", &sgoal),
        }
    }

    /// Actor input dimension of the teacher, |s_tea| + |g_tea|.
    pub fn teacher_dim(&self) -> usize {
        self.teacher_state.dim() + self.teacher_goal.dim()
    }
    /// Critic input dimension, |s_tea| + |g_tea| + |privileged|.
    pub fn critic_dim(&self) -> usize {
        self.teacher_dim() + self.critic_privileged.dim()
    }
    /// Student input dimension, |s_stu| + |g_stu|.
    pub fn student_dim(&self) -> usize {
        self.student_state.dim() + self.student_goal.dim()
    }

    /// Proprioceptive features F of one history step ([q, q̇, ω, Δr(6D), a]); the student state
    /// is K of them, oldest first.
    pub fn history_features(&self) -> usize {
        self.student_state.dim() / self.params.history.max(1)
    }
    /// Dimension of the randomized physics [μ, Δm, k_τ, Δq₀] (the first values of the
    /// privileged block, [`PHYSICS_FIELDS`]).
    pub fn physics_dim(&self) -> usize {
        PHYSICS_FIELDS
            .iter()
            .map(|n| self.critic_privileged.field(n).map_or(0, |f| f.dim))
            .sum()
    }

    /// SHA-256 (first 16 hex digits) over every layout's field names, offsets and dims.
    pub fn hash(&self) -> String {
        let mut h = Sha256::new();
        for l in [
            &self.teacher_state,
            &self.teacher_goal,
            &self.critic_privileged,
            &self.student_state,
            &self.student_goal,
        ] {
            h.update(l.name.as_bytes());
            for f in &l.fields {
                h.update(format!("|{}:{}:{}", f.name, f.offset, f.dim).as_bytes());
            }
            h.update(b";");
        }
        h.finalize()
            .iter()
            .take(8)
            .map(|b| format!("{b:02x}"))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_physics_lead_the_privileged_block_and_history_steps_are_whole() {
        let l = ObsLayouts::new(LayoutParams {
            horizon: 5,
            history: 10,
            keybodies: 9,
        });
        // [μ, Δm, k_τ (23), Δq₀ (23)], contiguous from offset 0.
        assert_eq!(l.physics_dim(), 48);
        let mut offset = 0;
        for (n, at, dim) in physics_fields() {
            let f = l.critic_privileged.field(n).unwrap();
            assert_eq!((f.offset, f.dim), (offset, dim), "{n}");
            assert_eq!(at, offset, "{n}");
            offset += f.dim;
        }
        assert_eq!(l.history_features(), 3 * G1_DOF + 3 + ROT6D);
        assert_eq!(l.history_features() * 10, l.student_state.dim());
    }
}
