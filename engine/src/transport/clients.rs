//! Tree side: typed device clients, the only way leaves reach devices.
//!
//! A client keeps the device's recent samples as zenoh delivers them (a subscriber callback
//! that decodes and queues them under a mutex), so a leaf's read never waits for the network:
//! it locks, checks and copies. A leaf reads the latest sample (`state`, `reading`), or
//! every sample since its last read from a [`Stream`] of its own: a 7 kHz F/T stream, each
//! mouse count, each tactile pad's frame, with a count of any it missed (see
//! [`crate::host::sample_queue`]). Every read is checked, in this order:
//!
//! 1. **Liveliness.** The host holds a liveliness token per device. When it goes — the host
//!    closed, crashed or became unreachable — the client is marked lost at once (from the
//!    liveliness callback) and every read and command after that fails with
//!    [`DeviceError::Lost`], naming the device and how long ago it was lost. A leaf that
//!    reads its device each tick so fails on the first tick after the loss.
//! 2. **Health.** A faulted or stopped device fails with the host's own message.
//! 3. **Age.** A reading older than the device's maximum age (from its `info`, see
//!    [`super::host_side::default_max_age`]) fails with [`DeviceError::Stale`] naming the
//!    device, the age and the limit. Stale data is never returned. (A simulated device in
//!    lock-step is fresh by step instead: the tree reads only after the step's readings
//!    arrived, see [`super::tree_side::SimLink`].)
//!
//! Commands are published on the device's `cmd` key with a per-client sequence number; the
//! host answers each with an ack, and [`DeviceLink::ack`] reports a rejection (safety
//! envelope, faulted device) with the host's reason.

use std::{
    collections::VecDeque,
    sync::{
        Arc, Mutex, MutexGuard,
        atomic::{AtomicBool, AtomicU64, Ordering},
    },
    time::{Duration, Instant},
};

use tendon_plugin_api::{
    ArmCommand, ArmState, CartesianPose, DeviceCommand, DeviceKind, DeviceState, GraspMode,
    HandCommand, HandState, JointTargets, MotionCounts, ProximityReading, SensorCommand,
    TactileFrame, TrajectoryPoint, Wrench,
};
use zenoh::{
    Session, Wait,
    pubsub::{Publisher, Subscriber},
    qos::{CongestionControl, Priority},
    sample::SampleKind,
};

use super::{
    keys::RigKeys,
    messages::{AckMsg, CommandMsg, Health, InfoMsg, StateMsg, decode, encode},
};
use crate::host::sample_queue::{Numbered, SampleQueue};

/// Why a device read or command failed. The text is the reason its leaf fails with.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DeviceError {
    #[error(
        "device `{device}` lost its liveliness {:.1} ms ago: its host is gone or unreachable",
        ago.as_secs_f64() * 1e3
    )]
    Lost { device: String, ago: Duration },
    #[error("device `{device}` has published no reading yet")]
    NoData { device: String },
    #[error(
        "device `{device}`: the latest reading is {:.1} ms old, older than its maximum age of \
         {:.1} ms; stale data is not used",
        age.as_secs_f64() * 1e3, max_age.as_secs_f64() * 1e3
    )]
    Stale {
        device: String,
        age: Duration,
        max_age: Duration,
    },
    #[error("device `{device}` is faulted: {message}")]
    Faulted { device: String, message: String },
    #[error(
        "device `{device}` reports a fault{}: {message}; reset it (ResetFault) once its cause is \
         cleared",
        code.map(|c| format!(" (code {c})")).unwrap_or_default()
    )]
    DeviceFault {
        device: String,
        code: Option<u32>,
        message: String,
    },
    #[error("device `{device}` is stopped")]
    Stopped { device: String },
    #[error("device `{device}` rejected the command: {reason}")]
    Rejected { device: String, reason: String },
    #[error("device `{device}` is a {found} device, not a {expected} device")]
    WrongKind {
        device: String,
        expected: DeviceKind,
        found: DeviceKind,
    },
    #[error("device `{device}` is a {kind} device and takes no {command} command")]
    WrongCommand {
        device: String,
        command: &'static str,
        kind: DeviceKind,
    },
    #[error("device `{device}` of rig `{rig}` is not reachable: {message}")]
    Unreachable {
        rig: String,
        device: String,
        message: String,
    },
    #[error("device `{device}`: zenoh: {message}")]
    Transport { device: String, message: String },
    #[error(
        "device `{device}` did not acknowledge command {sequence} within {after:?}: nobody took \
         it, so it is known to be lost"
    )]
    Unacknowledged {
        device: String,
        sequence: u64,
        after: Duration,
    },
    #[error(
        "device `{device}`: its host restarted, and numbers its samples afresh; the samples in \
         between are unknown"
    )]
    Restarted { device: String },
    #[error(
        "device `{device}` of rig `{rig}` is served by more than one host ({}): a rig has one \
         host, so none is used; stop all but one",
        hosts.join("; ")
    )]
    TwoHosts {
        rig: String,
        device: String,
        hosts: Vec<String>,
    },
}

