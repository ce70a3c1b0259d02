//! One device: its shared state (status, queue of samples, pending command, the driver call
//! in progress) and its I/O loop, which runs on the device's own thread — or, for a device of
//! a lock-step simulation, mostly on the thread that steps the world (see
//! [`DeviceShared::cycle_here`]): a step then costs no thread wake-ups, and reads each device
//! once, however the machine schedules its threads.
//!
//! The I/O loop, once per period at the rig's `rate_hz`: handle a requested halt or write the
//! pending command (if any), read the samples the device took since the last cycle, run the
//! watchdog. Every sample is checked and queued, numbered by the host without gaps (see
//! [`super::sample_queue`]); consumers take all of them, or learn how many they missed. Halts, `Stop` commands and
//! watchdog trips all call the driver's `stop`, its one safe-state routine. Every driver call
//! is recorded in the shared state while it runs, so the host's supervisor can see a call that
//! does not return (see [`super::driver_host`]). Any failure — an error the driver reports, a panic its glue caught,
//! a state of the wrong kind — faults the device with the driver's message, asks the driver
//! once more to reach its safe state, and ends the loop; nothing else in the host is affected.

use std::{
    fmt,
    sync::{
        Arc, Condvar, Mutex, MutexGuard, OnceLock,
        atomic::{AtomicBool, AtomicU64, Ordering},
    },
    time::{Duration, Instant},
};

use crossbeam_channel::{Receiver, Sender};
use tendon_plugin_api::{ArmCommand, DeviceCommand, DeviceDescription, DeviceKind, DeviceState};

use super::{
    driver::{CallFailure, DriverInstance, EmergencyLine},
    envelope::{Admitted, SafetyEnvelope},
    loader::DriverInfo,
    rig::DeviceSpec,
    sample_queue::{Numbered, SampleQueue, Taken},
};

/// One sample of a device, as the host received it.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSample {
    /// When the host read it from the driver.
    pub received: Instant,
    /// The host's count of the device's samples, from 1 and without gaps: a consumer tells a
    /// new sample from one it saw, and counts the ones it missed.
    pub sequence: u64,
    /// When the device took it, by its own clock (ns; see `Reading::device_time_ns`).
    pub device_time_ns: u64,
    /// Its number in the device's own stream (see `Reading::device_sequence`).
    pub device_sequence: u64,
    /// The device's status word with it (0: nothing to report).
    pub status: u32,
    pub state: DeviceState,
}

impl Numbered for StateSample {
    fn sequence(&self) -> u64 {
        self.sequence
    }
}

/// How many seconds of a device's samples its queue holds unless the rig says otherwise:
/// enough to ride out a stalled publisher or client, and little memory even for a 7 kHz F/T
/// (7000 samples of 64 bytes).
pub const DEFAULT_QUEUE_SPAN_S: f64 = 1.0;

/// The queue depth for a device read at `rate_hz` that samples at `sample_hz` (if faster):
/// [`DEFAULT_QUEUE_SPAN_S`] of its samples, between 64 and 65 536.
pub fn default_queue_depth(rate_hz: f64, sample_hz: Option<f64>) -> usize {
    let hz = sample_hz.unwrap_or(rate_hz).max(rate_hz);
    ((hz * DEFAULT_QUEUE_SPAN_S).ceil() as usize).clamp(64, 1 << 16)
}

/// Told why the driver refused a command it was given (see [`DeviceShared::post`]).
pub type RefusalReply = Box<dyn FnOnce(String) + Send>;

/// An accepted command waiting for the device's next cycle.
struct Posted {
    command: DeviceCommand,
    on_refusal: Option<RefusalReply>,
    /// What the envelope let through (a servo setpoint's step), for when it is taken.
    admitted: Admitted,
}

/// Where a device is in its life.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DeviceStatus {
    /// Opening and starting its driver.
    Starting,
    /// Reading at its rate and accepting commands.
    Running,
    /// The watchdog brought it to its safe state (the reason says why); the next accepted
    /// command resumes it.
    SafeStopped(String),
    /// The device reported a fault it can be reset from (a protective stop, an overload),
    /// with its code if it gave one: brought to its safe state, it still reads, and takes
    /// only `Stop` and `ResetFault` until a `ResetFault` its driver accepts.
    DeviceFault { code: Option<u32>, message: String },
    /// Its driver failed (the message says how); it takes no more commands.
    Faulted(String),
    /// Shut down by the host.
    Stopped,
}

impl fmt::Display for DeviceStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DeviceStatus::Starting => f.write_str("starting"),
            DeviceStatus::Running => f.write_str("running"),
            DeviceStatus::SafeStopped(reason) => write!(f, "safe-stopped: {reason}"),
            DeviceStatus::DeviceFault { code, message } => {
                write!(f, "device fault")?;
                if let Some(code) = code {
                    write!(f, " (code {code})")?;
                }
                write!(
                    f,
                    ": {message}; reset it (ResetFault) once its cause is cleared"
                )
            }
            DeviceStatus::Faulted(message) => write!(f, "faulted: {message}"),
            DeviceStatus::Stopped => f.write_str("stopped"),
        }
    }
}

/// The driver functions, named for messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DriverCall {
    Open,
    Describe,
    Start,
    Read,
    Write,
    Stop,
    Close,
}

impl fmt::Display for DriverCall {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            DriverCall::Open => "open",
            DriverCall::Describe => "describe",
            DriverCall::Start => "start",
            DriverCall::Read => "read",
            DriverCall::Write => "write",
            DriverCall::Stop => "stop",
            DriverCall::Close => "close",
        })
    }
}

