//! Left–right symmetry of the G1 and its observations (issue 30's lever; rsl_rl's symmetry
//! module): the mirror in the pelvis's sagittal (x–z) plane, M = diag(1, −1, 1), as signed
//! permutations y_i = s_i · x_{π(i)} of the joint vector and of the critic's observation row.
//!
//! Joints: left and right swap; roll and yaw angles change sign (the waist's too), pitch angles
//! and the knees and elbows keep theirs. Root-frame vectors: a position or linear velocity
//! v ↦ M v = (x, −y, z), an angular velocity ω ↦ −M ω = (−x, y, −z). A rotation R ↦ M R M; its
//! 6-D representation [R e_x, R e_y] ↦ [M c₀, −M c₁]. Keybodies swap left and right. In the
//! privileged block friction, mass and height stay, the motor strengths swap, the default-pose
//! offsets mirror as joints and the two foot contacts swap.

use crate::obs::{Layout, ObsLayouts, ROT6D};
use crate::{ConfigError, G1_DOF};

/// y_i = sign_i · x_{index_i}.
#[derive(Debug, Clone, PartialEq)]
pub struct SignedPermutation {
    pub index: Vec<usize>,
    pub sign: Vec<f32>,
}

impl SignedPermutation {
    fn identity(n: usize) -> SignedPermutation {
        SignedPermutation {
            index: (0..n).collect(),
            sign: vec![1.0; n],
        }
    }

    pub fn len(&self) -> usize {
        self.index.len()
    }

    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    /// Appends the mirror of every `len()`-value row of `rows` to `out`.
    pub fn apply_rows(&self, rows: &[f32], out: &mut Vec<f32>) {
        let n = self.len();
        out.reserve(rows.len());
        for row in rows.chunks_exact(n) {
            out.extend(self.index.iter().zip(&self.sign).map(|(&i, &s)| s * row[i]));
        }
    }

    /// Appends `block` shifted by `offset` (a field's map placed in a row).
    fn extend(&mut self, block: &SignedPermutation, offset: usize) {
        self.index.extend(block.index.iter().map(|i| i + offset));
        self.sign.extend_from_slice(&block.sign);
    }

    /// `inner` applied to each of `n` consecutive items of `inner.len()` values, the items
    /// reordered by `items` (item k of the result is the mirror of item `items[k]`).
    fn per_item(inner: &SignedPermutation, items: &[usize]) -> SignedPermutation {
        let d = inner.len();
        let mut p = SignedPermutation {
            index: Vec::new(),
            sign: Vec::new(),
        };
        for &k in items {
            p.extend(inner, k * d);
        }
        p
    }
}

/// The G1's 23 joints in their order: left leg (hip pitch, roll, yaw, knee, ankle pitch, roll),
/// right leg, waist (yaw, roll, pitch), left arm (shoulder pitch, roll, yaw, elbow), right arm.
/// (`vms-sim` tests it against the robot's joint names.)
pub fn g1_joint_mirror() -> SignedPermutation {
    let leg = [1.0, -1.0, -1.0, 1.0, 1.0, -1.0];
    let arm = [1.0, -1.0, -1.0, 1.0];
    let mut p = SignedPermutation {
        index: Vec::with_capacity(G1_DOF),
        sign: Vec::with_capacity(G1_DOF),
    };
    for (i, s) in leg.iter().enumerate() {
        p.index.push(6 + i);
        p.sign.push(*s);
    }
    for (i, s) in leg.iter().enumerate() {
        p.index.push(i);
        p.sign.push(*s);
    }
    p.index.extend([12, 13, 14]);
    p.sign.extend([-1.0, -1.0, 1.0]);
    for (i, s) in arm.iter().enumerate() {
        p.index.push(19 + i);
        p.sign.push(*s);
    }
    for (i, s) in arm.iter().enumerate() {
        p.index.push(15 + i);
        p.sign.push(*s);
    }
    p
}

/// The mirror of the G1's keybodies (head, left/right hand, elbow, knee, ankle): a permutation.
pub fn g1_keybody_mirror(keybodies: usize) -> Result<Vec<usize>, ConfigError> {
    if keybodies != 9 {
        return Err(ConfigError::new(
            "ppo.symmetry",
            format!("the G1's mirror knows its 9 keybodies, the layout has {keybodies}"),
        ));
    }
    Ok(vec![0, 2, 1, 4, 3, 6, 5, 8, 7])
}