/// A checked reading.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample<T> {
    /// When the device was read, on this process's monotonic clock.
    pub read_at: Instant,
    /// Its age at the moment it was checked.
    pub age: Duration,
    /// The host's count of the device's samples: a leaf can tell a new reading from one it
    /// has seen.
    pub sequence: u64,
    /// When the device took it, by the device's own clock (ns, arbitrary origin): the time to
    /// differentiate by.
    pub device_time_ns: u64,
    /// Its number in the device's own stream.
    pub device_sequence: u64,
    /// The device's status word with it (0: nothing to report; the bits are its driver's).
    pub status: u32,
    pub value: T,
}

/// Every sample a [`Stream`] read since its last read, and how many it missed.
#[derive(Debug, Clone, PartialEq)]
pub struct Batch<T> {
    /// Oldest first.
    pub samples: Vec<Sample<T>>,
    /// Samples numbered since the last read that are not in `samples`: dropped by a queue
    /// that the reader fell more than its depth behind, or lost in transport.
    pub missed: u64,
}

/// A sample as a link holds it.
#[derive(Debug, Clone)]
struct Received {
    stamp: Stamp,
    state: DeviceState,
}

/// When and which a received sample is.
#[derive(Debug, Clone, Copy)]
struct Stamp {
    read_at: Instant,
    sequence: u64,
    device_time_ns: u64,
    device_sequence: u64,
    status: u32,
}

impl Numbered for Received {
    fn sequence(&self) -> u64 {
        self.stamp.sequence
    }
}

impl Stamp {
    /// As a checked sample of `value`, aged now.
    fn sample<T>(self, value: T) -> Sample<T> {
        Sample {
            read_at: self.read_at,
            age: self.read_at.elapsed(),
            sequence: self.sequence,
            device_time_ns: self.device_time_ns,
            device_sequence: self.device_sequence,
            status: self.status,
            value,
        }
    }
}

/// The state type of one device kind, to read typed samples.
pub trait StateOf: Clone {
    const KIND: DeviceKind;
    /// `state`'s value, if it is of this kind.
    fn of(state: &DeviceState) -> Option<&Self>;
    /// `state`'s value, moved out, if it is of this kind (else `state` back).
    fn take(state: DeviceState) -> Result<Self, DeviceState>;
}

macro_rules! state_of {
    ($($ty:ty => $variant:ident),* $(,)?) => {$(
        impl StateOf for $ty {
            const KIND: DeviceKind = DeviceKind::$variant;
            fn of(state: &DeviceState) -> Option<&Self> {
                match state {
                    DeviceState::$variant(v) => Some(v),
                    _ => None,
                }
            }
            fn take(state: DeviceState) -> Result<Self, DeviceState> {
                match state {
                    DeviceState::$variant(v) => Ok(v),
                    other => Err(other),
                }
            }
        }
    )*};
}

state_of!(
    HandState => Hand,
    ArmState => Arm,
    Wrench => Wrench,
    MotionCounts => Motion,
    ProximityReading => Proximity,
    TactileFrame => Tactile,
);

/// A command's number, to ask for its ack.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct CommandId(pub u64);

