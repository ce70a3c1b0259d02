//! The host side: a [`DriverHost`] on zenoh.
//!
//! For each device of the rig, [`HostBridge`] declares
//! - a liveliness token `tendon/<rig>/dev/<device>` (dropped when the bridge closes or the
//!   process dies, which tells every client at once);
//! - a publisher of [`StateMsg`] on `.../state`, fed by one thread that the device loops wake
//!   with each new reading (and that looks at least every quarter of the fastest device
//!   period for status changes: fault, safe stop). Each message carries every sample since
//!   the previous one, from the device's queue, so every sample is published once; one that
//!   the queue dropped first leaves a gap in the numbers, which clients count;
//! - a subscriber on `.../cmd` that passes each [`CommandMsg`] to [`DriverHost::send`] — the
//!   safety envelope and device status checks — and answers with an [`AckMsg`] on `.../ack`;
//! - a queryable `.../info` answering [`InfoMsg`].
//!
//! For the rig it takes the e-stop on `tendon/<rig>/estop` ([`EstopMsg`], as a put or as a
//! query it answers with an [`EstopAckMsg`]): every device is halted at once, and the latch
//! refuses every command until the `tendon/<rig>/reset` queryable releases it; the latch is
//! published on `tendon/<rig>/estop/state` when it changes. It also follows the liveliness
//! of trees (`tendon/<rig>/tree/*`): when a tree's token goes —
//! its process ended or died, or its link was cut — every device is halted. The device
//! watchdog (no command while moving for `command_timeout_s`) stays underneath as the last
//! line. A simulated rig also serves `sim/reset` and `sim/step` through a [`SimControl`].

use std::{
    collections::{HashMap, HashSet},
    sync::{
        Arc, Mutex,
        atomic::{AtomicBool, Ordering},
    },
    thread::JoinHandle,
    time::{Duration, Instant},
};

use zenoh::{
    Session, Wait,
    liveliness::LivelinessToken,
    pubsub::{Publisher, Subscriber},
    qos::{CongestionControl, Priority},
    query::Queryable,
    sample::SampleKind,
};

use super::{
    keys::{RigKeys, check_name},
    messages::{
        AckMsg, CommandMsg, EstopAckMsg, EstopMsg, EstopStateMsg, Health, InfoMsg, ResetAckMsg,
        ResetMsg, SampleMsg, SessionGrantMsg, SessionMsg, SimMsg, SimReplyMsg, SimTruthMsg,
        StateMsg, decode, encode, unix_ns,
    },
};
use crate::host::{
    DeviceSpec, DeviceStatus, DriverHost, Rig, device::RefusalReply, sample_queue::Taken,
};

/// Why the bridge could not start.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    #[error("{0}")]
    Name(#[from] super::keys::BadName),
    #[error("zenoh: {0}")]
    Zenoh(String),
}

fn z(e: impl std::fmt::Display) -> BridgeError {
    BridgeError::Zenoh(e.to_string())
}

/// A reading older than this is refused by clients: five device periods, and never less than
/// 50 ms (so that a loaded machine's scheduling hiccups are not faults), nor more than 1 s.
pub fn default_max_age(rate_hz: f64) -> Duration {
    Duration::from_secs_f64((5.0 / rate_hz).clamp(0.05, 1.0))
}

/// A lock-step simulated world, stepped by the tree side over the transport.
pub trait SimControl: Send + Sync {
    /// Starts a new trial: the world (its file's text, or the host's own) and the seed.
    /// Returns the world's step count (0).
    fn reset(&self, world: Option<&str>, seed: u64) -> Result<u64, String>;
    /// Advances the world by `dt`; returns the new step count.
    fn step(&self, dt: Duration) -> Result<u64, String>;
    /// Ground truth as JSON text, published on `sim/truth` after each step while anyone
    /// subscribes to it, and served on request.
    fn truth(&self) -> Option<String> {
        None
    }
}

