//! A recorded rollout, as `vms eval --out DIR --record` writes it and `vms view --eval DIR` and
//! `vms render` read it: per policy step the robot's root pose, its 23 joint angles, the
//! reference frame it tracked, that step's errors, reward and reward terms; beside it the
//! reference clip itself (root pose and joints of every frame), so that a file is drawn with no
//! motion set at hand. One `.npz` per clip (`numpy.load` reads it), listed in `index.json`.
//!
//! Arrays (T steps, F clip frames, all `<f4` but `ref_frame` `<i8`):
//! `root_pos` (T, 3) p [m], `root_quat_xyzw` (T, 4) r, `dof_pos` (T, 23) q [rad], `ref_frame` (T),
//! `errors` (T, 4) [E_mpkpe mm, E_mpjpe rad, E_pos mm, E_vel m/s], `reward` (T), `reward_terms`
//! (T, 12) in `RewardTerms::NAMES` order; `clip_root_pos` (F, 3), `clip_root_quat_xyzw` (F, 4),
//! `clip_dof_pos` (F, 23). Step 0 is the state after the reset (errors and reward 0).

use std::fs::File;
use std::io::{BufReader, BufWriter};
use std::path::{Path, PathBuf};

use npyz::WriterBuilder;
use serde::{Deserialize, Serialize};
use vms_actor::evaluate::Observed;
use vms_config::eval::FallCauses;
use vms_motion::MotionClip;
use vms_robot::G1_DOF;
use vms_sim::env::TrackingEnv;
use vms_sim::reward::RewardTerms;

use crate::error::ViewError;

/// Where `vms eval --out DIR --record` puts its recordings: `DIR/rollouts/`.
pub const ROLLOUTS_DIR: &str = "rollouts";
/// The list of recordings in that folder.
pub const INDEX: &str = "index.json";

/// Reward terms per step.
pub const TERMS: usize = RewardTerms::NAMES.len();

/// One policy step of a rollout (or its reset state).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordedStep {
    /// Root (pelvis) position p, world [m].
    pub root_pos: [f32; 3],
    /// Root rotation r, world, quaternion (x, y, z, w).
    pub root_quat: [f32; 4],
    /// Joint angles q [rad], 23-DoF order.
    pub q: [f32; G1_DOF],
    /// The reference frame t the robot is at after this step.
    pub ref_frame: u32,
    /// [E_mpkpe mm, E_mpjpe rad, E_pos mm, E_vel m/s] of this step (0 at the reset).
    pub errors: [f32; 4],
    /// The step's reward r_t (0 at the reset).
    pub reward: f32,
    /// Its terms, `RewardTerms::NAMES` order.
    pub terms: [f32; TERMS],
}

impl RecordedStep {
    /// The env's state now, scored by `step` (None: the reset state).
    pub fn of(env: &TrackingEnv, step: Option<&vms_sim::env::StepResult>) -> RecordedStep {
        let s = env.robot_state();
        let q = s.root_rot.coords;
        RecordedStep {
            root_pos: std::array::from_fn(|i| s.root_pos[i] as f32),
            root_quat: std::array::from_fn(|i| q[i] as f32),
            q: std::array::from_fn(|i| s.q[i] as f32),
            ref_frame: env.frame() as u32,
            errors: step.map_or([0.0; 4], |r| r.errors.values().map(|v| v as f32)),
            reward: step.map_or(0.0, |r| r.reward as f32),
            terms: step.map_or([0.0; TERMS], |r| r.terms.values().map(|v| v as f32)),
        }
    }
}

/// The reference clip's poses, frame by frame (what the ghost is drawn from).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ClipPoses {
    pub root_pos: Vec<[f32; 3]>,
    /// (x, y, z, w).
    pub root_quat: Vec<[f32; 4]>,
    pub q: Vec<[f32; G1_DOF]>,
}

