//! Rollouts the tests record: a built-in clip replayed (shifted or not) or tracked by the PD
//! baseline, under the smoke preset's env config — no checkpoint needed.

use std::sync::Arc;

use vms_actor::eval_run::DriverKind;
use vms_actor::evaluate::EvalOptions;
use vms_config::TrainConfig;
use vms_robot::Robot;
use vms_view::recording::Recording;
use vms_view::rollout::RolloutSpec;

pub fn spec(clips: &[&str], kind: DriverKind) -> RolloutSpec {
    let robot = Robot::g1();
    let motions: Vec<String> = clips.iter().map(|c| format!("builtin:{c}")).collect();
    let refs = Arc::new(vms_actor::motions::references(&motions, robot, &|_| None).unwrap());
    let config = TrainConfig::preset("smoke").unwrap();
    RolloutSpec {
        robot,
        refs,
        policy: None,
        checkpoint: None,
        kind,
        opts: EvalOptions {
            env: config.env,
            rollouts: 1,
            randomize: false,
            seed: 3,
            batch: 4,
        },
    }
}

/// Rollout 0 of every clip of `spec`, in clip order.
pub fn record(spec: &RolloutSpec) -> Vec<Recording> {
    let clips: Vec<usize> = (0..spec.refs.len()).collect();
    let (_, mut recs) = spec
        .run(&clips, &mut |_, _, _, _, _| true, &mut |_| {})
        .unwrap();
    recs.sort_by_key(|r| spec.refs.iter().position(|x| x.clip.name == r.meta.clip));
    recs
}