/// The e-stop latch: once pressed, every command is refused, whoever sends it and whenever
/// its sender started, until `tendon reset <rig>` releases it. (A run's leaves would
/// otherwise resume the motion with their next command, and a new run would start one.) A
/// run that had commanded the rig before the press stays refused after the reset too: only a
/// new run moves the rig again. The latch lives in the host process: a host that restarts
/// starts released.
#[derive(Default)]
struct EstopLatch {
    latched: Option<String>,
    /// The origins this host issued (`tendon/<rig>/session`): a command carrying any other is
    /// refused, so a client cannot make up a number. (Origins travel in the clear: a client
    /// that reads the traffic can copy one. Who may reach the host at all is zenoh's access
    /// control's to decide.)
    issued: HashSet<u64>,
    /// Clients (by the origin their messages carry) that commanded since the last press.
    commanded: HashSet<u64>,
    /// Clients that had commanded before a press, with its reason.
    stopped: HashMap<u64, String>,
}

impl EstopLatch {
    /// A fresh origin for a new run: unpredictable, never 0, never issued before.
    fn issue(&mut self) -> u64 {
        use std::hash::{BuildHasher, RandomState};
        // RandomState's keys are random per process; hashing a counter through them gives
        // values another process cannot guess.
        static KEYS: std::sync::OnceLock<RandomState> = std::sync::OnceLock::new();
        let keys = KEYS.get_or_init(RandomState::new);
        let mut n = self.issued.len() as u64;
        loop {
            let origin = keys.hash_one((n, super::messages::unix_ns()));
            if origin != 0 && self.issued.insert(origin) {
                return origin;
            }
            n += 1;
        }
    }

    fn admit(&mut self, rig: &str, origin: u64) -> Result<(), String> {
        if !self.issued.contains(&origin) {
            return Err(format!(
                "this host did not issue origin {origin:#x}: a run asks for its origin on \
                 `tendon/{rig}/session` before it commands (the host may have restarted: start \
                 the run again)"
            ));
        }
        if let Some(reason) = &self.latched {
            return Err(format!(
                "{reason}; the rig is e-stopped until `tendon reset {rig}`"
            ));
        }
        if let Some(reason) = self.stopped.get(&origin) {
            return Err(format!(
                "{reason}; this run was e-stopped and may not command the rig again (start a new run)"
            ));
        }
        self.commanded.insert(origin);
        Ok(())
    }

    /// Latches (the first press's reason stays); returns the latch.
    fn press(&mut self, reason: String) -> String {
        let latched = self.latched.get_or_insert(reason).clone();
        for origin in self.commanded.drain() {
            self.stopped.insert(origin, latched.clone());
        }
        latched
    }
}

/// What pressing and releasing the e-stop do, shared by the put, the query and the reset.
struct Estop {
    rig: String,
    host: Arc<DriverHost>,
    latch: Mutex<EstopLatch>,
    state: Publisher<'static>,
    /// Who answers for this host in acks: program, pid, zenoh id.
    identity: String,
}

