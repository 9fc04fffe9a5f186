use vms_actor::eval_run::DriverKind;
use vms_view::recording::{read_dir, write_dir, Recording, INDEX};
use vms_view::ViewError;

use crate::common::{record, spec};

#[test]
fn a_recorded_rollout_is_the_eval_rollout_and_reads_back_exactly() {
    let s = spec(&["stand", "walk_forward"], DriverKind::Replay { shift: 0 });
    let mut recs = record(&s);
    assert_eq!(recs.len(), 2);
    for (rec, r) in recs.iter().zip(s.refs.iter()) {
        let frames = r.clip.frames();
        // The reset state plus one step per frame after the first; the replay completes.
        assert_eq!(rec.steps.len(), frames, "{}", rec.meta.clip);
        assert!(rec.meta.success, "{}", rec.meta.clip);
        assert_eq!(rec.clip.frames(), frames);
        assert_eq!(rec.meta.driver, "replay");
        assert_eq!(rec.steps.last().unwrap().ref_frame as usize, frames - 1);
        // A replay tracks exactly: every step's errors are zero and the robot is the clip.
        for (i, st) in rec.steps.iter().enumerate() {
            assert!(
                st.errors[0].abs() < 1e-3,
                "{} step {i}: {:?}",
                rec.meta.clip,
                st.errors
            );
            let t = st.ref_frame as usize;
            for k in 0..3 {
                assert!((st.root_pos[k] - rec.clip.root_pos[t][k]).abs() < 1e-5);
            }
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let index = write_dir(dir.path(), &mut recs).unwrap();
    assert!(index.ends_with(INDEX));
    let back = read_dir(dir.path()).unwrap();
    assert_eq!(back, recs);
}

#[test]
fn a_pd_baseline_walk_falls_and_the_recording_says_why() {
    let s = spec(&["walk_forward"], DriverKind::PdBaseline);
    let rec = record(&s).remove(0);
    assert!(
        !rec.meta.success,
        "PD tracking alone should not walk the clip through"
    );
    assert!(rec.meta.terminated_by.any());
    assert_eq!(rec.meta.steps, rec.steps.len());
    assert!(rec.steps.len() < rec.clip.frames());
    assert!(rec.meta.e_mpkpe_mm > 0.0);
}

#[test]
fn a_damaged_recording_is_refused_naming_the_file_and_the_field() {
    let s = spec(&["stand"], DriverKind::Replay { shift: 0 });
    let mut recs = record(&s);
    let dir = tempfile::tempdir().unwrap();
    write_dir(dir.path(), &mut recs).unwrap();
    let file = dir.path().join(&recs[0].meta.file);

    // Not a zip archive at all.
    std::fs::write(&file, b"not an npz").unwrap();
    let e = read_dir(dir.path()).unwrap_err();
    assert!(matches!(e, ViewError::Format { .. }), "{e}");
    assert!(e.to_string().contains(&recs[0].meta.file), "{e}");

    // An archive without one of the arrays.
    let mut broken: Recording = recs[0].clone();
    broken.clip.q.clear();
    broken.clip.root_pos.clear();
    broken.clip.root_quat.clear();
    broken.write_npz(&file).unwrap();
    let e = read_dir(dir.path()).unwrap_err().to_string();
    assert!(e.contains("clip_root_pos") && e.contains("0 frames"), "{e}");

    // A reference frame past the clip's end.
    let mut late = recs[0].clone();
    late.steps[2].ref_frame = 10_000;
    late.write_npz(&file).unwrap();
    let e = read_dir(dir.path()).unwrap_err().to_string();
    assert!(e.contains("ref_frame") && e.contains("row 2"), "{e}");

    // A NaN joint angle.
    let mut nan = recs[0].clone();
    nan.steps[1].q[4] = f32::NAN;
    nan.write_npz(&file).unwrap();
    let e = read_dir(dir.path()).unwrap_err().to_string();
    assert!(e.contains("dof_pos") && e.contains("row 1"), "{e}");

    // No index: the error says how to make one.
    let empty = tempfile::tempdir().unwrap();
    let e = read_dir(empty.path()).unwrap_err().to_string();
    assert!(e.contains("--record"), "{e}");
}
