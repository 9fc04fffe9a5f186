use std::fs::File;
use std::path::Path;

use vms_actor::eval_run::DriverKind;
use vms_robot::Robot;
use vms_view::recording::Recording;
use vms_view::render::{render, RenderOptions};

use crate::common::{record, spec};

/// The frames of a GIF as RGBA images.
fn gif_frames(path: &Path) -> (u16, u16, Vec<Vec<u8>>) {
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::RGBA);
    let mut d = opts.read_info(File::open(path).unwrap()).unwrap();
    let (w, h) = (d.width(), d.height());
    let mut frames = Vec::new();
    while let Some(f) = d.read_next_frame().unwrap() {
        assert_eq!(
            (f.width, f.height),
            (w, h),
            "every frame is the whole image"
        );
        frames.push(f.buffer.to_vec());
    }
    (w, h, frames)
}

/// Pixels of the robot (its blue, shaded) and of the ghost over the floor (orange blended into
/// grey), with their centroids.
struct Census {
    robot: usize,
    ghost: usize,
    target: usize,
    robot_at: (f64, f64),
    ghost_at: (f64, f64),
}

fn census(rgba: &[u8], w: usize) -> Census {
    let (mut c, mut rs, mut gs) = (
        Census {
            robot: 0,
            ghost: 0,
            target: 0,
            robot_at: (0.0, 0.0),
            ghost_at: (0.0, 0.0),
        },
        (0.0, 0.0),
        (0.0, 0.0),
    );
    for (i, p) in rgba.chunks_exact(4).enumerate() {
        let (r, g, b) = (p[0] as i32, p[1] as i32, p[2] as i32);
        let (x, y) = ((i % w) as f64, (i / w) as f64);
        if b > r + 40 && b > g + 20 {
            c.robot += 1;
            rs = (rs.0 + x, rs.1 + y);
        } else if r > b + 45 && g > b + 15 && r > g {
            c.ghost += 1;
            gs = (gs.0 + x, gs.1 + y);
        } else if r > 150 && g < 90 && b < 90 {
            c.target += 1;
        }
    }
    c.robot_at = (rs.0 / c.robot.max(1) as f64, rs.1 / c.robot.max(1) as f64);
    c.ghost_at = (gs.0 / c.ghost.max(1) as f64, gs.1 / c.ghost.max(1) as f64);
    c
}

fn walk(shift: isize) -> Recording {
    record(&spec(&["walk_forward"], DriverKind::Replay { shift })).remove(0)
}

#[test]
fn a_gif_has_the_frames_and_the_size_asked_for() {
    let rec = walk(0);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("walk.gif");
    let opts = RenderOptions {
        size: (160, 120),
        steps: 5..35,
        every: 3,
        text: false,
        ..Default::default()
    };
    let r = render(Robot::g1(), &rec, &out, &opts).unwrap();
    assert_eq!((r.frames, r.width, r.height), (10, 160, 120));
    let (w, h, frames) = gif_frames(&out);
    assert_eq!((w, h, frames.len()), (160, 120, 10));
    // The robot moves: the first and the last frame differ.
    assert_ne!(frames[0], frames[9]);
}

#[test]
fn a_replayed_reference_overlaps_its_ghost_and_a_shifted_one_shows_both() {
    // The walk replayed 100 frames (2 s) ahead of its reference: robot and ghost apart.
    let dir = tempfile::tempdir().unwrap();
    let opts = RenderOptions {
        size: (320, 240),
        steps: 60..61,
        text: false,
        ..Default::default()
    };
    let mut seen = Vec::new();
    for shift in [0, 100] {
        let out = dir.path().join(format!("shift{shift}.gif"));
        render(Robot::g1(), &walk(shift), &out, &opts).unwrap();
        let (w, _, frames) = gif_frames(&out);
        seen.push(census(&frames[0], w as usize));
    }
    let (same, apart) = (&seen[0], &seen[1]);
    assert!(same.robot > 500, "the robot is drawn: {} px", same.robot);
    assert!(
        same.target > 10,
        "the keybody targets are drawn: {} px",
        same.target
    );
    assert!(
        (same.ghost as f64) < 0.15 * same.robot as f64,
        "aligned, the ghost hides behind the robot: {} ghost px, {} robot px",
        same.ghost,
        same.robot
    );
    assert!(
        apart.ghost as f64 > 0.4 * apart.robot as f64,
        "shifted by 100 frames, the ghost shows beside the robot: {} ghost px, {} robot px",
        apart.ghost,
        apart.robot
    );
    let d = ((apart.robot_at.0 - apart.ghost_at.0).powi(2)
        + (apart.robot_at.1 - apart.ghost_at.1).powi(2))
    .sqrt();
    assert!(d > 15.0, "robot and ghost are apart on screen: {d:.1} px");
    assert!(
        apart.robot_at.0 > apart.ghost_at.0,
        "the robot, ahead along +x, is right of its ghost: {:?} vs {:?}",
        apart.robot_at,
        apart.ghost_at
    );
}

#[test]
fn a_contact_sheet_tiles_the_steps_and_bad_requests_say_what_is_wrong() {
    let rec = walk(0);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sheet.png");
    let opts = RenderOptions {
        size: (120, 90),
        tiles: 6,
        text: false,
        ..Default::default()
    };
    let r = render(Robot::g1(), &rec, &out, &opts).unwrap();
    assert_eq!((r.frames, r.width, r.height), (6, 480, 180));
    let img = image::open(&out).unwrap();
    assert_eq!((img.width(), img.height()), (480, 180));

    let e = render(Robot::g1(), &rec, &dir.path().join("x.mp4"), &opts)
        .unwrap_err()
        .to_string();
    assert!(e.contains(".gif") && e.contains(".png"), "{e}");
    let e = render(
        Robot::g1(),
        &rec,
        &dir.path().join("x.gif"),
        &RenderOptions {
            steps: 100_000..100_010,
            ..opts.clone()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("no steps"), "{e}");
}
