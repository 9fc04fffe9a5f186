//! `vms render`: a recorded rollout drawn without a browser, from a fixed camera, as an animated
//! GIF or a PNG contact sheet. The robot (blue, opaque, with its shadow) and the reference ghost
//! (orange, translucent) are the URDF's collision primitives, tessellated, flat-shaded and drawn
//! far to near (painter's algorithm, back faces culled) with plotters' bitmap backend, which also
//! encodes the GIF; red dots are the reference keybodies, green the goal window.

use std::ops::Range;
use std::path::Path;

use nalgebra::{Isometry3, Point3, Vector3};
use plotters::coord::Shift;
use plotters::prelude::*;
use vms_robot::{Robot, Shape};

use crate::error::ViewError;
use crate::recording::Recording;
use crate::scene::{root_pose, FrameBuilder, ViewFrame};

/// The robot's colour.
pub const ROBOT_RGB: (u8, u8, u8) = (52, 101, 196);
/// The ghost's colour (drawn at [`GHOST_ALPHA`]).
pub const GHOST_RGB: (u8, u8, u8) = (245, 140, 30);
pub const GHOST_ALPHA: f64 = 0.45;
/// Keybody targets.
pub const TARGET_RGB: (u8, u8, u8) = (220, 30, 30);
/// Goal window markers.
pub const WINDOW_RGB: (u8, u8, u8) = (30, 160, 60);
const SKY: RGBColor = RGBColor(246, 247, 250);
const TILE_A: (u8, u8, u8) = (226, 226, 220);
const TILE_B: (u8, u8, u8) = (206, 206, 200);

/// How to render.
#[derive(Debug, Clone)]
pub struct RenderOptions {
    /// Image size in pixels.
    pub size: (u32, u32),
    /// The steps drawn (clamped to the recording).
    pub steps: Range<usize>,
    /// Every k-th step of that range.
    pub every: usize,
    /// Tiles of a PNG contact sheet (evenly spaced over the selected steps).
    pub tiles: usize,
    /// Text overlay (needs a TrueType font, see [`crate::font`]).
    pub text: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            size: (480, 360),
            steps: 0..usize::MAX,
            every: 1,
            tiles: 8,
            text: true,
        }
    }
}

/// What was written.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    /// GIF frames (or PNG tiles).
    pub frames: usize,
    /// Image size.
    pub width: u32,
    pub height: u32,
}

/// A fixed pinhole camera.
#[derive(Debug, Clone)]
pub struct Camera {
    view: Isometry3<f64>,
    eye: Point3<f64>,
    focal: f64,
    cx: f64,
    cy: f64,
}

impl Camera {
    /// A camera seeing every root position in `points` from the robot's right (−y, a little
    /// toward +x), slightly above: +x runs left to right across the picture.
    pub fn framing(points: &[Point3<f64>], (w, h): (u32, u32)) -> Camera {
        let (mut lo, mut hi) = (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        );
        for p in points {
            lo = lo.inf(&p.coords);
            hi = hi.sup(&p.coords);
        }
        if points.is_empty() {
            (lo, hi) = (Vector3::zeros(), Vector3::zeros());
        }
        let mut target = Point3::from((lo + hi) * 0.5);
        target.z = 0.7;
        let half = ((hi - lo).xy().norm() * 0.5).max(0.5);
        let fov = 40f64.to_radians();
        let dist = (half / (fov * 0.5).tan() + 1.4).max(3.0);
        let dir = Vector3::new(0.3, -1.0, 0.3).normalize();
        let eye = target + dir * dist;
        Camera {
            view: Isometry3::look_at_rh(&eye, &target, &Vector3::z()),
            eye,
            focal: h as f64 / (2.0 * (fov * 0.5).tan()),
            cx: w as f64 * 0.5,
            cy: h as f64 * 0.5,
        }
    }

    /// Pixel of a world point (None behind the camera).
    pub fn project(&self, p: &Point3<f64>) -> Option<(i32, i32)> {
        let c = self.view * p;
        if c.z > -0.05 {
            return None;
        }
        let x = self.cx + self.focal * c.x / -c.z;
        let y = self.cy - self.focal * c.y / -c.z;
        (x.is_finite() && y.is_finite() && x.abs() < 1e5 && y.abs() < 1e5)
            .then_some((x.round() as i32, y.round() as i32))
    }
}

/// A flat face of a tessellated primitive, in its link's frame.
#[derive(Debug, Clone)]
struct Face {
    verts: Vec<Point3<f64>>,
    normal: Vector3<f64>,
}

const SEG: usize = 12;