fn lock<T>(mutex: &Mutex<T>) -> MutexGuard<'_, T> {
    // A poisoned lock only means another thread panicked while holding it; the data (plain
    // status values) is still meaningful.
    mutex
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// What the device thread, the supervisor and the host's callers share about one device.
pub(crate) struct DeviceShared {
    pub spec: DeviceSpec,
    /// The rig's limits, narrowed to the driver's own once it has described the device.
    envelope: Mutex<SafetyEnvelope>,
    status: Mutex<DeviceStatus>,
    /// The newest samples, numbered by the host (see [`super::sample_queue`]).
    samples: Mutex<SampleQueue<StateSample>>,
    /// Samples the device numbered but its driver never delivered (jumps in the device's
    /// sequence): lost between the device and the host.
    device_lost: AtomicU64,
    /// The newest accepted command not yet written: commands are setpoints, a newer one
    /// supersedes a pending one.
    mailbox: Mutex<Option<Posted>>,
    /// Sensor commands and fault resets not yet written, oldest first: they are not
    /// setpoints, so none supersedes another or a setpoint, and none feeds the watchdog or
    /// resumes a stopped device.
    side: Mutex<std::collections::VecDeque<Posted>>,
    /// Set from a cycle's take of its commands to the end of its readings (of its writes, for
    /// a delivery-only cycle): a command admitted meanwhile is the next cycle's, whose first
    /// reading is known only then.
    reading_window: AtomicBool,
    last_command: Mutex<Option<Instant>>,
    /// For a device of a lock-step simulation: the simulated time its host has stepped
    /// (µs), shared by the simulation's devices; the watchdog then counts simulated time,
    /// since a simulated device moves only in a step (a slow machine between steps is no
    /// reason to stop it).
    sim_clock: OnceLock<Arc<AtomicU64>>,
    /// When the device was set up: the origin of its wall clock.
    born: Instant,
    /// The sequence of the reading of the next cycle that takes the mailbox: the first
    /// reading that reflects a command admitted now. Changed only under the envelope's lock.
    next_take_reading: AtomicU64,
    /// Told of every new reading (the transport's state publisher waits on it).
    reading_signal: OnceLock<Sender<()>>,
    /// `sim_clock` when the last command was accepted (µs).
    last_command_sim: AtomicU64,
    /// How long the last command says it runs (µs): the watchdog's quiet time starts after.
    runs_for_us: AtomicU64,
    /// A requested halt and its reason, handled before any pending command.
    halt: Mutex<Option<String>>,
    description: Mutex<Option<DeviceDescription>>,
    /// The driver call in progress and when it began.
    call: Mutex<Option<(DriverCall, Instant)>>,
    /// Set by the supervisor when a call overran: the thread is given up on.
    abandoned: AtomicBool,
    /// The driver's emergency stop, once it is open: what halts the device when its thread
    /// is given up on (see [`super::hung_driver`]).
    emergency: OnceLock<EmergencyLine>,
    /// The reason of every stop the watchdog made, oldest first.
    watchdog_stops: Mutex<Vec<String>>,
    /// Requests (commands and halts) accepted so far; incremented after the request is in
    /// place, so a cycle that sees the count also sees the request.
    requests: AtomicU64,
    /// The request count a completed cycle began with: every request up to it has reached
    /// the driver (lock-step delivery, see [`super::sim_control`]).
    served: AtomicU64,
    /// Cycles that read, completed so far (a delivery-only cycle is not counted): the device
    /// thread tells from it that a step cycled the device meanwhile.
    cycles_completed: AtomicU64,
    /// Wakes the I/O loop for an early cycle: a halt's, or one an e-stop waits for. Real
    /// devices otherwise keep their fixed rate; a lock-step device is cycled by the steps.
    wake_tx: Sender<()>,
    wake_rx: Receiver<()>,
    /// Notified after every completed cycle and status change: what the lock-step waits
    /// sleep on. (Polling with short sleeps cost each waiter a timer slice, about 0.1 ms, per
    /// step and device.)
    progress: Mutex<()>,
    progressed: Condvar,
    /// The I/O loop's state once the device has started, until it ends: locked by whichever
    /// thread runs a cycle (the device's own, or a lock-step step's).
    cycler: Mutex<Option<DeviceLoop>>,
}

impl DeviceShared {
    pub fn new(spec: DeviceSpec) -> DeviceShared {
        let (wake_tx, wake_rx) = crossbeam_channel::bounded(1);
        let mut envelope = SafetyEnvelope::new(spec.limits.clone());
        envelope.set_device_period(1.0 / spec.rate_hz);
        let depth = spec
            .queue_depth
            .unwrap_or_else(|| default_queue_depth(spec.rate_hz, None));
        DeviceShared {
            wake_tx,
            wake_rx,
            envelope: Mutex::new(envelope),
            spec,
            status: Mutex::new(DeviceStatus::Starting),
            samples: Mutex::new(SampleQueue::new(depth)),
            device_lost: AtomicU64::new(0),
            mailbox: Mutex::new(None),
            side: Mutex::new(std::collections::VecDeque::new()),
            reading_window: AtomicBool::new(false),
            last_command: Mutex::new(None),
            born: Instant::now(),
            next_take_reading: AtomicU64::new(1),
            reading_signal: OnceLock::new(),
            sim_clock: OnceLock::new(),
            last_command_sim: AtomicU64::new(0),
            runs_for_us: AtomicU64::new(0),
            halt: Mutex::new(None),
            description: Mutex::new(None),
            call: Mutex::new(None),
            abandoned: AtomicBool::new(false),
            emergency: OnceLock::new(),
            watchdog_stops: Mutex::new(Vec::new()),
            requests: AtomicU64::new(0),
            served: AtomicU64::new(0),
            cycles_completed: AtomicU64::new(0),
            progress: Mutex::new(()),
            progressed: Condvar::new(),
            cycler: Mutex::new(None),
        }
    }

    pub fn status(&self) -> DeviceStatus {
        lock(&self.status).clone()
    }

    pub fn latest(&self) -> Option<StateSample> {
        lock(&self.samples).newest().cloned()
    }

    /// Every sample numbered after `after`, and how many after it the queue no longer holds.
    pub fn samples_since(&self, after: u64) -> Taken<StateSample> {
        lock(&self.samples).since(after)
    }

    /// How many samples the queue holds at most.
    pub fn queue_depth(&self) -> usize {
        lock(&self.samples).depth()
    }

    /// Samples the device numbered that never reached the host.
    pub fn device_lost(&self) -> u64 {
        self.device_lost.load(Ordering::SeqCst)
    }

    pub fn description(&self) -> Option<DeviceDescription> {
        lock(&self.description).clone()
    }

    /// The reasons of the watchdog's stops so far, oldest first.
    pub fn watchdog_stops(&self) -> Vec<String> {
        lock(&self.watchdog_stops).clone()
    }

    /// The limits the envelope enforces now: the rig's, narrowed to the driver's own once it
    /// has described the device.
    pub fn enforced_limits(&self) -> super::rig::Limits {
        lock(&self.envelope).limits().clone()
    }

