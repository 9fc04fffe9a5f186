//! Every bad-input case gets an error naming the file and where in it; physical problems are
//! counted warnings.

use std::io::Write;
use std::path::{Path, PathBuf};

use vms_motion::{load_file, MotionError, ReadOptions, WarningKind};
use vms_robot::Robot;

/// A 30-column (23-DoF) CSV row at the default stance.
fn row(x: f64, z: f64, quat: [f64; 4], q: &[f64; 23]) -> String {
    let mut v = vec![x, 0.0, z];
    v.extend(quat);
    v.extend(q);
    v.iter()
        .map(|f| f.to_string())
        .collect::<Vec<_>>()
        .join(",")
}

fn standing_rows(n: usize) -> Vec<String> {
    let d = Robot::g1().default_pose();
    (0..n)
        .map(|i| row(0.001 * i as f64, 0.8, [0.0, 0.0, 0.0, 1.0], &d))
        .collect()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::File::create(&p)
        .unwrap()
        .write_all(text.as_bytes())
        .unwrap();
    p
}

fn err(path: &Path) -> String {
    match load_file(path, &ReadOptions::default(), Robot::g1()) {
        Ok(_) => panic!("{} should be rejected", path.display()),
        Err(e) => {
            let s = e.to_string();
            assert!(
                s.contains(&path.display().to_string()),
                "error must name the file: {s}"
            );
            s
        }
    }
}

#[test]
fn wrong_column_count_names_the_row() {
    let dir = tempfile::tempdir().unwrap();
    let mut rows = standing_rows(5);
    rows[3].push_str(",0.5");
    let e = err(&write(dir.path(), "cols.csv", &rows.join("\n")));
    assert!(e.contains("row 4") && e.contains("31"), "{e}");
    let e = err(&write(
        dir.path(),
        "short.csv",
        "0,0,0.8,0,0,0,1,0.1,0.2\n0,0,0.8,0,0,0,1,0.1,0.2\n",
    ));
    assert!(e.contains("row 1") && e.contains("found 9"), "{e}");
}

#[test]
fn nan_inf_and_text_name_row_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let mut rows = standing_rows(5);
    let mut cells: Vec<String> = rows[2].split(',').map(String::from).collect();
    cells[9] = "nan".into();
    rows[2] = cells.join(",");
    let e = err(&write(dir.path(), "nan.csv", &rows.join("\n")));
    assert!(
        e.contains("row 3, column 10") && e.contains("not finite"),
        "{e}"
    );
    cells[9] = "inf".into();
    rows[2] = cells.join(",");
    assert!(err(&write(dir.path(), "inf.csv", &rows.join("\n"))).contains("row 3, column 10"));
    cells[9] = "abc".into();
    rows[2] = cells.join(",");
    let e = err(&write(dir.path(), "text.csv", &rows.join("\n")));
    assert!(
        e.contains("row 3, column 10") && e.contains("not a number"),
        "{e}"
    );
}

#[test]
fn zero_and_far_from_unit_quaternions_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = Robot::g1().default_pose();
    let mut rows = standing_rows(4);
    rows[1] = row(0.0, 0.8, [0.0, 0.0, 0.0, 0.0], &d);
    let e = err(&write(dir.path(), "zero.csv", &rows.join("\n")));
    assert!(
        e.contains("row 2") && e.contains("zero root quaternion"),
        "{e}"
    );
    rows[1] = row(0.0, 0.8, [0.0, 0.0, 0.0, 2.0], &d);
    let e = err(&write(dir.path(), "far.csv", &rows.join("\n")));
    assert!(e.contains("row 2") && e.contains("far from unit"), "{e}");
    // slightly off: renormalized with a warning
    rows[1] = row(0.0, 0.8, [0.0, 0.0, 0.0, 1.02], &d);
    let m = load_file(
        &write(dir.path(), "near.csv", &rows.join("\n")),
        &ReadOptions::default(),
        Robot::g1(),
    )
    .unwrap();
    let w = m[0]
        .warnings
        .iter()
        .find(|w| w.kind == WarningKind::QuatRenormalized)
        .unwrap();
    assert_eq!(w.count, 1);
}

