//! The floor of the real retargeted clips (`vms_motion::floor`, issue 46): the 18 train clips of
//! the campaign's target categories (standing, walking, arm) start on the floor at frame 0 —
//! the previous rule (the lowest point over all frames) started 8 of them 66–115 mm in the air —
//! and only the clips with real jumps start in the air at more than a few percent of their
//! frames.

use vms_motion::{load_file, Floor, QuatOrder, ReadOptions};
use vms_robot::Robot;

/// The 18 clips (`docs/real/targets.sh`), under `reference/motions/`, with whether the clip
/// has real flight phases (the CR7 celebration jump, a basketball jump shot, a fast walk).
const TARGETS: [(&str, bool); 18] = [
    ("LeCAR-Lab_ASAP/0-TairanTestbed_TairanTestbed_CR7_video_CR7_level1_filter_amass.pkl", true),
    ("LeCAR-Lab_ASAP/0-motions_raw_tairantestbed_smpl_video_APT_level1_amass.pkl", false),
    ("LeCAR-Lab_ASAP/0-motions_raw_tairantestbed_smpl_video_lebron1_filter_amass.pkl", false),
    ("LeCAR-Lab_ASAP/0-motions_raw_tairantestbed_smpl_video_shoot_level1_filter_amass.pkl", true),
    ("LeCAR-Lab_ASAP/0-motions_raw_tairantestbed_smpl_video_single_foot_balance_level3_filter_amass.pkl", false),
    ("LeCAR-Lab_ASAP/0-motions_raw_tairantestbed_smpl_video_squat_level1_filter_amass.pkl", false),
    ("LeCAR-Lab_ASAP/0-motions_raw_tairantestbed_smpl_video_step_forward_back_level1_filter_amass.pkl", false),
    ("LeCAR-Lab_ASAP/0-motions_raw_tairantestbed_smpl_video_step_forward_back_level3_filter_amass.pkl", false),
    ("LeCAR-Lab_ASAP/0-motions_raw_tairantestbed_smpl_video_step_forward_forward_level1_filter_amass.pkl", false),
    ("LeCAR-Lab_ASAP/0-motions_raw_tairantestbed_smpl_video_step_forward_forward_level4_filter_amass.pkl", false),
    ("LeCAR-Lab_ASAP/0-motions_raw_tairantestbed_smpl_video_walk_level1_filter_amass.pkl", false),
    ("LeCAR-Lab_ASAP/0-motions_raw_tairantestbed_smpl_video_walk_level3_filter_amass.pkl", true),
    ("TeleHuman_PBHC/Hooks_punch.pkl", false),
    ("TeleHuman_PBHC/Horse-stance_pose.pkl", false),
    ("zixuan417_humanoid-general-motion-tracking/kick_walk.pkl", false),
    ("NVlabs_ProtoMotions/g1_kimodo_generated/output_high5.csv", false),
    ("zixuan417_humanoid-general-motion-tracking/squat.pkl", false),
    ("wbc-mjlab_wbc-mjlab/lafan1_g1/walk1_subject1_f2400-3300.csv", false),
];

#[test]
fn the_target_clips_start_on_the_floor_except_in_flight() {
    let robot = Robot::g1();
    // Over uniform starts as the env draws them: a clip uniformly, then a frame uniformly.
    let (mut airborne, mut old_airborne) = (0.0f64, 0.0f64);
    for (rel, jumps) in TARGETS {
        let Some(path) = vms_testutil::reference(&format!("motions/{rel}")) else {
            return;
        };
        let options = ReadOptions {
            quat_order: if rel.starts_with("NVlabs") {
                QuatOrder::Wxyz
            } else {
                QuatOrder::Xyzw
            },
            ..ReadOptions::default()
        };
        let m = load_file(&path, &options, robot).unwrap().remove(0);
        let f = Floor::estimate(&m.track, m.clip.fps).unwrap();
        let r = f.report(&m.track.lowest_z);
        assert!(
            r.frame0_drop_m < 0.01,
            "{rel}: starts {:.3} m up",
            r.frame0_drop_m
        );
        if !jumps {
            assert!(
                r.airborne_start_fraction < 0.02,
                "{rel}: {:.1} % of its starts in the air",
                100.0 * r.airborne_start_fraction
            );
        }
        airborne += r.airborne_start_fraction / TARGETS.len() as f64;
        // The previous rule: 5 cm above the lowest point over all frames started in the air.
        let low = m
            .track
            .lowest_z
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let high = m.track.lowest_z.iter().filter(|&&z| z - low > 0.05).count();
        old_airborne += high as f64 / m.clip.frames() as f64 / TARGETS.len() as f64;
    }
    let (new, old) = (airborne, old_airborne);
    eprintln!(
        "starts in the air: {:.1} % (the previous rule: {:.1} %)",
        100.0 * new,
        100.0 * old
    );
    assert!(
        old > 0.25,
        "the previous rule started {:.0} % in the air",
        100.0 * old
    );
    assert!(
        new < 0.05,
        "{:.1} % of all starts in the air (was {:.0} %)",
        100.0 * new,
        100.0 * old
    );
}