    /// Queues `command` if it is within the device's safety envelope, from where the
    /// device's latest reading has its joints (and, for a servo setpoint, from the stream's
    /// last setpoint taken, timed by the device's clock), and feeds the watchdog. Checked and
    /// queued under the envelope's lock, which the device loop also takes to take a command,
    /// so a setpoint's step always starts where the driver's last one ended. If the driver
    /// refuses the command ([`CallFailure::Rejected`]), `on_refusal` gets the reason, on the
    /// thread running the cycle (the device's, or a lock-step step's, with the loop's lock
    /// held: it must not wait on this device), before the cycle's reading is published. A command superseded before
    /// it reaches the driver gets no answer.
    /// Returns the sequence of the reading of the cycle that will take the command.
    pub fn admit(
        &self,
        command: DeviceCommand,
        on_refusal: Option<RefusalReply>,
    ) -> Result<u64, super::envelope::Violation> {
        let joints = lock(&self.samples).newest().and_then(|s| match &s.state {
            DeviceState::Arm(arm) => Some(arm.joints.clone()),
            DeviceState::Hand(hand) => Some(hand.joints.clone()),
            _ => None,
        });
        let envelope = lock(&self.envelope);
        let admitted = envelope.admit(&command, joints.as_ref(), self.clock_s())?;
        let posted = Posted {
            command,
            on_refusal,
            admitted,
        };
        if is_side_command(&posted.command) {
            let mut side = lock(&self.side);
            if side.len() >= SIDE_COMMANDS_PENDING {
                return Err(super::envelope::Violation(format!(
                    "{SIDE_COMMANDS_PENDING} commands that move nothing (sensor commands, \
                     payloads, resets) wait for the device already; it writes those waiting \
                     once a cycle"
                )));
            }
            side.push_back(posted);
            self.requests.fetch_add(1, Ordering::SeqCst);
        } else {
            self.post(posted);
        }
        // Read under the envelope's lock, which the loop holds to take a command and to set
        // it once a cycle's readings are in.
        let mut taken_in = self.next_take_reading.load(Ordering::SeqCst);
        let in_window = self.reading_window.load(Ordering::SeqCst);
        drop(envelope);
        if in_window {
            // Taken by the next cycle, whose first reading comes after this cycle's batch:
            // known when that batch is in (one driver read; the wait ends if the device
            // stops cycling, and any later number is only more cautious).
            while self.reading_window.load(Ordering::SeqCst) && self.cycling() {
                std::thread::sleep(Duration::from_micros(20));
            }
            taken_in = taken_in.max(self.next_take_reading.load(Ordering::SeqCst));
        }
        Ok(taken_in)
    }

    /// The device's clock (s): simulated time for a simulated device, wall time since the
    /// device was set up otherwise.
    fn clock_s(&self) -> f64 {
        match self.sim_clock.get() {
            Some(clock) => clock.load(Ordering::SeqCst) as f64 * 1e-6,
            None => self.born.elapsed().as_secs_f64(),
        }
    }

    /// Ends any servo stream: after a watchdog stop or a refused setpoint the arm is not where
    /// the stream left it, so the next setpoint is checked from the arm.
    fn end_stream(&self) {
        lock(&self.envelope).end_stream();
    }

    /// Takes the pending halt and command for this cycle, under the envelope's lock (see
    /// [`DeviceShared::admit`]): a halt drops the command and ends any servo stream; a command
    /// taken becomes where the stream's next step starts, or ends it.
    /// A command admitted after this take is the next cycle's: until this cycle's readings
    /// are in ([`DeviceShared::readings_in`]) its first reflecting reading is not known.
    /// A device held in a device fault takes no setpoint but a stop: one pending is refused.
    /// Returns the halt, the side commands (oldest first) and the setpoint.
    fn take_pending(&self) -> (Option<String>, Vec<Posted>, Option<Posted>) {
        let mut envelope = lock(&self.envelope);
        let halt = lock(&self.halt).take();
        let pending = lock(&self.mailbox).take();
        let side: Vec<Posted> = lock(&self.side).drain(..).collect();
        self.reading_window.store(true, Ordering::SeqCst);
        let in_fault = matches!(self.status(), DeviceStatus::DeviceFault { .. });
        let pending = match pending {
            Some(posted) if in_fault && !posted.command.is_stop() => {
                drop(envelope);
                if let Some(reply) = posted.on_refusal {
                    reply(format!(
                        "{}: it takes only Stop and ResetFault",
                        self.status()
                    ));
                }
                return (halt, side, None);
            }
            other => other,
        };
        let (halt, pending) = match (&halt, pending) {
            (Some(_), _) => {
                envelope.end_stream();
                (halt, None)
            }
            (None, Some(posted)) => match envelope.taken(posted.admitted.clone(), self.clock_s()) {
                Ok(()) => (None, Some(posted)),
                // Checked against a stream that ended since: not sent, and its sender told.
                Err(why) => {
                    drop(envelope);
                    if let Some(reply) = posted.on_refusal {
                        reply(why.0);
                    }
                    (None, None)
                }
            },
            (None, None) => (None, None),
        };
        (halt, side, pending)
    }

    /// This cycle's readings are in, the newest numbered `sequence`: a command admitted from
    /// now on is reflected from `sequence + 1`.
    fn readings_in(&self, sequence: u64) {
        let _envelope = lock(&self.envelope);
        self.next_take_reading.store(sequence + 1, Ordering::SeqCst);
        self.reading_window.store(false, Ordering::SeqCst);
    }

    /// Queues a command that has passed the envelope, and feeds the watchdog.
    fn post(&self, posted: Posted) {
        let runs_for = posted.admitted.runs_for().as_micros();
        *lock(&self.mailbox) = Some(posted);
        *lock(&self.last_command) = Some(Instant::now());
        // After the command's time: a watchdog reading in between pairs the new time with
        // the old length, and waits a little longer, never shorter.
        self.runs_for_us.store(
            u64::try_from(runs_for).unwrap_or(u64::MAX),
            Ordering::SeqCst,
        );
        if let Some(clock) = self.sim_clock.get() {
            self.last_command_sim
                .store(clock.load(Ordering::SeqCst), Ordering::SeqCst);
        }
        self.requests.fetch_add(1, Ordering::SeqCst);
    }

    /// Asks the device loop to bring the device to its safe state at its next cycle,
    /// discarding any pending command.
    pub fn request_halt(&self, reason: String) {
        *lock(&self.halt) = Some(reason);
        self.requests.fetch_add(1, Ordering::SeqCst);
        // A halt is not kept waiting for the next period (nor, in a lock-step simulation, for
        // the next step).
        self.wake();
    }

    /// Whether the device loop is still cycling (not faulted, stopped or abandoned).
    pub(crate) fn is_cycling(&self) -> bool {
        self.cycling()
    }

