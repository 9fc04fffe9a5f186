//! An evaluation run as `vms eval` makes it: what drives the robot (a checkpoint's policy, the
//! reference replayed kinematically, or PD tracking of the reference joints), the rollouts over
//! every clip, and the report with a header that names the driver.

use std::sync::Arc;

use vms_config::eval::{EvalHeader, EvalReport};
use vms_robot::Robot;
use vms_sim::env::Reference;

use crate::error::ActorError;
use crate::evaluate::{evaluate_observed, Driver, EvalOptions, ObservationKind, Observed};
use crate::loaded::{observation_of, LoadedPolicy};

/// What drives the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DriverKind {
    /// The checkpoint's policy (deterministic actions).
    Policy,
    /// The reference replayed, shifted by this many frames (zero errors when aligned).
    Replay { shift: isize },
    /// PD targets on the reference joints, no policy: the baseline without balance feedback.
    PdBaseline,
}

/// Evaluates the clips `clips` of `refs` driven by `kind` (`policy` is needed for `Policy`; for
/// the others it only names the env config's source in the header). `checkpoint` is the name
/// the header gives the policy; `progress` gets the rollouts done and interrupts the evaluation
/// by returning false; `observe` sees every rollout's states (see [`evaluate_observed`]).
#[allow(clippy::too_many_arguments)]
pub fn run_eval(
    robot: &'static Robot,
    refs: Arc<Vec<Reference>>,
    clips: &[usize],
    policy: Option<&LoadedPolicy>,
    checkpoint: Option<&str>,
    kind: DriverKind,
    opts: &EvalOptions,
    progress: &mut dyn FnMut(usize) -> bool,
    observe: &mut dyn FnMut(Observed),
) -> Result<EvalReport, ActorError> {
    let driven = match (kind, policy) {
        (DriverKind::Policy, None) => {
            return Err(ActorError::Config(
                "a policy driver needs a checkpoint".into(),
            ))
        }
        (DriverKind::Policy, Some(l)) => Some(l),
        _ => None,
    };
    let act = |obs: &[f32], n: usize| -> Result<Vec<f32>, ActorError> {
        driven
            .expect("only the policy driver acts")
            .act(obs, n)
            .map_err(ActorError::from)
    };
    let driver = match (kind, driven) {
        (DriverKind::Replay { shift }, _) => Driver::Replay { shift },
        (DriverKind::PdBaseline, _) => Driver::PdBaseline,
        (DriverKind::Policy, _) => Driver::Policy {
            observation: driven.map_or(ObservationKind::Teacher, observation_of),
            act: &act,
        },
    };
    let results = evaluate_observed(robot, refs, clips, opts, &driver, progress, observe)?;
    let header = match (driven, kind) {
        (Some(l), _) => opts.header(l, checkpoint.unwrap_or("policy")),
        // No policy drove the robot: the header names the driver instead.
        (None, kind) => {
            let (checkpoint, policy_kind, policy_version) = match kind {
                DriverKind::Replay { shift } => (
                    format!("replay (shift {shift})"),
                    "replay",
                    policy.map_or(0, |l| l.meta.policy_version),
                ),
                _ => (
                    match checkpoint {
                        Some(c) => format!("pd baseline (env of {c})"),
                        None => "pd baseline".into(),
                    },
                    "pd-baseline",
                    0,
                ),
            };
            EvalHeader {
                checkpoint,
                policy_version,
                policy_kind: policy_kind.into(),
                rollouts_per_clip: opts.rollouts,
                randomize: opts.randomize,
                seed: opts.seed,
            }
        }
    };
    Ok(EvalReport::new(header, &results))
}
