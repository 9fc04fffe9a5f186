//! An actor's unit of an `EVALUATE` or `CURATE_DATASET` job: fetch the checkpoint (a job's
//! artifact, or a path this host reads) and the datasets, evaluate the clips of this shard
//! (clip i belongs to unit i mod units; for curation the static filters run first and the
//! clips they exclude are not rolled out), upload the shard as `shard_<unit>.json` of the job,
//! and end the unit as done (the lifecycle completes it with the coordinator, which merges the
//! shards when the last arrives).

use std::sync::Arc;

use vms_config::eval::{EvalJob, EvalShard};
use vms_proto::net::Client;
use vms_proto::WorkAssignment;
use vms_robot::Robot;
use vms_sim::env::Reference;
use vms_worker::{Lease, LeaseEnd, Outcome};

use crate::error::ActorError;
use crate::evaluate::{evaluate, Driver, EvalOptions};
use crate::loaded::{load_policy, observation_of};

/// Rollouts stepped together by an evaluation unit.
const EVAL_BATCH: usize = 64;

/// Runs the unit to its end: the shard uploaded is [`Outcome::Done`] (the lifecycle completes
/// the unit), an evaluation error [`Outcome::Failed`] (which fails the job with the message),
/// a lost lease or a stop [`Outcome::Interrupted`], an upload that failed
/// [`Outcome::Abandoned`] (the lease expires and another actor runs the shard).
pub async fn run(lease: &mut Lease, pool: Arc<rayon::ThreadPool>) -> Outcome {
    let a = lease.assignment.clone();
    let end = lease.end.clone();
    match shard(&mut lease.client, &a, &lease.worker_id, pool, end).await {
        Ok(Some(shard)) => {
            let bytes = match serde_json::to_vec(&shard) {
                Ok(b) => b,
                Err(e) => return Outcome::Failed(format!("shard: {e}")),
            };
            let name = format!("shard_{}.json", a.unit);
            if let Err(e) =
                vms_proto::net::put_artifact(&mut lease.client, &a.job_id, &name, &bytes).await
            {
                return Outcome::Abandoned(format!("uploading {name}: {}", e.message()));
            }
            let rollouts: usize = shard.clips.iter().map(|c| c.rollouts.len()).sum();
            Outcome::Done(format!(
                "{} clips evaluated ({rollouts} rollouts), {} excluded by the static filters",
                shard.clips.len(),
                shard.excluded.len()
            ))
        }
        Ok(None) => {
            Outcome::Interrupted(lease.end.why().unwrap_or_else(|| "interrupted".to_string()))
        }
        Err(e) => Outcome::Failed(e.to_string()),
    }
}

async fn shard(
    client: &mut Client,
    a: &WorkAssignment,
    worker: &str,
    pool: Arc<rayon::ThreadPool>,
    end: LeaseEnd,
) -> Result<Option<EvalShard>, ActorError> {
    let job: EvalJob = serde_json::from_str(&a.config_json)
        .map_err(|e| ActorError::Config(format!("job {}: {e}", a.job_id)))?;
    let base = crate::fetch::fetch_checkpoint(client, &job.checkpoint, worker).await?;
    let loaded = load_policy(&base)?;
    let motions = loaded.motions_or(&job.motions);
    let datasets = crate::fetch::fetch_datasets(client, &motions, worker).await?;
    let (unit, units) = (a.unit as usize, a.units.max(1) as usize);
    let work = move || -> Result<Option<EvalShard>, ActorError> {
        let robot = Robot::g1();
        let refs: Arc<Vec<Reference>> = Arc::new(crate::motions::references(
            &motions,
            robot,
            &crate::motions::fetched(&datasets),
        )?);
        let mine = (0..refs.len()).filter(|i| i % units == unit);
        let (indices, excluded) = match &job.curate {
            Some(c) => crate::curate::screen(&refs, mine, robot, &c.filters),
            None => (mine.collect(), Vec::new()),
        };
        let opts = EvalOptions {
            env: loaded.config.env.clone(),
            rollouts: job.rollouts,
            randomize: job.randomize,
            seed: job.seed,
            batch: EVAL_BATCH,
        };
        let act = |obs: &[f32], n: usize| loaded.act(obs, n).map_err(ActorError::from);
        let driver = Driver::Policy {
            observation: observation_of(&loaded),
            act: &act,
        };
        let result = evaluate(robot, refs.clone(), &indices, &opts, &driver, &mut |_| {
            !end.is_over()
        });
        let clips = match result {
            Ok(c) => c,
            Err(ActorError::Interrupted) => return Ok(None),
            Err(e) => return Err(e),
        };
        Ok(Some(EvalShard {
            header: opts.header(&loaded, &job.checkpoint),
            indices,
            clips,
            excluded,
        }))
    };
    tokio::task::spawn_blocking(move || pool.install(work))
        .await
        .map_err(|e| ActorError::Config(format!("evaluation thread: {e}")))?
}
