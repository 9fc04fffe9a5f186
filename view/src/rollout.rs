//! Rollouts recorded with the code of `vms eval`: the same driver (a checkpoint's policy, the
//! reference replayed, or the PD baseline), the same env config and seeds, the same
//! termination, so that what the viewer and the renderer show is what `vms eval` scored.

use std::sync::Arc;

use vms_actor::eval_run::{run_eval, DriverKind};
use vms_actor::evaluate::{EvalOptions, Observed};
use vms_config::eval::EvalReport;
use vms_policy::loaded::LoadedPolicy;
use vms_robot::Robot;
use vms_sim::env::Reference;

use crate::error::ViewError;
use crate::recording::{ClipPoses, RecordedStep, Recorder, Recording};

/// The driver's name in a recording (`policy`, `replay`, `pd-baseline`).
pub fn driver_name(kind: DriverKind) -> &'static str {
    match kind {
        DriverKind::Policy => "policy",
        DriverKind::Replay { .. } => "replay",
        DriverKind::PdBaseline => "pd-baseline",
    }
}

/// What to roll out and how.
pub struct RolloutSpec {
    pub robot: &'static Robot,
    pub refs: Arc<Vec<Reference>>,
    pub policy: Option<Arc<LoadedPolicy>>,
    /// The name reports give the policy.
    pub checkpoint: Option<String>,
    pub kind: DriverKind,
    pub opts: EvalOptions,
}

impl RolloutSpec {
    fn recorder(&self) -> Recorder {
        let clips = self
            .refs
            .iter()
            .map(|r| (r.clip.name.clone(), ClipPoses::of(&r.clip)))
            .collect();
        let fps = self.refs.first().map_or(50.0, |r| r.clip.fps);
        Recorder::new(clips, fps, self.opts.env.horizon, driver_name(self.kind))
    }

    /// Evaluates `clips` as `vms eval` does and records rollout 0 of each; `on_step(clip, i,
    /// step, ended, lift)` sees every recorded step as it is computed (a viewer streams it; `lift`
    /// is the episode's reference shift Δz, which its ghost carries) and stops
    /// the run by returning false ([`vms_actor::ActorError::Interrupted`]); `progress` gets the
    /// rollouts done.
    pub fn run(
        &self,
        clips: &[usize],
        on_step: &mut dyn FnMut(usize, usize, &RecordedStep, bool, f64) -> bool,
        progress: &mut dyn FnMut(usize),
    ) -> Result<(EvalReport, Vec<Recording>), ViewError> {
        let mut rec = self.recorder();
        let mut counts = vec![0usize; self.refs.len()];
        let go = std::cell::Cell::new(true);
        let report = run_eval(
            self.robot,
            self.refs.clone(),
            clips,
            self.policy.as_deref(),
            self.checkpoint.as_deref(),
            self.kind,
            &self.opts,
            &mut |n| {
                progress(n);
                go.get()
            },
            &mut |o: Observed| {
                if let Some(s) = rec.observe(&o) {
                    let i = counts[o.clip];
                    counts[o.clip] += 1;
                    if !on_step(o.clip, i, &s, o.ended, o.env.reference_lift()) {
                        go.set(false);
                    }
                }
            },
        )?;
        Ok((report, rec.finish()))
    }
}