    fn cycling(&self) -> bool {
        !self.is_abandoned()
            && matches!(
                self.status(),
                DeviceStatus::Running
                    | DeviceStatus::SafeStopped(_)
                    | DeviceStatus::DeviceFault { .. }
            )
    }

    /// Waits until `done` holds, the device stops cycling, or `patience` passes. Woken by
    /// [`Self::notify_progress`]; `done` and the status are checked under its lock, so no
    /// notification falls between a check and the sleep.
    fn wait_for(&self, what: &str, mut done: impl FnMut() -> bool) -> Result<(), String> {
        let spec = &self.spec;
        let patience =
            Duration::from_secs_f64(2.0 * spec.watchdog.call_timeout_s + 4.0 / spec.rate_hz + 1.0);
        let deadline = Instant::now() + patience;
        let mut guard = lock(&self.progress);
        while !done() && self.cycling() {
            let now = Instant::now();
            if now > deadline {
                return Err(format!(
                    "device `{}` did not {what} within {:.3} s",
                    spec.name,
                    patience.as_secs_f64()
                ));
            }
            // The timeout only bounds a wait on a thread that was given up on (no more
            // notifications come from it).
            guard = self
                .progressed
                .wait_timeout(guard, (deadline - now).min(Duration::from_millis(5)))
                .unwrap_or_else(|poisoned| poisoned.into_inner())
                .0;
        }
        Ok(())
    }

    /// Wakes the lock-step waits: a cycle completed or the status changed.
    fn notify_progress(&self) {
        let _guard = lock(&self.progress);
        self.progressed.notify_all();
    }

    /// Asks the loop for a cycle now if a request has not reached the driver yet; returns
    /// the requests (commands and halts) accepted so far, for [`Self::await_delivery_of`].
    /// (Asking every device first, then waiting for each, lets their cycles overlap.)
    pub fn ask_delivery(&self) -> u64 {
        let mark = self.requests.load(Ordering::SeqCst);
        // Nothing new to deliver (a sensor, an arm between commands): no cycle needed.
        if self.served.load(Ordering::SeqCst) < mark {
            self.wake();
        }
        mark
    }

    /// Waits until the requests counted in `mark` have reached the driver (or the device
    /// stopped cycling).
    pub fn await_delivery_of(&self, mark: u64) -> Result<(), String> {
        self.wait_for("take its pending command", || {
            self.served.load(Ordering::SeqCst) >= mark
        })
    }

    /// Runs one cycle of the device's I/O loop on the calling thread, after any cycle in
    /// progress: how a lock-step step cycles its devices without waking their threads (each
    /// wake cost a kernel round trip per device and step). False if the loop does not run
    /// (not started yet, ended, or its thread given up on).
    ///
    /// A driver call that hangs then holds the calling thread, as it would the device's own;
    /// the supervisor still faults the device and halts it through its emergency stop.
    pub(crate) fn cycle_here(&self, what: Cycle) -> bool {
        let Some(mut slot) = self.lock_loop() else {
            return false;
        };
        let Some(device_loop) = slot.as_mut() else {
            return false;
        };
        let ended = device_loop.cycle(self, what).is_err();
        if ended && let Some(device_loop) = slot.take() {
            device_loop.io(self).fail_safe(device_loop.driver);
        }
        drop(slot);
        // For a step waiting on the lock (see `lock_loop`).
        self.notify_progress();
        !ended
    }