struct LinkState {
    /// The newest samples, by the host's numbers.
    samples: SampleQueue<Received>,
    /// Counts the host's restarts seen (its numbers start again): a stream of an earlier
    /// epoch cannot know what it missed.
    epoch: u64,
    /// The number of the first sample received in this epoch: where a stream made before
    /// any sample arrived begins (the samples before it are not missed, only never sent
    /// here).
    first: Option<u64>,
    health: Health,
    /// When the device's liveliness token went.
    lost_at: Option<Instant>,
    /// Recent acks: (sequence, result).
    acks: VecDeque<(u64, Result<u64, String>)>,
    /// Commands sent and not yet acknowledged: (sequence, when sent).
    unacked: VecDeque<(u64, Instant)>,
}

const ACKS_KEPT: usize = 64;

/// A command the host has not acknowledged this long after it was sent is taken as lost:
/// nobody took it. Generous, because the host acks as it takes a command (before the
/// driver, and in a simulated rig before any step), so only a path that drops commands, or a
/// host that stopped taking them, comes near it.
pub const DEFAULT_ACK_PATIENCE: Duration = Duration::from_secs(2);

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// One device as the tree sees it: subscriptions, the latest reading, liveliness, acks.
/// Shared by every client of the device in a tree.
pub struct DeviceLink {
    device: String,
    info: InfoMsg,
    max_age: Duration,
    origin: u64,
    next: AtomicU64,
    shared: Arc<Mutex<LinkState>>,
    cmd: Publisher<'static>,
    /// Set while this run steps the rig's simulated world in lock-step (see
    /// `DeviceLink::fresh_newest`).
    lock_step: Arc<AtomicBool>,
    /// How long a command may go unacknowledged before it is known to be lost.
    ack_patience: Duration,
    _subscribers: Vec<Subscriber<()>>,
}

