//! The static half of curation: near-duplicates of an earlier passing clip are excluded, the
//! same way in whichever shard they are screened.

use vms_actor::curate::screen;
use vms_config::curate::StaticFilters;
use vms_robot::Robot;
use vms_sim::env::Reference;

fn builtin(name: &str) -> vms_motion::MotionClip {
    let spec = vms_motion::builtin::catalog()
        .iter()
        .find(|s| s.name == name)
        .unwrap();
    vms_motion::builtin::generate(spec, Robot::g1()).unwrap()
}

#[test]
fn a_repeat_of_an_earlier_passing_clip_is_excluded_in_every_shard() {
    let robot = Robot::g1();
    let stand = builtin("stand");
    let mut copy = stand.clone();
    copy.name = "stand-again".into();
    copy.q.pop();
    copy.root_pos.pop();
    copy.root_rot.pop();
    for q in &mut copy.q {
        q[0] += 1e-3;
    }
    // A broken clip (one frame teleported by 30 cm), which the next clip nearly repeats, does
    // not count as an original.
    let mut broken = builtin("squat");
    broken.name = "squat-broken".into();
    let mid = broken.frames() / 2;
    broken.root_pos[mid].x += 0.3;
    let mut squat = builtin("squat");
    squat.name = "squat-fine".into();
    let refs: Vec<Reference> = [stand, broken, copy, squat]
        .into_iter()
        .map(|c| Reference::new(c, robot))
        .collect();
    let f = StaticFilters::default();
    let (pass, ex) = screen(&refs, 0..refs.len(), robot, &f);
    assert_eq!(pass, [0, 3], "{ex:?}");
    let reasons: Vec<(usize, &str)> = ex.iter().map(|e| (e.index, e.reason.as_str())).collect();
    assert_eq!(reasons, [(1, "root_jump"), (2, "near_duplicate")]);
    assert!(
        vms_motion::similarity::compare(&refs[3].clip, &refs[1].clip)
            .unwrap()
            .rms_root_m
            < 0.05
    );
    assert!(
        ex[1].message.contains("repeats clip 0 `stand`"),
        "{}",
        ex[1].message
    );
    assert!(ex[1].value < f.near_duplicate_q_rad);
    // Shards: clip 2 alone; clip 3 alone (its near twin, clip 1, is broken: clip 3 stays).
    let (pass, ex) = screen(&refs, [2], robot, &f);
    assert!(
        pass.is_empty() && ex[0].reason == "near_duplicate",
        "{ex:?}"
    );
    let (pass, _) = screen(&refs, [3], robot, &f);
    assert_eq!(pass, [3]);
    // Off: every clip that passes the per-clip filters stays.
    let off = StaticFilters {
        near_duplicate_q_rad: -1.0,
        ..f
    };
    assert_eq!(screen(&refs, 0..refs.len(), robot, &off).0, [0, 2, 3]);
}