    /// The loop's state, once no other thread runs a cycle; `None` if the thread running
    /// one was given up on.
    fn lock_loop(&self) -> Option<MutexGuard<'_, Option<DeviceLoop>>> {
        loop {
            match self.cycler.try_lock() {
                Ok(slot) => return Some(slot),
                Err(std::sync::TryLockError::Poisoned(poisoned)) => {
                    return Some(poisoned.into_inner());
                }
                Err(std::sync::TryLockError::WouldBlock) if self.is_abandoned() => return None,
                Err(std::sync::TryLockError::WouldBlock) => {
                    // Woken when the cycle in progress ends; the timeout covers a wake that
                    // came between the try and the wait.
                    let guard = lock(&self.progress);
                    let _ = self
                        .progressed
                        .wait_timeout(guard, Duration::from_millis(1))
                        .unwrap_or_else(|poisoned| poisoned.into_inner());
                }
            }
        }
    }

    /// Writes every request accepted so far to the driver, on the calling thread (see
    /// [`Self::cycle_here`]). A loop not running has nothing to deliver to: the host starts
    /// no simulation before every device has left `Starting`.
    pub(crate) fn deliver_here(&self) {
        if self.served.load(Ordering::SeqCst) < self.requests.load(Ordering::SeqCst) {
            self.cycle_here(Cycle::Deliver);
        }
    }

    /// Reads the device afresh, on the calling thread (see [`Self::cycle_here`]).
    pub(crate) fn read_fresh_here(&self) {
        self.cycle_here(Cycle::Full);
    }

    /// Sends `signal` a message after every new reading (once; later calls are ignored).
    pub fn signal_readings(&self, signal: Sender<()>) {
        let _ = self.reading_signal.set(signal);
    }

    /// Makes the watchdog count `clock`'s simulated time (µs) instead of wall time: the
    /// device belongs to a lock-step simulation.
    pub fn use_sim_clock(&self, clock: Arc<AtomicU64>) {
        self.last_command_sim
            .store(clock.load(Ordering::SeqCst), Ordering::SeqCst);
        let _ = self.sim_clock.set(clock);
    }

    /// Counts the watchdog's quiet time from now, as if a command had just come (after a halt:
    /// the device gets a whole timeout to come to rest).
    fn restart_quiet_clock(&self) {
        self.runs_for_us.store(0, Ordering::SeqCst);
        *lock(&self.last_command) = Some(Instant::now());
        if let Some(clock) = self.sim_clock.get() {
            self.last_command_sim
                .store(clock.load(Ordering::SeqCst), Ordering::SeqCst);
        }
    }

    /// How long the device has gone without a command, beyond the time the last command
    /// states it runs for (a trajectory's, a speed command's): simulated time for a simulated
    /// device, wall time since `started` (or the last command) otherwise.
    fn quiet_for(&self, started: Instant) -> Duration {
        let runs_for = Duration::from_micros(self.runs_for_us.load(Ordering::SeqCst));
        self.quiet_since_command(started).saturating_sub(runs_for)
    }

    fn quiet_since_command(&self, started: Instant) -> Duration {
        match self.sim_clock.get() {
            Some(clock) => Duration::from_micros(
                clock
                    .load(Ordering::SeqCst)
                    .saturating_sub(self.last_command_sim.load(Ordering::SeqCst)),
            ),
            None => lock(&self.last_command).unwrap_or(started).elapsed(),
        }
    }

    /// Asks the I/O loop for a cycle now instead of at its next period (a wake already
    /// pending is enough).
    fn wake(&self) {
        let _ = self.wake_tx.try_send(());
    }

    /// Adds `note` to a faulted device's message (what became of its emergency stop).
    pub fn amend_fault(&self, note: &str) {
        if let DeviceStatus::Faulted(message) = &mut *lock(&self.status) {
            message.push_str("; ");
            message.push_str(note);
        }
    }

    /// The driver's emergency stop, once the driver is open.
    pub(crate) fn emergency_line(&self) -> Option<EmergencyLine> {
        self.emergency.get().copied()
    }

    /// Faults the device; the first fault's message is kept.
    pub fn fault(&self, message: String) {
        let mut status = lock(&self.status);
        if !matches!(*status, DeviceStatus::Faulted(_)) {
            tracing::error!(device = %self.spec.name, %message, "device faulted");
            *status = DeviceStatus::Faulted(message);
        }
    }

    /// Holds the device in a recoverable fault the driver reported (the first report's code
    /// and message are kept until a reset).
    fn device_fault(&self, code: Option<u32>, message: String) {
        let mut status = lock(&self.status);
        match *status {
            DeviceStatus::Faulted(_) | DeviceStatus::DeviceFault { .. } => {}
            _ => {
                tracing::warn!(device = %self.spec.name, ?code, %message, "device fault");
                *status = DeviceStatus::DeviceFault { code, message };
            }
        }
    }

    /// Moves to `next` unless the device is faulted (a fault is final), or held in a device
    /// fault, which only a reset (or the host's shutdown) ends.
    fn set_status(&self, next: DeviceStatus) {
        let mut status = lock(&self.status);
        let keep = match *status {
            DeviceStatus::Faulted(_) => true,
            DeviceStatus::DeviceFault { .. } => next != DeviceStatus::Stopped,
            _ => false,
        };
        if !keep {
            *status = next;
        }
        drop(status);
        self.notify_progress();
    }

    /// Gives up on the device's thread if `call` is still the call in progress and has run
    /// longer than `limit`: decided under the lock the thread takes to end a call, so a call
    /// that returns meanwhile is either seen as returned or as abandoned by both sides.
    /// Returns the call abandoned.
    pub fn abandon_if_overrunning(
        &self,
        limit: impl Fn(DriverCall) -> (f64, &'static str),
    ) -> Option<DriverCall> {
        let slot = lock(&self.call);
        let (call, since) = (*slot)?;
        let (limit_s, setting) = limit(call);
        if since.elapsed() <= Duration::from_secs_f64(limit_s) {
            return None;
        }
        self.abandoned.store(true, Ordering::SeqCst);
        drop(slot);
        self.fault(format!(
            "driver `{}` did not return from {call} within {limit_s} s ({setting}); its I/O \
             thread is abandoned",
            self.spec.driver
        ));
        Some(call)
    }

    pub fn is_abandoned(&self) -> bool {
        self.abandoned.load(Ordering::SeqCst)
    }
}

/// How far the last command has come, for the watchdog.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum CommandPhase {
    /// None in force: none yet, or the last was a stop or a halt.
    None,
    /// Sent; whether a reading has shown the device moving since.
    Sent { moved: bool },
    /// It came to rest: after its motion was seen, or after a whole `command_timeout_s` at
    /// rest (a command that found the device already where it stops). A reading taken before
    /// the command took effect is not rest.
    Rested,
}

impl CommandPhase {
    fn after_reading(self, moving: bool, quiet_for_the_timeout: bool) -> CommandPhase {
        match self {
            CommandPhase::Sent { .. } if moving => CommandPhase::Sent { moved: true },
            CommandPhase::Sent { moved } if moved || quiet_for_the_timeout => CommandPhase::Rested,
            other => other,
        }
    }
}

/// How long a device of a lock-step simulation goes without a cycle before it cycles on its
/// own (up to twice this, since its thread looks on its own schedule). A run's steps cycle its devices on the stepping thread ([`DeviceShared::cycle_here`]),
/// and between steps the world stands still, so a cycle of the device's own would only reread
/// it — and hand a consumer of every sample (a filter over the hand's readings) a duplicate
/// whose count would depend on how the threads were scheduled. Only a world nobody steps (a
/// host serving a rig that no run steps yet) is reread, to keep its state coming to monitors.
const LOCK_STEP_IDLE_PERIOD: Duration = Duration::from_secs(1);

/// What a cycle of the I/O loop does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Cycle {
    /// Writes what is pending, reads the device, runs the watchdog.
    Full,
    /// Only writes what is pending: a lock-step step's delivery before the world moves (a
    /// read then would only repeat the last step's state).
    Deliver,
}

/// The driver failed, or its thread was given up on: the loop ends.
struct Ended;

/// What a device's I/O loop keeps from cycle to cycle: the open driver, and what the reading
/// checks and the watchdog remember. It lives in [`DeviceShared`] behind a lock, so that a
/// lock-step step can run a cycle on its own thread; one cycle runs at a time, on whichever
/// thread.
pub(crate) struct DeviceLoop {
    driver: DriverInstance,
    info: &'static DriverInfo,
    description: DeviceDescription,
    /// The watchdog's `command_timeout_s`.
    timeout: Duration,
    /// When the loop started: the watchdog's quiet time of a device never commanded.
    started: Instant,
    /// The host's number of the newest sample queued.
    sequence: u64,
    /// The last sample's device number and time: the next must come after both.
    last_from_device: Option<(u64, u64)>,
    readings: Vec<tendon_plugin_api::Reading>,
    /// Whether the watchdog has already stopped the current motion.
    tripped: bool,
    /// Where the last command is (the keep-alive contract in `transport/README.md`): a hand
    /// whose command has come to rest holds its grasp, and its fingers moving on after that
    /// (the object slipped, or was taken) are left alone.
    command: CommandPhase,
    holds_at_rest: bool,
}

