//! The live view a teacher unit publishes after each chunk (`Acting::view`): env 0's steps of
//! that chunk, each with the robot's and the reference's pose, in the order they were taken.

use std::sync::Arc;

use prost::Message;
use vms_actor::acting::{Seeds, TeacherActing};
use vms_actor::collect::ChunkSource;
use vms_config::TrainConfig;
use vms_proto::acting::Acting;
use vms_robot::{Robot, G1_DOF};

#[test]
fn a_teachers_view_holds_env_0s_steps_of_the_chunk_just_collected() {
    let cfg = TrainConfig::preset("smoke").unwrap();
    let robot = Robot::g1();
    let refs = Arc::new(
        vms_actor::motions::references(&["builtin:walk_forward".into()], robot, &|_| None).unwrap(),
    );
    let steps = cfg.runner.steps_per_env;
    let make = |view: bool| {
        TeacherActing::new(
            &cfg,
            refs.clone(),
            4,
            Seeds::of(5, 0),
            ChunkSource::in_process("v"),
        )
        .unwrap()
        .with_view(view)
    };
    let mut off = make(false);
    off.collect().unwrap();
    assert!(off.view().is_none(), "no view unless asked for");

    let mut on = make(true);
    let first = on.collect().unwrap();
    let v = on.view().expect("a view after a chunk");
    assert_eq!(v.steps.len(), steps);
    assert_eq!(v.job_id, "v");
    for s in &v.steps {
        assert_eq!(
            (s.root_pos.len(), s.root_quat_xyzw.len(), s.dof_pos.len()),
            (3, 4, G1_DOF)
        );
        assert_eq!(s.ref_dof_pos.len(), G1_DOF);
        assert_eq!(s.clip, "walk_forward");
        assert!(s.mpkpe_mm.is_finite() && s.mpkpe_mm >= 0.0);
        assert!((s.ref_frame as usize) < s.clip_frames as usize);
    }
    // The rewards are env 0's of the chunk, step by step (row-major: step t, env e).
    for (t, s) in v.steps.iter().enumerate() {
        assert_eq!(s.reward, first.rewards[t * 4]);
        assert_eq!(
            s.ended,
            first.terminated[t * 4] != 0 || first.truncated[t * 4] != 0
        );
    }
    // Within an episode the reference advances one frame a step.
    let w = &v.steps;
    assert!((1..w.len()).any(|t| !w[t - 1].ended && w[t].ref_frame == w[t - 1].ref_frame + 1));
    // Taken once: the next call has nothing until the next chunk.
    assert!(on.view().unwrap().steps.is_empty());
    let bytes = v.encode_to_vec().len();
    println!(
        "view of one {steps}-step chunk: {bytes} bytes ({:.0} per step); the chunk itself: {} bytes",
        bytes as f64 / steps as f64,
        first.encode_to_vec().len()
    );
    assert!(bytes < 400 * steps, "{bytes} bytes");
}