impl Estop {
    fn latch(&self) -> std::sync::MutexGuard<'_, EstopLatch> {
        self.latch.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Latches (the first press's reason stays), halts every device, publishes the latch.
    /// The latch is held while the devices are halted, so no command admitted before the
    /// press can reach a device after its halt.
    fn press(&self, reason: String) -> EstopAckMsg {
        tracing::warn!("{reason}");
        let latched = {
            let mut latch = self.latch();
            let latched = latch.press(reason);
            self.host.halt_all(&latched);
            latched
        };
        self.publish(Some(latched.clone()));
        EstopAckMsg {
            host: self.identity.clone(),
            halted: self
                .host
                .devices()
                .filter(|(d, kind)| {
                    kind.takes_commands()
                        && !matches!(
                            self.host.status(d),
                            Some(DeviceStatus::Faulted(_) | DeviceStatus::Stopped) | None
                        )
                })
                .map(|(d, _)| d.to_string())
                .collect(),
            latched,
        }
    }

    fn release(&self, origin: &str) -> ResetAckMsg {
        let released = self.latch().latched.take();
        if let Some(r) = &released {
            tracing::warn!("e-stop released by {origin} (it was: {r})");
            self.publish(None);
        }
        ResetAckMsg {
            host: self.identity.clone(),
            released,
        }
    }

    fn publish(&self, latched: Option<String>) {
        let msg = EstopStateMsg {
            host: self.identity.clone(),
            latched,
        };
        if let Err(e) = self.state.put(encode(&msg)).wait() {
            tracing::warn!(rig = %self.rig, "cannot publish the e-stop latch: {e}");
        }
    }
}

/// The e-stop as a put or a query carries it.
fn estop_reason(payload: Option<&zenoh::bytes::ZBytes>) -> String {
    match payload.map(|p| decode::<EstopMsg>(&p.to_bytes())) {
        Some(Ok(m)) => format!("e-stop from {}: {}", m.origin, m.reason),
        Some(Err(e)) => format!("e-stop (undecodable message: {e})"),
        None => "e-stop (no message)".to_string(),
    }
}

/// Who this process is, as hosts name themselves to clients: program, pid, zenoh id.
pub(super) fn identity(session: &Session) -> String {
    let program = std::env::args()
        .next()
        .and_then(|p| {
            std::path::Path::new(&p)
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
        })
        .unwrap_or_else(|| "tendon".to_string());
    format!(
        "{program} (pid {}, zenoh {})",
        std::process::id(),
        session.zid()
    )
}

/// Options of a [`HostBridge`].
#[derive(Clone, Default)]
pub struct BridgeOptions {
    /// Overrides each device's maximum age (the rig's `max_age_s`, else [`default_max_age`]).
    pub max_age: Option<Duration>,
    /// Serves `sim/reset` and `sim/step`.
    pub sim: Option<Arc<dyn SimControl>>,
}

/// A running [`DriverHost`] served on a zenoh session. Close it with [`HostBridge::close`]
/// (or drop it) before closing the session.
pub struct HostBridge {
    host: Arc<DriverHost>,
    /// What serves `sim/reset` and `sim/step`, for a simulated rig.
    sim_server: Option<Arc<SimServer>>,
    _tokens: Vec<LivelinessToken>,
    _subscribers: Vec<Subscriber<()>>,
    _queryables: Vec<Queryable<()>>,
    stop: Arc<AtomicBool>,
    publisher: Option<JoinHandle<()>>,
}

fn info_of(
    rig: &str,
    identity: &str,
    spec: &DeviceSpec,
    host: &DriverHost,
    max_age: Duration,
    simulated: bool,
) -> InfoMsg {
    InfoMsg {
        rig: rig.to_string(),
        device: spec.name.clone(),
        host: identity.to_string(),
        kind: spec.kind,
        plugin: spec.plugin.clone(),
        driver: spec.driver.clone(),
        rate_hz: spec.rate_hz,
        max_age_ns: max_age.as_nanos() as u64,
        queue_depth: host.queue_depth(&spec.name).unwrap_or(0) as u64,
        device_lost: host.device_lost(&spec.name).unwrap_or(0),
        mounted_on: spec.mounted_on.clone(),
        command_timeout_s: spec.watchdog.command_timeout_s,
        health: host
            .status(&spec.name)
            .map(|s| Health::from(&s))
            .unwrap_or(Health::Stopped),
        simulated,
        limits: format!(
            "{:?}",
            host.enforced_limits(&spec.name)
                .unwrap_or_else(|| spec.limits.clone())
        ),
        description: host.description(&spec.name),
    }
}

impl HostBridge {
    /// Serves `host` (started from `rig`) on `session`.
    pub fn start(
        session: &Session,
        host: Arc<DriverHost>,
        rig: &Rig,
        options: BridgeOptions,
    ) -> Result<HostBridge, BridgeError> {
        let keys = RigKeys::new(&rig.name)?;
        let mut tokens = Vec::new();
        let mut subscribers = Vec::new();
        let mut queryables = Vec::new();
        let mut state_publishers = Vec::new();
        let estop = Arc::new(Estop {
            rig: rig.name.clone(),
            host: host.clone(),
            latch: Mutex::new(EstopLatch::default()),
            state: session
                .declare_publisher(keys.estop_state())
                .priority(Priority::RealTime)
                .congestion_control(CongestionControl::Block)
                .wait()
                .map_err(z)?,
            identity: identity(session),
        });
        for spec in rig.devices() {
            let device = check_name(&spec.name)?.to_string();
            // --max-age over the rig's `max_age_s` over the default for the rate.
            let max_age = options
                .max_age
                .or(spec.max_age)
                .unwrap_or_else(|| default_max_age(spec.rate_hz));
            let state = session
                .declare_publisher(keys.state(&device))
                .express(true)
                // Blocks rather than drops on a congested link: the device's queue holds its
                // samples meanwhile, so none is lost up to its depth (with `Drop`, a loaded
                // machine lost whole messages on loopback). The price: one congested
                // subscriber slows every device's publication, and the sim step answers
                // that publish under the same lock.
                .congestion_control(CongestionControl::Block)
                .wait()
                .map_err(z)?;
            state_publishers.push((device.clone(), state));

            let ack: Arc<Publisher<'static>> = Arc::new(
                session
                    .declare_publisher(keys.ack(&device))
                    .express(true)
                    .priority(Priority::InteractiveHigh)
                    .congestion_control(CongestionControl::Block)
                    .wait()
                    .map_err(z)?,
            );
            let h = host.clone();
            let name = device.clone();
            let e = estop.clone();
            subscribers.push(
                session
                    .declare_subscriber(keys.cmd(&device))
                    .callback(move |sample| {
                        let bytes = sample.payload().to_bytes();
                        let msg: CommandMsg = match decode(&bytes) {
                            Ok(m) => m,
                            Err(e) => {
                                tracing::warn!(device = %name, "ignoring a command: {e}");
                                return;
                            }
                        };
                        // The latch is held from admitting to posting: a press waits for it,
                        // so its halt comes after any command it let through.
                        // A driver that refuses the command later, in the device's cycle,
                        // gets a second ack for it: the rejection supersedes the acceptance.
                        // It is put before that cycle's reading is published.
                        let (origin, sequence) = (msg.origin, msg.sequence);
                        let later = ack.clone();
                        let device = name.clone();
                        let on_refusal: RefusalReply = Box::new(move |reason| {
                            let reply = AckMsg {
                                origin,
                                sequence,
                                result: Err(reason),
                            };
                            if let Err(e) = later.put(encode(&reply)).wait() {
                                tracing::warn!(%device, "cannot report a refused command: {e}");
                            }
                        });
                        let result = {
                            let mut latch = e.latch();
                            match latch.admit(&e.rig, msg.origin) {
                                Err(refusal) => Err(refusal),
                                Ok(()) => h
                                    // The reading of the cycle that takes the command: exact,
                                    // since the device takes it under the lock it was checked
                                    // under.
                                    .send_then(&name, msg.command, Some(on_refusal))
                                    .map_err(|r| r.to_string()),
                            }
                        };
                        let reply = AckMsg {
                            origin: msg.origin,
                            sequence: msg.sequence,
                            result,
                        };
                        if let Err(e) = ack.put(encode(&reply)).wait() {
                            tracing::warn!(device = %name, "cannot acknowledge a command: {e}");
                        }
                    })
                    .wait()
                    .map_err(z)?,
            );

            let h = host.clone();
            let spec_c = spec.clone();
            let rig_name = rig.name.clone();
            let simulated = options.sim.is_some();
            let identity = estop.identity.clone();
            queryables.push(
                session
                    .declare_queryable(keys.info(&device))
                    .callback(move |query| {
                        let info = info_of(&rig_name, &identity, &spec_c, &h, max_age, simulated);
                        if let Err(e) = query.reply(query.key_expr().clone(), encode(&info)).wait()
                        {
                            tracing::warn!(device = %spec_c.name, "cannot answer info: {e}");
                        }
                    })
                    .wait()
                    .map_err(z)?,
            );
            // The token last: a client that sees it finds everything else declared.
            tokens.push(
                session
                    .liveliness()
                    .declare_token(keys.device(&device))
                    .wait()
                    .map_err(z)?,
            );
        }

