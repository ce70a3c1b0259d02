//! # tendon-plugin-faulty-test
//!
//! Drivers that misbehave on purpose, so the driver host's tests can show that a faulty
//! driver faults only its own device and the host keeps running. Each is a one-joint hand
//! (joint `finger`) that misbehaves in the call its config's `misbehave_in` names (by default
//! `read`, after `healthy_reads` good reads):
//!
//! - `panicking-hand` panics (the glue must catch it on the plugin side);
//! - `hanging-hand` never returns (the host must notice and abandon the thread);
//! - `faulting-hand` returns a driver error, as a real driver does on a hardware fault;
//! - `rejecting-hand` refuses the command (a transient [`DriverError::rejected`]) and stays
//!   healthy.
//!
//! Each may have an emergency stop (config `emergency`, for the hanging hand's tests): `none`
//! (the default), `stops` (halts, and reports rest 50 ms later), `keeps_moving` (halts, but
//! reports motion for ever), `cannot_tell` (halts, and cannot measure rest) or `hangs` (the
//! halt never returns either).
//!
//! And `slipping-hand` (config `(late_reads, move_reads, rest_reads, slip_reads)`), healthy but
//! moving on its own: after each command it still reports rest for `late_reads` reads (as real
//! hardware reports the last goal's state for a while), moves for `move_reads` reads, rests for
//! `rest_reads` (its finger stopped on contact), then moves again for `slip_reads` (the object slipped) with
//! nobody commanding it, and it does so after a stop too (as a driver that ignores its stop
//! would), so the watchdog's tests can tell a held grasp from a motion after a stop.
//!
//! And `lying-hand` (config `(lie: wrong_kind | wrong_joint_count | not_finite |
//! repeated_sequence | time_goes_back | no_reading)`), healthy until its first command, then
//! reporting readings its description or the reading contract rules out: an arm's state, two
//! joints for its one, a NaN position, a sample numbered like the one before, a sample older
//! than the one before, or no sample at all (a hand reports its state every cycle).
//!
//! And `tripping-hand` (config `(trip_after: u32, code: u32)`), healthy until `trip_after`
//! reads after its first command, then reporting a fault it can be reset from (a protective
//! stop, code `code`) from every read until a `ResetFault`, which clears it; it then trips
//! again `trip_after` reads after its next command.
//!
//! The crate's examples are broken plugins the loader must refuse (no entry point, wrong ABI
//! version, wrong api version). Never put any of this in a real rig.

use std::{
    ffi::CStr,
    sync::{Arc, Mutex},
    time::{Duration, Instant},
};

use serde::Deserialize;
use tendon_plugin_api::{
    DeviceCommand, DeviceDescription, DeviceKind, DeviceState, Driver, DriverError, EffortUnit,
    EmergencyStop, HandState, JointDescription, JointStates, Rates, Reading, ReadingCounter,
};

/// Config of every faulty driver.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultyConfig {
    /// How many reads succeed before the driver misbehaves (when it misbehaves in `read`).
    pub healthy_reads: u32,
    /// Which call misbehaves; `read` unless the config says otherwise.
    #[serde(default)]
    pub misbehave_in: Call,
    /// What its emergency stop does; it has none unless the config says otherwise.
    #[serde(default)]
    pub emergency: Emergency,
}

/// The emergency stops a faulty driver can have (see the crate docs).
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Emergency {
    #[default]
    None,
    Stops,
    KeepsMoving,
    CannotTell,
    Hangs,
}

/// How long a `stops` emergency stop takes to bring the finger to rest.
const COMES_TO_REST: Duration = Duration::from_millis(50);

/// A faulty driver's emergency stop: when it halted, and what it then reports.
struct FaultyStop {
    mode: Emergency,
    halted: Mutex<Option<Instant>>,
}

impl EmergencyStop for FaultyStop {
    fn halt(&self) -> Result<(), DriverError> {
        if self.mode == Emergency::Hangs {
            loop {
                std::thread::sleep(Duration::from_secs(3600));
            }
        }
        let mut halted = self.halted.lock().unwrap_or_else(|p| p.into_inner());
        halted.get_or_insert_with(Instant::now);
        Ok(())
    }

