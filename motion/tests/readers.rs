//! Every reader against real clips of its format: pickles against their CSV twins, 29-DoF CSV
//! against its raw columns, Kimodo's wxyz CSV with and without `--quat-order`, and npz against
//! the CSV it was made from.

use std::path::Path;

use vms_motion::readers::{read_file, ReadOptions};
use vms_motion::{load_file, MotionFormat, QuatOrder, SourceMotion, WarningKind};
use vms_robot::g1::{G1_29_TO_23, G1_ISAACLAB29_TO_23};
use vms_robot::Robot;
use vms_testutil::require_reference;

fn read_one(path: &Path, order: QuatOrder) -> (SourceMotion, Vec<vms_motion::Warning>) {
    let (mut m, w) = read_file(
        path,
        &ReadOptions {
            quat_order: order,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(m.len(), 1, "{}", path.display());
    (m.remove(0), w)
}

/// The raw CSV rows of a file.
fn csv_rows(path: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split(',').map(|v| v.trim().parse().unwrap()).collect())
        .collect()
}

#[allow(clippy::needless_range_loop)]
/// A pickle and its CSV twin (`x,y,z,qx,qy,qz,qw,23 joints`, quaternion copied raw) agree.
fn assert_pickle_matches_twin(pkl: &Path, format: MotionFormat) {
    let (m, _) = read_one(pkl, QuatOrder::Xyzw);
    assert_eq!(m.format, format);
    let rows = csv_rows(&pkl.with_extension("csv"));
    assert_eq!(m.frames(), rows.len());
    assert_eq!(m.dof, 23);
    for (t, r) in rows.iter().enumerate() {
        for k in 0..3 {
            assert!(
                (m.root_pos[t][k] - r[k]).abs() < 1e-6 * (1.0 + r[k].abs()),
                "{} frame {t} pos {k}",
                pkl.display()
            );
        }
        for k in 0..4 {
            assert!(
                (m.root_quat_xyzw[t][k] - r[3 + k]).abs() < 1e-6,
                "{} frame {t} quat {k}",
                pkl.display()
            );
        }
        for j in 0..23 {
            assert!(
                (m.joints[t * 23 + j] - r[7 + j]).abs() < 1e-6 * (1.0 + r[7 + j].abs()),
                "{} frame {t} joint {j}",
                pkl.display()
            );
        }
    }
}

#[test]
fn pbhc_joblib_pickles_match_their_csv_twins() {
    let dir = require_reference!("motions/TeleHuman_PBHC");
    for name in [
        "Hooks_punch",
        "Side_kick",
        "Horse-stance_pose",
        "Charleston_dance",
    ] {
        assert_pickle_matches_twin(&dir.join(format!("{name}.pkl")), MotionFormat::PklPbhc);
    }
    let (m, _) = read_one(&dir.join("Hooks_punch.pkl"), QuatOrder::Xyzw);
    assert_eq!(m.fps, 30.0);
    let c = m.contacts.expect("PBHC clips carry contact_mask");
    assert_eq!(c.len(), 175);
}

#[test]
fn asap_joblib_pickles_match_their_csv_twins() {
    let dir = require_reference!("motions/LeCAR-Lab_ASAP");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "pkl") {
            assert_pickle_matches_twin(&p, MotionFormat::PklPbhc);
            n += 1;
        }
    }
    assert!(n >= 30, "found {n} ASAP pickles");
}

#[test]
fn gmt_pickles_match_their_csv_twins_and_are_renormalized() {
    let dir = require_reference!("motions/zixuan417_humanoid-general-motion-tracking");
    for name in ["basic_walk", "squat", "kick_walk", "dance", "dance_waltz"] {
        assert_pickle_matches_twin(&dir.join(format!("{name}.pkl")), MotionFormat::PklGmt);
    }
    let (m, _) = read_one(&dir.join("squat.pkl"), QuatOrder::Xyzw);
    assert!((m.fps - 60.0).abs() < 1e-4, "{}", m.fps);
    // GMT quaternions are not unit-norm: import renormalizes them with a warning.
    let loaded = load_file(
        &dir.join("basic_walk.pkl"),
        &ReadOptions::default(),
        Robot::g1(),
    )
    .unwrap();
    let w = loaded[0]
        .warnings
        .iter()
        .find(|w| w.kind == WarningKind::QuatRenormalized)
        .expect("renormalization warning");
    assert_eq!(w.count, 1173);
    for q in &loaded[0].clip.root_rot {
        assert!((q.norm() - 1.0).abs() < 1e-12, "{}", q.norm());
    }
}

#[test]
fn lafan_29dof_csv_drops_the_wrists() {
    let p = require_reference!(
        "motions/unitreerobotics_unitree_rl_mjlab/lafan1_g1/dance1_subject2_f121-722.csv"
    );
    let (m, w) = read_one(&p, QuatOrder::Xyzw);
    assert!(w.is_empty(), "{w:?}");
    assert_eq!((m.dof, m.frames(), m.fps), (29, 601, 30.0));
    let rows = csv_rows(&p);
    let loaded = load_file(&p, &ReadOptions::default(), Robot::g1())
        .unwrap()
        .remove(0);
    // frame 0 of the 50 Hz clip is row 0; the 23 joints are columns 7 + G1_29_TO_23
    for (i, &c) in G1_29_TO_23.iter().enumerate() {
        assert!((loaded.clip.q[0][i] - rows[0][7 + c]).abs() < 1e-12);
    }
    let q = loaded.clip.root_rot[0];
    assert!((q.i - rows[0][3]).abs() < 1e-6 && (q.w - rows[0][6]).abs() < 1e-6);
    assert_eq!(loaded.clip.frames(), 1001); // 20 s at 50 Hz
}

