//! Datasets: import, content hashing, round trip, all-or-nothing on invalid input, and nothing
//! already stored is lost.

use std::path::{Path, PathBuf};

use vms_motion::builtin;
use vms_motion::import::{import_paths, ImportError};
use vms_motion::{Dataset, MotionFormat, ReadOptions};
use vms_robot::Robot;

/// Writes built-in clips as 23-DoF LAFAN-style CSV (30 Hz is what readers assume; we write at 50
/// Hz rows and the reader treats them as 30 Hz, which is fine for dataset mechanics).
fn write_csvs(dir: &Path, n: usize) -> Vec<PathBuf> {
    let robot = Robot::g1();
    builtin::catalog()
        .iter()
        .take(n)
        .map(|spec| {
            let c = builtin::generate(spec, robot).unwrap();
            let text: String = (0..c.frames())
                .map(|t| {
                    let (p, r) = (c.root_pos[t], c.root_rot[t]);
                    let mut v = vec![p.x, p.y, p.z, r.i, r.j, r.k, r.w];
                    v.extend(c.q[t]);
                    v.iter()
                        .map(|x| x.to_string())
                        .collect::<Vec<_>>()
                        .join(",")
                        + "\n"
                })
                .collect();
            let p = dir.join(format!("{}.csv", spec.name));
            std::fs::write(&p, text).unwrap();
            p
        })
        .collect()
}

#[test]
fn import_writes_a_content_hashed_dataset_that_round_trips() {
    let src = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    let out = out.path().join("ds");
    let files = write_csvs(src.path(), 3);
    let robot = Robot::g1();
    let rep = import_paths(
        &[src.path().to_path_buf()],
        &out,
        &ReadOptions::default(),
        false,
        robot,
        |_| {},
    )
    .unwrap();
    assert_eq!(rep.files, 3);
    assert_eq!(rep.summary.added.len(), 3);
    let ds = Dataset::open(&out).unwrap();
    assert_eq!(ds.manifest.clips.len(), 3);
    assert_eq!(ds.manifest.joint_names.len(), 23);
    assert_eq!(ds.manifest.keybody_names.len(), 9);
    for e in &ds.manifest.clips {
        assert_eq!(e.format, MotionFormat::Csv);
        assert_eq!(e.id, e.hash[..16]);
        assert!(out.join(&e.file).exists());
        assert!(files
            .iter()
            .any(|f| f.display().to_string() == e.source_path));
        let back = ds.load_clip(e).unwrap();
        assert_eq!(back.frames(), e.frames);
        let orig = vms_motion::load_file(Path::new(&e.source_path), &ReadOptions::default(), robot)
            .unwrap()
            .remove(0)
            .clip;
        for t in 0..back.frames() {
            assert!((back.root_pos[t] - orig.root_pos[t]).norm() < 1e-6);
            for j in 0..23 {
                assert!((back.q[t][j] - orig.q[t][j]).abs() < 1e-6);
            }
        }
    }
    // importing the same files again stores nothing new
    let again = import_paths(
        &[src.path().to_path_buf()],
        &out,
        &ReadOptions::default(),
        false,
        robot,
        |_| {},
    )
    .unwrap();
    assert!(again.summary.added.is_empty());
    assert_eq!(again.summary.duplicates.len(), 3);
    assert_eq!(Dataset::open(&out).unwrap().manifest.clips.len(), 3);
}

#[test]
fn one_invalid_file_fails_the_import_listing_every_bad_file_and_writes_nothing() {
    let src = tempfile::tempdir().unwrap();
    write_csvs(src.path(), 2);
    std::fs::write(src.path().join("bad1.csv"), "1,2,3\n").unwrap();
    std::fs::write(src.path().join("bad2.pkl"), "nope").unwrap();
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("ds");
    let robot = Robot::g1();
    let e = import_paths(
        &[src.path().to_path_buf()],
        &out,
        &ReadOptions::default(),
        false,
        robot,
        |_| {},
    )
    .unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(e, ImportError::Invalid { ref errors, total: 4 } if errors.len() == 2),
        "{msg}"
    );
    assert!(
        msg.contains("bad1.csv") && msg.contains("bad2.pkl"),
        "{msg}"
    );
    assert!(!out.exists(), "nothing may be written");
    // --skip-invalid imports the rest and reports the bad ones
    let rep = import_paths(
        &[src.path().to_path_buf()],
        &out,
        &ReadOptions::default(),
        true,
        robot,
        |_| {},
    )
    .unwrap();
    assert_eq!(rep.summary.added.len(), 2);
    assert_eq!(rep.skipped.len(), 2);
    // a later failing import leaves the stored dataset exactly as it was
    let before = std::fs::read(out.join("manifest.json")).unwrap();
    let more = tempfile::tempdir().unwrap();
    write_csvs(more.path(), 4);
    std::fs::write(more.path().join("zzz.csv"), "x\n").unwrap();
    assert!(import_paths(
        &[more.path().to_path_buf()],
        &out,
        &ReadOptions::default(),
        false,
        robot,
        |_| {}
    )
    .is_err());
    assert_eq!(std::fs::read(out.join("manifest.json")).unwrap(), before);
    assert_eq!(std::fs::read_dir(out.join("clips")).unwrap().count(), 2);
}