impl DeviceLink {
    /// Connects to `device` of the rig: asks its `info` (waiting at most `timeout`), then
    /// subscribes to its state, acks and liveliness. Blocks; call it while building a tree,
    /// never in a tick.
    pub fn connect(
        session: &Session,
        keys: &RigKeys,
        device: &str,
        origin: u64,
        timeout: Duration,
        max_age: Option<Duration>,
    ) -> Result<DeviceLink, DeviceError> {
        let unreachable = |message: String| DeviceError::Unreachable {
            rig: keys.rig().to_string(),
            device: device.to_string(),
            message,
        };
        let zerr = |e: zenoh::Error| DeviceError::Transport {
            device: device.to_string(),
            message: e.to_string(),
        };
        // Every host that serves the device answers, one answer each. One host serves a rig,
        // so two answers mean neither can be trusted.
        let asked = super::query::ask::<(), InfoMsg>(session, &keys.info(device), &(), timeout)
            .map_err(|message| DeviceError::Transport {
                device: device.to_string(),
                message,
            })?;
        if let Some(problem) = asked.problems.first() {
            return Err(unreachable(problem.clone()));
        }
        let answers = asked.answers;
        let mut hosts: Vec<String> = answers.iter().map(|i| i.host.clone()).collect();
        hosts.sort();
        hosts.dedup();
        if hosts.len() > 1 {
            return Err(DeviceError::TwoHosts {
                rig: keys.rig().to_string(),
                device: device.to_string(),
                hosts,
            });
        }
        let info = answers.into_iter().next().ok_or_else(|| {
            unreachable(format!(
                "no answer to `{}` within {:.1} s (is its host running, and reachable from \
                 here?)",
                keys.info(device),
                timeout.as_secs_f64()
            ))
        })?;
        let max_age = max_age.unwrap_or(Duration::from_nanos(info.max_age_ns));
        let depth = match info.queue_depth {
            0 => crate::host::device::default_queue_depth(info.rate_hz, None),
            depth => depth as usize,
        };
        let shared = Arc::new(Mutex::new(LinkState {
            samples: SampleQueue::new(depth),
            epoch: 0,
            first: None,
            health: info.health.clone(),
            lost_at: None,
            acks: VecDeque::with_capacity(ACKS_KEPT),
            unacked: VecDeque::with_capacity(ACKS_KEPT),
        }));
        let mut subscribers = Vec::new();
        let s = shared.clone();
        let name = device.to_string();
        subscribers.push(
            session
                .declare_subscriber(keys.state(device))
                .callback(move |sample| {
                    let arrived = Instant::now();
                    match decode::<StateMsg>(&sample.payload().to_bytes()) {
                        Ok(msg) => {
                            let mut st = lock(&s);
                            st.health = msg.health;
                            // A host numbers its samples once, upwards: a number at or below
                            // the newest is another host's, restarted since (its liveliness
                            // may have come back unseen), numbering afresh.
                            if msg
                                .samples
                                .first()
                                .is_some_and(|f| f.sequence <= st.samples.newest_sequence())
                            {
                                st.samples.clear();
                                st.first = None;
                                st.epoch += 1;
                            }
                            for sample in msg.samples {
                                st.first.get_or_insert(sample.sequence);
                                let read_at = arrived
                                    .checked_sub(Duration::from_nanos(sample.age_ns))
                                    .unwrap_or(arrived);
                                st.samples.push(Received {
                                    stamp: Stamp {
                                        read_at,
                                        sequence: sample.sequence,
                                        device_time_ns: sample.device_time_ns,
                                        device_sequence: sample.device_sequence,
                                        status: sample.status,
                                    },
                                    state: sample.state,
                                });
                            }
                        }
                        Err(e) => tracing::warn!(device = %name, "ignoring a state: {e}"),
                    }
                })
                .wait()
                .map_err(zerr)?,
        );
        let s = shared.clone();
        subscribers.push(
            session
                .declare_subscriber(keys.ack(device))
                .callback(move |sample| {
                    if let Ok(ack) = decode::<AckMsg>(&sample.payload().to_bytes())
                        && ack.origin == origin
                    {
                        let mut st = lock(&s);
                        if st.acks.len() == ACKS_KEPT {
                            st.acks.pop_front();
                        }
                        st.acks.push_back((ack.sequence, ack.result));
                        st.unacked.retain(|(s, _)| *s != ack.sequence);
                    }
                })
                .wait()
                .map_err(zerr)?,
        );
        let s = shared.clone();
        subscribers.push(
            session
                .liveliness()
                .declare_subscriber(keys.device(device))
                .history(true)
                .callback(move |sample| {
                    let mut st = lock(&s);
                    match sample.kind() {
                        SampleKind::Delete => {
                            st.lost_at.get_or_insert_with(Instant::now);
                        }
                        // The host came back (a restarted `tendon host`): a new reading must
                        // arrive before one is used again (a lock-step run waives the age
                        // check, so an old one would pass).
                        SampleKind::Put => {
                            if st.lost_at.take().is_some() {
                                st.samples.clear();
                                st.first = None;
                                st.epoch += 1;
                            }
                        }
                    }
                })
                .wait()
                .map_err(zerr)?,
        );
        let cmd = session
            .declare_publisher(keys.cmd(device))
            .express(true)
            .priority(Priority::InteractiveHigh)
            .congestion_control(CongestionControl::Block)
            .wait()
            .map_err(zerr)?;
        Ok(DeviceLink {
            device: device.to_string(),
            info,
            max_age,
            origin,
            next: AtomicU64::new(1),
            shared,
            cmd,
            lock_step: Arc::new(AtomicBool::new(false)),
            ack_patience: DEFAULT_ACK_PATIENCE,
            _subscribers: subscribers,
        })
    }

    /// Takes a command unacknowledged for `patience` as lost (default
    /// [`DEFAULT_ACK_PATIENCE`]).
    pub fn with_ack_patience(mut self, patience: Duration) -> DeviceLink {
        self.ack_patience = patience;
        self
    }

    /// Shares `flag`, set while the run that owns this link steps the world in lock-step.
    pub fn stepped_by(mut self, flag: Arc<AtomicBool>) -> DeviceLink {
        self.lock_step = flag;
        self
    }

    pub fn device(&self) -> &str {
        &self.device
    }

    pub fn kind(&self) -> DeviceKind {
        self.info.kind
    }

    /// What the host said about the device when the link was made.
    pub fn info(&self) -> &InfoMsg {
        &self.info
    }

    /// The age beyond which a reading is refused.
    pub fn max_age(&self) -> Duration {
        self.max_age
    }

