//! `vms view`'s HTTP server (axum): one page (`/`, three.js vendored and served from the binary,
//! so it loads with no network), the scene's geometry (`/api/scene`), the clips of the source
//! (`/api/clips`) and each clip's frames as server-sent events (`/api/stream/{clip}`: one
//! `frame` event per step, JSON, sent as it is computed; then `end`). Sources: recorded rollouts
//! (`vms view --eval DIR`), rollouts computed on demand with the code of `vms eval` (`vms view
//! CHECKPOINT`), or the live state actors publish during a job ([`crate::live`]).

use std::collections::HashMap;
use std::convert::Infallible;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};

use axum::extract::{Path, State};
use axum::http::{header, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::{Json, Router};
use futures::StreamExt;
use serde::Serialize;
use tokio::sync::{broadcast, mpsc};
use tokio_stream::wrappers::ReceiverStream;
use tokio_util::sync::CancellationToken;
use vms_robot::Robot;

use crate::error::ViewError;
use crate::live::{live_frame, LiveFeed};
use crate::recording::{ClipPoses, Recording};
use crate::rollout::RolloutSpec;
use crate::scene::{ending, FrameBuilder, Scene, ViewFrame};

const INDEX_HTML: &str = include_str!("../page/index.html");
const VIEWER_JS: &str = include_str!("../page/viewer.js");
const THREE_JS: &str = include_str!("../page/vendor/three/three.module.min.js");
const ORBIT_JS: &str = include_str!("../page/vendor/three/OrbitControls.js");
const THREE_LICENSE: &str = include_str!("../page/vendor/three/LICENSE");

/// Where frames come from.
pub enum Source {
    /// Recorded rollouts (`vms view --eval DIR`).
    Recorded(Vec<Recording>),
    /// Rollouts computed when a clip is asked for (`vms view CHECKPOINT`).
    Rollout(Box<RolloutSpec>),
    /// What the actors of a running job publish (`vms view --job`); its "clips" are the
    /// actors heard so far.
    Live(LiveFeed),
}

/// One clip the page can select.
#[derive(Debug, Clone, Serialize)]
pub struct ClipInfo {
    pub index: usize,
    pub name: String,
    pub frames: usize,
}

#[derive(Debug, Clone, Serialize)]
struct Clips {
    /// `recorded`, `rollout` or `live`.
    source: &'static str,
    title: String,
    fps: f64,
    clips: Vec<ClipInfo>,
}

struct App {
    robot: &'static Robot,
    scene: Scene,
    title: String,
    source: Source,
    /// Frames of the clips already rolled out (JSON per frame), replayed on the next request.
    done: Mutex<HashMap<usize, Arc<Vec<String>>>>,
    stop: CancellationToken,
}

impl App {
    fn clips(&self) -> Clips {
        let (source, fps, clips) = match &self.source {
            Source::Recorded(r) => (
                "recorded",
                r.first().map_or(50.0, |r| r.meta.fps),
                r.iter()
                    .enumerate()
                    .map(|(index, r)| ClipInfo {
                        index,
                        name: r.meta.clip.clone(),
                        frames: r.meta.clip_frames,
                    })
                    .collect(),
            ),
            Source::Rollout(s) => (
                "rollout",
                s.refs.first().map_or(50.0, |r| r.clip.fps),
                s.refs
                    .iter()
                    .enumerate()
                    .map(|(index, r)| ClipInfo {
                        index,
                        name: r.clip.name.clone(),
                        frames: r.clip.frames(),
                    })
                    .collect(),
            ),
            Source::Live(l) => (
                "live",
                50.0,
                l.actors()
                    .into_iter()
                    .enumerate()
                    .map(|(index, (actor, clip))| ClipInfo {
                        index,
                        name: format!("actor {actor} (env 0: {clip})"),
                        frames: 0,
                    })
                    .collect(),
            ),
        };
        Clips {
            source,
            title: self.title.clone(),
            fps,
            clips,
        }
    }
}

/// A running viewer: its address, and the task serving it.
pub struct Viewer {
    pub addr: SocketAddr,
    pub task: tokio::task::JoinHandle<()>,
}

/// Binds `listen` and serves the viewer until `stop` is cancelled (streams end with it, so the
/// server stops at once and leaves nothing listening).
pub async fn serve(
    listen: SocketAddr,
    robot: &'static Robot,
    title: String,
    source: Source,
    stop: CancellationToken,
) -> Result<Viewer, ViewError> {
    let count = match &source {
        Source::Recorded(r) => r.len(),
        Source::Rollout(s) => s.refs.len(),
        Source::Live(_) => 1,
    };
    if count == 0 {
        return Err(ViewError::Input("no clips to view".into()));
    }
    let listener = tokio::net::TcpListener::bind(listen).await.map_err(|e| {
        let hint = if e.kind() == std::io::ErrorKind::AddrInUse {
            " (another process listens there: choose a free port with --listen)"
        } else {
            ""
        };
        ViewError::Input(format!("--listen {listen}: {e}{hint}"))
    })?;
    let addr = listener
        .local_addr()
        .map_err(|e| ViewError::Input(format!("--listen {listen}: {e}")))?;
    let app = Arc::new(App {
        robot,
        scene: Scene::of(robot),
        title,
        source,
        done: Mutex::new(HashMap::new()),
        stop: stop.clone(),
    });
    let router = Router::new()
        .route(
            "/",
            get(|| async { page("text/html; charset=utf-8", INDEX_HTML) }),
        )
        .route(
            "/viewer.js",
            get(|| async { page("text/javascript", VIEWER_JS) }),
        )
        .route(
            "/vendor/three/three.module.min.js",
            get(|| async { page("text/javascript", THREE_JS) }),
        )
        .route(
            "/vendor/three/OrbitControls.js",
            get(|| async { page("text/javascript", ORBIT_JS) }),
        )
        .route(
            "/vendor/three/LICENSE",
            get(|| async { page("text/plain", THREE_LICENSE) }),
        )
        .route(
            "/api/scene",
            get(|State(a): State<Arc<App>>| async move { Json(a.scene.clone()) }),
        )
        .route(
            "/api/clips",
            get(|State(a): State<Arc<App>>| async move { Json(a.clips()) }),
        )
        .route("/api/stream/{clip}", get(stream))
        .with_state(app);
    let task = tokio::spawn(async move {
        let shutdown = stop.clone();
        if let Err(e) = axum::serve(listener, router)
            .with_graceful_shutdown(async move { shutdown.cancelled().await })
            .await
        {
            tracing::error!("viewer: {e}");
        }
    });
    Ok(Viewer { addr, task })
}

fn page(kind: &'static str, body: &'static str) -> Response {
    ([(header::CONTENT_TYPE, kind)], body).into_response()
}

fn frame_json(f: &ViewFrame) -> String {
    serde_json::to_string(f).expect("plain data")
}

/// Sends a finished clip's frames (JSON) and then `end`, from a blocking thread; stops early
/// when the page has gone.
fn send_finished(tx: &mpsc::Sender<Event>, frames: &[String]) {
    for f in frames {
        if tx
            .blocking_send(Event::default().event("frame").data(f.as_str()))
            .is_err()
        {
            return;
        }
    }
    let _ = tx.blocking_send(Event::default().event("end").data("{}"));
}

async fn stream(State(app): State<Arc<App>>, Path(clip): Path<String>) -> Response {
    let info = app.clips();
    let Some(index) = clip
        .parse::<usize>()
        .ok()
        .filter(|&i| i < info.clips.len() || matches!(app.source, Source::Live(_)))
    else {
        return (
            StatusCode::NOT_FOUND,
            format!(
                "no clip `{clip}`: this viewer has clips 0 to {} ({})",
                info.clips.len().saturating_sub(1),
                info.clips
                    .iter()
                    .map(|c| c.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )
            .into_response();
    };
    let (tx, rx) = mpsc::channel::<Event>(256);
    let cached = app.done.lock().expect("not poisoned").get(&index).cloned();
    match (&app.source, cached) {
        (_, Some(frames)) => {
            tokio::task::spawn_blocking(move || send_finished(&tx, &frames));
        }
        (Source::Recorded(_), None) => {
            let app = app.clone();
            tokio::task::spawn_blocking(move || {
                let Source::Recorded(recs) = &app.source else {
                    unreachable!()
                };
                let rec = &recs[index];
                let frames: Vec<String> = FrameBuilder::new(app.robot, &rec.clip, rec.meta.horizon)
                    .frames(rec)
                    .iter()
                    .map(frame_json)
                    .collect();
                let frames = Arc::new(frames);
                app.done
                    .lock()
                    .expect("not poisoned")
                    .insert(index, frames.clone());
                send_finished(&tx, &frames);
            });
        }
        (Source::Rollout(_), None) => {
            let app = app.clone();
            tokio::task::spawn_blocking(move || {
                let Source::Rollout(spec) = &app.source else {
                    unreachable!()
                };
                let r = &spec.refs[index];
                // The ghost is the clip raised by the episode's reference shift, known from its
                // first step on.
                let mut builder = None;
                let mut frames = Vec::new();
                let mut open = true;
                let result = spec.run(
                    &[index],
                    &mut |_, i, step, ended, lift| {
                        let builder = builder.get_or_insert_with(|| {
                            FrameBuilder::new(
                                app.robot,
                                &ClipPoses::of(&r.clip).lifted(lift),
                                spec.opts.env.horizon,
                            )
                        });
                        let f = builder.frame(i, step, None);
                        frames.push(f);
                        if !ended {
                            let json = frame_json(frames.last().expect("pushed"));
                            open &= tx
                                .blocking_send(Event::default().event("frame").data(json))
                                .is_ok();
                        }
                        open && !app.stop.is_cancelled()
                    },
                    &mut |_| {},
                );
                match result {
                    Ok((_, recs)) => {
                        // The last step's ending is known from the finished recording.
                        if let (Some(last), Some(rec)) = (frames.last_mut(), recs.first()) {
                            last.ended = Some(ending(rec.meta.success, &rec.meta.terminated_by));
                            let _ = tx.blocking_send(
                                Event::default().event("frame").data(frame_json(last)),
                            );
                        }
                        let json: Vec<String> = frames.iter().map(frame_json).collect();
                        app.done
                            .lock()
                            .expect("not poisoned")
                            .insert(index, Arc::new(json));
                        let _ = tx.blocking_send(Event::default().event("end").data("{}"));
                    }
                    Err(e) => {
                        let _ =
                            tx.blocking_send(Event::default().event("failure").data(e.to_string()));
                    }
                }
            });
        }
        (Source::Live(feed), None) => {
            // The actor's steps from now on (an actor not heard yet: its first view).
            let mut sub = feed.subscribe();
            let robot = app.robot;
            tokio::spawn(async move {
                let mut step = 0;
                loop {
                    let got = match sub.recv().await {
                        Ok(g) => g,
                        Err(broadcast::error::RecvError::Lagged(_)) => continue,
                        Err(broadcast::error::RecvError::Closed) => return,
                    };
                    if got.actor != index {
                        continue;
                    }
                    for s in &got.view.steps {
                        let Some(f) = live_frame(robot, step, s) else {
                            continue;
                        };
                        step += 1;
                        if tx
                            .send(Event::default().event("frame").data(frame_json(&f)))
                            .await
                            .is_err()
                        {
                            return;
                        }
                    }
                }
            });
        }
    }
    let stop = app.stop.clone();
    let events = ReceiverStream::new(rx)
        .map(Ok::<Event, Infallible>)
        .take_until(async move { stop.cancelled().await });
    Sse::new(events)
        .keep_alive(KeepAlive::default())
        .into_response()
}
