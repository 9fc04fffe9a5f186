//! Headless Chromium for the viewer's tests: Debian's `chromium` (which `.ci/run` installs) or
//! `VMS_CHROMIUM`, started as the machine allows it — no sandbox, software WebGL (SwiftShader),
//! a fresh profile, background networking off (this machine's closed network refuses it).

use std::path::{Path, PathBuf};
use std::process::Command;

/// The Chromium to run, or `None` after printing why the calling test skips (under CI, where
/// `.ci/run` installs it, a missing Chromium fails the test instead).
pub fn chromium() -> Option<PathBuf> {
    let candidates = std::env::var_os("VMS_CHROMIUM")
        .map(PathBuf::from)
        .into_iter()
        .chain(
            [
                "/usr/bin/chromium",
                "/usr/bin/chromium-browser",
                "/usr/bin/google-chrome",
            ]
            .map(PathBuf::from),
        );
    for c in candidates {
        if c.is_file() {
            return Some(c);
        }
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "CI must run the viewer's browser tests: no Chromium (.ci/run installs Debian's `chromium`)"
    );
    println!("SKIP: no Chromium (install Debian's `chromium`, or set VMS_CHROMIUM)");
    None
}

/// Chromium's flags for the tests: headless, no sandbox, software WebGL (SwiftShader), nothing
/// that reaches the network on its own, an 800×600 window.
pub const HEADLESS_FLAGS: &[&str] = &[
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--window-size=800,600",
    "--hide-scrollbars",
];

/// `python3 cdp_drive.py CHROMIUM URL OUTDIR [--live] -- HEADLESS_FLAGS…`: the page at `url`
/// driven over the DevTools protocol (see the script's docstring for what it does and prints).
pub fn cdp_drive(chromium: &Path, url: &str, out: &Path, live: bool) -> Command {
    let mut c = Command::new("python3");
    c.arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("cdp_drive.py"))
        .arg(chromium)
        .arg(url)
        .arg(out);
    if live {
        c.arg("--live");
    }
    c.arg("--").args(HEADLESS_FLAGS);
    c
}

/// `chromium --headless …` with a fresh profile in `profile` and an 800×600 window.
pub fn headless(chromium: &Path, profile: &Path) -> Command {
    let mut c = Command::new(chromium);
    c.args(HEADLESS_FLAGS)
        .arg(format!("--user-data-dir={}", profile.display()));
    c
}

/// The page at `url` after `budget_ms` of its (virtual) time, as `--dump-dom` prints it.
pub fn dump_dom(chromium: &Path, profile: &Path, url: &str, budget_ms: u32) -> String {
    let out = headless(chromium, profile)
        .arg("--dump-dom")
        .arg(format!("--virtual-time-budget={budget_ms}"))
        .arg(url)
        .output()
        .expect("chromium runs");
    String::from_utf8_lossy(&out.stdout).to_string()
}

/// The frame the viewer page shows (`<body data-frame="N">`) in a dumped DOM.
pub fn shown_frame(dom: &str) -> Option<usize> {
    let at = dom.find("data-frame=\"")?;
    dom[at + 12..].split('"').next()?.parse().ok()
}
