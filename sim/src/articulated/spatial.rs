//! Spatial vectors and inertias (Featherstone, *Rigid Body Dynamics Algorithms*, ch. 2) in world
//! axes about one reference point O (the pelvis origin at the start of the step). A motion
//! vector is (ω, v_O): angular velocity and the velocity of the body-fixed point at O; a force
//! vector is (n_O, f): moment about O and force.

use nalgebra::{Matrix3, Vector3};

/// A spatial motion or force vector, world axes, about the reference point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spatial {
    /// ω (motion) or n_O (force).
    pub ang: Vector3<f64>,
    /// v_O (motion) or f (force).
    pub lin: Vector3<f64>,
}

impl Default for Spatial {
    fn default() -> Self {
        Spatial::ZERO
    }
}

impl Spatial {
    pub const ZERO: Spatial = Spatial {
        ang: Vector3::new(0.0, 0.0, 0.0),
        lin: Vector3::new(0.0, 0.0, 0.0),
    };

    pub fn new(ang: Vector3<f64>, lin: Vector3<f64>) -> Spatial {
        Spatial { ang, lin }
    }

    /// The motion subspace S of a revolute joint with unit axis â through the point r:
    /// S = (â, r × â).
    pub fn revolute(axis: &Vector3<f64>, through: &Vector3<f64>) -> Spatial {
        Spatial::new(*axis, through.cross(axis))
    }

    /// The force of a unit push along d applied at point p: (p × d, d).
    pub fn point_force(at: &Vector3<f64>, dir: &Vector3<f64>) -> Spatial {
        Spatial::new(at.cross(dir), *dir)
    }

    /// mᵀ f: power of a force on a motion.
    pub fn dot(&self, f: &Spatial) -> f64 {
        self.ang.dot(&f.ang) + self.lin.dot(&f.lin)
    }

    /// m ×ₘ m₂ = (ω × ω₂, ω × v₂ + v × ω₂).
    pub fn cross_motion(&self, m: &Spatial) -> Spatial {
        Spatial::new(
            self.ang.cross(&m.ang),
            self.ang.cross(&m.lin) + self.lin.cross(&m.ang),
        )
    }

    /// m ×* f = (ω × n + v × f, ω × f).
    pub fn cross_force(&self, f: &Spatial) -> Spatial {
        Spatial::new(
            self.ang.cross(&f.ang) + self.lin.cross(&f.lin),
            self.ang.cross(&f.lin),
        )
    }

    pub fn scale(&self, s: f64) -> Spatial {
        Spatial::new(self.ang * s, self.lin * s)
    }
}

impl std::ops::Add for Spatial {
    type Output = Spatial;
    fn add(self, o: Spatial) -> Spatial {
        Spatial::new(self.ang + o.ang, self.lin + o.lin)
    }
}

impl std::ops::AddAssign for Spatial {
    fn add_assign(&mut self, o: Spatial) {
        self.ang += o.ang;
        self.lin += o.lin;
    }
}

/// A spatial inertia about the reference point, in the additive parameters (m, h = m c, Ī_O):
/// mass, first moment and rotational inertia about O (Ī_O = Ī_c − m [c]×²). Sums of these are the
/// composite inertias of subtrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia {
    pub mass: f64,
    pub h: Vector3<f64>,
    pub i_o: Matrix3<f64>,
}

impl Inertia {
    pub const ZERO: Inertia = Inertia {
        mass: 0.0,
        h: Vector3::new(0.0, 0.0, 0.0),
        i_o: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// A body of mass m with centre of mass c (relative to O) and inertia Ī_c about c (world
    /// axes).
    pub fn body(mass: f64, com: &Vector3<f64>, i_c: &Matrix3<f64>) -> Inertia {
        let cx = com.cross_matrix();
        Inertia {
            mass,
            h: com * mass,
            i_o: i_c - cx * cx * mass,
        }
    }

    /// I m = (Ī_O ω + h × v, m v − h × ω): the momentum of motion m.
    pub fn apply(&self, m: &Spatial) -> Spatial {
        Spatial::new(
            self.i_o * m.ang + self.h.cross(&m.lin),
            m.lin * self.mass - self.h.cross(&m.ang),
        )
    }
}

impl std::ops::AddAssign for Inertia {
    fn add_assign(&mut self, o: Inertia) {
        self.mass += o.mass;
        self.h += o.h;
        self.i_o += o.i_o;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inertia_gives_the_kinetic_energy_of_a_point_mass() {
        // A point mass 2 kg at c, moving with the body (ω, v_O): v_c = v_O + ω × c.
        let c = Vector3::new(0.3, -0.2, 0.5);
        let i = Inertia::body(2.0, &c, &Matrix3::zeros());
        let m = Spatial::new(Vector3::new(0.1, 0.7, -0.4), Vector3::new(1.0, 0.5, 2.0));
        let vc = m.lin + m.ang.cross(&c);
        let e_spatial = 0.5 * m.dot(&i.apply(&m));
        let e_point = 0.5 * 2.0 * vc.norm_squared();
        assert!(
            (e_spatial - e_point).abs() < 1e-12,
            "{e_spatial} vs {e_point}"
        );
    }
}