    fn at_rest(&self) -> Result<Option<bool>, DriverError> {
        let halted = *self.halted.lock().unwrap_or_else(|p| p.into_inner());
        Ok(match self.mode {
            Emergency::CannotTell => None,
            Emergency::Stops => Some(halted.is_some_and(|at| at.elapsed() >= COMES_TO_REST)),
            _ => Some(false),
        })
    }
}

/// The driver calls a faulty driver can misbehave in.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Call {
    Open,
    Start,
    #[default]
    Read,
    Write,
}

/// What a faulty driver does instead of its job.
pub trait Misbehaviour {
    const NAME: &'static CStr;
    /// Panics, never returns, or returns the fault to report.
    fn misbehave() -> DriverError;
}

/// A one-joint hand that misbehaves as `M` says, in the call its config names.
pub struct FaultyHand<M> {
    stamps: ReadingCounter,
    reads_left: u32,
    misbehave_in: Call,
    emergency: Emergency,
    misbehaviour: std::marker::PhantomData<fn() -> M>,
}

impl<M: Misbehaviour> FaultyHand<M> {
    fn check(&self, call: Call) -> Result<(), DriverError> {
        if self.misbehave_in == call {
            return Err(M::misbehave());
        }
        Ok(())
    }
}

fn healthy_state() -> DeviceState {
    DeviceState::Hand(HandState {
        joints: JointStates {
            positions: vec![0.0],
            velocities: vec![0.0],
            efforts: vec![0.0],
        },
        sensors: Vec::new(),
        moving: false,
        ..HandState::default()
    })
}

impl<M: Misbehaviour + 'static> Driver for FaultyHand<M> {
    const NAME: &'static CStr = M::NAME;
    const KIND: DeviceKind = DeviceKind::Hand;
    const CONFIG_SCHEMA: &'static CStr = c"(healthy_reads: u32, misbehave_in: open | start | read | write, emergency: none | stops | keeps_moving | cannot_tell | hangs)";
    type Config = FaultyConfig;

    fn open(config: FaultyConfig) -> Result<Self, DriverError> {
        let hand = FaultyHand {
            stamps: ReadingCounter::default(),
            reads_left: config.healthy_reads,
            misbehave_in: config.misbehave_in,
            emergency: config.emergency,
            misbehaviour: std::marker::PhantomData,
        };
        hand.check(Call::Open)?;
        Ok(hand)
    }

    fn start(&mut self) -> Result<(), DriverError> {
        self.check(Call::Start)
    }

    fn read(&mut self, readings: &mut Vec<Reading>) -> Result<(), DriverError> {
        if self.reads_left == 0 {
            self.check(Call::Read)?;
        }
        self.reads_left = self.reads_left.saturating_sub(1);
        readings.push(self.stamps.now(healthy_state()));
        Ok(())
    }

    fn write(&mut self, _command: &DeviceCommand) -> Result<(), DriverError> {
        self.check(Call::Write)
    }

    fn stop(&mut self) -> Result<(), DriverError> {
        Ok(())
    }

    fn describe(&self) -> DeviceDescription {
        one_joint_hand(M::NAME)
    }

    fn emergency_stop(&self) -> Option<Arc<dyn EmergencyStop>> {
        (self.emergency != Emergency::None).then(|| {
            Arc::new(FaultyStop {
                mode: self.emergency,
                halted: Mutex::new(None),
            }) as Arc<dyn EmergencyStop>
        })
    }
}

/// What every driver of this plugin is: a one-joint hand.
fn one_joint_hand(model: &CStr) -> DeviceDescription {
    DeviceDescription {
        kind: DeviceKind::Hand,
        model: model.to_string_lossy().into_owned(),
        joints: vec![JointDescription {
            name: "finger".to_string(),
            min_position: 0.0,
            max_position: 1.0,
            max_velocity: 1.0,
            max_acceleration: 0.0,
            max_effort: 1.0,
            effort_unit: EffortUnit::Newton,
            role: tendon_plugin_api::JointRole::Flexion,
        }],
        fingers: Vec::new(),
        sensors: Vec::new(),
        rates: Rates {
            default_hz: 100.0,
            max_hz: 1000.0,
            sample_hz: None,
        },
        kinematics: None,
        open_envelope: Vec::new(),
        linkage: Vec::new(),
        grasp_modes: Vec::new(),
        needs_activation: false,
    }
}