fn ring(r: f64, z: f64, i: usize) -> Point3<f64> {
    let a = i as f64 * std::f64::consts::TAU / SEG as f64;
    Point3::new(r * a.cos(), r * a.sin(), z)
}

/// The side of a cylinder of radius r between heights z0 < z1.
fn tube(r: f64, z0: f64, z1: f64, out: &mut Vec<Face>) {
    for i in 0..SEG {
        let a = (i as f64 + 0.5) * std::f64::consts::TAU / SEG as f64;
        out.push(Face {
            verts: vec![
                ring(r, z0, i),
                ring(r, z0, i + 1),
                ring(r, z1, i + 1),
                ring(r, z1, i),
            ],
            normal: Vector3::new(a.cos(), a.sin(), 0.0),
        });
    }
}

/// Bands of a sphere of radius r centred at height zc, latitudes from `lat0` to `lat1` [rad].
fn cap(r: f64, zc: f64, lat0: f64, lat1: f64, bands: usize, out: &mut Vec<Face>) {
    for b in 0..bands {
        let l0 = lat0 + (lat1 - lat0) * b as f64 / bands as f64;
        let l1 = lat0 + (lat1 - lat0) * (b + 1) as f64 / bands as f64;
        let lm = 0.5 * (l0 + l1);
        for i in 0..SEG {
            let a = (i as f64 + 0.5) * std::f64::consts::TAU / SEG as f64;
            let p = |l: f64, k: usize| ring(r * l.cos(), zc + r * l.sin(), k);
            out.push(Face {
                verts: vec![p(l0, i), p(l0, i + 1), p(l1, i + 1), p(l1, i)],
                normal: Vector3::new(lm.cos() * a.cos(), lm.cos() * a.sin(), lm.sin()),
            });
        }
    }
}

fn tessellate(shape: &Shape) -> Vec<Face> {
    use std::f64::consts::FRAC_PI_2;
    let mut f = Vec::new();
    match shape {
        Shape::Box { size } => {
            let h = size * 0.5;
            for axis in 0..3 {
                for s in [-1.0, 1.0] {
                    let mut n = Vector3::zeros();
                    n[axis] = s;
                    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                    let corner = |a: f64, b: f64| {
                        let mut p = Vector3::zeros();
                        p[axis] = s * h[axis];
                        p[u] = a * h[u];
                        p[v] = b * h[v];
                        Point3::from(p)
                    };
                    f.push(Face {
                        verts: vec![
                            corner(-1., -1.),
                            corner(1., -1.),
                            corner(1., 1.),
                            corner(-1., 1.),
                        ],
                        normal: n,
                    });
                }
            }
        }
        Shape::Cylinder { radius, length } => {
            let z = length * 0.5;
            tube(*radius, -z, z, &mut f);
            for s in [-1.0, 1.0] {
                f.push(Face {
                    verts: (0..SEG).map(|i| ring(*radius, s * z, i)).collect(),
                    normal: Vector3::new(0.0, 0.0, s),
                });
            }
        }
        Shape::Capsule { radius, length } => {
            let z = length * 0.5;
            tube(*radius, -z, z, &mut f);
            cap(*radius, z, 0.0, FRAC_PI_2, 3, &mut f);
            cap(*radius, -z, -FRAC_PI_2, 0.0, 3, &mut f);
        }
        Shape::Sphere { radius } => cap(*radius, 0.0, -FRAC_PI_2, FRAC_PI_2, 6, &mut f),
        Shape::Mesh { .. } => {}
    }
    f
}

/// The robot's tessellated primitives: per link, (origin in the link frame, faces).
pub struct RobotMesh {
    links: Vec<Vec<(Isometry3<f64>, Vec<Face>)>>,
}

impl RobotMesh {
    pub fn of(robot: &Robot) -> RobotMesh {
        RobotMesh {
            links: robot
                .model
                .links
                .iter()
                .map(|l| {
                    l.collisions
                        .iter()
                        .map(|c| (c.origin, tessellate(&c.shape)))
                        .filter(|(_, f)| !f.is_empty())
                        .collect()
                })
                .collect(),
        }
    }
}

fn isometry(p: &[f32; 7]) -> Isometry3<f64> {
    root_pose(&[p[0], p[1], p[2]], &[p[3], p[4], p[5], p[6]])
}

fn rgba((r, g, b): (u8, u8, u8), k: f64, alpha: f64) -> RGBAColor {
    let s = |c: u8| (c as f64 * k).clamp(0.0, 255.0) as u8;
    RGBAColor(s(r), s(g), s(b), alpha)
}

