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
    /// Delassus matrix A, row-major n × n.
    pub a: Vec<f64>,
    /// Free velocity of each row w = J ν_free.
    pub w: Vec<f64>,
    /// Lower bound b of a normal or limit row's velocity (0 for tangent rows).
    pub b: Vec<f64>,
    /// Friction coefficient μ of each contact.
    pub mu: Vec<f64>,
    pub contacts: usize,
}

impl Problem {
    pub fn clear(&mut self) {
        self.n = 0;
        self.a.clear();
        self.w.clear();
        self.b.clear();
        self.mu.clear();
        self.contacts = 0;
    }

    fn velocity(&self, r: usize, lambda: &[f64]) -> f64 {
        let row = &self.a[r * self.n..(r + 1) * self.n];
        self.w[r] + row.iter().zip(lambda).map(|(a, l)| a * l).sum::<f64>()
    }

    /// Runs up to `sweeps` sweeps from the warm start in `lambda`; stops early when no impulse
    /// changes by more than `tol` [N s]. Returns the sweeps done.
    pub fn solve(&self, lambda: &mut [f64], sweeps: usize, tol: f64) -> usize {
        debug_assert_eq!(lambda.len(), self.n);
        for sweep in 1..=sweeps {
            let mut change: f64 = 0.0;
            for c in 0..self.contacts {
                let (rn, rx, ry) = (3 * c, 3 * c + 1, 3 * c + 2);
                let un = self.velocity(rn, lambda);
                let ln = (lambda[rn] + (self.b[rn] - un) / self.a[rn * self.n + rn]).max(0.0);
                change = change.max((ln - lambda[rn]).abs());
                lambda[rn] = ln;
                let ux = self.velocity(rx, lambda);
                let lx = lambda[rx] - ux / self.a[rx * self.n + rx];
                let old_x = lambda[rx];
                lambda[rx] = lx;
                let uy = self.velocity(ry, lambda);
                let ly = lambda[ry] - uy / self.a[ry * self.n + ry];
                let old_y = lambda[ry];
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
                lambda[rx] = lx;
                lambda[ry] = ly;
            }
            for r in 3 * self.contacts..self.n {
                let u = self.velocity(r, lambda);
                let l = (lambda[r] + (self.b[r] - u) / self.a[r * self.n + r]).max(0.0);
                change = change.max((l - lambda[r]).abs());
                lambda[r] = l;
            }
            if change <= tol {
                return sweep;
            }
        }
        sweeps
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
        let p = Problem {
            n: 3,
            a: vec![1.0 / m, 0.0, 0.0, 0.0, 1.0 / m, 0.0, 0.0, 0.0, 1.0 / m],
            w: vec![-9.81 * dt, 0.1, 0.0],
            b: vec![0.0, 0.0, 0.0],
            mu: vec![0.5],
            contacts: 1,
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
}
