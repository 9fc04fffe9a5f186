//! The page in headless Chromium (Debian's `chromium`, which `.ci/run` installs; elsewhere these
//! tests print why they skip): WebGL by SwiftShader, background networking off, a fresh
//! profile. The rollout shown is the walk replayed 100 frames ahead of its reference, so the
//! robot and its ghost stand apart, the robot farther along +x (to the right on screen).

use std::path::Path;

use vms_actor::eval_run::DriverKind;
use vms_testutil::browser::{cdp_drive, chromium, dump_dom, headless, shown_frame};
use vms_view::server::Source;

use crate::common::{record, spec};
use crate::server::start;

/// Robot-blue and ghost-orange pixels of a screenshot, with their mean x.
fn colours(png: &Path) -> (usize, f64, usize, f64) {
    let img = image::open(png).unwrap().to_rgb8();
    let (mut nr, mut xr, mut ng, mut xg) = (0, 0.0, 0, 0.0);
    for (x, _, p) in img.enumerate_pixels() {
        let (r, g, b) = (p[0] as i32, p[1] as i32, p[2] as i32);
        if b > r + 40 && b > g + 20 {
            nr += 1;
            xr += x as f64;
        } else if r > b + 45 && g > b + 15 && r > g {
            ng += 1;
            xg += x as f64;
        }
    }
    (nr, xr / nr.max(1) as f64, ng, xg / ng.max(1) as f64)
}

fn walk_ahead() -> Source {
    Source::Recorded(record(&spec(
        &["walk_forward"],
        DriverKind::Replay { shift: 100 },
    )))
}

#[test]
fn the_page_draws_the_robot_and_its_ghost_at_a_known_frame() {
    let Some(chromium) = chromium() else { return };
    let rt = tokio::runtime::Runtime::new().unwrap();
    let (viewer, stop) = start(&rt, walk_ahead());
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join("frame60.png");
    let out = headless(&chromium, &dir.path().join("p1"))
        .arg(format!("--screenshot={}", shot.display()))
        .arg("--virtual-time-budget=8000")
        .arg(format!("http://{}/?frame=60", viewer.addr))
        .output()
        .unwrap();
    assert!(
        shot.exists(),
        "no screenshot: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (robot, robot_x, ghost, ghost_x) = colours(&shot);
    assert!(robot > 800, "the robot is drawn: {robot} px");
    assert!(ghost > 300, "the ghost is drawn: {ghost} px");
    assert!(
        robot_x > ghost_x + 10.0,
        "the robot, 100 frames ahead, is to the right of its ghost: x {robot_x:.0} vs {ghost_x:.0}"
    );
    // The page itself says which frame it shows.
    let url = format!("http://{}/?frame=60", viewer.addr);
    let dom = dump_dom(&chromium, &dir.path().join("p2"), &url, 8000);
    assert_eq!(shown_frame(&dom), Some(60), "{dom}");
    assert!(dom.contains("60 / "), "the counter reads frame 60: {dom}");
    stop.cancel();
    rt.block_on(viewer.task).unwrap();
}

#[test]
fn the_page_plays_pauses_and_scrubs_under_the_devtools_protocol() {
    let Some(chromium) = chromium() else { return };
    let rt = tokio::runtime::Runtime::new().unwrap();
    let (viewer, stop) = start(&rt, walk_ahead());
    let dir = tempfile::tempdir().unwrap();
    let out = cdp_drive(
        &chromium,
        &format!("http://{}/", viewer.addr),
        dir.path(),
        false,
    )
    .output()
    .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(r["error"].is_null(), "{r}");
    let (a, b) = (
        r["frame_a"].as_i64().unwrap(),
        r["frame_b"].as_i64().unwrap(),
    );
    assert!(b > a, "playing advances the frame: {a} then {b}");
    assert_eq!(r["paused_frame"], 60, "{r}");
    assert_eq!(r["paused_frame_later"], 60, "paused, the frame stays: {r}");
    assert!(
        r["counter_paused"].as_str().unwrap().starts_with("60 / "),
        "{r}"
    );
    assert!(
        r["overlay_paused"].as_str().unwrap().contains("frame 60 /"),
        "{r}"
    );
    assert_eq!(r["scrub_frame"], 20, "the scrub bar moves the frame: {r}");
    let paused = image::open(dir.path().join("paused.png"))
        .unwrap()
        .to_rgb8();
    let later = image::open(dir.path().join("paused_later.png"))
        .unwrap()
        .to_rgb8();
    assert_eq!(paused.dimensions(), later.dimensions());
    let differing = paused
        .pixels()
        .zip(later.pixels())
        .filter(|(p, q)| p != q)
        .count();
    assert!(
        differing < 50,
        "paused, nothing moves: {differing} pixels changed"
    );
    let (robot, _, ghost, _) = colours(&dir.path().join("paused.png"));
    assert!(
        robot > 800 && ghost > 300,
        "robot {robot} px, ghost {ghost} px"
    );
    stop.cancel();
    rt.block_on(viewer.task).unwrap();
}