pub struct Panics;
impl Misbehaviour for Panics {
    const NAME: &'static CStr = c"panicking-hand";
    fn misbehave() -> DriverError {
        panic!("simulated bug: finger index out of range");
    }
}

pub struct Hangs;
impl Misbehaviour for Hangs {
    const NAME: &'static CStr = c"hanging-hand";
    fn misbehave() -> DriverError {
        loop {
            std::thread::sleep(Duration::from_secs(3600));
        }
    }
}

pub struct Faults;
impl Misbehaviour for Faults {
    const NAME: &'static CStr = c"faulting-hand";
    fn misbehave() -> DriverError {
        DriverError::new("encoder fault on finger 2 (simulated)")
    }
}

pub struct Rejects;
impl Misbehaviour for Rejects {
    const NAME: &'static CStr = c"rejecting-hand";
    fn misbehave() -> DriverError {
        DriverError::rejected("the hand is not activated (simulated): send activation first")
    }
}

/// Config of `slipping-hand`: how many reads each phase after a command lasts.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlipConfig {
    #[serde(default)]
    pub late_reads: u32,
    pub move_reads: u32,
    pub rest_reads: u32,
    pub slip_reads: u32,
}

/// A hand that moves, rests on contact, then moves on by itself (see the crate docs).
pub struct SlippingHand {
    config: SlipConfig,
    /// Reads since the last command or stop; `None` before the first.
    reads: Option<u32>,
    stamps: ReadingCounter,
}

impl Driver for SlippingHand {
    const NAME: &'static CStr = c"slipping-hand";
    const KIND: DeviceKind = DeviceKind::Hand;
    const CONFIG_SCHEMA: &'static CStr =
        c"(late_reads: u32, move_reads: u32, rest_reads: u32, slip_reads: u32)";
    type Config = SlipConfig;

    fn open(config: SlipConfig) -> Result<Self, DriverError> {
        Ok(SlippingHand {
            config,
            reads: None,
            stamps: ReadingCounter::default(),
        })
    }

    fn start(&mut self) -> Result<(), DriverError> {
        Ok(())
    }

    fn read(&mut self, readings: &mut Vec<Reading>) -> Result<(), DriverError> {
        let c = &self.config;
        let moving = match self.reads {
            None => false,
            Some(n) => n.checked_sub(c.late_reads).is_some_and(|n| {
                n < c.move_reads
                    || (c.move_reads + c.rest_reads..c.move_reads + c.rest_reads + c.slip_reads)
                        .contains(&n)
            }),
        };
        self.reads = self.reads.map(|n| n.saturating_add(1));
        let DeviceState::Hand(mut state) = healthy_state() else {
            unreachable!("healthy_state is a hand's")
        };
        state.moving = moving;
        readings.push(self.stamps.now(DeviceState::Hand(state)));
        Ok(())
    }

    fn write(&mut self, _command: &DeviceCommand) -> Result<(), DriverError> {
        self.reads = Some(0);
        Ok(())
    }

    fn stop(&mut self) -> Result<(), DriverError> {
        self.reads = Some(0);
        Ok(())
    }

    fn describe(&self) -> DeviceDescription {
        one_joint_hand(Self::NAME)
    }
}

/// Config of `lying-hand`: how its readings lie once it has been commanded.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LieConfig {
    pub lie: Lie,
}

/// The lies a `lying-hand` tells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Lie {
    WrongKind,
    WrongJointCount,
    NotFinite,
    RepeatedSequence,
    TimeGoesBack,
    NoReading,
}

/// A hand whose readings lie after its first command (see the crate docs).
pub struct LyingHand {
    lie: Lie,
    commanded: bool,
    stamps: ReadingCounter,
}

impl Driver for LyingHand {
    const NAME: &'static CStr = c"lying-hand";
    const KIND: DeviceKind = DeviceKind::Hand;
    const CONFIG_SCHEMA: &'static CStr = c"(lie: wrong_kind | wrong_joint_count | not_finite | repeated_sequence | time_goes_back | no_reading)";
    type Config = LieConfig;

