//! The Unitree SDK2 back end: the G1's low level over DDS (rustdds, pure Rust), as Unitree's own
//! SDK speaks it — `rt/lowstate` (`unitree_hg::msg::dds_::LowState_`) in, `rt/lowcmd`
//! (`LowCmd_`) out, each with its CRC — so the runtime drives the real robot, Unitree's MuJoCo
//! simulator or any SDK2 peer on a chosen domain id and network. A simulator or state estimator
//! may also publish `rt/sportmodestate` (`unitree_go::msg::dds_::SportModeState_`): its position
//! and velocity become the root's p and v (the teacher's observation needs them; the robot's
//! low level does not report them).
//!
//! States arrive on reader threads; [`RobotIo::read`] returns the newest (a state whose CRC is
//! wrong is dropped and counted, so a corrupted stream looks stale to the watchdog). In lockstep
//! (`lockstep: Some(timeout)`, for a simulator that advances one control period per command),
//! `read` waits for a state newer than the last one it returned, each command carries the tick
//! of the state it answers in `reserve[0]`, and a peer that repeats a state (its command was
//! lost) gets the last command again.

use std::net::IpAddr;
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use futures::StreamExt;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rustdds::no_key::DataWriter;
use rustdds::policy::{History, Reliability};
use rustdds::{
    CDRSerializerAdapter, DomainParticipant, DomainParticipantBuilder, QosPolicies,
    QosPolicyBuilder, TopicKind,
};
use serde::de::DeserializeOwned;
use vms_robot::{Robot, G1_DOF};

use super::crc::{low_cmd_crc, low_state_crc};
use super::hg::{LowCmd, LowState, SportModeState, LOW_CMD_TYPE, LOW_STATE_TYPE, SPORT_STATE_TYPE};
use super::motors::MotorMap;
use crate::error::RuntimeError;
use crate::io::{CommandMode, JointCommand, RobotIo, RobotState};

/// Where and how to talk to the robot.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitreeDdsConfig {
    /// The DDS domain id (the G1 uses 0; Unitree's MuJoCo simulator 1 by default).
    pub domain_id: u16,
    /// The local addresses DDS may use (discovery, advertised locators): the address of the
    /// interface that faces the robot (e.g. 192.168.123.x), or 127.0.0.1 for a local simulator.
    /// `None`: every interface.
    pub networks: Option<Vec<IpAddr>>,
    /// Also read `rt/sportmodestate` for the root's position and velocity.
    pub sport_state: bool,
    /// Gains that hold the locked wrists at q = 0 while tracking [N m/rad, N m s/rad].
    pub hold_kp: f64,
    pub hold_kd: f64,
    /// Lockstep with a simulator: `read` waits up to this long for a newer state.
    pub lockstep: Option<Duration>,
}

impl Default for UnitreeDdsConfig {
    fn default() -> Self {
        UnitreeDdsConfig {
            domain_id: 0,
            networks: None,
            sport_state: false,
            hold_kp: 20.0,
            hold_kd: 1.0,
            lockstep: None,
        }
    }
}

/// What the reader threads have received.
#[derive(Default)]
struct Inbox {
    state: Option<(LowState, Duration)>,
    /// Valid states received (repeats included).
    seq: u64,
    sport: Option<SportModeState>,
    /// Sport states received.
    sport_seq: u64,
    bad_crc: u64,
}

struct Shared {
    inbox: Mutex<Inbox>,
    arrived: Condvar,
    start: Instant,
}

/// Counters of the link, for logs and tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LinkStats {
    /// `LowState_` reports with a valid CRC.
    pub states: u64,
    /// Reports dropped for a wrong CRC.
    pub bad_crc: u64,
    /// Commands sent.
    pub commands: u64,
}

/// A G1 over Unitree SDK2's DDS topics.
pub struct UnitreeDds {
    // Field order: the writer and readers go before the participant.
    writer: DataWriter<LowCmd, CDRSerializerAdapter<LowCmd>>,
    threads: Vec<(JoinHandle<()>, futures::channel::oneshot::Sender<()>)>,
    shared: Arc<Shared>,
    _participant: DomainParticipant,
    config: UnitreeDdsConfig,
    map: MotorMap,
    last_seq: u64,
    last_sport_seq: u64,
    last_tick: Option<u32>,
    last_command: Option<LowCmd>,
    commands: u64,
}

fn dds_err(what: &str, e: impl std::fmt::Debug) -> RuntimeError {
    RuntimeError::Robot(format!("DDS {what}: {e:?}"))
}

fn qos() -> QosPolicies {
    // Best effort, newest only: what a 500 Hz state stream and a 50 Hz command want, and what
    // matches every SDK2 peer (a best-effort reader matches reliable and best-effort writers).
    QosPolicyBuilder::new()
        .reliability(Reliability::BestEffort)
        .history(History::KeepLast { depth: 1 })
        .build()
}

