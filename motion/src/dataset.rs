//! Content-hashed motion datasets on disk:
//!
//! ```text
//! DIR/manifest.json                 clips (id, name, source, format, frames, duration, hash, warnings)
//! DIR/clips/<id>.safetensors        one clip: float32 arrays (see `TENSORS`), readable from Python
//! ```
//!
//! The id is the first 16 hex digits of the SHA-256 of the clip's canonical content (fps and the
//! float32 root position, root quaternion and joint arrays), so the same motion imported twice is
//! stored once. Writes go to temporary files renamed into place, the manifest last: a failed
//! import leaves what was stored untouched.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use vms_robot::{Robot, G1_DOF, G1_JOINT_NAMES};

use crate::clip::{MotionClip, MotionFormat};
use crate::error::{Warning, WarningKind};
use crate::loaded::LoadedMotion;
use crate::track::MotionTrack;

pub const MANIFEST: &str = "manifest.json";
pub const MANIFEST_VERSION: u32 = 1;

/// Tensor names in each clip file (T frames, K keybodies), all float32:
/// `root_pos` (T,3), `root_quat_xyzw` (T,4), `q` (T,23), `root_lin_vel` (T,3), `root_ang_vel` (T,3),
/// `q_vel` (T,23), `keybody_pos` (T,K,3), `keybody_quat_xyzw` (T,K,4), `keybody_lin_vel` (T,K,3),
/// `keybody_ang_vel` (T,K,3), `keybody_pos_local` (T,K,3), `keybody_quat_local_xyzw` (T,K,4);
/// `contacts` (T,2) uint8 where the source has contact labels.
pub const TENSORS: [&str; 12] = [
    "root_pos",
    "root_quat_xyzw",
    "q",
    "root_lin_vel",
    "root_ang_vel",
    "q_vel",
    "keybody_pos",
    "keybody_quat_xyzw",
    "keybody_lin_vel",
    "keybody_ang_vel",
    "keybody_pos_local",
    "keybody_quat_local_xyzw",
];

#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: {message}", path.display())]
    Corrupt { path: PathBuf, message: String },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> DatasetError + '_ {
    move |source| DatasetError::Io {
        path: path.to_path_buf(),
        source,
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClipEntry {
    pub id: String,
    pub name: String,
    pub source_path: String,
    pub format: MotionFormat,
    pub source_fps: f64,
    pub source_frames: usize,
    pub source_dof: usize,
    pub frames: usize,
    pub duration_s: f64,
    /// SHA-256 of the canonical content (hex).
    pub hash: String,
    /// Relative path of the clip file.
    pub file: String,
    /// SHA-256 of the clip file's bytes (hex), checked on load.
    pub file_hash: String,
    pub warnings: Vec<Warning>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub version: u32,
    pub fps: f64,
    pub joint_names: Vec<String>,
    pub keybody_names: Vec<String>,
    pub clips: Vec<ClipEntry>,
}

impl Manifest {
    pub fn new(robot: &Robot) -> Self {
        Manifest {
            version: MANIFEST_VERSION,
            fps: crate::clip::POLICY_FPS,
            joint_names: G1_JOINT_NAMES.iter().map(|s| s.to_string()).collect(),
            keybody_names: robot
                .keybody_names()
                .iter()
                .map(|s| s.to_string())
                .collect(),
            clips: Vec::new(),
        }
    }
    pub fn total_frames(&self) -> usize {
        self.clips.iter().map(|c| c.frames).sum()
    }
    pub fn total_duration(&self) -> f64 {
        self.clips.iter().map(|c| c.duration_s).sum()
    }
}

/// What a write added.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WriteSummary {
    pub added: Vec<String>,
    pub duplicates: Vec<String>,
    /// Clips skipped as near-duplicates of one already there (`crate::similarity`), each with
    /// the clip it repeats and how far apart they are.
    pub near_duplicates: Vec<String>,
    pub total_clips: usize,
}