        let publishers = Arc::new(StatePublishers {
            host: host.clone(),
            last: Mutex::new(
                (0..state_publishers.len())
                    .map(|_| Published::default())
                    .collect(),
            ),
            list: state_publishers,
        });
        // The e-stop: a put (anyone may publish one) or a query, answered with the ack.
        let e = estop.clone();
        subscribers.push(
            session
                .declare_subscriber(keys.estop())
                .callback(move |sample| {
                    e.press(estop_reason(Some(sample.payload())));
                })
                .wait()
                .map_err(z)?,
        );
        let e = estop.clone();
        queryables.push(
            session
                .declare_queryable(keys.estop())
                .callback(move |query| {
                    let ack = e.press(estop_reason(query.payload()));
                    if let Err(err) = query.reply(query.key_expr().clone(), encode(&ack)).wait() {
                        tracing::warn!("cannot acknowledge the e-stop: {err}");
                    }
                })
                .wait()
                .map_err(z)?,
        );
        // Every run asks here for the origin its commands carry.
        let e = estop.clone();
        queryables.push(
            session
                .declare_queryable(keys.session())
                .callback(move |query| {
                    let tree = match query.payload().map(|p| decode::<SessionMsg>(&p.to_bytes())) {
                        Some(Ok(m)) => m.tree,
                        _ => {
                            let _ = query.reply_err("a session needs a SessionMsg").wait();
                            return;
                        }
                    };
                    let origin = e.latch().issue();
                    tracing::info!(%tree, "issued origin {origin:#x}");
                    let grant = SessionGrantMsg {
                        origin,
                        host: e.identity.clone(),
                    };
                    if let Err(err) = query.reply(query.key_expr().clone(), encode(&grant)).wait() {
                        tracing::warn!("cannot answer a session request: {err}");
                    }
                })
                .wait()
                .map_err(z)?,
        );
        let e = estop.clone();
        queryables.push(
            session
                .declare_queryable(keys.reset())
                .callback(move |query| {
                    // Releasing the latch takes a well-formed request: garbage on this key
                    // (unlike on the e-stop's, where anything halts) does nothing.
                    let origin = match query.payload().map(|p| decode::<ResetMsg>(&p.to_bytes())) {
                        Some(Ok(m)) => m.origin,
                        Some(Err(err)) => {
                            tracing::warn!("ignoring an undecodable reset: {err}");
                            let why =
                                format!("the reset does not decode ({err}): nothing released");
                            let _ = query.reply_err(why).wait();
                            return;
                        }
                        None => {
                            let _ = query
                                .reply_err("a reset needs a ResetMsg: nothing released")
                                .wait();
                            return;
                        }
                    };
                    let ack = e.release(&origin);
                    if let Err(err) = query.reply(query.key_expr().clone(), encode(&ack)).wait() {
                        tracing::warn!("cannot acknowledge the reset: {err}");
                    }
                })
                .wait()
                .map_err(z)?,
        );
        let h = host.clone();
        subscribers.push(
            session
                .liveliness()
                .declare_subscriber(keys.all_trees())
                .callback(move |sample| {
                    if sample.kind() == SampleKind::Delete {
                        let tree = sample
                            .key_expr()
                            .as_str()
                            .rsplit('/')
                            .next()
                            .unwrap_or("?")
                            .to_string();
                        let reason = format!("tree `{tree}` is gone (its liveliness token ended)");
                        tracing::info!("{reason}; halting every device");
                        h.halt_all(&reason);
                    }
                })
                .wait()
                .map_err(z)?,
        );
        // When a step was last served: while a run steps the world, each step's answer
        // publishes the readings (see `publish_states`).
        let last_served_step: Arc<Mutex<Option<Instant>>> = Arc::default();
        let mut sim_server = None;
        if let Some(sim) = &options.sim {
            let last_step = Arc::new(std::sync::atomic::AtomicU64::new(0));
            let server = Arc::new(SimServer {
                sim: sim.clone(),
                publishers: publishers.clone(),
                last_step: last_step.clone(),
                last_served_step: last_served_step.clone(),
                truth: session
                    .declare_publisher(keys.sim_truth())
                    .wait()
                    .map_err(z)?,
            });
            for (key, what) in [(keys.sim_reset(), "reset"), (keys.sim_step(), "step")] {
                let server = server.clone();
                queryables.push(
                    session
                        .declare_queryable(key)
                        .callback(move |query| answer_sim_request(&query, &server, what))
                        .wait()
                        .map_err(z)?,
                );
            }
            sim_server = Some(server);
            // `sim/truth` is also a queryable: the truth as of the last step, on request (the
            // tree side asks at the end of a trial, so the report does not depend on when
            // the last publication arrived).
            let s = sim.clone();
            let l = last_step.clone();
            queryables.push(
                session
                    .declare_queryable(keys.sim_truth())
                    .callback(move |query| {
                        let _ = match s.truth() {
                            Some(json) => query
                                .reply(
                                    query.key_expr().clone(),
                                    encode(&SimTruthMsg {
                                        step: l.load(Ordering::Acquire),
                                        json,
                                    }),
                                )
                                .wait(),
                            None => query.reply_err("the simulation has no ground truth").wait(),
                        };
                    })
                    .wait()
                    .map_err(z)?,
            );
        }