impl UnitreeDds {
    /// Joins the domain and starts reading; fails when DDS cannot start (no such address, ports
    /// taken) or the robot model is not the G1's.
    pub fn new(robot: &Robot, config: UnitreeDdsConfig) -> Result<UnitreeDds, RuntimeError> {
        let map = MotorMap::g1(robot)?;
        let mut b = DomainParticipantBuilder::new(config.domain_id);
        if let Some(n) = &config.networks {
            b = b.with_only_networks(n.iter().copied());
        }
        let participant = b.build().map_err(|e| dds_err("participant", e))?;
        let q = qos();
        let topic = |name: &str, ty: &str| {
            participant
                .create_topic(name.into(), ty.into(), &q, TopicKind::NoKey)
                .map_err(|e| dds_err(&format!("topic {name}"), e))
        };
        let cmd_topic = topic("rt/lowcmd", LOW_CMD_TYPE)?;
        let state_topic = topic("rt/lowstate", LOW_STATE_TYPE)?;
        let publisher = participant
            .create_publisher(&q)
            .map_err(|e| dds_err("publisher", e))?;
        let writer = publisher
            .create_datawriter_no_key_cdr::<LowCmd>(&cmd_topic, None)
            .map_err(|e| dds_err("rt/lowcmd writer", e))?;
        let subscriber = participant
            .create_subscriber(&q)
            .map_err(|e| dds_err("subscriber", e))?;
        let shared = Arc::new(Shared {
            inbox: Mutex::new(Inbox::default()),
            arrived: Condvar::new(),
            start: Instant::now(),
        });
        let mut threads = Vec::new();
        let reader = subscriber
            .create_datareader_no_key_cdr::<LowState>(&state_topic, None)
            .map_err(|e| dds_err("rt/lowstate reader", e))?;
        threads.push(spawn_reader(
            "rt/lowstate",
            reader,
            shared.clone(),
            |inbox: &mut Inbox, s: LowState, at| {
                if low_state_crc(&s) == s.crc {
                    inbox.state = Some((s, at));
                    inbox.seq += 1;
                } else {
                    if inbox.bad_crc == 0 {
                        tracing::warn!("rt/lowstate: a report with a wrong CRC (dropped)");
                    }
                    inbox.bad_crc += 1;
                }
            },
        )?);
        if config.sport_state {
            let t = topic("rt/sportmodestate", SPORT_STATE_TYPE)?;
            let reader = subscriber
                .create_datareader_no_key_cdr::<SportModeState>(&t, None)
                .map_err(|e| dds_err("rt/sportmodestate reader", e))?;
            threads.push(spawn_reader(
                "rt/sportmodestate",
                reader,
                shared.clone(),
                |inbox: &mut Inbox, s: SportModeState, _| {
                    inbox.sport = Some(s);
                    inbox.sport_seq += 1;
                },
            )?);
        }
        tracing::info!(
            "unitree: DDS domain {} ({}), rt/lowstate → rt/lowcmd{}",
            config.domain_id,
            config
                .networks
                .as_ref()
                .map_or("every interface".to_string(), |n| format!("{n:?}")),
            if config.sport_state {
                ", rt/sportmodestate"
            } else {
                ""
            }
        );
        Ok(UnitreeDds {
            writer,
            threads,
            shared,
            _participant: participant,
            config,
            map,
            last_seq: 0,
            last_sport_seq: 0,
            last_tick: None,
            last_command: None,
            commands: 0,
        })
    }

    /// The link's counters so far.
    pub fn stats(&self) -> LinkStats {
        let inbox = self.shared.inbox.lock().unwrap_or_else(|e| e.into_inner());
        LinkStats {
            states: inbox.seq,
            bad_crc: inbox.bad_crc,
            commands: self.commands,
        }
    }

    fn to_state(&self, s: &LowState, at: Duration, sport: Option<&SportModeState>) -> RobotState {
        let m = &s.motor_state;
        let [w, x, y, z] = s.imu_state.quaternion.map(f64::from);
        let g = s.imu_state.gyroscope.map(f64::from);
        let v3 = |a: [f32; 3]| Vector3::new(a[0] as f64, a[1] as f64, a[2] as f64);
        RobotState {
            stamp: at,
            q: std::array::from_fn(|j| m[self.map.slot[j]].q as f64),
            q_vel: std::array::from_fn(|j| m[self.map.slot[j]].dq as f64),
            root_rot: UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
            gyro: Vector3::new(g[0], g[1], g[2]),
            root_pos: sport.map(|p| v3(p.position)),
            root_lin_vel: sport.map(|p| v3(p.velocity)),
        }
    }

    fn write(&mut self, cmd: LowCmd) -> Result<(), RuntimeError> {
        self.writer
            .write(cmd.clone(), None)
            .map_err(|e| dds_err("rt/lowcmd write", e))?;
        self.last_command = Some(cmd);
        self.commands += 1;
        Ok(())
    }
}