impl ClipPoses {
    pub fn of(clip: &MotionClip) -> ClipPoses {
        ClipPoses {
            root_pos: clip
                .root_pos
                .iter()
                .map(|p| std::array::from_fn(|i| p[i] as f32))
                .collect(),
            root_quat: clip
                .root_rot
                .iter()
                .map(|r| std::array::from_fn(|i| r.coords[i] as f32))
                .collect(),
            q: clip
                .q
                .iter()
                .map(|q| std::array::from_fn(|i| q[i] as f32))
                .collect(),
        }
    }
    pub fn frames(&self) -> usize {
        self.q.len()
    }

    /// The same poses raised by `dz` [m]: the reference as an episode with that start shift
    /// tracks it (`TrackingEnv::reference_lift`).
    pub fn lifted(&self, dz: f64) -> ClipPoses {
        let mut c = self.clone();
        for p in &mut c.root_pos {
            p[2] += dz as f32;
        }
        c
    }
}

/// What `index.json` says of one recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordingMeta {
    /// The clip's name (as `vms eval` reports it).
    pub clip: String,
    /// The `.npz` file, relative to the index.
    pub file: String,
    /// Rollout number r of the clip.
    pub rollout: usize,
    /// The episode seed (the rollout replays exactly from it).
    pub seed: u64,
    /// Frame rate of the clip and of the policy [Hz].
    pub fps: f64,
    /// Goal horizon H (frames the observation previews).
    pub horizon: usize,
    /// Steps recorded (the reset state included).
    pub steps: usize,
    /// Frames of the clip.
    pub clip_frames: usize,
    /// Reached the clip's end.
    pub success: bool,
    /// What ended a failed rollout.
    pub terminated_by: FallCauses,
    /// Mean E_mpkpe over the scored steps [mm].
    pub e_mpkpe_mm: f64,
    /// What drove the robot (`policy`, `replay`, `pd-baseline`).
    pub driver: String,
}

/// One rollout with its clip.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub meta: RecordingMeta,
    pub steps: Vec<RecordedStep>,
    pub clip: ClipPoses,
}

impl Recording {
    /// E_mpkpe averaged over the scored steps (all but the reset) [mm].
    pub fn mean_mpkpe(&self) -> f64 {
        let scored = &self.steps[1.min(self.steps.len())..];
        if scored.is_empty() {
            return 0.0;
        }
        scored.iter().map(|s| s.errors[0] as f64).sum::<f64>() / scored.len() as f64
    }