#[test]
fn fewer_than_two_frames() {
    let dir = tempfile::tempdir().unwrap();
    let e = err(&write(dir.path(), "one.csv", &standing_rows(1).join("\n")));
    assert!(e.contains("at least 2 frames, found 1"), "{e}");
    assert!(err(&write(dir.path(), "empty.csv", "")).contains("found 0"));
}

#[test]
fn truncated_and_unknown_files() {
    let dir = tempfile::tempdir().unwrap();
    let e = err(&write(dir.path(), "notes.txt", "hello"));
    assert!(e.contains("unknown motion file type"), "{e}");
    let e = err(&write(dir.path(), "garbage.pkl", "this is not a pickle"));
    assert!(e.contains("not a pickle"), "{e}");
    let e = err(&write(dir.path(), "garbage.npz", "PK not really"));
    assert!(e.contains("npz"), "{e}");
    let missing = dir.path().join("missing.csv");
    assert!(matches!(
        load_file(&missing, &ReadOptions::default(), Robot::g1()),
        Err(MotionError::Io { .. })
    ));
    let Some(real) = vms_testutil::reference("motions/TeleHuman_PBHC/Hooks_punch.pkl") else {
        return;
    };
    let bytes = std::fs::read(real).unwrap();
    for cut in [bytes.len() / 2, bytes.len() - 3, 40] {
        let p = dir.path().join(format!("cut{cut}.pkl"));
        std::fs::write(&p, &bytes[..cut]).unwrap();
        let e = err(&p);
        assert!(e.contains("truncated"), "cut at {cut}: {e}");
    }
    let Some(real) =
        vms_testutil::reference("motions/zixuan417_humanoid-general-motion-tracking/squat.pkl")
    else {
        return;
    };
    let bytes = std::fs::read(real).unwrap();
    let p = dir.path().join("gmt_cut.pkl");
    std::fs::write(&p, &bytes[..bytes.len() / 3]).unwrap();
    assert!(err(&p).contains("truncated"));
}

#[test]
fn physical_problems_are_counted_warnings() {
    let dir = tempfile::tempdir().unwrap();
    let robot = Robot::g1();
    let d = robot.default_pose();
    let mut rows = standing_rows(30);
    let mut bent = d;
    bent[3] = 3.2; // knee beyond its 2.8798 rad limit
    for r in rows.iter_mut().take(6).skip(3) {
        *r = row(0.0, 0.8, [0.0, 0.0, 0.0, 1.0], &bent);
    }
    let mut jump = d;
    jump[15] = 2.5; // shoulder jumps 2.3 rad in one frame
    rows[20] = row(0.0, 0.8, [0.0, 0.0, 0.0, 1.0], &jump);
    for r in rows.iter_mut().skip(25) {
        *r = row(0.0, 0.6, [0.0, 0.0, 0.0, 1.0], &d); // 20 cm too low: feet under the floor
    }
    let m = load_file(
        &write(dir.path(), "bad.csv", &rows.join("\n")),
        &ReadOptions::default(),
        robot,
    )
    .unwrap()
    .remove(0);
    let kinds: Vec<_> = m.warnings.iter().map(|w| w.kind).collect();
    assert!(kinds.contains(&WarningKind::JointLimit), "{:?}", m.warnings);
    assert!(
        kinds.contains(&WarningKind::VelocitySpike),
        "{:?}",
        m.warnings
    );
    assert!(
        kinds.contains(&WarningKind::GroundPenetration),
        "{:?}",
        m.warnings
    );
    let jl = m
        .warnings
        .iter()
        .find(|w| w.kind == WarningKind::JointLimit)
        .unwrap();
    assert!(jl.message.contains("left_knee_joint"), "{}", jl.message);
    // a clean standing clip has none
    let clean = load_file(
        &write(dir.path(), "clean.csv", &standing_rows(30).join("\n")),
        &ReadOptions::default(),
        robot,
    )
    .unwrap()
    .remove(0);
    assert!(clean.warnings.is_empty(), "{:?}", clean.warnings);
}

