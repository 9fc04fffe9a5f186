//! The teachers of a many-teacher distillation (`vms_config::teachers`), loaded: every
//! cluster's teacher checkpoint, checked against the first (whose env the student acts in),
//! and the student's clips with the teacher of each.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use vms_config::TeacherCluster;
use vms_policy::PolicyKind;
use vms_robot::Robot;
use vms_sim::env::Reference;

use crate::acting::Teachers;
use crate::error::ActorError;
use crate::loaded::{load_policy, LoadedPolicy};

/// Refuses teachers that cannot label the same env: a checkpoint that is not a teacher's, or
/// one whose observation layout or action mode differs from the first cluster's teacher (its
/// actions would mean other joint targets). Errors name the cluster.
pub fn check(clusters: &[TeacherCluster], loaded: &[LoadedPolicy]) -> Result<(), ActorError> {
    let first = loaded
        .first()
        .ok_or_else(|| ActorError::Config("no teacher cluster".into()))?;
    let hash = |t: &LoadedPolicy| vms_config::g1_layouts(&t.config.env).hash();
    for (c, t) in clusters.iter().zip(loaded) {
        let bad =
            |m: String| ActorError::Config(format!("cluster `{}` ({}): {m}", c.name, c.teacher));
        if t.kind() != PolicyKind::Teacher {
            return Err(bad(format!(
                "a {} checkpoint, not a teacher",
                t.kind().name()
            )));
        }
        if hash(t) != hash(first) {
            return Err(bad(format!(
                "observation layout {} differs from the first cluster's {}",
                hash(t),
                hash(first)
            )));
        }
        if t.config.env.action != first.config.env.action {
            return Err(bad(format!(
                "action mode {:?} differs from the first cluster's {:?}",
                t.config.env.action, first.config.env.action
            )));
        }
    }
    Ok(())
}

/// Loads every cluster's teacher from its checkpoint path (`bases[k]` for cluster k: the
/// cluster's own `teacher` in one process, the fetched artifact in the service) and checks them
/// ([`check`]).
pub fn load(
    clusters: &[TeacherCluster],
    bases: &[PathBuf],
) -> Result<Vec<LoadedPolicy>, ActorError> {
    if bases.len() != clusters.len() {
        return Err(ActorError::Config(format!(
            "{} checkpoints for {} clusters",
            bases.len(),
            clusters.len()
        )));
    }
    let loaded = clusters
        .iter()
        .zip(bases)
        .map(|(c, p)| {
            load_policy(Path::new(p))
                .map_err(|e| ActorError::Config(format!("cluster `{}`: {e}", c.name)))
        })
        .collect::<Result<Vec<_>, _>>()?;
    check(clusters, &loaded)?;
    Ok(loaded)
}

/// The student's references and the teachers labelling them: with clusters, every cluster's
/// clips in order, each labelled by its cluster's teacher (`loaded[k]`); without, `motions`
/// (the student config's) labelled by the one teacher `loaded[0]`.
pub fn references_and_teachers(
    clusters: &[TeacherCluster],
    motions: &[String],
    loaded: Vec<LoadedPolicy>,
    robot: &'static Robot,
    artifact_dir: &dyn Fn(&str) -> Option<PathBuf>,
) -> Result<(Arc<Vec<Reference>>, Teachers), ActorError> {
    if clusters.is_empty() {
        let teacher = loaded
            .into_iter()
            .next()
            .ok_or_else(|| ActorError::Config("no teacher".into()))?;
        let refs = crate::motions::references(motions, robot, artifact_dir)?;
        let teachers = Teachers::one(teacher.policy, refs.len());
        return Ok((Arc::new(refs), teachers));
    }
    let motions: Vec<Vec<String>> = clusters.iter().map(|c| c.motions.clone()).collect();
    let (refs, teacher_of) = crate::motions::clustered_references(&motions, robot, artifact_dir)?;
    Ok((
        Arc::new(refs),
        Teachers {
            policies: loaded.into_iter().map(|t| t.policy).collect(),
            teacher_of,
        },
    ))
}
