//! The physics step compiled twice and chosen at run time: for the baseline x86-64 (SSE2, what
//! every x86-64 CPU runs) and for AVX2 + FMA (256-bit vectors for the step's many 6-, 29- and
//! n-long loops: the Delassus dots, the tree factor's rows, PGS's velocity updates). Every
//! callee of the step is `#[inline(always)]`, so [`step_portable`]'s body is the whole step and
//! [`step_avx2`] recompiles all of it. Rust never contracts a·b + c into an FMA nor reorders a
//! floating-point sum, so both builds give the same state bit for bit (tested): a run replays
//! exactly on any x86-64 CPU.

use std::sync::atomic::{AtomicBool, Ordering};

use super::ArticulatedWorld;

/// Set by [`force_portable`]: every step takes the baseline build.
static PORTABLE: AtomicBool = AtomicBool::new(false);

/// Makes every later step of every world in this process take the baseline build (`true`) or
/// the best one the CPU runs (`false`, the default): for benchmarks side by side
/// (`vms bench sim --portable`).
pub fn force_portable(portable: bool) {
    PORTABLE.store(portable, Ordering::Relaxed);
}

/// The build the next step takes: `"avx2+fma"` or `"portable"`.
pub fn selected() -> &'static str {
    if uses_avx2() {
        "avx2+fma"
    } else {
        "portable"
    }
}

fn uses_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        !PORTABLE.load(Ordering::Relaxed) && cpu_has_avx2_fma()
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether this CPU runs [`step_avx2`] (AVX2 and FMA, detected at run time).
#[cfg(target_arch = "x86_64")]
fn cpu_has_avx2_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

/// One physics step in the build [`selected`] names (never inlined: one symbol that profiles
/// collect, `--toggle-collect='*dispatch*step*'`).
#[inline(never)]
pub(super) fn step(w: &mut ArticulatedWorld) {
    #[cfg(target_arch = "x86_64")]
    if uses_avx2() {
        // SAFETY: the CPU has AVX2 and FMA (detected just now).
        unsafe { step_avx2(w) };
        return;
    }
    step_portable(w);
}

/// One physics step: the velocity update, then the positions.
#[inline(always)]
fn step_portable(w: &mut ArticulatedWorld) {
    w.advance_velocity();
    w.advance_position();
}

/// [`step_portable`] with AVX2 + FMA enabled.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn step_avx2(w: &mut ArticulatedWorld) {
    step_portable(w);
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;
    use crate::world_config::WorldConfig;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};
    use rand::{Rng, SeedableRng};
    use vms_robot::{Robot, G1_DOF};

    /// The AVX2 build gives the portable build's state bit for bit: a tilted, spinning drop
    /// with random joint torques (contacts, joint limits, sliding) for 600 steps.
    #[test]
    fn the_avx2_step_gives_the_portable_step_bit_for_bit() {
        if !cpu_has_avx2_fma() {
            eprintln!("SKIP: this CPU has no AVX2 + FMA (only the portable step runs here)");
            return;
        }
        let robot = Robot::g1();
        let world = || {
            let mut w = ArticulatedWorld::new(robot, &WorldConfig::default());
            let root = Isometry3::from_parts(
                Translation3::new(0.0, 0.0, 0.5),
                UnitQuaternion::from_euler_angles(0.6, -0.3, 0.2),
            );
            let twist = [0.3, 0.0, -0.2, 0.5, 0.1, 0.0];
            w.set_state(&root, &robot.default_pose(), &twist, &[0.0; G1_DOF]);
            w
        };
        let (mut a, mut b) = (world(), world());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut contacts = 0;
        for _ in 0..600 {
            let tau: [f64; G1_DOF] = std::array::from_fn(|_| rng.random_range(-40.0..40.0));
            a.apply_joint_torques(&tau);
            b.apply_joint_torques(&tau);
            step_portable(&mut a);
            // SAFETY: the CPU has AVX2 and FMA (checked above).
            unsafe { step_avx2(&mut b) };
            contacts += a.points.len();
            assert_eq!(a.q.map(f64::to_bits), b.q.map(f64::to_bits));
            assert_eq!(a.nu.map(f64::to_bits), b.nu.map(f64::to_bits));
            assert_eq!(a.root, b.root);
            assert!(a.nu.iter().all(|x| x.is_finite()));
        }
        assert!(
            contacts > 600,
            "the drop touched the ground: {contacts} contact points"
        );
    }
}
