//! `vms eval --record`, `vms render` and `vms view` from the command line: files, messages,
//! and a viewer that serves, stops on SIGTERM and leaves nothing listening.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::cli::{train_tiny, vms};

fn ok(o: &std::process::Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).to_string()
}

fn fails(o: &std::process::Output) -> String {
    assert!(
        !o.status.success(),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    String::from_utf8_lossy(&o.stderr).to_string()
}

fn get(addr: &str, path: &str) -> String {
    vms_testutil::http::get(addr, path).1
}

#[test]
fn eval_records_render_draws_and_view_serves_a_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let run = train_tiny(dir.path());
    let ckpt = run.join("model_1");
    let c = ckpt.to_str().unwrap();
    let out = dir.path().join("eval");
    let o = vms(&[
        "eval",
        c,
        "--motions",
        "builtin:stand",
        "builtin:squat",
        "--threads",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--record",
    ]);
    ok(&o);
    let index: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("rollouts/index.json")).unwrap())
            .unwrap();
    let clips: Vec<&str> = index
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["clip"].as_str().unwrap())
        .collect();
    assert_eq!(clips.len(), 2);
    assert!(
        clips.contains(&"stand") && clips.contains(&"squat"),
        "{clips:?}"
    );
    for gif in ["best.gif", "worst.gif"] {
        assert_eq!(
            &std::fs::read(out.join(gif)).unwrap()[..6],
            b"GIF89a",
            "{gif}"
        );
    }
    // From the recording, without running anything.
    let gif = dir.path().join("squat.gif");
    let said = ok(&vms(&[
        "render",
        "--eval",
        out.to_str().unwrap(),
        "--clip",
        "squat",
        "--out",
        gif.to_str().unwrap(),
        "--frames",
        "0..6",
        "--size",
        "64x48",
    ]));
    assert!(
        said.contains("6 frames of 64x48") && said.contains("clip squat"),
        "{said}"
    );
    assert_eq!(&std::fs::read(&gif).unwrap()[..6], b"GIF89a");
    // From the checkpoint, as a contact sheet.
    let png = dir.path().join("stand.png");
    let said = ok(&vms(&[
        "render",
        c,
        "--motion",
        "builtin:stand",
        "--out",
        png.to_str().unwrap(),
        "--tiles",
        "4",
        "--size",
        "80x60",
    ]));
    assert!(said.contains("4 tiles of 320x60"), "{said}");
    assert_eq!(&std::fs::read(&png).unwrap()[..4], b"\x89PNG");
    // Bad requests name what is wrong.
    let eval_dir = out.to_str().unwrap();
    for (args, said) in [
        (
            vec!["--eval", eval_dir, "--clip", "nope", "--out", "x.gif"],
            vec!["no clip `nope`", "squat"],
        ),
        (
            vec!["--replay", "--motion", "builtin:stand", "--out", "x.mp4"],
            vec![".gif", ".png"],
        ),
        (
            vec!["--replay", "--motion", "builtin:no_such", "--out", "x.gif"],
            vec!["no_such"],
        ),
        (
            vec![
                "--replay",
                "--motion",
                "builtin:stand",
                "--out",
                "x.gif",
                "--size",
                "64",
            ],
            vec!["--size 64"],
        ),
    ] {
        let e = fails(&vms(&[&["render"], &args[..]].concat()));
        assert!(said.iter().all(|s| e.contains(s)), "{args:?}: {e}");
    }
    let e = fails(&vms(&["view", "--eval", dir.path().to_str().unwrap()]));
    assert!(e.contains("--record"), "{e}");

    // The viewer on the checkpoint: it serves the page and the clips, stops on SIGTERM.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let addr = format!("127.0.0.1:{port}");
    let mut view = Command::new(env!("CARGO_BIN_EXE_vms"))
        .args(["view", c, "--motions", "builtin:stand", "--listen", &addr])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(view.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    assert!(line.contains(&format!("http://{addr}/")), "{line}");
    assert!(get(&addr, "/").contains("viewer.js"));
    let clips = get(&addr, "/api/clips");
    assert!(
        clips.contains("\"rollout\"") && clips.contains("\"stand\""),
        "{clips}"
    );
    let frames = get(&addr, "/api/stream/0");
    assert!(frames.matches("event: frame").count() >= 2, "{frames}");
    // The page of `vms view` in headless Chromium, opened paused at step 1 of the clip.
    if let Some(chromium) = vms_testutil::browser::chromium() {
        let url = format!("http://{addr}/?frame=1");
        let dom = vms_testutil::browser::dump_dom(&chromium, &dir.path().join("p"), &url, 8000);
        assert_eq!(vms_testutil::browser::shown_frame(&dom), Some(1), "{dom}");
        assert!(dom.contains("clip stand"), "{dom}");
    }
    // A second viewer on the taken port is refused by the flag's name.
    let e = fails(&vms(&[
        "view",
        "--replay",
        "--motions",
        "builtin:stand",
        "--listen",
        &addr,
    ]));
    assert!(e.contains("--listen") && e.contains(&addr), "{e}");
    unsafe { libc::kill(view.id() as i32, libc::SIGTERM) };
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = view.try_wait().unwrap() {
            break s;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "vms view did not stop on SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(status.success(), "{status}");
    std::net::TcpListener::bind(&addr).expect("nothing listens after the stop");

    // A checkpoint of another layout: refused, naming the hash, before anything listens.
    let meta = run.join("model_1.json");
    let mut j: Value = serde_json::from_str(&std::fs::read_to_string(&meta).unwrap()).unwrap();
    j["layout_hash"] = Value::from("0000");
    std::fs::write(&meta, j.to_string()).unwrap();
    let e = fails(&vms(&[
        "view",
        c,
        "--motions",
        "builtin:stand",
        "--listen",
        &addr,
    ]));
    assert!(e.contains("0000"), "{e}");
}
