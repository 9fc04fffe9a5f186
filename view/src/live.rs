//! The live view of a running training job (`vms view --job JOB`): every teacher actor
//! publishes, after each chunk it sends, what its env 0 did during that chunk (`EnvView` on
//! `vms/<job>/view/<actor>`: per step the robot's root pose and joints, the reference frame
//! and its pose). The feed subscribes to all of them, numbers the actors in the order they are
//! first heard, and hands each viewer stream the frames of the actor it follows. Nothing comes
//! from the learner.

use std::sync::{Arc, Mutex};

use prost::Message;
use tokio::sync::broadcast;
use tokio_util::sync::CancellationToken;
use vms_proto::{EnvView, ViewStep};
use vms_robot::{Robot, G1_DOF};

use crate::error::ViewError;
use crate::scene::{link_poses, pose_frame, ViewFrame};

/// The steps of one actor's chunk, as received.
#[derive(Debug, Clone)]
pub struct ActorSteps {
    /// The actor's number (order first heard).
    pub actor: usize,
    pub view: Arc<EnvView>,
}

#[derive(Default)]
struct Seen {
    /// Actor ids, and the clip each was last seen tracking.
    actors: Vec<(String, String)>,
}

/// The subscription to a job's views.
#[derive(Clone)]
pub struct LiveFeed {
    pub job: String,
    seen: Arc<Mutex<Seen>>,
    tx: broadcast::Sender<ActorSteps>,
}

impl LiveFeed {
    /// Subscribes `session` to job `job`'s views until `stop`.
    pub async fn open(
        session: zenoh::Session,
        job: &str,
        stop: CancellationToken,
    ) -> Result<LiveFeed, ViewError> {
        let sub = session
            .declare_subscriber(vms_proto::view_key_all(job))
            .await
            .map_err(|e| ViewError::Input(format!("zenoh: subscribing to job {job}: {e}")))?;
        let (tx, _) = broadcast::channel(64);
        let feed = LiveFeed {
            job: job.to_string(),
            seen: Arc::new(Mutex::new(Seen::default())),
            tx,
        };
        let f = feed.clone();
        tokio::spawn(async move {
            loop {
                let sample = tokio::select! {
                    s = sub.recv_async() => s,
                    _ = stop.cancelled() => break,
                };
                let Ok(sample) = sample else { break };
                match EnvView::decode(&*sample.payload().to_bytes()) {
                    Ok(v) => f.take(v),
                    Err(e) => tracing::warn!("a view that does not decode dropped: {e}"),
                }
            }
            let _ = session.close().await;
        });
        Ok(feed)
    }

    /// Takes one actor's view (numbering a new actor).
    pub fn take(&self, v: EnvView) {
        let actor = {
            let mut seen = self.seen.lock().expect("not poisoned");
            let clip = v.steps.last().map(|s| s.clip.clone()).unwrap_or_default();
            match seen.actors.iter().position(|(a, _)| *a == v.actor_id) {
                Some(i) => {
                    seen.actors[i].1 = clip;
                    i
                }
                None => {
                    seen.actors.push((v.actor_id.clone(), clip));
                    seen.actors.len() - 1
                }
            }
        };
        let _ = self.tx.send(ActorSteps {
            actor,
            view: Arc::new(v),
        });
    }

    /// The actors heard so far, in their numbering, each with the clip its env 0 was last seen
    /// tracking.
    pub fn actors(&self) -> Vec<(String, String)> {
        self.seen.lock().expect("not poisoned").actors.clone()
    }

    /// Every view from now on.
    pub fn subscribe(&self) -> broadcast::Receiver<ActorSteps> {
        self.tx.subscribe()
    }
}

fn arr<const N: usize>(v: &[f32]) -> Option<[f32; N]> {
    v.try_into().ok()
}

/// The frame of one live step (`step` numbers the frames of a stream); None for a step whose
/// arrays have the wrong lengths (a peer of another version).
pub fn live_frame(robot: &Robot, step: usize, s: &ViewStep) -> Option<ViewFrame> {
    let q: [f32; G1_DOF] = arr(&s.dof_pos)?;
    let rq: [f32; G1_DOF] = arr(&s.ref_dof_pos)?;
    let robot_links = link_poses(robot, &arr(&s.root_pos)?, &arr(&s.root_quat_xyzw)?, &q);
    let ghost = link_poses(
        robot,
        &arr(&s.ref_root_pos)?,
        &arr(&s.ref_root_quat_xyzw)?,
        &rq,
    );
    let ended = s.ended.then(|| {
        if s.fell {
            "fell (the env starts a new episode)".to_string()
        } else {
            "completed (the env starts a new episode)".to_string()
        }
    });
    Some(pose_frame(
        robot,
        step,
        s.ref_frame,
        s.clip_frames as usize,
        &robot_links,
        &ghost,
        Vec::new(),
        [s.mpkpe_mm, s.mpjpe_rad, s.pos_mm, 0.0],
        s.reward,
        [0.0; 12],
        ended,
    ))
}