fn draw_err<E: std::fmt::Debug>(path: &Path) -> impl Fn(E) -> ViewError + '_ {
    move |e| ViewError::Draw {
        path: path.to_path_buf(),
        message: format!("{e:?}"),
    }
}

/// A face to paint: its distance from the eye, its pixels, its colour.
type Painted = (f64, Vec<(i32, i32)>, RGBAColor);

/// Draws one frame onto `area` (filled first).
pub fn draw_frame<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    mesh: &RobotMesh,
    cam: &Camera,
    frame: &ViewFrame,
    overlay: Option<&str>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    area.fill(&SKY)?;
    let light = Vector3::new(0.35, -0.45, 0.82).normalize();
    // The floor: 0.5 m tiles around the robot.
    let (rx, ry) = (frame.robot[0][0] as f64, frame.robot[0][1] as f64);
    let (ix, iy) = ((rx / 0.5).floor() as i64, (ry / 0.5).floor() as i64);
    for i in ix - 10..ix + 10 {
        for j in iy - 10..iy + 10 {
            let (x, y) = (i as f64 * 0.5, j as f64 * 0.5);
            let pts: Option<Vec<(i32, i32)>> =
                [(x, y), (x + 0.5, y), (x + 0.5, y + 0.5), (x, y + 0.5)]
                    .iter()
                    .map(|&(a, b)| cam.project(&Point3::new(a, b, 0.0)))
                    .collect();
            if let Some(pts) = pts {
                let c = if (i + j).rem_euclid(2) == 0 {
                    TILE_A
                } else {
                    TILE_B
                };
                area.draw(&Polygon::new(pts, rgba(c, 1.0, 1.0).filled()))?;
            }
        }
    }
    // Faces of both bodies, with the robot's shadow straight below it.
    let mut faces: Vec<Painted> = Vec::new();
    let mut shadow: Vec<Vec<(i32, i32)>> = Vec::new();
    for (poses, rgb, alpha, is_robot) in [
        (&frame.ghost, GHOST_RGB, GHOST_ALPHA, false),
        (&frame.robot, ROBOT_RGB, 1.0, true),
    ] {
        for (link, prims) in mesh.links.iter().enumerate() {
            let Some(pose) = poses.get(link) else {
                continue;
            };
            let pose = isometry(pose);
            for (origin, fs) in prims {
                let t = pose * origin;
                for f in fs {
                    let n = t.rotation * f.normal;
                    let w: Vec<Point3<f64>> = f.verts.iter().map(|v| t * v).collect();
                    let c = w.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / w.len() as f64;
                    if is_robot && n.z > 0.0 {
                        let s: Option<Vec<_>> = w
                            .iter()
                            .map(|p| cam.project(&Point3::new(p.x, p.y, 0.001)))
                            .collect();
                        shadow.extend(s);
                    }
                    if n.dot(&(cam.eye.coords - c)) <= 0.0 {
                        continue;
                    }
                    let Some(px) = w.iter().map(|p| cam.project(p)).collect::<Option<Vec<_>>>()
                    else {
                        continue;
                    };
                    let k = 0.45 + 0.55 * n.dot(&light).max(0.0);
                    faces.push(((cam.eye.coords - c).norm(), px, rgba(rgb, k, alpha)));
                }
            }
        }
    }
    for s in shadow {
        area.draw(&Polygon::new(s, rgba(TILE_B, 0.72, 1.0).filled()))?;
    }
    faces.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (_, px, c) in faces {
        area.draw(&Polygon::new(px, c.filled()))?;
    }
    for p in &frame.window {
        if let Some(px) = cam.project(&Point3::new(p[0] as f64, p[1] as f64, p[2] as f64)) {
            area.draw(&Circle::new(px, 2, rgba(WINDOW_RGB, 1.0, 1.0).filled()))?;
        }
    }
    for p in &frame.targets {
        if let Some(px) = cam.project(&Point3::new(p[0] as f64, p[1] as f64, p[2] as f64)) {
            area.draw(&Circle::new(px, 3, rgba(TARGET_RGB, 1.0, 1.0).filled()))?;
        }
    }
    if let Some(text) = overlay {
        for (i, line) in text.lines().enumerate() {
            let red = line.starts_with("fell");
            let style = ("sans-serif", 13)
                .into_font()
                .color(if red { &RED } else { &BLACK });
            area.draw(&Text::new(line.to_string(), (6, 4 + 15 * i as i32), style))?;
        }
    }
    Ok(())
}

