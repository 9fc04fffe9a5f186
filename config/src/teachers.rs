//! The many-teacher route (Humanoid-GPT, BumbleBee): one teacher per motion cluster, and one
//! DAgger student distilled from all of them, each env's clip labelled by its cluster's
//! teacher. A teachers file maps clusters to teacher checkpoints and clips:
//!
//! ```toml
//! [[cluster]]
//! name = "stance"
//! teacher = "models/teacher-stance/model_9000"   # or JOB_ID/model_N in the service
//! motions = ["data/stance"]                       # builtin:NAME, artifact:NAME, a dataset
//!
//! [[cluster]]
//! name = "walk"
//! teacher = "JOB_ID/model_3000"
//! motions = ["artifact:walk"]
//! ```
//!
//! The student's clips are the clusters' motions in this order; its env (observations,
//! randomization, termination) is the first cluster's teacher's, and every teacher must read
//! the same observation (checked where the teachers are loaded).

use serde::{Deserialize, Serialize};

use crate::error::ConfigError;

/// One motion cluster and the teacher that labels its clips.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeacherCluster {
    /// The cluster's name (unique in the file; in logs and errors).
    pub name: String,
    /// The teacher checkpoint: `JOB_ID/model_N` or a checkpoint path every worker reads
    /// (absent in a clusters file, whose teachers are still to be trained).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub teacher: String,
    /// The cluster's clips: `builtin:NAME`, `artifact:NAME` or dataset directories.
    pub motions: Vec<String>,
}

/// How a student distilled from `clusters` names its teachers (`stand=CKPT, walk=CKPT`).
pub fn label(clusters: &[TeacherCluster]) -> String {
    clusters
        .iter()
        .map(|c| format!("{}={}", c.name, c.teacher))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A teachers file: `[[cluster]]` tables.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeachersFile {
    #[serde(default)]
    pub cluster: Vec<TeacherCluster>,
}

impl TeachersFile {
    /// Parses and checks a teachers file; an error names the field (`cluster[i].FIELD`).
    pub fn from_toml(text: &str) -> Result<TeachersFile, ConfigError> {
        let f: TeachersFile = crate::toml_text::parse(text, "")?;
        f.validate()?;
        Ok(f)
    }

    /// A clusters file: the same tables without teachers (`vms submit many-teacher` trains
    /// them); a `teacher` given anyway is refused.
    pub fn clusters_from_toml(text: &str) -> Result<TeachersFile, ConfigError> {
        let f: TeachersFile = crate::toml_text::parse(text, "")?;
        f.check(false)?;
        Ok(f)
    }

    /// At least one cluster; each with a name of its own, a teacher and a clip.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.check(true)
    }

    fn check(&self, teachers: bool) -> Result<(), ConfigError> {
        if self.cluster.is_empty() {
            return Err(ConfigError::new(
                "cluster",
                "no [[cluster]]: give each motion cluster its teacher",
            ));
        }
        for (i, c) in self.cluster.iter().enumerate() {
            let field = |f: &str| format!("cluster[{i}].{f}");
            if c.name.trim().is_empty() {
                return Err(ConfigError::new(field("name"), "empty"));
            }
            if self.cluster[..i].iter().any(|p| p.name == c.name) {
                return Err(ConfigError::new(
                    field("name"),
                    format!("`{}` names two clusters", c.name),
                ));
            }
            match (teachers, c.teacher.trim().is_empty()) {
                (true, true) => return Err(ConfigError::new(field("teacher"), "empty")),
                (false, false) => {
                    return Err(ConfigError::new(
                        field("teacher"),
                        "a clusters file names no teacher (each is trained)",
                    ))
                }
                _ => {}
            }
            if c.motions.is_empty() {
                return Err(ConfigError::new(field("motions"), "no clip"));
            }
        }
        Ok(())
    }

    /// Every cluster's motions, in order (the student's clips).
    pub fn motions(&self) -> Vec<String> {
        self.cluster
            .iter()
            .flat_map(|c| c.motions.iter().cloned())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO: &str = r#"
[[cluster]]
name = "stance"
teacher = "runs/a/model_10"
motions = ["builtin:stand", "builtin:squat"]

[[cluster]]
name = "arms"
teacher = "job-1/model_20"
motions = ["builtin:arm_swing"]
"#;

    #[test]
    fn a_teachers_file_lists_its_clusters_and_their_clips_in_order() {
        let f = TeachersFile::from_toml(TWO).unwrap();
        assert_eq!(f.cluster.len(), 2);
        assert_eq!(f.cluster[1].teacher, "job-1/model_20");
        assert_eq!(
            f.motions(),
            ["builtin:stand", "builtin:squat", "builtin:arm_swing"]
        );
        assert_eq!(
            label(&f.cluster),
            "stance=runs/a/model_10, arms=job-1/model_20"
        );
    }

    #[test]
    fn a_bad_teachers_file_names_the_field() {
        let field = |t: &str| TeachersFile::from_toml(t).unwrap_err().field;
        assert_eq!(field(""), "cluster");
        assert_eq!(
            field(&TWO.replace("\"arms\"", "\"stance\"")),
            "cluster[1].name"
        );
        assert_eq!(
            field(&TWO.replace("\"runs/a/model_10\"", "\"\"")),
            "cluster[0].teacher"
        );
        assert_eq!(
            field(&TWO.replace("[\"builtin:arm_swing\"]", "[]")),
            "cluster[1].motions"
        );
        assert!(
            field(&TWO.replace("name = \"arms\"", "name = \"arms\"\nseed = 3")).contains("seed")
        );
        // A clusters file: the same without teachers.
        let bare = "[[cluster]]\nname = \"a\"\nmotions = [\"builtin:stand\"]\n";
        assert_eq!(
            TeachersFile::clusters_from_toml(bare).unwrap().cluster[0].teacher,
            ""
        );
        assert_eq!(field(bare), "cluster[0].teacher");
        assert_eq!(
            TeachersFile::clusters_from_toml(TWO).unwrap_err().field,
            "cluster[0].teacher"
        );
    }
}