    fn open(config: LieConfig) -> Result<Self, DriverError> {
        Ok(LyingHand {
            lie: config.lie,
            commanded: false,
            stamps: ReadingCounter::default(),
        })
    }

    fn start(&mut self) -> Result<(), DriverError> {
        Ok(())
    }

    fn read(&mut self, readings: &mut Vec<Reading>) -> Result<(), DriverError> {
        let DeviceState::Hand(mut hand) = healthy_state() else {
            unreachable!("healthy_state is a hand's")
        };
        let honest = self.stamps.now(DeviceState::Hand(hand.clone()));
        if !self.commanded {
            readings.push(honest);
            return Ok(());
        }
        let lie = match self.lie {
            Lie::WrongKind => Reading {
                state: DeviceState::Arm(tendon_plugin_api::ArmState {
                    joints: hand.joints,
                    tool: None,
                    moving: false,
                }),
                ..honest
            },
            Lie::WrongJointCount => {
                hand.joints.positions.push(0.0);
                Reading {
                    state: DeviceState::Hand(hand),
                    ..honest
                }
            }
            Lie::NotFinite => {
                hand.joints.positions[0] = f64::NAN;
                Reading {
                    state: DeviceState::Hand(hand),
                    ..honest
                }
            }
            Lie::RepeatedSequence => Reading {
                device_sequence: honest.device_sequence - 1,
                ..honest
            },
            Lie::TimeGoesBack => Reading {
                device_time_ns: 0,
                ..honest
            },
            Lie::NoReading => return Ok(()),
        };
        readings.push(lie);
        Ok(())
    }

    fn write(&mut self, _command: &DeviceCommand) -> Result<(), DriverError> {
        self.commanded = true;
        Ok(())
    }

    fn stop(&mut self) -> Result<(), DriverError> {
        Ok(())
    }

    fn describe(&self) -> DeviceDescription {
        one_joint_hand(Self::NAME)
    }
}

/// Config of `tripping-hand`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TripConfig {
    pub trip_after: u32,
    pub code: u32,
}

/// A hand that reports a recoverable fault after its commands (see the crate docs).
pub struct TrippingHand {
    config: TripConfig,
    /// Reads since the last command, while one is pending a trip.
    reads: Option<u32>,
    tripped: bool,
    stamps: ReadingCounter,
}

impl Driver for TrippingHand {
    const NAME: &'static CStr = c"tripping-hand";
    const KIND: DeviceKind = DeviceKind::Hand;
    const CONFIG_SCHEMA: &'static CStr = c"(trip_after: u32, code: u32)";
    type Config = TripConfig;

    fn open(config: TripConfig) -> Result<Self, DriverError> {
        Ok(TrippingHand {
            config,
            reads: None,
            tripped: false,
            stamps: ReadingCounter::default(),
        })
    }

    fn start(&mut self) -> Result<(), DriverError> {
        Ok(())
    }

    fn read(&mut self, readings: &mut Vec<Reading>) -> Result<(), DriverError> {
        if let Some(n) = self.reads {
            if n >= self.config.trip_after {
                self.tripped = true;
                self.reads = None;
            } else {
                self.reads = Some(n + 1);
            }
        }
        if self.tripped {
            return Err(DriverError::recoverable(
                Some(self.config.code),
                "protective stop: the finger met more than its force limit",
            ));
        }
        readings.push(self.stamps.now(healthy_state()));
        Ok(())
    }

    fn write(&mut self, command: &DeviceCommand) -> Result<(), DriverError> {
        match command {
            DeviceCommand::ResetFault => self.tripped = false,
            _ => self.reads = Some(0),
        }
        Ok(())
    }

    fn stop(&mut self) -> Result<(), DriverError> {
        Ok(())
    }

    fn describe(&self) -> DeviceDescription {
        one_joint_hand(Self::NAME)
    }
}

tendon_plugin_api::export_plugin! {
    name: "tendon-plugin-faulty-test",
    drivers: [
        FaultyHand<Panics>,
        FaultyHand<Hangs>,
        FaultyHand<Faults>,
        FaultyHand<Rejects>,
        SlippingHand,
        LyingHand,
        TrippingHand,
    ],
}
