//! Projected Gauss–Seidel on the contact and joint-limit impulses: find λ with
//! u = w + A λ (A = J H⁻¹ Jᵀ, the Delassus matrix; w = J ν_free) such that every normal and limit
//! row has u ≥ b, λ ≥ 0 and λ (u − b) = 0, and every contact's tangential impulse λ_t minimizes
//! the sliding velocity inside the friction disk ‖λ_t‖ ≤ μ λ_n (Coulomb).

/// The impulse problem of one step. Rows: `contacts` blocks of three (normal, tangent x,
/// tangent y), then the one-sided limit rows.
#[derive(Debug, Clone, Default)]
pub struct Problem {
    /// Number of rows.
    pub n: usize,
    /// Delassus matrix A, row-major n × n (the first n² entries).
    pub a: Vec<f64>,
    /// Free velocity of each row w = J ν_free.
    pub w: Vec<f64>,
    /// Lower bound b of a normal or limit row's velocity (0 for tangent rows).
    pub b: Vec<f64>,
    /// Friction coefficient μ of each contact.
    pub mu: Vec<f64>,
    pub contacts: usize,
    /// Row velocities u = w + Aλ during a solve (scratch).
    pub u: Vec<f64>,
    /// 1 / A_rr during a solve (scratch): a sweep multiplies instead of dividing, off the
    /// dependent chain of row updates.
    pub inv_diag: Vec<f64>,
}

impl Problem {
    /// Empties the problem; `a` keeps its storage (the next problem writes every entry it reads).
    pub fn clear(&mut self) {
        self.n = 0;
        self.w.clear();
        self.b.clear();
        self.mu.clear();
        self.contacts = 0;
    }

    /// Runs up to `sweeps` sweeps from the warm start in `lambda`; stops early when no impulse
    /// changes by more than `tol` [N s]. Returns the sweeps done. A must be symmetric: the row
    /// velocities u = w + Aλ are kept up to date by adding column r of A (= row r) times each
    /// change of λ_r, so reading a row's velocity costs nothing and the update is a vectorizable
    /// axpy instead of a dot product.
    #[inline(always)]
    pub fn solve(&mut self, lambda: &mut [f64], sweeps: usize, tol: f64) -> usize {
        debug_assert_eq!(lambda.len(), self.n);
        let n = self.n;
        let u = &mut self.u;
        u.clear();
        u.extend_from_slice(&self.w[..n]);
        for (c, &l) in lambda.iter().enumerate() {
            if l != 0.0 {
                axpy(u, &self.a[c * n..(c + 1) * n], l);
            }
        }
        let a = &self.a;
        let inv = &mut self.inv_diag;
        inv.clear();
        inv.extend((0..n).map(|r| 1.0 / a[r * n + r]));
        let inv = &*inv;
        // λ_r ← value, and u follows.
        let set = |u: &mut [f64], lambda: &mut [f64], r: usize, value: f64| {
            let d = value - lambda[r];
            if d != 0.0 {
                axpy(u, &a[r * n..(r + 1) * n], d);
                lambda[r] = value;
            }
        };
        for sweep in 1..=sweeps {
            let mut change: f64 = 0.0;
            for c in 0..self.contacts {
                let (rn, rx, ry) = (3 * c, 3 * c + 1, 3 * c + 2);
                // The block's own velocities follow each change inside it (u_x after λ_n's,
                // u_y after λ_n's and the unprojected λ_x's); the other rows get the three
                // changes at once, in one pass over u.
                let (old_n, old_x, old_y) = (lambda[rn], lambda[rx], lambda[ry]);
                let ln = (old_n + (self.b[rn] - u[rn]) * inv[rn]).max(0.0);
                change = change.max((ln - old_n).abs());
                let dn = ln - old_n;
                let ux = u[rx] + a[rx * n + rn] * dn;
                let lx = old_x - ux * inv[rx];
                let uy = u[ry] + a[ry * n + rn] * dn + a[ry * n + rx] * (lx - old_x);
                let ly = old_y - uy * inv[ry];
                // Project onto the friction disk ‖λ_t‖ ≤ μ λ_n.
                let (mut lx, mut ly) = (lx, ly);
                let r = (lx * lx + ly * ly).sqrt();
                let cap = self.mu[c] * ln;
                if r > cap {
                    let s = if r > 0.0 { cap / r } else { 0.0 };
                    lx *= s;
                    ly *= s;
                }
                change = change.max((lx - old_x).abs()).max((ly - old_y).abs());
                let (dx, dy) = (lx - old_x, ly - old_y);
                if dn != 0.0 || dx != 0.0 || dy != 0.0 {
                    let (an, ax, ay) = (
                        &a[rn * n..(rn + 1) * n],
                        &a[rx * n..(rx + 1) * n],
                        &a[ry * n..(ry + 1) * n],
                    );
                    for (((u, an), ax), ay) in u.iter_mut().zip(an).zip(ax).zip(ay) {
                        *u += an * dn + ax * dx + ay * dy;
                    }
                    lambda[rn] = ln;
                    lambda[rx] = lx;
                    lambda[ry] = ly;
                }
            }
            for r in 3 * self.contacts..n {
                let l = (lambda[r] + (self.b[r] - u[r]) * inv[r]).max(0.0);
                change = change.max((l - lambda[r]).abs());
                set(u, lambda, r, l);
            }
            if change <= tol {
                return sweep;
            }
        }
        sweeps
    }
}