#[test]
fn kimodo_wxyz_csv_needs_quat_order_and_is_detected() {
    let p = require_reference!("motions/NVlabs_ProtoMotions/g1_kimodo_generated/output_walk.csv");
    let (_, w) = read_one(&p, QuatOrder::Xyzw);
    assert!(
        w.iter()
            .any(|w| w.kind == WarningKind::QuatOrder && w.message.contains("wxyz")),
        "{w:?}"
    );
    let (m, w) = read_one(&p, QuatOrder::Wxyz);
    assert!(w.is_empty(), "{w:?}");
    let rows = csv_rows(&p);
    // wxyz in the file → xyzw inside
    assert_eq!(
        m.root_quat_xyzw[0],
        [rows[0][4], rows[0][5], rows[0][6], rows[0][3]]
    );
}

#[test]
fn npz_matches_the_csv_it_was_made_from() {
    use npyz::WriterBuilder;
    let csv =
        require_reference!("motions/wbc-mjlab_wbc-mjlab/lafan1_g1/walk1_subject1_f2400-3300.csv");
    let rows = csv_rows(&csv);
    let t = rows.len();
    let dir = tempfile::tempdir().unwrap();
    let npz_path = dir.path().join("walk.npz");
    // BeyondMimic layout: joints in Isaac Lab order; body 0 = pelvis, quaternions wxyz; a second body.
    let mut isaac_from_csv = [usize::MAX; 29];
    for (vms, &isaac) in G1_ISAACLAB29_TO_23.iter().enumerate() {
        isaac_from_csv[isaac] = G1_29_TO_23[vms];
    }
    // wrists (not tracked by VMS) fill the remaining Isaac Lab slots in any order
    let mut wrists = [19usize, 20, 21, 26, 27, 28].into_iter();
    for s in isaac_from_csv.iter_mut() {
        if *s == usize::MAX {
            *s = wrists.next().unwrap();
        }
    }
    let joint_pos: Vec<f32> = rows
        .iter()
        .flat_map(|r| {
            isaac_from_csv
                .iter()
                .map(|&c| r[7 + c] as f32)
                .collect::<Vec<_>>()
        })
        .collect();
    let body_pos: Vec<f32> = rows
        .iter()
        .flat_map(|r| [r[0], r[1], r[2], r[0], r[1], r[2] + 0.3].map(|v| v as f32))
        .collect();
    let body_quat: Vec<f32> = rows
        .iter()
        .flat_map(|r| [r[6], r[3], r[4], r[5], 1.0, 0.0, 0.0, 0.0].map(|v| v as f32))
        .collect();
    {
        // What `numpy.savez_compressed` writes: a zip of deflated `NAME.npy` members.
        let mut npz = zip::ZipWriter::new(std::fs::File::create(&npz_path).unwrap());
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated);
        npz.start_file(npyz::npz::file_name_from_array_name("fps"), opts)
            .unwrap();
        let mut w = npyz::WriteOptions::<i64>::new()
            .default_dtype()
            .shape(&[1])
            .writer(&mut npz)
            .begin_nd()
            .unwrap();
        w.push(&30).unwrap();
        w.finish().unwrap();
        for (name, shape, data) in [
            ("joint_pos", vec![t as u64, 29], &joint_pos),
            ("body_pos_w", vec![t as u64, 2, 3], &body_pos),
            ("body_quat_w", vec![t as u64, 2, 4], &body_quat),
        ] {
            npz.start_file(npyz::npz::file_name_from_array_name(name), opts)
                .unwrap();
            let mut w = npyz::WriteOptions::<f32>::new()
                .default_dtype()
                .shape(&shape)
                .writer(&mut npz)
                .begin_nd()
                .unwrap();
            w.extend(data.iter().copied()).unwrap();
            w.finish().unwrap();
        }
        npz.finish().unwrap();
    }
    let robot = Robot::g1();
    let a = load_file(&npz_path, &ReadOptions::default(), robot)
        .unwrap()
        .remove(0);
    let b = load_file(&csv, &ReadOptions::default(), robot)
        .unwrap()
        .remove(0);
    assert_eq!(a.format, MotionFormat::Npz);
    assert_eq!(a.clip.frames(), b.clip.frames());
    for f in 0..a.clip.frames() {
        for j in 0..23 {
            assert!(
                (a.clip.q[f][j] - b.clip.q[f][j]).abs() < 1e-5,
                "frame {f} joint {j}"
            );
        }
        assert!((a.clip.root_pos[f] - b.clip.root_pos[f]).norm() < 1e-5);
        assert!(a.clip.root_rot[f].angle_to(&b.clip.root_rot[f]) < 1e-5);
    }
}

#[test]
fn every_reference_clip_imports() {
    let dir = require_reference!("motions");
    let files = vms_motion::import::collect_inputs(&[dir]).unwrap();
    assert!(files.len() >= 51, "{} files", files.len());
    let robot = Robot::g1();
    for f in &files {
        let order = if f.to_string_lossy().contains("kimodo") {
            QuatOrder::Wxyz
        } else {
            QuatOrder::Xyzw
        };
        let m = load_file(
            f,
            &ReadOptions {
                quat_order: order,
                ..Default::default()
            },
            robot,
        )
        .unwrap_or_else(|e| panic!("{e}"));
        for l in &m {
            assert!(l.clip.frames() >= 2 && (l.clip.fps - 50.0).abs() < 1e-12);
            assert!(
                !l.warnings.iter().any(|w| w.kind == WarningKind::QuatOrder),
                "{}: {:?}",
                f.display(),
                l.warnings
            );
        }
    }
}