    /// Writes the arrays to `path` (deflated `.npz`).
    pub fn write_npz(&self, path: &Path) -> Result<(), ViewError> {
        let file = File::create(path).map_err(|e| ViewError::io(path, e))?;
        let mut npz = zip::ZipWriter::new(BufWriter::new(file));
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated);
        let bad =
            |field: &str, e: &dyn std::fmt::Display| ViewError::format(path, field, e.to_string());
        let t = self.steps.len() as u64;
        let f = self.clip.frames() as u64;
        let st = &self.steps;
        let arrays: Vec<(&str, Vec<u64>, Vec<f32>)> = vec![
            (
                "root_pos",
                vec![t, 3],
                st.iter().flat_map(|s| s.root_pos).collect(),
            ),
            (
                "root_quat_xyzw",
                vec![t, 4],
                st.iter().flat_map(|s| s.root_quat).collect(),
            ),
            (
                "dof_pos",
                vec![t, G1_DOF as u64],
                st.iter().flat_map(|s| s.q).collect(),
            ),
            (
                "errors",
                vec![t, 4],
                st.iter().flat_map(|s| s.errors).collect(),
            ),
            ("reward", vec![t], st.iter().map(|s| s.reward).collect()),
            (
                "reward_terms",
                vec![t, TERMS as u64],
                st.iter().flat_map(|s| s.terms).collect(),
            ),
            (
                "clip_root_pos",
                vec![f, 3],
                self.clip.root_pos.iter().flatten().copied().collect(),
            ),
            (
                "clip_root_quat_xyzw",
                vec![f, 4],
                self.clip.root_quat.iter().flatten().copied().collect(),
            ),
            (
                "clip_dof_pos",
                vec![f, G1_DOF as u64],
                self.clip.q.iter().flatten().copied().collect(),
            ),
        ];
        for (name, shape, data) in arrays {
            npz.start_file(npyz::npz::file_name_from_array_name(name), opts)
                .map_err(|e| bad(name, &e))?;
            let mut w = npyz::WriteOptions::<f32>::new()
                .default_dtype()
                .shape(&shape)
                .writer(&mut npz)
                .begin_nd()
                .map_err(|e| bad(name, &e))?;
            w.extend(data).map_err(|e| bad(name, &e))?;
            w.finish().map_err(|e| bad(name, &e))?;
        }
        npz.start_file(npyz::npz::file_name_from_array_name("ref_frame"), opts)
            .map_err(|e| bad("ref_frame", &e))?;
        let mut w = npyz::WriteOptions::<i64>::new()
            .default_dtype()
            .shape(&[t])
            .writer(&mut npz)
            .begin_nd()
            .map_err(|e| bad("ref_frame", &e))?;
        w.extend(st.iter().map(|s| s.ref_frame as i64))
            .map_err(|e| bad("ref_frame", &e))?;
        w.finish().map_err(|e| bad("ref_frame", &e))?;
        let mut out = npz.finish().map_err(|e| bad("archive", &e))?;
        std::io::Write::flush(&mut out).map_err(|e| ViewError::io(path, e))?;
        Ok(())
    }

    /// Reads the arrays of `path` under `meta` (checked against each other: step and frame
    /// counts, widths, finite values, reference frames inside the clip).
    pub fn read_npz(path: &Path, meta: RecordingMeta) -> Result<Recording, ViewError> {
        let file = File::open(path).map_err(|e| ViewError::io(path, e))?;
        let mut npz = zip::ZipArchive::new(BufReader::new(file))
            .map_err(|e| ViewError::format(path, "archive", e.to_string()))?;
        let mut f32s = |name: &str, width: usize| -> Result<Vec<Vec<f32>>, ViewError> {
            let (shape, data) = read_f32(path, &mut npz, name)?;
            let w = shape.get(1).copied().unwrap_or(1);
            if w != width || shape.len() > 2 {
                return Err(ViewError::format(
                    path,
                    name,
                    format!("shape {shape:?}, expected (N, {width})"),
                ));
            }
            if let Some(i) = data.iter().position(|v| !v.is_finite()) {
                return Err(ViewError::format(
                    path,
                    name,
                    format!("non-finite value at row {}", i / width),
                ));
            }
            Ok(data.chunks_exact(width).map(<[f32]>::to_vec).collect())
        };
        let root_pos = f32s("root_pos", 3)?;
        let root_quat = f32s("root_quat_xyzw", 4)?;
        let q = f32s("dof_pos", G1_DOF)?;
        let errors = f32s("errors", 4)?;
        let reward = f32s("reward", 1)?;
        let terms = f32s("reward_terms", TERMS)?;
        let clip_root_pos = f32s("clip_root_pos", 3)?;
        let clip_root_quat = f32s("clip_root_quat_xyzw", 4)?;
        let clip_q = f32s("clip_dof_pos", G1_DOF)?;
        let ref_frame = read_i64(path, &mut npz, "ref_frame")?;
        let t = root_pos.len();
        for (name, n) in [
            ("root_quat_xyzw", root_quat.len()),
            ("dof_pos", q.len()),
            ("errors", errors.len()),
            ("reward", reward.len()),
            ("reward_terms", terms.len()),
            ("ref_frame", ref_frame.len()),
        ] {
            if n != t {
                return Err(ViewError::format(
                    path,
                    name,
                    format!("{n} rows, but root_pos has {t}"),
                ));
            }
        }
        let frames = clip_q.len();
        if clip_root_pos.len() != frames || clip_root_quat.len() != frames || frames == 0 {
            return Err(ViewError::format(
                path,
                "clip_root_pos",
                format!(
                    "clip arrays of {}, {} and {frames} frames",
                    clip_root_pos.len(),
                    clip_root_quat.len()
                ),
            ));
        }
        if let Some(i) = ref_frame
            .iter()
            .position(|&f| f < 0 || f as usize >= frames)
        {
            return Err(ViewError::format(
                path,
                "ref_frame",
                format!(
                    "row {i}: frame {} outside the clip's {frames}",
                    ref_frame[i]
                ),
            ));
        }
        let arr = |v: &[f32]| -> [f32; 3] { [v[0], v[1], v[2]] };
        let arr4 = |v: &[f32]| -> [f32; 4] { [v[0], v[1], v[2], v[3]] };
        let steps = (0..t)
            .map(|i| RecordedStep {
                root_pos: arr(&root_pos[i]),
                root_quat: arr4(&root_quat[i]),
                q: std::array::from_fn(|k| q[i][k]),
                ref_frame: ref_frame[i] as u32,
                errors: arr4(&errors[i]),
                reward: reward[i][0],
                terms: std::array::from_fn(|k| terms[i][k]),
            })
            .collect();
        let clip = ClipPoses {
            root_pos: clip_root_pos.iter().map(|v| arr(v)).collect(),
            root_quat: clip_root_quat.iter().map(|v| arr4(v)).collect(),
            q: clip_q
                .iter()
                .map(|v| std::array::from_fn(|k| v[k]))
                .collect(),
        };
        Ok(Recording { meta, steps, clip })
    }
}

