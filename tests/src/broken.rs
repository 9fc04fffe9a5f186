//! Deliberately broken motion files for the curation tests, written as LAFAN-style CSV (23
//! joints, 30 columns, read as 30 Hz) from the built-in standing clip: `teleport.csv` (the root
//! jumps 1 m forward halfway through) and `over_limits.csv` (four leg joints 1.5 rad past their
//! upper limits for a second).

use std::path::{Path, PathBuf};

use vms_robot::Robot;

/// Writes the two files into `dir`; returns their paths.
pub fn write_broken_clips(dir: &Path) -> Vec<PathBuf> {
    let robot = Robot::g1();
    let spec = vms_motion::builtin::catalog()
        .iter()
        .find(|s| s.name == "stand")
        .expect("built-in stand");
    let clip = vms_motion::builtin::generate(spec, robot).expect("stand clip");
    let (_, hi) = robot.joint_limits();
    let frames = 120;
    let row =
        |t: usize, dx: f64, over: bool| {
            let p = clip.root_pos[t];
            let r = clip.root_rot[t];
            let mut cells = vec![p.x + dx, p.y, p.z, r.i, r.j, r.k, r.w];
            cells.extend(clip.q[t].iter().enumerate().map(|(j, &q)| {
                if over && j < 4 {
                    hi[j] + 1.5
                } else {
                    q
                }
            }));
            cells
                .iter()
                .map(|c| format!("{c:.6}"))
                .collect::<Vec<_>>()
                .join(",")
        };
    let write = |name: &str, f: &dyn Fn(usize) -> String| {
        let path = dir.join(name);
        let text: String = (0..frames).map(|t| f(t) + "\n").collect();
        std::fs::write(&path, text).expect("write broken clip");
        path
    };
    vec![
        write("teleport.csv", &|t| {
            row(t, if t >= frames / 2 { 1.0 } else { 0.0 }, false)
        }),
        write("over_limits.csv", &|t| row(t, 0.0, (40..70).contains(&t))),
    ]
}