/// The overlay lines of a frame.
pub fn overlay_text(clip: &str, frame: &ViewFrame, steps: usize) -> String {
    let mut s = format!(
        "{clip}  step {}/{}  frame {}/{}\nE_mpkpe {:.1} mm  E_mpjpe {:.3} rad  root {:.0} mm",
        frame.step,
        steps.saturating_sub(1),
        frame.ref_frame,
        frame.clip_frames.saturating_sub(1),
        frame.errors[0],
        frame.errors[1],
        frame.errors[2]
    );
    if let Some(e) = &frame.ended {
        s.push('\n');
        s.push_str(e);
    }
    s
}

/// The steps `opts` selects from a recording of `n` steps.
pub fn selected_steps(n: usize, opts: &RenderOptions) -> Vec<usize> {
    let end = opts.steps.end.min(n);
    (opts.steps.start.min(end)..end)
        .step_by(opts.every.max(1))
        .collect()
}

/// Renders `rec` to `path`: `.gif` an animation of the selected steps (at the recording's rate
/// divided by `every`), `.png` a contact sheet of `tiles` of them.
pub fn render(
    robot: &Robot,
    rec: &Recording,
    path: &Path,
    opts: &RenderOptions,
) -> Result<Rendered, ViewError> {
    let builder = FrameBuilder::new(robot, &rec.clip, rec.meta.horizon);
    let mut steps = selected_steps(rec.steps.len(), opts);
    if steps.is_empty() {
        return Err(ViewError::Input(format!(
            "{}: no steps to draw (the recording of `{}` has {}, asked for {:?})",
            path.display(),
            rec.meta.clip,
            rec.steps.len(),
            opts.steps
        )));
    }
    let (w, h) = opts.size;
    if !(16..=4096).contains(&w) || !(16..=4096).contains(&h) {
        return Err(ViewError::Input(format!(
            "--size {w}x{h}: each side 16 to 4096 pixels"
        )));
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let sheet = match ext.as_deref() {
        Some("gif") => false,
        Some("png") => true,
        _ => {
            return Err(ViewError::Input(format!(
                "{}: the output must end in .gif (animation) or .png (contact sheet)",
                path.display()
            )))
        }
    };
    if sheet && steps.len() > opts.tiles.max(1) {
        let n = opts.tiles.max(1);
        let picked: Vec<usize> = (0..n)
            .map(|i| steps[i * (steps.len() - 1) / (n - 1).max(1)])
            .collect();
        steps = picked;
    }
    let last = rec.steps.len() - 1;
    let frames: Vec<ViewFrame> = steps
        .iter()
        .map(|&i| {
            let end = (i == last)
                .then(|| crate::scene::ending(rec.meta.success, &rec.meta.terminated_by));
            builder.frame(i, &rec.steps[i], end)
        })
        .collect();
    let roots: Vec<Point3<f64>> = frames
        .iter()
        .flat_map(|f| [&f.robot[0], &f.ghost[0]])
        .map(|p| Point3::new(p[0] as f64, p[1] as f64, p[2] as f64))
        .collect();
    let cam = Camera::framing(&roots, (w, h));
    let text = opts.text && crate::font::register_font().is_ok();
    let overlay = |f: &ViewFrame| text.then(|| overlay_text(&rec.meta.clip, f, rec.steps.len()));
    let err = draw_err(path);
    let mesh = RobotMesh::of(robot);
    if sheet {
        let cols = frames.len().min(4) as u32;
        let rows = frames.len().div_ceil(4) as u32;
        let root = BitMapBackend::new(path, (w * cols, h * rows)).into_drawing_area();
        root.fill(&WHITE).map_err(&err)?;
        for (i, f) in frames.iter().enumerate() {
            let (c, r) = (i as u32 % 4, i as u32 / 4);
            let cell = root
                .clone()
                .shrink(((c * w) as i32, (r * h) as i32), (w, h));
            draw_frame(&cell, &mesh, &cam, f, overlay(f).as_deref()).map_err(&err)?;
        }
        root.present().map_err(&err)?;
        return Ok(Rendered {
            frames: frames.len(),
            width: w * cols,
            height: h * rows,
        });
    }
    let delay_ms = (1000.0 * opts.every.max(1) as f64 / rec.meta.fps.max(1.0)).round() as u32;
    let root = BitMapBackend::gif(path, (w, h), delay_ms)
        .map_err(draw_err(path))?
        .into_drawing_area();
    for f in &frames {
        draw_frame(&root, &mesh, &cam, f, overlay(f).as_deref()).map_err(&err)?;
        root.present().map_err(&err)?;
    }
    Ok(Rendered {
        frames: frames.len(),
        width: w,
        height: h,
    })
}
