//! Tree-sparse LᵀL factorization of the joint-space inertia matrix H (Featherstone, *Rigid Body
//! Dynamics Algorithms*, §6.5): with the DoFs numbered parents first, H_ij ≠ 0 only where j is an
//! ancestor of i, the factor L has the same pattern (no fill-in), and H = LᵀL costs
//! Σ depth² instead of n³/6. The solves with L and Lᵀ walk the parent array λ; a vector supported
//! on one branch (a contact Jacobian row) stays on it under L⁻ᵀ.

#![allow(clippy::needless_range_loop)]

/// Generalized velocities of the G1: the floating base (ω, v_O) and the 23 joints.
pub const NV: usize = 29;

/// No parent.
pub const ROOT: usize = usize::MAX;

/// The floating base's DoFs (ω, v_O): the first six, each the parent of the next; every other
/// DoF has DoF 5 among its ancestors.
pub const BASE: usize = 6;

/// H (lower triangle) before [`TreeFactor::factor`], L after.
#[derive(Debug, Clone)]
pub struct TreeFactor {
    /// λ(i): the parent DoF of DoF i (`ROOT` for DoF 0), λ(i) < i.
    pub parent: [usize; NV],
    /// Row-major lower triangle; only the entries (i, j), j an ancestor of i or i itself, are
    /// read or written.
    pub l: [[f64; NV]; NV],
    /// 1 / L_ii after [`TreeFactor::factor`]: the factor and its solves multiply by it instead
    /// of dividing by L_ii (one division per DoF; a division's latency was on the solves'
    /// dependent chain).
    pub inv: [f64; NV],
}

impl TreeFactor {
    pub fn new(parent: [usize; NV]) -> TreeFactor {
        debug_assert!(parent.iter().enumerate().all(|(i, &p)| p == ROOT || p < i));
        debug_assert!((0..BASE).all(|i| parent[i] == i.checked_sub(1).unwrap_or(ROOT)));
        debug_assert!((BASE..NV).all(|i| parent[i] >= BASE - 1 && parent[i] != ROOT));
        TreeFactor {
            parent,
            l: [[0.0; NV]; NV],
            inv: [0.0; NV],
        }
    }

    /// H = LᵀL in place. `Err(i)` where the pivot of DoF i is not positive (H not positive
    /// definite: a body without mass).
    ///
    /// Every joint's ancestors end in the six base DoFs, stored contiguously: a joint row's
    /// base part is updated as one fixed run of six (the same operations on every entry, in the
    /// same order, as the walk over the parent array).
    #[inline(always)]
    pub fn factor(&mut self) -> Result<(), usize> {
        let lam = &self.parent;
        let l = &mut self.l;
        for k in (0..NV).rev() {
            let hkk = l[k][k];
            if !(hkk > 0.0 && hkk.is_finite()) {
                return Err(k);
            }
            let a = hkk.sqrt();
            l[k][k] = a;
            let inv = 1.0 / a;
            self.inv[k] = inv;
            if k < BASE {
                let mut i = lam[k];
                while i != ROOT {
                    l[k][i] *= inv;
                    i = lam[i];
                }
                let mut i = lam[k];
                while i != ROOT {
                    let lki = l[k][i];
                    let mut j = i;
                    while j != ROOT {
                        l[i][j] -= lki * l[k][j];
                        j = lam[j];
                    }
                    i = lam[i];
                }
                continue;
            }
            let mut i = lam[k];
            while i >= BASE {
                l[k][i] *= inv;
                i = lam[i];
            }
            for j in 0..BASE {
                l[k][j] *= inv;
            }
            let lk = l[k];
            // The joint ancestors i: their joint ancestors by the walk, then the base run.
            let mut i = lam[k];
            while i >= BASE {
                let lki = lk[i];
                let row = &mut l[i];
                let mut j = i;
                while j >= BASE {
                    row[j] -= lki * lk[j];
                    j = lam[j];
                }
                for j in 0..BASE {
                    row[j] -= lki * lk[j];
                }
                i = lam[i];
            }
            // The base ancestors: the lower triangle of the base block.
            for i in (0..BASE).rev() {
                let lki = lk[i];
                for j in (0..=i).rev() {
                    l[i][j] -= lki * lk[j];
                }
            }
        }
        Ok(())
    }