        let stop = Arc::new(AtomicBool::new(false));
        let fastest = rig
            .devices()
            .iter()
            .map(|d| d.rate_hz)
            .fold(1.0f64, f64::max);
        let poll = Duration::from_secs_f64((0.25 / fastest).clamp(100e-6, 5e-3));
        let (signal, readings) = crossbeam_channel::bounded(1);
        host.signal_readings(signal);
        let s = stop.clone();
        let p = publishers.clone();
        let publisher = std::thread::Builder::new()
            .name("tendon-state-publisher".to_string())
            .spawn(move || publish_states(p, poll, readings, last_served_step, s))
            .map_err(z)?;
        Ok(HostBridge {
            host,
            sim_server,
            _tokens: tokens,
            _subscribers: subscribers,
            _queryables: queryables,
            stop,
            publisher: Some(publisher),
        })
    }

    /// Its simulated world, to be stepped by a tree in this process without a query (see
    /// [`LocalSimulation`]); `None` for a rig of real hardware.
    pub fn local_simulation(&self) -> Option<LocalSimulation> {
        self.sim_server.clone().map(LocalSimulation)
    }

    /// The host it serves.
    pub fn host(&self) -> &Arc<DriverHost> {
        &self.host
    }

    /// Undeclares everything (the devices' tokens go: clients fail at once) and stops the
    /// publishing thread. Returns the host.
    pub fn close(mut self) -> Arc<DriverHost> {
        self.shutdown();
        self.host.clone()
    }