#[test]
fn a_corrupted_clip_file_is_detected() {
    let out_dir = tempfile::tempdir().unwrap();
    let robot = Robot::g1();
    let clip = builtin::generate(&builtin::catalog()[0], robot).unwrap();
    let mut ds = Dataset::open_or_new(out_dir.path(), robot).unwrap();
    ds.add(&[builtin::to_loaded(clip, robot)], true).unwrap();
    let e = ds.manifest.clips[0].clone();
    let path = out_dir.path().join(&e.file);
    let mut bytes = std::fs::read(&path).unwrap();
    let n = bytes.len();
    bytes[n - 100] ^= 0x55; // flip bits inside the joint data
    std::fs::write(&path, &bytes).unwrap();
    let err = ds
        .load_clip(&e)
        .expect_err("corruption must be detected")
        .to_string();
    assert!(err.contains(&e.file) || err.contains("hash"), "{err}");
}

#[test]
fn a_motion_imported_twice_in_two_shapes_is_skipped_as_a_near_duplicate_unless_kept() {
    let src = tempfile::tempdir().unwrap();
    let files = write_csvs(src.path(), 1);
    // The same motion a row shorter, joints off by 1 mrad: another file, other bytes.
    let text = std::fs::read_to_string(&files[0]).unwrap();
    let n = text.lines().count();
    let rows: Vec<String> = text
        .lines()
        .take(n - 1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            let v: Vec<String> = v
                .iter()
                .enumerate()
                .map(|(i, x)| (if i >= 7 { x + 1e-3 } else { *x }).to_string())
                .collect();
            v.join(",")
        })
        .collect();
    std::fs::write(src.path().join("copy.csv"), rows.join("\n") + "\n").unwrap();
    let robot = Robot::g1();
    let out = tempfile::tempdir().unwrap();
    let import = |dir: &Path, keep: bool| {
        import_paths(
            &[src.path().to_path_buf()],
            dir,
            &ReadOptions {
                keep_near_duplicates: keep,
                ..Default::default()
            },
            false,
            robot,
            |_| {},
        )
        .unwrap()
    };
    let rep = import(&out.path().join("skip"), false);
    assert_eq!(rep.summary.added.len(), 1, "{:?}", rep.summary);
    assert_eq!(rep.summary.near_duplicates.len(), 1, "{:?}", rep.summary);
    let d = &rep.summary.near_duplicates[0];
    assert!(d.contains("near-duplicate of") && d.contains("rad"), "{d}");
    // Importing it again into the same dataset compares with the stored clips too.
    let again = import(&out.path().join("skip"), false);
    assert_eq!(again.summary.added.len(), 0, "{:?}", again.summary);
    assert_eq!(
        again.summary.duplicates.len() + again.summary.near_duplicates.len(),
        2
    );
    let kept = import(&out.path().join("keep"), true);
    assert_eq!(kept.summary.added.len(), 2, "{:?}", kept.summary);
    assert!(kept.summary.near_duplicates.is_empty());
}

#[test]
fn a_real_pickle_and_the_csv_derived_from_it_are_one_motion() {
    let (Some(pkl), Some(csv)) = (
        vms_testutil::reference("motions/TeleHuman_PBHC/Horse-stance_pose.pkl"),
        vms_testutil::reference("motions/TeleHuman_PBHC/Horse-stance_pose.csv"),
    ) else {
        return;
    };
    let out = tempfile::tempdir().unwrap();
    let rep = import_paths(
        &[pkl, csv],
        &out.path().join("ds"),
        &ReadOptions::default(),
        false,
        Robot::g1(),
        |_| {},
    )
    .unwrap();
    assert_eq!(rep.summary.added.len(), 1, "{:?}", rep.summary);
    assert_eq!(rep.summary.near_duplicates.len(), 1, "{:?}", rep.summary);
}