impl DeviceLoop {
    /// Opens, describes and starts the driver, and narrows the envelope to what it describes;
    /// `None` if any of it failed (the device is faulted and, if it opened, brought to its
    /// safe state and closed).
    fn open(shared: &DeviceShared, info: &'static DriverInfo) -> Option<DeviceLoop> {
        let io = DeviceIo {
            shared,
            driver_name: &info.name,
        };
        let mut driver = io.call(DriverCall::Open, || {
            DriverInstance::open(info, &shared.spec.config.text)
        })?;
        let _ = shared.emergency.set(driver.emergency_line());
        let Some(description) = io.call(DriverCall::Describe, || driver.describe()) else {
            io.fail_safe(driver);
            return None;
        };
        let problem = match description.problem() {
            Some(problem) => Some(format!(
                "driver `{}` describes its device inconsistently: {problem}",
                info.name
            )),
            None if shared.spec.rate_hz > description.rates.max_hz => Some(format!(
                "rate_hz {} is faster than the device's maximum rate, {} Hz",
                shared.spec.rate_hz, description.rates.max_hz
            )),
            None if shared.spec.kind.takes_commands() => {
                match SafetyEnvelope::within(&shared.spec.limits, &description) {
                    Ok(mut envelope) => {
                        envelope.set_device_period(1.0 / shared.spec.rate_hz);
                        *lock(&shared.envelope) = envelope;
                        None
                    }
                    Err(message) => Some(format!("driver `{}`: {message}", info.name)),
                }
            }
            None => None,
        };
        if let Some(problem) = problem {
            shared.fault(problem);
            io.fail_safe(driver);
            return None;
        }
        if shared.spec.queue_depth.is_none() {
            lock(&shared.samples).set_depth(default_queue_depth(
                shared.spec.rate_hz,
                description.rates.sample_hz,
            ));
        }
        *lock(&shared.description) = Some(description.clone());
        if io.call(DriverCall::Start, || driver.start()).is_none() {
            io.fail_safe(driver);
            return None;
        }
        Some(DeviceLoop {
            driver,
            info,
            description,
            timeout: Duration::from_secs_f64(shared.spec.watchdog.command_timeout_s),
            started: Instant::now(),
            sequence: 0,
            last_from_device: None,
            readings: Vec::new(),
            tripped: false,
            command: CommandPhase::None,
            holds_at_rest: shared.spec.kind == DeviceKind::Hand,
        })
    }

    /// One cycle: handle a requested halt or write the pending command (if any) and the side
    /// commands; for a [`Cycle::Full`], read the samples the device took since the last
    /// cycle, check and queue them, and run the watchdog.
    fn cycle(&mut self, shared: &DeviceShared, what: Cycle) -> Result<(), Ended> {
        let requests = shared.requests.load(Ordering::SeqCst);
        self.write_pending(shared)?;
        let moving = match what {
            Cycle::Full => Some(self.read(shared)?),
            Cycle::Deliver => None,
        };
        shared.readings_in(self.sequence);
        shared.served.store(requests, Ordering::SeqCst);
        if moving.is_some() {
            shared.cycles_completed.fetch_add(1, Ordering::SeqCst);
        }
        shared.notify_progress();
        let Some(moving) = moving else {
            return Ok(());
        };
        if let Some(signal) = shared.reading_signal.get() {
            // Full means a wake is already pending: one is enough.
            let _ = signal.try_send(());
        }
        self.watch(shared, moving)
    }

