use std::io::Write;
use std::net::{SocketAddr, TcpStream};
use std::time::Duration;

use tokio_util::sync::CancellationToken;
use vms_actor::eval_run::DriverKind;
use vms_robot::Robot;
use vms_view::server::{serve, Source, Viewer};

use crate::common::{record, spec};

/// GET `path`: (status code, body).
pub fn get(addr: SocketAddr, path: &str) -> (u16, String) {
    vms_testutil::http::get(&addr.to_string(), path)
}

/// The JSON of every `frame` event of an event stream.
pub fn frames(sse: &str) -> Vec<serde_json::Value> {
    sse.split("\n\n")
        .filter_map(|ev| {
            let mut name = "";
            let mut data = String::new();
            for line in ev.lines() {
                if let Some(v) = line.strip_prefix("event:") {
                    name = v.trim();
                } else if let Some(v) = line.strip_prefix("data:") {
                    data.push_str(v.trim_start());
                }
            }
            (name == "frame").then(|| serde_json::from_str(&data).unwrap())
        })
        .collect()
}

pub fn start(rt: &tokio::runtime::Runtime, source: Source) -> (Viewer, CancellationToken) {
    let stop = CancellationToken::new();
    let v = rt
        .block_on(serve(
            "127.0.0.1:0".parse().unwrap(),
            Robot::g1(),
            "test".into(),
            source,
            stop.clone(),
        ))
        .unwrap();
    (v, stop)
}

#[test]
fn the_server_gives_the_page_the_scene_and_every_frame_then_stops_leaving_nothing_listening() {
    let rt = tokio::runtime::Runtime::new().unwrap();
    let recs = record(&spec(&["stand", "squat"], DriverKind::Replay { shift: 0 }));
    let steps: Vec<usize> = recs.iter().map(|r| r.steps.len()).collect();
    let (viewer, stop) = start(&rt, Source::Recorded(recs));
    let addr = viewer.addr;

    let (code, html) = get(addr, "/");
    assert_eq!(code, 200);
    assert!(
        html.contains("importmap") && html.contains("/viewer.js"),
        "{html}"
    );
    let (code, three) = get(addr, "/vendor/three/three.module.min.js");
    assert_eq!(code, 200);
    assert!(
        three.len() > 500_000 && three.contains("REVISION"),
        "three.js is served whole"
    );
    assert_eq!(get(addr, "/vendor/three/LICENSE").0, 200);

    let (_, scene) = get(addr, "/api/scene");
    let scene: serde_json::Value = serde_json::from_str(&scene).unwrap();
    let links = scene["links"].as_array().unwrap();
    assert_eq!(links.len(), Robot::g1().model.links.len());
    let prims: usize = links
        .iter()
        .map(|l| l["prims"].as_array().unwrap().len())
        .sum();
    assert!(prims >= 20, "{prims} primitives");
    assert_eq!(
        scene["keybodies"].as_array().unwrap().len(),
        Robot::g1().keybodies.len()
    );

    let (_, clips) = get(addr, "/api/clips");
    let clips: serde_json::Value = serde_json::from_str(&clips).unwrap();
    assert_eq!(clips["source"], "recorded");
    assert_eq!(clips["clips"][1]["name"], "squat");

    let (code, sse) = get(addr, "/api/stream/1");
    assert_eq!(code, 200);
    let f = frames(&sse);
    assert_eq!(f.len(), steps[1]);
    assert_eq!(f[0]["robot"].as_array().unwrap().len(), links.len());
    assert_eq!(f[10]["step"], 10);
    assert!(f[..f.len() - 1].iter().all(|x| x["ended"].is_null()));
    assert_eq!(f.last().unwrap()["ended"], "completed");

    let (code, msg) = get(addr, "/api/stream/7");
    assert_eq!(code, 404);
    assert!(
        msg.contains("no clip `7`") && msg.contains("stand, squat"),
        "{msg}"
    );

    // A second viewer on the same port: refused with the flag to change.
    let other = rt.block_on(serve(
        addr,
        Robot::g1(),
        "other".into(),
        Source::Recorded(record(&spec(&["stand"], DriverKind::Replay { shift: 0 }))),
        CancellationToken::new(),
    ));
    let e = other.err().expect("the port is taken").to_string();
    assert!(
        e.contains("--listen") && e.contains(&addr.to_string()),
        "{e}"
    );

    // Stopping ends open streams too, and frees the port.
    let mut open = TcpStream::connect(addr).unwrap();
    write!(open, "GET /api/stream/0 HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
    std::thread::sleep(Duration::from_millis(200));
    stop.cancel();
    rt.block_on(async {
        tokio::time::timeout(Duration::from_secs(10), viewer.task)
            .await
            .expect("the server stops")
            .unwrap()
    });
    std::net::TcpListener::bind(addr).expect("nothing listens after the stop");
}

#[test]
fn a_rollout_source_streams_the_rollout_as_it_runs_and_replays_it_after() {
    let rt = tokio::runtime::Runtime::new().unwrap();
    // The clip 10 cm above its floor: the start is placed on the ground, and the reference the
    // episode is compared with (and its ghost) comes down with it.
    let floating = || {
        let mut s = spec(&["walk_forward"], DriverKind::PdBaseline);
        let mut r = s.refs[0].clone();
        vms_motion::ground::shift_root_height(&mut r.clip, 0.1);
        r.track = vms_motion::MotionTrack::new(&r.clip, s.robot);
        s.refs = std::sync::Arc::new(vec![r]);
        s
    };
    let s = floating();
    let expected = record(&floating()).remove(0);
    let (viewer, stop) = start(&rt, Source::Rollout(Box::new(s)));
    let (_, clips) = get(viewer.addr, "/api/clips");
    assert!(clips.contains("\"rollout\""), "{clips}");
    let first = frames(&get(viewer.addr, "/api/stream/0").1);
    assert_eq!(first.len(), expected.steps.len());
    let end = first.last().unwrap()["ended"].as_str().unwrap().to_string();
    assert!(end.starts_with("fell:"), "{end}");
    // The errors streamed are those `vms eval` scores for the same rollout.
    for (f, s) in first.iter().zip(&expected.steps) {
        assert!((f["errors"][0].as_f64().unwrap() - s.errors[0] as f64).abs() < 1e-3);
    }
    // The ghost is the clip raised by the episode's reference shift, as the recording has it.
    for f in &first {
        let t = f["ref_frame"].as_u64().unwrap() as usize;
        let z = f["ghost"][0][2].as_f64().unwrap();
        let want = expected.clip.root_pos[t][2] as f64;
        assert!(
            (z - want).abs() < 1e-6,
            "frame {t}: ghost at {z}, recorded {want}"
        );
    }
    let again = frames(&get(viewer.addr, "/api/stream/0").1);
    assert_eq!(again, first);
    stop.cancel();
    rt.block_on(viewer.task).unwrap();
}