    fn shutdown(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(t) = self.publisher.take() {
            let _ = t.join();
        }
        self._tokens.clear();
        self._subscribers.clear();
        self._queryables.clear();
    }
}

impl Drop for HostBridge {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// The state publishers of a rig's devices and what each last published. Shared by the
/// polling thread and the `sim/step` and `sim/reset` answers (which publish the readings of
/// the new step before they reply); the lock keeps their publications in order.
/// Answers a `sim/reset` or `sim/step` query (`what`) with the server's reply.
fn answer_sim_request(query: &zenoh::query::Query, server: &SimServer, what: &str) {
    let reply = match query.payload().map(|p| p.to_bytes()) {
        Some(bytes) => match decode::<SimMsg>(&bytes) {
            Ok(m) => server.serve(&m, what),
            Err(e) => SimServer::refusal(format!("bad sim {what} request: {e}")),
        },
        None => SimServer::refusal(format!("a sim {what} request needs a message")),
    };
    let _ = query
        .reply(query.key_expr().clone(), encode(&SimMsg::Reply(reply)))
        .wait();
}

/// Serves a simulated rig's `sim/reset` and `sim/step`: to the queryables, and directly to a
/// tree in the same process ([`LocalSimulation`]).
pub(crate) struct SimServer {
    sim: Arc<dyn SimControl>,
    publishers: Arc<StatePublishers>,
    /// The last step served, for `sim/truth`'s answers.
    last_step: Arc<std::sync::atomic::AtomicU64>,
    last_served_step: Arc<Mutex<Option<Instant>>>,
    truth: Publisher<'static>,
}

impl SimServer {
    fn refusal(why: String) -> SimReplyMsg {
        SimReplyMsg {
            result: Err(why),
            readings: Vec::new(),
        }
    }