fn polar() -> SignedPermutation {
    SignedPermutation {
        index: vec![0, 1, 2],
        sign: vec![1.0, -1.0, 1.0],
    }
}

fn axial() -> SignedPermutation {
    SignedPermutation {
        index: vec![0, 1, 2],
        sign: vec![-1.0, 1.0, -1.0],
    }
}

fn rot6d() -> SignedPermutation {
    SignedPermutation {
        index: (0..ROT6D).collect(),
        sign: vec![1.0, -1.0, 1.0, -1.0, 1.0, -1.0],
    }
}

/// The mirror of one observation field, by its name (a goal's `t+h/` prefix dropped).
fn field_mirror(name: &str, dim: usize, keybodies: &[usize]) -> Result<SignedPermutation, String> {
    let base = name.rsplit('/').next().unwrap_or(name);
    let joints = g1_joint_mirror();
    let p = match base {
        "q" | "q_vel" | "last_action" | "q_ref" | "q_vel_ref" | "default_pos_offset" => joints,
        "motor_strength" => SignedPermutation {
            sign: vec![1.0; G1_DOF],
            ..joints
        },
        "root_lin_vel" | "root_pos_error" => polar(),
        "root_ang_vel" => axial(),
        "root_rot_error6d" => rot6d(),
        "keybody_pos" | "keybody_pos_ref" => SignedPermutation::per_item(&polar(), keybodies),
        "keybody_rot6d" | "keybody_rot6d_ref" => SignedPermutation::per_item(&rot6d(), keybodies),
        "friction" | "base_mass_offset" | "root_height" => SignedPermutation::identity(dim),
        "foot_contact" => SignedPermutation {
            index: vec![1, 0],
            sign: vec![1.0, 1.0],
        },
        other => return Err(format!("no mirror for the observation field `{other}`")),
    };
    if p.len() != dim {
        return Err(format!(
            "field `{name}` has {dim} values, its mirror {}",
            p.len()
        ));
    }
    Ok(p)
}

fn layout_mirror(
    layout: &Layout,
    keybodies: &[usize],
    row: &mut SignedPermutation,
) -> Result<(), ConfigError> {
    let offset = row.len();
    for f in &layout.fields {
        let p = field_mirror(&f.name, f.dim, keybodies)
            .map_err(|m| ConfigError::new("ppo.symmetry", m))?;
        row.extend(&p, offset + f.offset);
    }
    Ok(())
}

/// The mirror of a critic row [s_tea, g_tea, privileged] (its first `teacher_dim()` values are
/// the actor row's mirror).
pub fn critic_mirror(layouts: &ObsLayouts) -> Result<SignedPermutation, ConfigError> {
    let keybodies = g1_keybody_mirror(layouts.params.keybodies)?;
    let mut row = SignedPermutation {
        index: Vec::new(),
        sign: Vec::new(),
    };
    for l in [
        &layouts.teacher_state,
        &layouts.teacher_goal,
        &layouts.critic_privileged,
    ] {
        layout_mirror(l, &keybodies, &mut row)?;
    }
    Ok(row)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::obs::LayoutParams;

    fn involution(p: &SignedPermutation) {
        let x: Vec<f32> = (0..p.len()).map(|i| i as f32 + 1.0).collect();
        let mut y = Vec::new();
        p.apply_rows(&x, &mut y);
        let mut z = Vec::new();
        p.apply_rows(&y, &mut z);
        assert_eq!(x, z, "mirroring twice is the identity");
        let mut seen = p.index.clone();
        seen.sort();
        assert_eq!(seen, (0..p.len()).collect::<Vec<_>>(), "a permutation");
    }

    #[test]
    fn every_mirror_is_a_signed_permutation_and_its_own_inverse() {
        involution(&g1_joint_mirror());
        let l = ObsLayouts::new(LayoutParams {
            horizon: 5,
            history: 10,
            keybodies: 9,
        });
        let c = critic_mirror(&l).unwrap();
        assert_eq!(c.len(), l.critic_dim());
        involution(&c);
        // Left hip roll ↔ −right hip roll; the waist's pitch stays.
        let j = g1_joint_mirror();
        assert_eq!((j.index[1], j.sign[1]), (7, -1.0));
        assert_eq!((j.index[14], j.sign[14]), (14, 1.0));
        assert!(critic_mirror(&ObsLayouts::new(LayoutParams {
            keybodies: 7,
            ..l.params
        }))
        .is_err());
    }
}