fn f32_bytes(values: impl IntoIterator<Item = f64>) -> Vec<u8> {
    values
        .into_iter()
        .flat_map(|v| (v as f32).to_le_bytes())
        .collect()
}

fn v3(v: &[Vector3<f64>]) -> impl Iterator<Item = f64> + '_ {
    v.iter().flat_map(|x| [x.x, x.y, x.z])
}

fn quats(v: &[UnitQuaternion<f64>]) -> impl Iterator<Item = f64> + '_ {
    v.iter().flat_map(|q| [q.i, q.j, q.k, q.w])
}

fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// SHA-256 over fps and the float32 root position, root quaternion and joint arrays.
pub fn content_hash(clip: &MotionClip) -> String {
    let mut h = Sha256::new();
    h.update(clip.fps.to_le_bytes());
    h.update(f32_bytes(v3(&clip.root_pos)));
    h.update(f32_bytes(quats(&clip.root_rot)));
    h.update(f32_bytes(clip.q.iter().flat_map(|q| q.iter().copied())));
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// The safetensors bytes of one clip.
pub fn clip_bytes(m: &LoadedMotion) -> Result<Vec<u8>, String> {
    let t = m.clip.frames();
    let tr = &m.track;
    let k = tr.keybody_pos.first().map(|v| v.len()).unwrap_or(0);
    let flat3 =
        |v: &Vec<Vec<Vector3<f64>>>| f32_bytes(v.iter().flat_map(|f| v3(f).collect::<Vec<_>>()));
    let flatq = |v: &Vec<Vec<UnitQuaternion<f64>>>| {
        f32_bytes(v.iter().flat_map(|f| quats(f).collect::<Vec<_>>()))
    };
    let arrays: Vec<(&str, Vec<usize>, Vec<u8>, Dtype)> = vec![
        (
            "root_pos",
            vec![t, 3],
            f32_bytes(v3(&m.clip.root_pos)),
            Dtype::F32,
        ),
        (
            "root_quat_xyzw",
            vec![t, 4],
            f32_bytes(quats(&m.clip.root_rot)),
            Dtype::F32,
        ),
        (
            "q",
            vec![t, G1_DOF],
            f32_bytes(m.clip.q.iter().flat_map(|q| q.iter().copied())),
            Dtype::F32,
        ),
        (
            "root_lin_vel",
            vec![t, 3],
            f32_bytes(v3(&tr.root_lin_vel)),
            Dtype::F32,
        ),
        (
            "root_ang_vel",
            vec![t, 3],
            f32_bytes(v3(&tr.root_ang_vel)),
            Dtype::F32,
        ),
        (
            "q_vel",
            vec![t, G1_DOF],
            f32_bytes(tr.q_vel.iter().flat_map(|q| q.iter().copied())),
            Dtype::F32,
        ),
        (
            "keybody_pos",
            vec![t, k, 3],
            flat3(&tr.keybody_pos),
            Dtype::F32,
        ),
        (
            "keybody_quat_xyzw",
            vec![t, k, 4],
            flatq(&tr.keybody_rot),
            Dtype::F32,
        ),
        (
            "keybody_lin_vel",
            vec![t, k, 3],
            flat3(&tr.keybody_lin_vel),
            Dtype::F32,
        ),
        (
            "keybody_ang_vel",
            vec![t, k, 3],
            flat3(&tr.keybody_ang_vel),
            Dtype::F32,
        ),
        (
            "keybody_pos_local",
            vec![t, k, 3],
            flat3(&tr.keybody_pos_local),
            Dtype::F32,
        ),
        (
            "keybody_quat_local_xyzw",
            vec![t, k, 4],
            flatq(&tr.keybody_rot_local),
            Dtype::F32,
        ),
    ];
    let contacts: Option<Vec<u8>> = m
        .clip
        .contacts
        .as_ref()
        .map(|c| c.iter().flat_map(|f| [f[0] as u8, f[1] as u8]).collect());
    let mut views = Vec::new();
    for (name, shape, data, dtype) in &arrays {
        views.push((
            name.to_string(),
            TensorView::new(*dtype, shape.clone(), data).map_err(|e| e.to_string())?,
        ));
    }
    if let Some(c) = &contacts {
        views.push((
            "contacts".to_string(),
            TensorView::new(Dtype::U8, vec![t, 2], c).map_err(|e| e.to_string())?,
        ));
    }
    let mut info = HashMap::new();
    info.insert("name".to_string(), m.clip.name.clone());
    info.insert("fps".to_string(), m.clip.fps.to_string());
    safetensors::tensor::serialize(views, Some(info)).map_err(|e| e.to_string())
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), DatasetError> {
    let tmp = path.with_extension(format!("tmp-{}", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io(path))
}

/// A dataset directory.
#[derive(Debug, Clone)]
pub struct Dataset {
    pub dir: PathBuf,
    pub manifest: Manifest,
}

impl Dataset {
    /// Opens an existing dataset.
    pub fn open(dir: &Path) -> Result<Dataset, DatasetError> {
        let path = dir.join(MANIFEST);
        let text = std::fs::read_to_string(&path).map_err(io(&path))?;
        let manifest: Manifest =
            serde_json::from_str(&text).map_err(|e| DatasetError::Corrupt {
                path: path.clone(),
                message: e.to_string(),
            })?;
        if manifest.version != MANIFEST_VERSION {
            return Err(DatasetError::Corrupt {
                path,
                message: format!(
                    "manifest version {} (this build reads {MANIFEST_VERSION})",
                    manifest.version
                ),
            });
        }
        Ok(Dataset {
            dir: dir.to_path_buf(),
            manifest,
        })
    }

    /// The dataset that a clip file belongs to (`DIR/clips/ID.safetensors` of the dataset at
    /// `DIR`) and the file's entry in its manifest.
    pub fn of_clip_file(file: &Path) -> Result<(Dataset, ClipEntry), DatasetError> {
        let not_a_clip = |message: &str| DatasetError::Corrupt {
            path: file.to_path_buf(),
            message: message.into(),
        };
        let dir = file
            .parent()
            .and_then(Path::parent)
            .filter(|d| d.join(MANIFEST).is_file())
            .ok_or_else(|| {
                not_a_clip("not a dataset's clip file (no manifest.json two folders up)")
            })?;
        let ds = Dataset::open(dir)?;
        let same = |e: &ClipEntry| {
            let listed = ds.dir.join(&e.file);
            listed == file
                || matches!(
                    (listed.canonicalize(), file.canonicalize()),
                    (Ok(a), Ok(b)) if a == b
                )
        };
        let entry = ds
            .manifest
            .clips
            .iter()
            .find(|e| same(e))
            .cloned()
            .ok_or_else(|| not_a_clip("not listed in its dataset's manifest.json"))?;
        Ok((ds, entry))
    }

    /// Opens `dir` if it holds a dataset, or starts an empty one there.
    pub fn open_or_new(dir: &Path, robot: &Robot) -> Result<Dataset, DatasetError> {
        if dir.join(MANIFEST).exists() {
            Dataset::open(dir)
        } else {
            Ok(Dataset {
                dir: dir.to_path_buf(),
                manifest: Manifest::new(robot),
            })
        }
    }

    /// Adds clips, writing clip files then the manifest. Content already present is skipped,
    /// and so, unless `keep_near_duplicates`, is a clip whose trajectories repeat one already
    /// there or added before it (`crate::similarity::near_duplicate`, at the default
    /// tolerances).
    pub fn add(
        &mut self,
        motions: &[LoadedMotion],
        keep_near_duplicates: bool,
    ) -> Result<WriteSummary, DatasetError> {
        let clips_dir = self.dir.join("clips");
        std::fs::create_dir_all(&clips_dir).map_err(io(&clips_dir))?;
        let mut summary = WriteSummary::default();
        let mut manifest = self.manifest.clone();
        // The clips to compare with: those added here, and those stored whose length an incoming
        // clip could repeat (read back once; the others cannot be near-duplicates).
        let mut known: Vec<(String, MotionClip)> = Vec::new();
        if !keep_near_duplicates {
            for e in &manifest.clips {
                let comparable = motions
                    .iter()
                    .any(|m| crate::similarity::comparable_lengths(m.clip.frames(), e.frames));
                if comparable {
                    known.push((e.name.clone(), self.load_clip(e)?));
                }
            }
        }
        for m in motions {
            let hash = content_hash(&m.clip);
            let id = hash[..16].to_string();
            if let Some(existing) = manifest.clips.iter().find(|c| c.id == id) {
                summary.duplicates.push(format!(
                    "{} (same content as {})",
                    m.clip.name, existing.name
                ));
                continue;
            }
            if !keep_near_duplicates {
                let near = known.iter().find_map(|(name, c)| {
                    crate::similarity::near_duplicate(
                        &m.clip,
                        c,
                        crate::similarity::NEAR_DUPLICATE_Q_RAD,
                        crate::similarity::NEAR_DUPLICATE_ROOT_M,
                    )
                    .map(|s| (name, s))
                });
                if let Some((name, s)) = near {
                    summary.near_duplicates.push(format!(
                        "{} from {} (near-duplicate of {name}: {s})",
                        m.clip.name,
                        m.source_path.display()
                    ));
                    continue;
                }
                known.push((m.clip.name.clone(), m.clip.clone()));
            }
            let file = format!("clips/{id}.safetensors");
            let bytes = clip_bytes(m).map_err(|message| DatasetError::Corrupt {
                path: self.dir.join(&file),
                message,
            })?;
            write_atomic(&self.dir.join(&file), &bytes)?;
            manifest.clips.push(ClipEntry {
                id: id.clone(),
                name: m.clip.name.clone(),
                source_path: m.source_path.display().to_string(),
                format: m.format,
                source_fps: m.source_fps,
                source_frames: m.source_frames,
                source_dof: m.source_dof,
                frames: m.clip.frames(),
                duration_s: m.clip.duration(),
                hash,
                file_hash: sha256_hex(&bytes),
                file,
                warnings: m.warnings.clone(),
            });
            summary.added.push(id);
        }
        let text = serde_json::to_string_pretty(&manifest).expect("manifest serializes");
        write_atomic(&self.dir.join(MANIFEST), text.as_bytes())?;
        self.manifest = manifest;
        summary.total_clips = self.manifest.clips.len();
        Ok(summary)
    }

    /// Loads a clip back (float32 precision) and checks its content hash.
    /// Writes the clips `keep` (indices into the manifest) as a new dataset in `out`, which
    /// must not hold a dataset yet: their entries verbatim (content hashes kept), copies of
    /// their files, the manifest last. Returns the new dataset.
    pub fn write_subset(&self, out: &Path, keep: &[usize]) -> Result<Dataset, DatasetError> {
        if out.join(MANIFEST).exists() {
            return Err(DatasetError::Corrupt {
                path: out.join(MANIFEST),
                message: "a dataset exists here already (choose another output)".into(),
            });
        }
        let mut manifest = Manifest {
            clips: Vec::with_capacity(keep.len()),
            ..self.manifest.clone()
        };
        for &i in keep {
            let e = self
                .manifest
                .clips
                .get(i)
                .ok_or_else(|| DatasetError::Corrupt {
                    path: self.dir.join(MANIFEST),
                    message: format!("no clip {i} ({} clips)", self.manifest.clips.len()),
                })?;
            let (from, to) = (self.dir.join(&e.file), out.join(&e.file));
            if let Some(parent) = to.parent() {
                std::fs::create_dir_all(parent).map_err(io(parent))?;
            }
            let bytes = std::fs::read(&from).map_err(io(&from))?;
            write_atomic(&to, &bytes)?;
            manifest.clips.push(e.clone());
        }
        let text = serde_json::to_string_pretty(&manifest).expect("manifest serializes");
        write_atomic(&out.join(MANIFEST), text.as_bytes())?;
        Ok(Dataset {
            dir: out.to_path_buf(),
            manifest,
        })
    }

    /// A stored clip as the import left it: the clip, its derived tracks, where it came from
    /// and the warnings recorded at import.
    pub fn load_motion(
        &self,
        entry: &ClipEntry,
        robot: &Robot,
    ) -> Result<LoadedMotion, DatasetError> {
        let clip = self.load_clip(entry)?;
        Ok(LoadedMotion {
            source_path: PathBuf::from(&entry.source_path),
            format: entry.format,
            source_fps: entry.source_fps,
            source_frames: entry.source_frames,
            source_dof: entry.source_dof,
            track: MotionTrack::new(&clip, robot),
            clip,
            warnings: entry.warnings.clone(),
        })
    }

    pub fn load_clip(&self, entry: &ClipEntry) -> Result<MotionClip, DatasetError> {
        let path = self.dir.join(&entry.file);
        let bytes = std::fs::read(&path).map_err(io(&path))?;
        let corrupt = |message: String| DatasetError::Corrupt {
            path: path.clone(),
            message,
        };
        if sha256_hex(&bytes) != entry.file_hash {
            return Err(corrupt(
                "file hash does not match the manifest (the file was changed or damaged)".into(),
            ));
        }
        let st = SafeTensors::deserialize(&bytes).map_err(|e| corrupt(e.to_string()))?;
        let read = |name: &str, width: usize| -> Result<Vec<f64>, DatasetError> {
            let t = st
                .tensor(name)
                .map_err(|e| corrupt(format!("tensor {name}: {e}")))?;
            if t.dtype() != Dtype::F32 || t.shape() != [entry.frames, width] {
                return Err(corrupt(format!(
                    "tensor {name}: expected float32 ({}, {width}), found {:?} {:?}",
                    entry.frames,
                    t.dtype(),
                    t.shape()
                )));
            }
            Ok(t.data()
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes(c.try_into().unwrap()) as f64)
                .collect())
        };
        let pos = read("root_pos", 3)?;
        let quat = read("root_quat_xyzw", 4)?;
        let q = read("q", G1_DOF)?;
        let contacts = match st.tensor("contacts") {
            Ok(c) => Some(
                c.data()
                    .chunks_exact(2)
                    .map(|x| [x[0] != 0, x[1] != 0])
                    .collect(),
            ),
            Err(_) => None,
        };
        let clip = MotionClip {
            name: entry.name.clone(),
            fps: self.manifest.fps,
            root_pos: pos
                .chunks_exact(3)
                .map(|c| Vector3::new(c[0], c[1], c[2]))
                .collect(),
            root_rot: quat
                .chunks_exact(4)
                .map(|c| UnitQuaternion::new_unchecked(Quaternion::new(c[3], c[0], c[1], c[2])))
                .collect(),
            q: q.chunks_exact(G1_DOF)
                .map(|c| std::array::from_fn(|i| c[i]))
                .collect(),
            contacts,
        };
        if content_hash(&clip) != entry.hash {
            return Err(corrupt("content hash does not match the manifest".into()));
        }
        Ok(clip)
    }

    /// Warning counts by kind over all clips.
    pub fn warning_counts(&self) -> Vec<(WarningKind, usize)> {
        let mut counts: Vec<(WarningKind, usize)> = Vec::new();
        for w in self.manifest.clips.iter().flat_map(|c| &c.warnings) {
            match counts.iter_mut().find(|(k, _)| *k == w.kind) {
                Some((_, n)) => *n += 1,
                None => counts.push((w.kind, 1)),
            }
        }
        counts
    }
}