/// y ← y + s x.
#[inline(always)]
fn axpy(y: &mut [f64], x: &[f64], s: f64) {
    for (y, x) in y.iter_mut().zip(x) {
        *y += s * x;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_resting_point_mass_gets_its_weight_and_no_more() {
        // A 2 kg point on the ground, free velocity after gravity −g dt, friction μ = 0.5,
        // sliding along x at 0.1 m/s: the normal impulse cancels the approach, friction is capped.
        let (m, dt) = (2.0, 0.005);
        let mut p = Problem {
            n: 3,
            a: vec![1.0 / m, 0.0, 0.0, 0.0, 1.0 / m, 0.0, 0.0, 0.0, 1.0 / m],
            w: vec![-9.81 * dt, 0.1, 0.0],
            b: vec![0.0, 0.0, 0.0],
            mu: vec![0.5],
            contacts: 1,
            u: Vec::new(),
            inv_diag: Vec::new(),
        };
        let mut l = vec![0.0; 3];
        p.solve(&mut l, 50, 1e-12);
        assert!((l[0] - m * 9.81 * dt).abs() < 1e-12);
        assert!((l[1] + 0.5 * l[0]).abs() < 1e-12, "{l:?}");
        assert!(l[2].abs() < 1e-12);
        // A point leaving the ground gets no impulse.
        let mut q = p.clone();
        q.w[0] = 0.3;
        let mut l = vec![0.0; 3];
        q.solve(&mut l, 50, 1e-12);
        assert_eq!(l, vec![0.0; 3]);
    }

    /// The reference: PGS with every row velocity evaluated afresh as w_r + A_r·λ.
    fn reference_solve(p: &Problem, lambda: &mut [f64], sweeps: usize) {
        let n = p.n;
        let vel = |r: usize, l: &[f64]| -> f64 {
            p.w[r] + (0..n).map(|c| p.a[r * n + c] * l[c]).sum::<f64>()
        };
        for _ in 0..sweeps {
            for c in 0..p.contacts {
                let (rn, rx, ry) = (3 * c, 3 * c + 1, 3 * c + 2);
                let ln = (lambda[rn] + (p.b[rn] - vel(rn, lambda)) / p.a[rn * n + rn]).max(0.0);
                lambda[rn] = ln;
                lambda[rx] -= vel(rx, lambda) / p.a[rx * n + rx];
                let mut ly = lambda[ry] - vel(ry, lambda) / p.a[ry * n + ry];
                let mut lx = lambda[rx];
                let r = (lx * lx + ly * ly).sqrt();
                if r > p.mu[c] * ln {
                    lx *= p.mu[c] * ln / r;
                    ly *= p.mu[c] * ln / r;
                }
                lambda[rx] = lx;
                lambda[ry] = ly;
            }
            for r in 3 * p.contacts..n {
                lambda[r] = (lambda[r] + (p.b[r] - vel(r, lambda)) / p.a[r * n + r]).max(0.0);
            }
        }
    }

    #[test]
    fn kept_velocities_give_the_impulses_of_fresh_ones() {
        // A coupled problem: A = J Jᵀ + εI from a fixed pseudo-random J (5 contacts, 3 limits),
        // some rows approaching, some separating, a warm start on some rows.
        let mut seed = 0x2545_f491_u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let (contacts, n, m) = (5, 18, 29);
        let j: Vec<f64> = (0..n * m).map(|_| rnd()).collect();
        let mut a = vec![0.0; n * n];
        for r in 0..n {
            for c in 0..n {
                a[r * n + c] = (0..m).map(|k| j[r * m + k] * j[c * m + k]).sum::<f64>();
            }
            a[r * n + r] += 1e-3;
        }
        let mut p = Problem {
            n,
            a,
            w: (0..n).map(|_| rnd()).collect(),
            b: (0..n)
                .map(|r| {
                    if r % 3 == 0 || r >= 15 {
                        0.2 * rnd()
                    } else {
                        0.0
                    }
                })
                .collect(),
            mu: vec![0.8; contacts],
            contacts,
            u: Vec::new(),
            inv_diag: Vec::new(),
        };
        let warm: Vec<f64> = (0..n)
            .map(|r| if r % 4 == 0 { rnd().abs() } else { 0.0 })
            .collect();
        for sweeps in [1, 3, 20] {
            let (mut kept, mut fresh) = (warm.clone(), warm.clone());
            p.solve(&mut kept, sweeps, 0.0);
            reference_solve(&p, &mut fresh, sweeps);
            for r in 0..n {
                assert!(
                    (kept[r] - fresh[r]).abs() < 1e-9,
                    "{sweeps} sweeps, row {r}: {kept:?} vs {fresh:?}"
                );
            }
            assert!(
                kept.iter().any(|&l| l > 1e-3),
                "the problem has active rows"
            );
        }
    }
}
