//! # tendon-plugin-faulty-test
//!
//! Drivers that misbehave on purpose, so the driver host's tests can show that a faulty
//! driver faults only its own device and the host keeps running. Each is a one-joint hand
//! (joint `finger`) that misbehaves in the call its config's `misbehave_in` names (by default
//! `read`, after `healthy_reads` good reads):
//!
//! - `panicking-hand` panics (the glue must catch it on the plugin side);
//! - `hanging-hand` never returns (the host must notice and abandon the thread);
//! - `faulting-hand` returns a driver error, as a real driver does on a hardware fault.
//!
//! The crate's examples are broken plugins the loader must refuse (no entry point, wrong ABI
//! version, wrong api version). Never put any of this in a real rig.

use std::{ffi::CStr, time::Duration};

use serde::Deserialize;
use tendon_plugin_api::{
    DeviceCommand, DeviceDescription, DeviceKind, DeviceState, Driver, DriverError, HandState,
    JointDescription, JointStates, Rates,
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
    reads_left: u32,
    misbehave_in: Call,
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
    })
}

impl<M: Misbehaviour + 'static> Driver for FaultyHand<M> {
    const NAME: &'static CStr = M::NAME;
    const KIND: DeviceKind = DeviceKind::Hand;
    const CONFIG_SCHEMA: &'static CStr =
        c"(healthy_reads: u32, misbehave_in: open | start | read | write)";
    type Config = FaultyConfig;

    fn open(config: FaultyConfig) -> Result<Self, DriverError> {
        let hand = FaultyHand {
            reads_left: config.healthy_reads,
            misbehave_in: config.misbehave_in,
            misbehaviour: std::marker::PhantomData,
        };
        hand.check(Call::Open)?;
        Ok(hand)
    }

    fn start(&mut self) -> Result<(), DriverError> {
        self.check(Call::Start)
    }

    fn read(&mut self) -> Result<DeviceState, DriverError> {
        if self.reads_left == 0 {
            self.check(Call::Read)?;
        }
        self.reads_left = self.reads_left.saturating_sub(1);
        Ok(healthy_state())
    }

    fn write(&mut self, _command: &DeviceCommand) -> Result<(), DriverError> {
        self.check(Call::Write)
    }

    fn stop(&mut self) -> Result<(), DriverError> {
        Ok(())
    }

    fn describe(&self) -> DeviceDescription {
        DeviceDescription {
            kind: DeviceKind::Hand,
            model: M::NAME.to_string_lossy().into_owned(),
            joints: vec![JointDescription {
                name: "finger".to_string(),
                min_position: 0.0,
                max_position: 1.0,
                max_velocity: 1.0,
                max_effort: 1.0,
            }],
            fingers: Vec::new(),
            sensors: Vec::new(),
            rates: Rates {
                default_hz: 100.0,
                max_hz: 1000.0,
            },
        }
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

tendon_plugin_api::export_plugin! {
    name: "tendon-plugin-faulty-test",
    drivers: [FaultyHand<Panics>, FaultyHand<Hangs>, FaultyHand<Faults>],
}