    fn io<'a>(&self, shared: &'a DeviceShared) -> DeviceIo<'a> {
        DeviceIo {
            shared,
            driver_name: &self.info.name,
        }
    }

    /// Takes the pending halt, setpoint and side commands, and writes them.
    fn write_pending(&mut self, shared: &DeviceShared) -> Result<(), Ended> {
        let io = self.io(shared);
        let (halt, side, pending) = shared.take_pending();
        if let Some(reason) = halt {
            // A halt overrides any pending command.
            io.call(DriverCall::Stop, || self.driver.stop())
                .ok_or(Ended)?;
            // Still watched: a device that keeps moving after its stop is stopped again, and
            // the stop is recorded.
            self.tripped = false;
            self.command = CommandPhase::None;
            shared.restart_quiet_clock();
            shared.set_status(DeviceStatus::SafeStopped(reason));
        } else if let Some(Posted {
            command: sent,
            on_refusal,
            ..
        }) = pending
        {
            // Every stop, commanded or not, goes through the driver's one safe-state routine.
            let done = if sent.is_stop() {
                io.call(DriverCall::Stop, || self.driver.stop())
                    .map(|()| Written::Taken)
            } else {
                io.write(|| self.driver.write(&sent))
            };
            match done.ok_or(Ended)? {
                // The device did not take the command: nothing about its motion changed.
                Written::Refused(reason) => {
                    tracing::warn!(device = %shared.spec.name, %reason, "command refused by the driver");
                    shared.end_stream();
                    // Its motion never started: the watchdog waits for nothing.
                    shared.runs_for_us.store(0, Ordering::SeqCst);
                    if let Some(reply) = on_refusal {
                        reply(reason);
                    }
                }
                Written::DeviceFault { code, message } => {
                    self.command = CommandPhase::None;
                    if !io.hold_in_fault(&mut self.driver, code, message, on_refusal) {
                        return Err(Ended);
                    }
                }
                Written::Taken => {
                    self.tripped = false;
                    // After a stop the device must stay still: no grasp is held by a stop.
                    self.command = if sent.is_stop() {
                        CommandPhase::None
                    } else {
                        CommandPhase::Sent { moved: false }
                    };
                    let mut status = lock(&shared.status);
                    if matches!(*status, DeviceStatus::SafeStopped(_)) {
                        *status = DeviceStatus::Running;
                    }
                }
            }
        }
        for Posted {
            command: sent,
            on_refusal,
            ..
        } in side
        {
            match io.write(|| self.driver.write(&sent)).ok_or(Ended)? {
                Written::Taken => {
                    let mut status = lock(&shared.status);
                    if sent == DeviceCommand::ResetFault
                        && matches!(*status, DeviceStatus::DeviceFault { .. })
                    {
                        *status = DeviceStatus::Running;
                    }
                }
                Written::Refused(reason) => {
                    if let Some(reply) = on_refusal {
                        reply(reason);
                    }
                }
                Written::DeviceFault { code, message } => {
                    self.command = CommandPhase::None;
                    if !io.hold_in_fault(&mut self.driver, code, message, on_refusal) {
                        return Err(Ended);
                    }
                }
            }
        }
        Ok(())
    }

    /// Reads the device, checks the samples and queues them; returns whether the newest says
    /// the device moves (a sensor never does).
    fn read(&mut self, shared: &DeviceShared) -> Result<bool, Ended> {
        let io = self.io(shared);
        self.readings.clear();
        let read = io
            .run(DriverCall::Read, || self.driver.read(&mut self.readings))
            .ok_or(Ended)?;
        match read {
            Ok(()) => {}
            // The device still answers, and reports a fault it can be reset from: held in
            // its safe state, this cycle without a reading.
            Err(CallFailure::Recoverable { code, message }) => {
                self.readings.clear();
                self.command = CommandPhase::None;
                if !io.hold_in_fault(&mut self.driver, code, message, None) {
                    return Err(Ended);
                }
            }
            Err(failure) => {
                io.faulting::<()>(DriverCall::Read, Err(failure));
                return Err(Ended);
            }
        }
        let in_fault = matches!(shared.status(), DeviceStatus::DeviceFault { .. });
        let checked = check_readings(
            &self.readings,
            &self.description,
            shared.spec.kind,
            in_fault,
            &mut self.last_from_device,
        );
        let lost = match checked {
            Ok(lost) => lost,
            Err(problem) => {
                shared.fault(format!("driver `{}` {problem}", self.info.name));
                return Err(Ended);
            }
        };
        if lost > 0 {
            shared.device_lost.fetch_add(lost, Ordering::SeqCst);
        }
        let moving = self.readings.last().is_some_and(|r| r.state.is_moving());
        let received = Instant::now();
        let mut queue = lock(&shared.samples);
        for reading in self.readings.drain(..) {
            self.sequence += 1;
            queue.push(StateSample {
                received,
                sequence: self.sequence,
                device_time_ns: reading.device_time_ns,
                device_sequence: reading.device_sequence,
                status: reading.status,
                state: reading.state,
            });
        }
        Ok(moving)
    }

    /// The watchdog: a device still moving a whole `command_timeout_s` after its last
    /// command (beyond the time that command runs) is brought to its safe state.
    fn watch(&mut self, shared: &DeviceShared, moving: bool) -> Result<(), Ended> {
        let quiet = shared.quiet_for(self.started);
        self.command = self.command.after_reading(moving, quiet >= self.timeout);
        let holding = self.holds_at_rest && self.command == CommandPhase::Rested;
        if !moving || self.tripped || holding || quiet <= self.timeout {
            return Ok(());
        }
        self.io(shared)
            .call(DriverCall::Stop, || self.driver.stop())
            .ok_or(Ended)?;
        self.tripped = true;
        shared.end_stream();
        let reason = format!(
            "watchdog: no command for {:.3} s while moving (command_timeout_s {}); brought to \
             its safe state",
            quiet.as_secs_f64(),
            shared.spec.watchdog.command_timeout_s
        );
        tracing::warn!(device = %shared.spec.name, %reason);
        lock(&shared.watchdog_stops).push(reason.clone());
        shared.set_status(DeviceStatus::SafeStopped(reason));
        Ok(())
    }

    /// Brings the device to its safe state and closes the driver: the host is shutting down.
    fn shut_down(mut self, shared: &DeviceShared) {
        let io = self.io(shared);
        let Some(stopped) = io.run(DriverCall::Stop, || self.driver.stop()) else {
            // Given up on during the stop: the driver is left alone, never closed (its
            // emergency stop may be in use).
            std::mem::forget(self);
            return;
        };
        io.faulting(DriverCall::Stop, stopped);
        shared.set_status(DeviceStatus::Stopped);
        let driver = self.driver;
        io.call(DriverCall::Close, || {
            drop(driver);
            Ok(())
        });
    }
}

/// The device's I/O thread: opens the device, cycles it at the rig's rate (or when a
/// lock-step wait or a halt wakes it), and shuts it down when told to stop; returns early if
/// the device faults.
pub(crate) fn run_device(shared: Arc<DeviceShared>, info: &'static DriverInfo, stop: Receiver<()>) {
    crate::runtime::clock::wake_on_time();
    let Some(device_loop) = DeviceLoop::open(&shared, info) else {
        return;
    };
    *lock(&shared.cycler) = Some(device_loop);
    shared.set_status(DeviceStatus::Running);
    let period = Duration::from_secs_f64(1.0 / shared.spec.rate_hz);
    let mut next_cycle = Instant::now();
    loop {
        if !shared.cycle_here(Cycle::Full) {
            return;
        }
        let mut seen = shared.cycles_completed.load(Ordering::SeqCst);
        loop {
            // A device of a lock-step simulation is cycled by the steps; on its own it cycles
            // only when they stop coming (see `LOCK_STEP_IDLE_PERIOD`).
            let lock_step = shared.sim_clock.get().is_some();
            next_cycle += if lock_step {
                period.max(LOCK_STEP_IDLE_PERIOD)
            } else {
                period
            };
            let now = Instant::now();
            if next_cycle < now {
                // Overran a period: skip the missed cycles rather than burst to catch up.
                next_cycle = now;
            }
            crossbeam_channel::select! {
                // The host dropped its sender, or sent: shut down.
                recv(stop) -> _ => {
                    // After any cycle a step is running; not at all if that step's thread
                    // was given up on (it is blocked in the driver).
                    if let Some(device_loop) = shared.lock_loop().and_then(|mut slot| slot.take())
                    {
                        device_loop.shut_down(&shared);
                    }
                    return;
                }
                // A halt or a lock-step wait wants a cycle now.
                recv(shared.wake_rx) -> _ => {
                    next_cycle = Instant::now();
                    break;
                }
                default(next_cycle - now) => {}
            }
            // A step cycled the device since: its next cycle of its own waits again.
            let completed = shared.cycles_completed.load(Ordering::SeqCst);
            if !lock_step || completed == seen {
                break;
            }
            seen = completed;
        }
    }
}

