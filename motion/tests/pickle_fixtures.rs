//! Pickle paths that the reference clips do not cover: a protocol-2 GMR pickle with 29 joints
//! (float64, `_codecs.encode` bytes), and a zlib-compressed joblib dump holding two PBHC motions
//! with a Fortran-order array. Fixtures: `fixtures/make_fixtures.py`.

use std::path::PathBuf;

use vms_motion::readers::{read_file, ReadOptions};
use vms_motion::{MotionFormat, WarningKind};
use vms_robot::g1::G1_29_TO_23;
use vms_robot::Robot;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

/// The generator's joint value for frame t, source joint j.
fn joint(t: usize, j: usize) -> f64 {
    0.001 * (t + 1) as f64 * (j + 1) as f64
}

#[test]
fn gmr_protocol2_pickle_with_29_joints() {
    let (m, _) = read_file(&fixture("gmr_29dof_p2.pkl"), &ReadOptions::default()).unwrap();
    let m = &m[0];
    assert_eq!(
        (m.format, m.dof, m.frames(), m.fps),
        (MotionFormat::PklGmt, 29, 12, 30.0)
    );
    for t in 0..12 {
        assert!((m.root_pos[t][0] - 0.01 * t as f64).abs() < 1e-12);
        let yaw = 0.02 * t as f64;
        assert!((m.root_quat_xyzw[t][2] - 0.98 * (yaw / 2.0).sin()).abs() < 1e-12);
        for j in 0..29 {
            assert!((m.joints[t * 29 + j] - joint(t, j)).abs() < 1e-12);
        }
    }
    let loaded = vms_motion::load_file(
        &fixture("gmr_29dof_p2.pkl"),
        &ReadOptions::default(),
        Robot::g1(),
    )
    .unwrap()
    .remove(0);
    assert!(loaded
        .warnings
        .iter()
        .any(|w| w.kind == WarningKind::QuatRenormalized));
    // VMS joint i is source column G1_29_TO_23[i] (wrists dropped)
    for (i, &c) in G1_29_TO_23.iter().enumerate() {
        assert!((loaded.clip.q[0][i] - joint(0, c)).abs() < 1e-12);
    }
}

#[test]
fn compressed_joblib_with_two_motions_and_fortran_order() {
    let (m, _) = read_file(
        &fixture("pbhc_two_motions_zlib.pkl"),
        &ReadOptions::default(),
    )
    .unwrap();
    assert_eq!(m.len(), 2);
    assert_eq!(m[0].name, "pbhc_two_motions_zlib/first");
    assert_eq!(m[1].name, "pbhc_two_motions_zlib/second");
    assert_eq!(
        (m[0].frames(), m[0].fps, m[1].frames(), m[1].fps),
        (12, 30.0, 6, 50.0)
    );
    for t in 0..12 {
        for j in 0..23 {
            assert!(
                (m[0].joints[t * 23 + j] - joint(t, j)).abs() < 1e-6,
                "frame {t} joint {j}"
            );
        }
    }
    assert_eq!(m[0].contacts.as_ref().unwrap().len(), 12);
    assert!(m[1].contacts.is_none());
}