    fn check_health(&self, st: &LinkState) -> Result<(), DeviceError> {
        if let Some(at) = st.lost_at {
            return Err(DeviceError::Lost {
                device: self.device.clone(),
                ago: at.elapsed(),
            });
        }
        match &st.health {
            Health::Faulted(message) => Err(DeviceError::Faulted {
                device: self.device.clone(),
                message: message.clone(),
            }),
            Health::Stopped => Err(DeviceError::Stopped {
                device: self.device.clone(),
            }),
            Health::DeviceFault { code, message } => Err(DeviceError::DeviceFault {
                device: self.device.clone(),
                code: *code,
                message: message.clone(),
            }),
            _ => Ok(()),
        }
    }

    /// Fails when the device is lost, faulted or stopped (no staleness check).
    pub fn check(&self) -> Result<(), DeviceError> {
        self.check_health(&lock(&self.shared))
    }

    /// The latest reading's sequence (0 before the first).
    pub fn sequence(&self) -> u64 {
        lock(&self.shared).samples.newest_sequence()
    }

    /// True once a reading has arrived (fresh or not).
    pub fn has_reading(&self) -> bool {
        lock(&self.shared).samples.newest().is_some()
    }

    /// How many samples the link holds for a stream that has not read them.
    pub fn queue_depth(&self) -> usize {
        lock(&self.shared).samples.depth()
    }

    /// The device's status as last published.
    pub fn health(&self) -> Health {
        lock(&self.shared).health.clone()
    }

    /// Calls `f` on the latest reading if it passes every check; never blocks on the network
    /// and allocates nothing itself.
    fn with_latest<R>(&self, f: impl FnOnce(&Received) -> R) -> Result<R, DeviceError> {
        let st = lock(&self.shared);
        self.check_health(&st)?;
        let latest = self.fresh_newest(&st)?;
        Ok(f(latest))
    }