    /// x ← L⁻ᵀ x for an x that is zero outside the ancestors of DoF `from` (inclusive).
    #[inline(always)]
    pub fn solve_lt_from(&self, x: &mut [f64; NV], from: usize) {
        let mut i = from;
        while i != ROOT {
            self.back_substitute(x, i);
            i = self.parent[i];
        }
    }

    /// x ← L⁻ᵀ x.
    #[inline(always)]
    pub fn solve_lt(&self, x: &mut [f64; NV]) {
        for i in (0..NV).rev() {
            self.back_substitute(x, i);
        }
    }

    /// One column of Lᵀ z = x, after every descendant of i: z_i = x_i / L_ii, then x_j −= L_ij z_i
    /// for each ancestor j (a joint's base ancestors as one run of six).
    #[inline(always)]
    fn back_substitute(&self, x: &mut [f64; NV], i: usize) {
        x[i] *= self.inv[i];
        let xi = x[i];
        let row = &self.l[i];
        let mut j = self.parent[i];
        if i >= BASE {
            while j >= BASE {
                x[j] -= row[j] * xi;
                j = self.parent[j];
            }
            for j in 0..BASE {
                x[j] -= row[j] * xi;
            }
            return;
        }
        while j != ROOT {
            x[j] -= row[j] * xi;
            j = self.parent[j];
        }
    }

    /// x ← L⁻¹ x.
    #[inline(always)]
    pub fn solve_l(&self, x: &mut [f64; NV]) {
        for i in 0..NV {
            let row = &self.l[i];
            let mut s = x[i];
            let mut j = self.parent[i];
            while j != ROOT && j >= BASE {
                s -= row[j] * x[j];
                j = self.parent[j];
            }
            // The base ancestors, in the walk's order (5, 4, …, 0).
            for j in (0..j.wrapping_add(1).min(BASE)).rev() {
                s -= row[j] * x[j];
            }
            x[i] = s * self.inv[i];
        }
    }