/// Checks one cycle's `readings` against the device's description and the reading contract
/// (see `Driver::read`): the device's kind and shape, at least one sample from a device that
/// takes commands (unless it is held in a device fault), device numbers that increase and
/// device times that never go back.
/// `last` is the previous sample's (device sequence, device time), updated. Returns how many
/// samples the device numbered but never delivered; the error completes "driver `x` …".
fn check_readings(
    readings: &[tendon_plugin_api::Reading],
    description: &DeviceDescription,
    kind: DeviceKind,
    in_fault: bool,
    last: &mut Option<(u64, u64)>,
) -> Result<u64, String> {
    if readings.is_empty() && kind.takes_commands() && !in_fault {
        return Err(format!(
            "returned no reading: a {kind} reports its state every cycle (the watchdog and the \
             envelope work from it)"
        ));
    }
    let mut lost = 0;
    for reading in readings {
        if reading.state.kind() != kind {
            return Err(format!(
                "returned a state of kind {} for a device of kind {kind}",
                reading.state.kind()
            ));
        }
        if let Some(problem) = super::reading::problem(&reading.state, description) {
            return Err(format!(
                "returned a reading its description rules out: {problem}"
            ));
        }
        let (sequence, time) = (reading.device_sequence, reading.device_time_ns);
        if let Some((last_sequence, last_time)) = *last {
            if sequence <= last_sequence {
                return Err(format!(
                    "returned a sample numbered {sequence} after one numbered {last_sequence}: \
                     a driver delivers each sample once, oldest first"
                ));
            }
            if time < last_time {
                return Err(format!(
                    "returned a sample taken at {time} ns after one taken at {last_time} ns: a \
                     device's clock never goes back"
                ));
            }
            lost += sequence - last_sequence - 1;
        }
        *last = Some((sequence, time));
    }
    Ok(lost)
}

/// At most this many sensor commands and resets wait for a device; each cycle writes all
/// that wait, in order.
const SIDE_COMMANDS_PENDING: usize = 32;

/// Commands that move nothing — sensor commands, an arm's payload, fault resets: not
/// setpoints, so they neither replace one nor feed the watchdog (see `DeviceShared::side`).
fn is_side_command(command: &DeviceCommand) -> bool {
    matches!(
        command,
        DeviceCommand::Sensor(_)
            | DeviceCommand::Arm(ArmCommand::SetPayload { .. })
            | DeviceCommand::ResetFault
    )
}

/// How a `write` ended, when the device loop goes on.
enum Written {
    Taken,
    /// The driver refused this one command (the reason, for its sender).
    Refused(String),
    /// The device reported a fault it can be reset from.
    DeviceFault {
        code: Option<u32>,
        message: String,
    },
}

/// Runs driver calls on the thread running the cycle, recording them for the supervisor.
struct DeviceIo<'a> {
    shared: &'a DeviceShared,
    driver_name: &'a str,
}

impl DeviceIo<'_> {
    /// Runs `write`: how it ended, or `None` as [`DeviceIo::call`] (a fault: the loop ends).
    fn write(&self, write: impl FnOnce() -> Result<(), CallFailure>) -> Option<Written> {
        match self.run(DriverCall::Write, write)? {
            Err(CallFailure::Rejected(message)) => Some(Written::Refused(format!(
                "driver `{}` refused the command: {message}",
                self.driver_name
            ))),
            Err(CallFailure::Recoverable { code, message }) => {
                Some(Written::DeviceFault { code, message })
            }
            result => self
                .faulting(DriverCall::Write, result)
                .map(|()| Written::Taken),
        }
    }

    /// Holds the device in the recoverable fault it reported: its status says so, any servo
    /// stream ends, and the driver's stop brings it to its safe state; then the sender of the
    /// command that met the fault, if any, is told (after the stop: the reply may wait on the
    /// network). False if the loop must end (the stop failed).
    fn hold_in_fault(
        &self,
        driver: &mut DriverInstance,
        code: Option<u32>,
        message: String,
        sender: Option<RefusalReply>,
    ) -> bool {
        self.shared.device_fault(code, message.clone());
        self.shared.end_stream();
        self.shared.runs_for_us.store(0, Ordering::SeqCst);
        let stopped = self.call(DriverCall::Stop, || driver.stop()).is_some();
        if let Some(reply) = sender {
            reply(format!("the device reported a fault: {message}"));
        }
        stopped
    }

    /// Runs `call`, recorded for the supervisor; `None` if the supervisor gave up on this
    /// thread meanwhile.
    fn run<T>(
        &self,
        which: DriverCall,
        call: impl FnOnce() -> Result<T, CallFailure>,
    ) -> Option<Result<T, CallFailure>> {
        *lock(&self.shared.call) = Some((which, Instant::now()));
        let result = call();
        // Ending the call and reading `abandoned` under one lock: the supervisor decides under
        // it too (`abandon_if_overrunning`).
        let abandoned = {
            let mut slot = lock(&self.shared.call);
            *slot = None;
            self.shared.is_abandoned()
        };
        if abandoned {
            // The supervisor gave up on this thread: whatever the call produced (even a new
            // driver) is left alone.
            std::mem::forget(result);
            return None;
        }
        Some(result)
    }

    /// Runs `call`, turning a failure into a fault with the driver's message. `None` means
    /// the loop must end: the call failed, or the supervisor gave up on this thread meanwhile.
    fn call<T>(
        &self,
        which: DriverCall,
        call: impl FnOnce() -> Result<T, CallFailure>,
    ) -> Option<T> {
        let result = self.run(which, call)?;
        self.faulting(which, result)
    }

    /// A call's result, its failure turned into a fault.
    fn faulting<T>(&self, which: DriverCall, result: Result<T, CallFailure>) -> Option<T> {
        match result {
            Ok(value) => Some(value),
            Err(failure) => {
                let name = self.driver_name;
                self.shared.fault(match failure {
                    CallFailure::Error(message) => {
                        format!("driver `{name}` reported a fault in {which}: {message}")
                    }
                    CallFailure::Panic(message) => {
                        format!("driver `{name}` panicked in {which}: {message}")
                    }
                    CallFailure::Protocol(message) => {
                        format!("driver `{name}` broke the plugin ABI in {which}: {message}")
                    }
                    CallFailure::Rejected(message) => {
                        format!("driver `{name}` refused {which}: {message}")
                    }
                    CallFailure::Recoverable { code, message } => format!(
                        "driver `{name}` reported a device fault{} in {which}, where none can \
                         be reset from: {message}",
                        code.map(|c| format!(" (code {c})")).unwrap_or_default()
                    ),
                });
                None
            }
        }
    }

    /// After a fault: one more attempt to bring the device to its safe state, then close.
    /// An abandoned thread touches the driver no more.
    fn fail_safe(&self, mut driver: DriverInstance) {
        if self.shared.is_abandoned() {
            std::mem::forget(driver);
            return;
        }
        self.call(DriverCall::Stop, || driver.stop());
        if self.shared.is_abandoned() {
            std::mem::forget(driver);
            return;
        }
        self.call(DriverCall::Close, || {
            drop(driver);
            Ok(())
        });
    }
}