    /// The newest sample, if there is one and it is not stale.
    fn fresh_newest<'a>(&self, st: &'a LinkState) -> Result<&'a Received, DeviceError> {
        let latest = st.samples.newest().ok_or_else(|| DeviceError::NoData {
            device: self.device.clone(),
        })?;
        let age = latest.stamp.read_at.elapsed();
        // A simulated device in lock-step is fresh by step, not by wall time: before each
        // tick the tree waits for the readings of that tick's step (see `SimLink`), and
        // between steps the world does not move, however long a step takes to compute. Only
        // while this run itself steps the world: a host's word that it is simulated does
        // not turn the check off.
        let by_step = self.info.simulated && self.lock_step.load(Ordering::Acquire);
        if age > self.max_age && !by_step {
            return Err(DeviceError::Stale {
                device: self.device.clone(),
                age,
                max_age: self.max_age,
            });
        }
        Ok(latest)
    }

    /// The latest reading, checked, as a `T`.
    fn typed<T: StateOf>(&self) -> Result<Sample<T>, DeviceError> {
        self.with_latest(|received| {
            let value = self.value_of::<T>(&received.state)?;
            Ok(received.stamp.sample(value.clone()))
        })?
    }

    fn value_of<'a, T: StateOf>(&self, state: &'a DeviceState) -> Result<&'a T, DeviceError> {
        T::of(state).ok_or_else(|| self.wrong_kind::<T>(state))
    }

    fn wrong_kind<T: StateOf>(&self, found: &DeviceState) -> DeviceError {
        DeviceError::WrongKind {
            device: self.device.clone(),
            expected: T::KIND,
            found: found.kind(),
        }
    }

    /// A stream of this device's samples from the next one on (from the first one the link
    /// receives, if none has come yet).
    pub fn stream<T: StateOf>(self: &Arc<Self>) -> Stream<T> {
        let st = lock(&self.shared);
        Stream {
            link: self.clone(),
            after: st.first.map(|_| st.samples.newest_sequence()),
            epoch: st.epoch,
            kind: std::marker::PhantomData,
        }
    }

    /// Publishes a command; the host's verdict arrives later ([`DeviceLink::ack`]).
    pub fn send(&self, command: DeviceCommand) -> Result<CommandId, DeviceError> {
        // A device held in a fault takes a stop, and the reset that ends the fault.
        match self.check() {
            Err(DeviceError::DeviceFault { .. })
                if command.is_stop() || command == DeviceCommand::ResetFault => {}
            checked => checked?,
        }
        if !command.fits(self.info.kind) {
            return Err(DeviceError::WrongCommand {
                device: self.device.clone(),
                command: command.kind_name(),
                kind: self.info.kind,
            });
        }
        let sequence = self.next.fetch_add(1, Ordering::Relaxed);
        {
            let mut st = lock(&self.shared);
            if st.unacked.len() == ACKS_KEPT {
                st.unacked.pop_front();
            }
            st.unacked.push_back((sequence, Instant::now()));
        }
        let msg = CommandMsg {
            origin: self.origin,
            sequence,
            command,
        };
        // No lock is held here: in one process the host's callback, and its ack's, run
        // inside this put.
        self.cmd
            .put(encode(&msg))
            .wait()
            .map_err(|e| DeviceError::Transport {
                device: self.device.clone(),
                message: e.to_string(),
            })?;
        Ok(CommandId(sequence))
    }

    /// Asks the device to clear the fault it reported (see `DeviceCommand::ResetFault`);
    /// the ack says whether its driver did.
    pub fn reset_fault(&self) -> Result<CommandId, DeviceError> {
        self.send(DeviceCommand::ResetFault)
    }

    /// The host's verdict on command `id`: `None` until it arrives (or when it is too old to
    /// be remembered), then `Ok(n)` — readings from sequence `n` on reflect the command — or
    /// [`DeviceError::Rejected`] with the host's reason, or [`DeviceError::Unacknowledged`]
    /// once it has waited longer than the link's patience.
    pub fn ack(&self, id: CommandId) -> Option<Result<u64, DeviceError>> {
        let st = lock(&self.shared);
        if let Some(lost) = self.overdue(&st, |s| s == id.0) {
            return Some(Err(lost));
        }
        // A refusal wins over an acceptance of the same command, whichever came last: the
        // driver's refusal (a second ack) may overtake the host's acceptance.
        let mine = || st.acks.iter().rev().filter(|(s, _)| *s == id.0);
        mine()
            .find(|(_, r)| r.is_err())
            .or_else(|| mine().next())
            .map(|(_, r)| {
                r.clone().map_err(|reason| DeviceError::Rejected {
                    device: self.device.clone(),
                    reason,
                })
            })
    }

    /// A command `pick` selects that waited for its ack longer than the patience, as lost.
    fn overdue(&self, st: &LinkState, pick: impl Fn(u64) -> bool) -> Option<DeviceError> {
        let (sequence, sent) = st.unacked.iter().find(|(s, _)| pick(*s))?;
        (sent.elapsed() > self.ack_patience).then(|| DeviceError::Unacknowledged {
            device: self.device.clone(),
            sequence: *sequence,
            after: self.ack_patience,
        })
    }

    /// Fails if any command from `id` on was rejected (the reason of the newest rejection),
    /// or has gone unacknowledged past the patience (lost).
    pub fn rejection_since(&self, id: CommandId) -> Option<DeviceError> {
        let st = lock(&self.shared);
        if let Some(lost) = self.overdue(&st, |s| s >= id.0) {
            return Some(lost);
        }
        st.acks
            .iter()
            .rev()
            .filter(|(s, _)| *s >= id.0)
            .find_map(|(_, r)| r.as_ref().err())
            .map(|reason| DeviceError::Rejected {
                device: self.device.clone(),
                reason: reason.clone(),
            })
    }
}

/// Every sample of one device from when the stream was made, for a reader that must not miss
/// one: each read returns every sample since the previous read, and counts the ones it
/// missed. Each reader holds its own stream, so readers of one device do not take each
/// other's samples.
pub struct Stream<T> {
    link: Arc<DeviceLink>,
    /// The number of the last sample read; `None`: from the first the link receives.
    after: Option<u64>,
    /// The link's epoch when it was read (see `LinkState::epoch`).
    epoch: u64,
    kind: std::marker::PhantomData<fn() -> T>,
}