    /// x ← H⁻¹ x (after `factor`).
    #[inline(always)]
    pub fn solve(&self, x: &mut [f64; NV]) {
        self.solve_lt(x);
        self.solve_l(x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tree: a 6-chain base with three branches of different lengths.
    fn parents() -> [usize; NV] {
        let mut p = [ROOT; NV];
        for (i, pi) in p.iter_mut().enumerate().skip(1) {
            *pi = match i {
                1..=6 => i - 1,
                7 | 15 | 22 => 5,
                _ => i - 1,
            };
        }
        p
    }

    fn ancestors(p: &[usize; NV], i: usize) -> Vec<usize> {
        let mut v = vec![i];
        let mut j = p[i];
        while j != ROOT {
            v.push(j);
            j = p[j];
        }
        v
    }

    /// H = Σ_b s_b s_bᵀ-like sum with the tree pattern: H_ij = Σ over common descendants.
    fn tree_matrix(p: &[usize; NV]) -> [[f64; NV]; NV] {
        let mut h = [[0.0; NV]; NV];
        for k in 0..NV {
            let anc = ancestors(p, k);
            let w: Vec<f64> = anc
                .iter()
                .map(|&a| 1.0 + ((a * 7 + k) % 5) as f64 * 0.3)
                .collect();
            for (x, &i) in anc.iter().enumerate() {
                for (y, &j) in anc.iter().enumerate() {
                    h[i][j] += w[x] * w[y];
                }
            }
            h[k][k] += 0.5;
        }
        h
    }

    /// The test tree's H, and a factor holding it (before `factor`).
    fn loaded() -> ([usize; NV], [[f64; NV]; NV], TreeFactor) {
        let p = parents();
        let h = tree_matrix(&p);
        let mut f = TreeFactor::new(p);
        for i in 0..NV {
            for j in ancestors(&p, i) {
                f.l[i][j] = h[i][j];
            }
        }
        (p, h, f)
    }

    #[test]
    fn solve_matches_the_dense_product() {
        let (p, h, mut f) = loaded();
        f.factor().expect("positive definite");
        let b: [f64; NV] = std::array::from_fn(|i| ((i * 13) % 7) as f64 - 3.0);
        let mut x = b;
        f.solve(&mut x);
        for i in 0..NV {
            let hx: f64 = (0..NV).map(|j| h[i][j] * x[j]).sum();
            assert!((hx - b[i]).abs() < 1e-9, "row {i}: {hx} vs {}", b[i]);
        }
        // A branch-supported vector: the path solve equals the full one and stays on the branch.
        let from = 20;
        let anc = ancestors(&p, from);
        let mut y = [0.0; NV];
        for &a in &anc {
            y[a] = 1.0 + a as f64;
        }
        let mut full = y;
        f.solve_lt(&mut full);
        f.solve_lt_from(&mut y, from);
        for i in 0..NV {
            assert!((full[i] - y[i]).abs() < 1e-12);
            if !anc.contains(&i) {
                assert_eq!(y[i], 0.0);
            }
        }
    }

    /// The factor and solves as dense loops over an ancestor mask (each entry updated by the
    /// same operations in the same order as the tree walk: k descending; a row's ancestors
    /// nearest first).
    fn masked(f: &mut TreeFactor, b: &mut [f64; NV]) {
        let p = f.parent;
        let mut anc = [[false; NV]; NV];
        for i in 0..NV {
            for a in ancestors(&p, i).into_iter().skip(1) {
                anc[i][a] = true;
            }
        }
        let l = &mut f.l;
        for k in (0..NV).rev() {
            let a = l[k][k].sqrt();
            l[k][k] = a;
            let inv = 1.0 / a;
            for i in (0..k).rev().filter(|&i| anc[k][i]) {
                l[k][i] *= inv;
            }
            for i in (0..k).rev().filter(|&i| anc[k][i]) {
                let lki = l[k][i];
                for j in (0..=i).rev().filter(|&j| j == i || anc[i][j]) {
                    l[i][j] -= lki * l[k][j];
                }
            }
        }
        for i in (0..NV).rev() {
            b[i] *= 1.0 / l[i][i];
            for j in (0..i).rev().filter(|&j| anc[i][j]) {
                b[j] -= l[i][j] * b[i];
            }
        }
        for i in 0..NV {
            let mut s = b[i];
            for j in (0..i).rev().filter(|&j| anc[i][j]) {
                s -= l[i][j] * b[j];
            }
            b[i] = s * (1.0 / l[i][i]);
        }
    }

    #[test]
    fn the_base_runs_give_the_walks_factor_and_solves_bit_for_bit() {
        let (p, _, mut f) = loaded();
        let mut reference = f.clone();
        let b: [f64; NV] = std::array::from_fn(|i| ((i * 17) % 11) as f64 * 0.37 - 1.9);
        let (mut x, mut y) = (b, b);
        masked(&mut reference, &mut y);
        f.factor().expect("positive definite");
        f.solve(&mut x);
        for i in 0..NV {
            for j in ancestors(&p, i) {
                assert_eq!(
                    f.l[i][j].to_bits(),
                    reference.l[i][j].to_bits(),
                    "L[{i}][{j}]"
                );
            }
            assert_eq!(x[i].to_bits(), y[i].to_bits(), "x[{i}]");
        }
    }

    #[test]
    fn a_massless_dof_is_refused() {
        let mut f = TreeFactor::new(parents());
        assert_eq!(f.factor(), Err(NV - 1));
    }
}