/// A thread that feeds one topic's samples into the inbox until the back end is dropped.
fn spawn_reader<D, F>(
    name: &'static str,
    reader: rustdds::no_key::DataReader<D, rustdds::CDRDeserializerAdapter<D>>,
    shared: Arc<Shared>,
    mut put: F,
) -> Result<(JoinHandle<()>, futures::channel::oneshot::Sender<()>), RuntimeError>
where
    D: DeserializeOwned + Send + 'static,
    F: FnMut(&mut Inbox, D, Duration) + Send + 'static,
{
    let (tx, mut rx) = futures::channel::oneshot::channel::<()>();
    let h = std::thread::Builder::new()
        .name(format!("dds {name}"))
        .spawn(move || {
            let mut stream = reader.async_sample_stream();
            futures::executor::block_on(async {
                loop {
                    let next = stream.select_next_some();
                    match futures::future::select(next, &mut rx).await {
                        futures::future::Either::Left((Ok(sample), _)) => {
                            let at = shared.start.elapsed();
                            let mut inbox = shared.inbox.lock().unwrap_or_else(|e| e.into_inner());
                            put(&mut inbox, sample.into_value(), at);
                            drop(inbox);
                            shared.arrived.notify_all();
                        }
                        futures::future::Either::Left((Err(e), _)) => {
                            tracing::warn!("{name}: {e:?}");
                        }
                        futures::future::Either::Right(_) => break,
                    }
                }
            });
        })
        .map_err(|e| RuntimeError::Robot(format!("{name} reader thread: {e}")))?;
    Ok((h, tx))
}

impl RobotIo for UnitreeDds {
    fn read(&mut self) -> Result<Option<RobotState>, RuntimeError> {
        let deadline = self.config.lockstep.map(|t| Instant::now() + t);
        let mut inbox = self.shared.inbox.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(deadline) = deadline {
            loop {
                // With the sport state, a step is both reports (a simulator publishes the pair).
                let sport_ok = !self.config.sport_state || inbox.sport_seq > self.last_sport_seq;
                if inbox.seq > self.last_seq && sport_ok {
                    self.last_sport_seq = inbox.sport_seq;
                    self.last_seq = inbox.seq;
                    let tick = inbox.state.as_ref().map(|(s, _)| s.tick);
                    if tick.is_some() && tick == self.last_tick {
                        // The peer repeated the state we answered: our command was lost.
                        if let Some(c) = self.last_command.clone() {
                            drop(inbox);
                            self.write(c)?;
                            inbox = self.shared.inbox.lock().unwrap_or_else(|e| e.into_inner());
                        }
                        continue;
                    }
                    self.last_tick = tick;
                    break;
                }
                let now = Instant::now();
                if now >= deadline {
                    break;
                }
                inbox = self
                    .shared
                    .arrived
                    .wait_timeout(inbox, deadline - now)
                    .unwrap_or_else(|e| e.into_inner())
                    .0;
            }
        }
        // Told to read the sport state, a low state alone is not a state yet: the two topics'
        // first samples arrive in either order, and a state without the root's position would
        // look like a robot that never reports it.
        if self.config.sport_state && inbox.sport.is_none() {
            return Ok(None);
        }
        Ok(inbox
            .state
            .as_ref()
            .map(|(s, at)| self.to_state(s, *at, inbox.sport.as_ref())))
    }

    fn send(&mut self, c: &JointCommand) -> Result<(), RuntimeError> {
        let mode_machine = {
            let inbox = self.shared.inbox.lock().unwrap_or_else(|e| e.into_inner());
            inbox.state.as_ref().map_or(0, |(s, _)| s.mode_machine)
        };
        let mut cmd = LowCmd {
            mode_machine,
            ..LowCmd::default()
        };
        for j in 0..G1_DOF {
            let m = &mut cmd.motor_cmd[self.map.slot[j]];
            m.mode = 1;
            m.q = c.q[j] as f32;
            m.dq = c.q_vel[j] as f32;
            m.tau = c.tau[j] as f32;
            m.kp = c.kp[j] as f32;
            m.kd = c.kd[j] as f32;
        }
        let damping = c.mode == CommandMode::Damping;
        for &s in &self.map.held {
            let m = &mut cmd.motor_cmd[s];
            m.mode = 1;
            m.kp = if damping {
                0.0
            } else {
                self.config.hold_kp as f32
            };
            m.kd = self.config.hold_kd as f32;
        }
        if self.config.lockstep.is_some() {
            // Which state this answers (a lockstep simulator waits for it); the firmware
            // ignores the reserve words, and a robot never runs in lockstep.
            cmd.reserve[0] = self.last_tick.unwrap_or(0);
        }
        cmd.crc = low_cmd_crc(&cmd);
        self.write(cmd)
    }

    fn now(&self) -> Duration {
        self.shared.start.elapsed()
    }
}

impl Drop for UnitreeDds {
    fn drop(&mut self) {
        for (h, tx) in self.threads.drain(..) {
            let _ = tx.send(());
            let _ = h.join();
        }
    }
}