type Archive = zip::ZipArchive<BufReader<File>>;

fn member<'a>(
    path: &Path,
    npz: &'a mut Archive,
    name: &str,
) -> Result<npyz::NpyFile<zip::read::ZipFile<'a, BufReader<File>>>, ViewError> {
    let m = npz
        .by_name(&npyz::npz::file_name_from_array_name(name))
        .map_err(|e| match e {
            zip::result::ZipError::FileNotFound => ViewError::format(path, name, "missing"),
            e => ViewError::format(path, name, e.to_string()),
        })?;
    npyz::NpyFile::new(m).map_err(|e| ViewError::format(path, name, e.to_string()))
}

fn dtype<R: std::io::Read>(f: &npyz::NpyFile<R>) -> String {
    f.dtype()
        .descr()
        .trim_matches(|c| c == '\'' || c == '"')
        .to_string()
}

fn read_f32(
    path: &Path,
    npz: &mut Archive,
    name: &str,
) -> Result<(Vec<usize>, Vec<f32>), ViewError> {
    let f = member(path, npz, name)?;
    let shape: Vec<usize> = f.shape().iter().map(|&d| d as usize).collect();
    match dtype(&f).as_str() {
        "<f4" => Ok((
            shape,
            f.into_vec::<f32>()
                .map_err(|e| ViewError::format(path, name, e.to_string()))?,
        )),
        other => Err(ViewError::format(
            path,
            name,
            format!("dtype {other}, expected <f4"),
        )),
    }
}

fn read_i64(path: &Path, npz: &mut Archive, name: &str) -> Result<Vec<i64>, ViewError> {
    let f = member(path, npz, name)?;
    match dtype(&f).as_str() {
        "<i8" => f
            .into_vec::<i64>()
            .map_err(|e| ViewError::format(path, name, e.to_string())),
        other => Err(ViewError::format(
            path,
            name,
            format!("dtype {other}, expected <i8"),
        )),
    }
}

/// Collects rollouts from [`Observed`] moments: rollout 0 of every clip (the others are
/// skipped), in the order they end.
pub struct Recorder {
    clips: Vec<(String, ClipPoses)>,
    fps: f64,
    horizon: usize,
    driver: String,
    open: Vec<Option<Recording>>,
    done: Vec<Recording>,
}

impl Recorder {
    /// `clips`: (name, clip) of every index `Observed::clip` can take.
    pub fn new(
        clips: Vec<(String, ClipPoses)>,
        fps: f64,
        horizon: usize,
        driver: &str,
    ) -> Recorder {
        Recorder {
            open: vec![None; clips.len()],
            clips,
            fps,
            horizon,
            driver: driver.to_string(),
            done: Vec::new(),
        }
    }