    /// Carries out `request`, a `what` (reset or step); the reply names each device's
    /// newest reading, published before it returns.
    pub(crate) fn serve(&self, request: &SimMsg, what: &str) -> SimReplyMsg {
        let result = match (what, request) {
            ("reset", SimMsg::Reset(m)) => self.sim.reset(m.world.as_deref(), m.seed),
            ("step", SimMsg::Step(m)) => self.sim.step(Duration::from_nanos(m.dt_ns)),
            (_, other) => return Self::refusal(format!("not a sim {what} request: {other:?}")),
        };
        let readings = match result {
            Ok(_) => self.publishers.publish_changed(),
            Err(_) => Vec::new(),
        };
        if let ("step", Ok(step)) = (what, &result) {
            self.stepped(*step);
        }
        SimReplyMsg { result, readings }
    }

    fn stepped(&self, step: u64) {
        self.last_step.store(step, Ordering::Release);
        *self
            .last_served_step
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner()) = Some(Instant::now());
        // Only for a listener: the truth can be costly (the sim judges a held object's grasp
        // by shaking a copy of the world).
        let listened = self
            .truth
            .matching_status()
            .wait()
            .map_or(true, |m| m.matching());
        if listened && let Some(json) = self.sim.truth() {
            let _ = self.truth.put(encode(&SimTruthMsg { step, json })).wait();
        }
    }
}

/// The simulated world of a host in this process, stepped without a query: a tree that
/// shares the host's zenoh session gets it from [`HostBridge::local_simulation`]. Its commands
/// still travel as puts, which one session delivers inline, before the put returns (zenoh's
/// `Session::resolve_put` runs local subscribers on the caller's thread), so a step called
/// after them still follows them; the readings are still published, and the reply is the one
/// `sim/step` gives.
#[derive(Clone)]
pub struct LocalSimulation(pub(crate) Arc<SimServer>);

impl std::fmt::Debug for LocalSimulation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("LocalSimulation")
    }
}