#[test]
fn grounding_lifts_a_sunken_clip_by_one_constant_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let robot = Robot::g1();
    let d = robot.default_pose();
    // 6 cm below 0.8 m (where the default pose stands 1.6 cm above the floor) in every frame, so
    // 4.4 cm under it, and a 10 cm hop in the middle (it must stay a hop).
    let z = |i: usize| 0.8 - 0.06 + if (10..15).contains(&i) { 0.1 } else { 0.0 };
    let rows: Vec<String> = (0..30)
        .map(|i| row(0.0, z(i), [0.0, 0.0, 0.0, 1.0], &d))
        .collect();
    let path = write(dir.path(), "sunken.csv", &rows.join("\n"));
    let load = |ground| {
        load_file(
            &path,
            &ReadOptions {
                ground,
                ..Default::default()
            },
            robot,
        )
        .unwrap()
        .remove(0)
    };
    let kinds =
        |m: &vms_motion::LoadedMotion| m.warnings.iter().map(|w| w.kind).collect::<Vec<_>>();
    let raw = load(false);
    assert!(
        kinds(&raw).contains(&WarningKind::GroundPenetration),
        "{:?}",
        raw.warnings
    );
    assert!(!kinds(&raw).contains(&WarningKind::Grounded));
    let low = |m: &vms_motion::LoadedMotion| {
        m.track
            .lowest_z
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
    };
    assert!(
        low(&raw) < -0.03,
        "the feet are under the floor: {}",
        low(&raw)
    );

    let g = load(true);
    assert!(
        low(&g).abs() < 1e-9,
        "lowest point after grounding {}",
        low(&g)
    );
    let dz: Vec<f64> = (0..raw.clip.frames())
        .map(|t| g.clip.root_pos[t].z - raw.clip.root_pos[t].z)
        .collect();
    assert!(
        dz.iter().all(|x| (x - dz[0]).abs() < 1e-12),
        "one constant shift: {dz:?}"
    );
    assert!((dz[0] + low(&raw)).abs() < 1e-12);
    assert_eq!(
        g.clip
            .root_pos
            .iter()
            .map(|p| (p.x, p.y))
            .collect::<Vec<_>>(),
        raw.clip
            .root_pos
            .iter()
            .map(|p| (p.x, p.y))
            .collect::<Vec<_>>()
    );
    assert_eq!(g.clip.q, raw.clip.q);
    let k = kinds(&g);
    assert!(
        !k.contains(&WarningKind::GroundPenetration),
        "{:?}",
        g.warnings
    );
    let w = g
        .warnings
        .iter()
        .find(|w| w.kind == WarningKind::Grounded)
        .expect("a Grounded warning");
    let said = format!("{:+.1} mm", -low(&raw) * 1000.0);
    assert!(w.message.contains(&said), "{} should say {said}", w.message);
    assert_eq!(w.count, g.clip.frames());

    // A clip already on the floor is left alone.
    let on_floor = 0.8 - 0.06 - low(&raw);
    let rows: Vec<String> = (0..30)
        .map(|_| row(0.0, on_floor, [0.0, 0.0, 0.0, 1.0], &d))
        .collect();
    let flat = load_file(
        &write(dir.path(), "flat.csv", &rows.join("\n")),
        &ReadOptions {
            ground: true,
            ..Default::default()
        },
        robot,
    )
    .unwrap()
    .remove(0);
    assert!(flat.warnings.is_empty(), "{:?}", flat.warnings);
}
