//! `vms_motion::open`, the one reader of a motion as a command names it: a built-in clip, a
//! dataset's stored clip (the same series as the built-in it was imported from), a motion file;
//! `--ground` refused for the first two, an unknown built-in and a missing file named.

use vms_motion::{open, open_clip, OpenError, ReadOptions};
use vms_robot::Robot;

#[test]
fn opens_builtins_stored_clips_and_files_and_names_what_it_cannot() {
    let robot = Robot::g1();
    let opts = ReadOptions::default();
    let squat = open_clip("builtin:squat", &opts, robot).unwrap();
    assert!(squat.frames() > 100);

    // The squat written as a dataset, then its stored clip opened by path.
    let dir = tempfile::tempdir().unwrap();
    let mut ds = vms_motion::Dataset::open_or_new(dir.path(), robot).unwrap();
    ds.add(
        &[vms_motion::builtin::to_loaded(squat.clone(), robot)],
        true,
    )
    .unwrap();
    let entry = &ds.manifest.clips[0];
    let stored = dir.path().join(&entry.file);
    let again = open(&stored.to_string_lossy(), &opts, robot).unwrap();
    assert_eq!(again.len(), 1);
    // Stored as float32.
    assert_eq!(again[0].clip.frames(), squat.frames());
    let d = again[0]
        .clip
        .q
        .iter()
        .flatten()
        .zip(squat.q.iter().flatten())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(d < 1e-6, "stored clip differs by {d}");

    let ground = ReadOptions {
        ground: true,
        ..ReadOptions::default()
    };
    for spec in ["builtin:squat".to_string(), stored.to_string_lossy().into()] {
        match open(&spec, &ground, robot) {
            Err(OpenError::GroundStored(s)) => assert_eq!(s, spec),
            other => panic!("{spec} with --ground: {other:?}"),
        }
    }
    let e = open("builtin:nope", &opts, robot).unwrap_err().to_string();
    assert!(e.contains("nope") && e.contains("squat"), "{e}");
    let e = open("/no/such/walk.csv", &opts, robot)
        .unwrap_err()
        .to_string();
    assert!(e.contains("/no/such/walk.csv"), "{e}");
}