struct StatePublishers {
    host: Arc<DriverHost>,
    list: Vec<(String, Publisher<'static>)>,
    last: Mutex<Vec<Published>>,
}

/// What a device's publisher last published.
#[derive(Default)]
struct Published {
    /// The newest sample's number (0: none yet).
    sequence: u64,
    health: Option<Health>,
    /// Samples the host's queue dropped before they were published, so far.
    dropped: u64,
}

impl StatePublishers {
    /// Publishes, for each device, the samples since its last message and its status, if
    /// either is new; returns every device's newest sample number as published.
    fn publish_changed(&self) -> Vec<(String, u64)> {
        let mut last = self.last.lock().unwrap_or_else(|p| p.into_inner());
        let mut sequences = Vec::with_capacity(self.list.len());
        for ((device, publisher), last) in self.list.iter().zip(last.iter_mut()) {
            // The samples first, then the status: a status read after a sample is at least as
            // new as it (a reading taken after a command's write never shows the safe stop the
            // command ended).
            let taken = self
                .host
                .samples_since(device, last.sequence)
                .unwrap_or(Taken {
                    samples: Vec::new(),
                    missed: 0,
                });
            let health = self
                .host
                .status(device)
                .map(|s| Health::from(&s))
                .unwrap_or(Health::Stopped);
            let sequence = taken.samples.last().map_or(last.sequence, |s| s.sequence);
            sequences.push((device.clone(), sequence));
            if taken.samples.is_empty() && last.health.as_ref() == Some(&health) {
                continue;
            }
            if taken.missed > 0 {
                last.dropped += taken.missed;
                tracing::warn!(
                    %device,
                    missed = taken.missed,
                    dropped = last.dropped,
                    "the state publisher fell more than the queue depth behind; clients count \
                     the gap"
                );
            }
            let now_unix = unix_ns();
            let samples = taken
                .samples
                .into_iter()
                .map(|s| {
                    let age = s.received.elapsed().as_nanos() as u64;
                    SampleMsg {
                        sequence: s.sequence,
                        age_ns: age,
                        stamp_unix_ns: now_unix.saturating_sub(age),
                        device_time_ns: s.device_time_ns,
                        device_sequence: s.device_sequence,
                        status: s.status,
                        state: s.state,
                    }
                })
                .collect();
            let msg = StateMsg {
                health: health.clone(),
                samples,
            };
            if let Err(e) = publisher.put(encode(&msg)).wait() {
                tracing::warn!(%device, "cannot publish the state: {e}");
            }
            last.sequence = sequence;
            last.health = Some(health);
        }
        sequences
    }
}

/// Publishes each device's new readings and status changes until `stop`: woken by every new
/// reading, and at least every `poll` for status changes that come without one.
///
/// While a run steps a simulated world (a step served within [`STEPPED_RECENTLY`]), each
/// step's answer publishes every reading up to the step, and the tree reads none before it:
/// this thread then only looks every [`STEPPED_RECENTLY`] for a status that changed between
/// steps. (Woken by every reading, it published each device's reading of the world before
/// the step too, at a cost of two thread wake-ups per device and step.)
fn publish_states(
    publishers: Arc<StatePublishers>,
    poll: Duration,
    readings: crossbeam_channel::Receiver<()>,
    last_served_step: Arc<Mutex<Option<Instant>>>,
    stop: Arc<AtomicBool>,
) {
    while !stop.load(Ordering::Acquire) {
        publishers.publish_changed();
        let served = *last_served_step
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        if served.is_some_and(|at| at.elapsed() < STEPPED_RECENTLY) {
            std::thread::sleep(STEPPED_RECENTLY);
            // The signals of readings the steps have published meanwhile.
            while readings.try_recv().is_ok() {}
        } else {
            let _ = readings.recv_timeout(poll);
        }
    }
}

/// See [`publish_states`].
const STEPPED_RECENTLY: Duration = Duration::from_millis(20);

/// A rig's plugin simulation as the bridge serves it: after a reset or a step, it waits until
/// every device has read the world as of then (so the readings published with the answer
/// show that world).
pub struct HostSimulation(pub Arc<crate::host::sim_control::PluginSimulation>);

impl SimControl for HostSimulation {
    fn reset(&self, world: Option<&str>, seed: u64) -> Result<u64, String> {
        let steps = self.0.reset(world, seed).map_err(|e| e.to_string())?;
        self.0.await_fresh_readings().map_err(|e| e.to_string())?;
        Ok(steps)
    }

    fn step(&self, dt: Duration) -> Result<u64, String> {
        let steps = self.0.step(dt).map_err(|e| e.to_string())?;
        self.0.await_fresh_readings().map_err(|e| e.to_string())?;
        Ok(steps)
    }

    fn truth(&self) -> Option<String> {
        self.0
            .truth()
            .inspect_err(|error| tracing::warn!(%error, "no ground truth"))
            .ok()
    }
}