impl<T: StateOf> Stream<T> {
    /// Every sample since the last read (none is an answer too), checked like a read: the
    /// device is live and healthy, and its newest sample is fresh, or the read fails. After
    /// the host restarted, one read fails with [`DeviceError::Restarted`] and the stream
    /// goes on from the new host's first sample.
    pub fn next_batch(&mut self) -> Result<Batch<T>, DeviceError> {
        let link = &self.link;
        let st = lock(&link.shared);
        link.check_health(&st)?;
        if st.epoch != self.epoch {
            self.epoch = st.epoch;
            self.after = None;
            return Err(DeviceError::Restarted {
                device: link.device.clone(),
            });
        }
        link.fresh_newest(&st)?;
        // Fresh: a sample has come, so `first` is set.
        let after = self
            .after
            .unwrap_or_else(|| st.first.map_or(0, |first| first.saturating_sub(1)));
        let taken = st.samples.since(after);
        let newest = st.samples.newest_sequence();
        drop(st);
        // The queue's copies are this read's own: their values move into the batch.
        let mut samples = Vec::with_capacity(taken.samples.len());
        for Received { stamp, state } in taken.samples {
            let value = T::take(state).map_err(|other| link.wrong_kind::<T>(&other))?;
            samples.push(stamp.sample(value));
        }
        self.after = Some(newest);
        Ok(Batch {
            samples,
            missed: taken.missed,
        })
    }
}