    /// Takes one moment; returns the step just recorded (None for rollouts r ≥ 1).
    pub fn observe(&mut self, o: &Observed) -> Option<RecordedStep> {
        if o.rollout != 0 || o.clip >= self.clips.len() {
            return None;
        }
        let step = RecordedStep::of(o.env, o.step);
        let (name, poses) = &self.clips[o.clip];
        let rec = self.open[o.clip].get_or_insert_with(|| Recording {
            meta: RecordingMeta {
                clip: name.clone(),
                file: file_name(name),
                rollout: 0,
                seed: o.env.episode.seed,
                fps: self.fps,
                horizon: self.horizon,
                steps: 0,
                clip_frames: poses.frames(),
                success: false,
                terminated_by: FallCauses::default(),
                e_mpkpe_mm: 0.0,
                driver: self.driver.clone(),
            },
            steps: Vec::new(),
            clip: poses.lifted(o.env.reference_lift()),
        });
        rec.steps.push(step);
        if o.ended {
            let mut rec = self.open[o.clip].take().expect("open above");
            let r = o.step.expect("a rollout ends at a step");
            rec.meta.success = r.truncated && !r.terminated();
            rec.meta.terminated_by = r.fall;
            rec.meta.steps = rec.steps.len();
            rec.meta.e_mpkpe_mm = rec.mean_mpkpe();
            self.done.push(rec);
        }
        Some(step)
    }

    /// The finished rollouts.
    pub fn finish(self) -> Vec<Recording> {
        self.done
    }
}

/// A clip name as a file name: path separators and odd characters become `_`.
pub fn file_name(clip: &str) -> String {
    let stem: String = clip
        .chars()
        .map(|c| match c {
            'a'..='z' | 'A'..='Z' | '0'..='9' | '-' | '_' | '.' => c,
            _ => '_',
        })
        .collect();
    format!("{stem}.npz")
}

/// Writes `recordings` into `dir` (created): one `.npz` each and `index.json`. Two clips whose
/// names map to the same file name get `-1`, `-2` … suffixes.
pub fn write_dir(dir: &Path, recordings: &mut [Recording]) -> Result<PathBuf, ViewError> {
    std::fs::create_dir_all(dir).map_err(|e| ViewError::io(dir, e))?;
    let mut used = std::collections::HashSet::new();
    for r in recordings.iter_mut() {
        let base = file_name(&r.meta.clip);
        let mut name = base.clone();
        let mut k = 1;
        while !used.insert(name.clone()) {
            name = format!("{}-{k}.npz", base.trim_end_matches(".npz"));
            k += 1;
        }
        r.meta.file = name;
        r.write_npz(&dir.join(&r.meta.file))?;
    }
    let index: Vec<&RecordingMeta> = recordings.iter().map(|r| &r.meta).collect();
    let path = dir.join(INDEX);
    let text = serde_json::to_string_pretty(&index).expect("plain data");
    std::fs::write(&path, text).map_err(|e| ViewError::io(&path, e))?;
    Ok(path)
}

/// Reads every recording that `dir/index.json` lists (`dir` may also be an eval output folder
/// holding `rollouts/`).
pub fn read_dir(dir: &Path) -> Result<Vec<Recording>, ViewError> {
    let dir = if dir.join(INDEX).exists() {
        dir.to_path_buf()
    } else {
        dir.join(ROLLOUTS_DIR)
    };
    let path = dir.join(INDEX);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        ViewError::Input(format!(
            "{}: {e} (record rollouts with `vms eval --out DIR --record`)",
            path.display()
        ))
    })?;
    let metas: Vec<RecordingMeta> = serde_json::from_str(&text)
        .map_err(|e| ViewError::format(&path, "index", e.to_string()))?;
    metas
        .into_iter()
        .map(|m| {
            let file = dir.join(&m.file);
            Recording::read_npz(&file, m)
        })
        .collect()
}