macro_rules! client {
    ($(#[$doc:meta])* $name:ident, $kind:ident, $state:ty) => {
        $(#[$doc])*
        #[derive(Clone)]
        pub struct $name {
            link: Arc<DeviceLink>,
        }

        impl $name {
            /// Wraps a link to a device of this client's kind.
            pub fn new(link: Arc<DeviceLink>) -> Result<Self, DeviceError> {
                if link.kind() != DeviceKind::$kind {
                    return Err(DeviceError::WrongKind {
                        device: link.device.clone(),
                        expected: DeviceKind::$kind,
                        found: link.kind(),
                    });
                }
                Ok($name { link })
            }

            /// The shared link (info, health, acks).
            pub fn link(&self) -> &DeviceLink {
                &self.link
            }

            pub fn device(&self) -> &str {
                &self.link.device
            }

            /// A stream of every sample from the next one on (see [`Stream`]).
            pub fn stream(&self) -> Stream<$state> {
                self.link.stream()
            }
        }
    };
}

client!(
    /// A hand (gripper): joint state and sensors; joint-target and stop commands.
    HandClient,
    Hand,
    HandState
);
client!(
    /// An arm: joint and tool state; joint, Cartesian and stop commands.
    ArmClient,
    Arm,
    ArmState
);
client!(
    /// A force/torque sensor.
    WrenchClient,
    Wrench,
    Wrench
);
client!(
    /// A motion (optical mouse) sensor.
    MotionClient,
    Motion,
    MotionCounts
);
client!(
    /// Proximity sensors.
    ProximityClient,
    Proximity,
    ProximityReading
);
client!(
    /// A tactile array: the latest frame (of whichever pad sent it last), or, from a
    /// [`Stream`], every pad's frames.
    TactileClient,
    Tactile,
    TactileFrame
);

impl HandClient {
    /// The latest checked reading.
    pub fn state(&self) -> Result<Sample<HandState>, DeviceError> {
        self.link.typed()
    }
    /// Moves the joints to `targets` (checked by the host's safety envelope).
    pub fn move_to(&self, targets: JointTargets) -> Result<CommandId, DeviceError> {
        self.link
            .send(DeviceCommand::Hand(HandCommand::Move(targets)))
    }
    /// Activates a hand that needs it (its description says `needs_activation`); its state
    /// says `activated` once done.
    pub fn activate(&self) -> Result<CommandId, DeviceError> {
        self.link.send(DeviceCommand::Hand(HandCommand::Activate))
    }
    /// Sets the fingers out for `mode`, one the hand's description lists.
    pub fn set_mode(&self, mode: GraspMode) -> Result<CommandId, DeviceError> {
        self.link
            .send(DeviceCommand::Hand(HandCommand::SetMode(mode)))
    }
    /// Stops where it is.
    pub fn stop(&self) -> Result<CommandId, DeviceError> {
        self.link.send(DeviceCommand::Hand(HandCommand::Stop))
    }
}

impl ArmClient {
    pub fn state(&self) -> Result<Sample<ArmState>, DeviceError> {
        self.link.typed()
    }
    /// Moves the joints to `positions` at most at `velocities` (rad/s) and `accelerations`
    /// (rad/s²).
    pub fn move_joints(
        &self,
        positions: Vec<f64>,
        velocities: Vec<f64>,
        accelerations: Vec<f64>,
    ) -> Result<CommandId, DeviceError> {
        self.link.send(DeviceCommand::Arm(ArmCommand::Joint {
            positions,
            velocities,
            accelerations,
        }))
    }
    /// Moves the tool to `pose` in a straight line at `speed_m_s`, ramping at
    /// `acceleration_m_s2`.
    pub fn move_tool(
        &self,
        pose: CartesianPose,
        speed_m_s: f64,
        acceleration_m_s2: f64,
    ) -> Result<CommandId, DeviceError> {
        self.link.send(DeviceCommand::Arm(ArmCommand::Cartesian {
            pose,
            speed_m_s,
            acceleration_m_s2,
        }))
    }
    /// Sends one setpoint of a servo stream: reach `positions` in `period_s` (see
    /// [`ArmCommand::Servo`]); the host checks the speed and acceleration the stream implies.
    pub fn servo(
        &self,
        positions: Vec<f64>,
        period_s: f64,
        lookahead_s: f64,
        gain: f64,
    ) -> Result<CommandId, DeviceError> {
        self.link.send(DeviceCommand::Arm(ArmCommand::Servo {
            positions,
            period_s,
            lookahead_s,
            gain,
        }))
    }
    /// Turns the joints at `velocities` (rad/s, signed) for `duration_s`, ramping at
    /// `accelerations`, then to rest (see [`ArmCommand::Speed`]).
    pub fn speed(
        &self,
        velocities: Vec<f64>,
        accelerations: Vec<f64>,
        duration_s: f64,
    ) -> Result<CommandId, DeviceError> {
        self.link.send(DeviceCommand::Arm(ArmCommand::Speed {
            velocities,
            accelerations,
            duration_s,
        }))
    }
    /// Follows a timed trajectory from the arm at rest (see [`ArmCommand::Trajectory`]); the
    /// host checks every joint's range, speed and acceleration along its cubics.
    pub fn follow(&self, points: Vec<TrajectoryPoint>) -> Result<CommandId, DeviceError> {
        self.link
            .send(DeviceCommand::Arm(ArmCommand::Trajectory { points }))
    }
    /// Tells the arm what it now carries (after a grasp or a release), within the rig's
    /// `max_payload_kg`.
    pub fn set_payload(
        &self,
        mass_kg: f64,
        centre_of_mass_m: [f64; 3],
    ) -> Result<CommandId, DeviceError> {
        self.link.send(DeviceCommand::Arm(ArmCommand::SetPayload {
            mass_kg,
            centre_of_mass_m,
        }))
    }
    pub fn stop(&self) -> Result<CommandId, DeviceError> {
        self.link.send(DeviceCommand::Arm(ArmCommand::Stop))
    }
}

impl WrenchClient {
    pub fn reading(&self) -> Result<Sample<Wrench>, DeviceError> {
        self.link.typed()
    }
    /// Zeroes the sensor at its present reading (an F/T's bias): readings from the ack's
    /// sequence on are relative to it.
    pub fn tare(&self) -> Result<CommandId, DeviceError> {
        self.link.send(DeviceCommand::Sensor(SensorCommand::Tare))
    }
    /// Drops the tare: readings are absolute again.
    pub fn clear_tare(&self) -> Result<CommandId, DeviceError> {
        self.link
            .send(DeviceCommand::Sensor(SensorCommand::ClearTare))
    }
    /// Uses the device's calibration number `n`.
    pub fn select_calibration(&self, n: u32) -> Result<CommandId, DeviceError> {
        self.link
            .send(DeviceCommand::Sensor(SensorCommand::SelectCalibration(n)))
    }
}

impl MotionClient {
    pub fn reading(&self) -> Result<Sample<MotionCounts>, DeviceError> {
        self.link.typed()
    }
}

impl ProximityClient {
    pub fn reading(&self) -> Result<Sample<ProximityReading>, DeviceError> {
        self.link.typed()
    }
}

impl TactileClient {
    pub fn reading(&self) -> Result<Sample<TactileFrame>, DeviceError> {
        self.link.typed()
    }
    /// Takes the array's present frame as its baseline.
    pub fn tare(&self) -> Result<CommandId, DeviceError> {
        self.link.send(DeviceCommand::Sensor(SensorCommand::Tare))
    }
}
