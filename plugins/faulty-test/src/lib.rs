//! # tendon-plugin-faulty-test
//!
//! Drivers that misbehave on purpose, so the driver host's tests can show that a faulty
//! driver faults only its own device and the host keeps running. Each is a one-joint hand (joint `finger`) that reads
//! normally `healthy_reads` times and then:
//!
//! - `panics-on-read` panics (the glue must catch it on the plugin side);
//! - `hangs-on-read` never returns (the host must notice and abandon the thread);
//! - `faults-on-read` returns a driver error, as a real driver does on a hardware fault.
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
    /// How many reads succeed before the driver misbehaves.
    pub healthy_reads: u32,
}

/// What a faulty driver does once its healthy reads are used up.
trait Misbehaviour {
    const NAME: &'static CStr;
    fn misbehave() -> Result<DeviceState, DriverError>;
}

/// A one-joint hand that reads `healthy_reads` times, then misbehaves as `M` says.
pub struct FaultyHand<M> {
    reads_left: u32,
    misbehaviour: std::marker::PhantomData<fn() -> M>,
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
    const CONFIG_SCHEMA: &'static CStr = c"(healthy_reads: u32)";
    type Config = FaultyConfig;

    fn open(config: FaultyConfig) -> Result<Self, DriverError> {
        Ok(FaultyHand {
            reads_left: config.healthy_reads,
            misbehaviour: std::marker::PhantomData,
        })
    }

    fn start(&mut self) -> Result<(), DriverError> {
        Ok(())
    }

    fn read(&mut self) -> Result<DeviceState, DriverError> {
        if self.reads_left == 0 {
            return M::misbehave();
        }
        self.reads_left -= 1;
        Ok(healthy_state())
    }

    fn write(&mut self, _command: &DeviceCommand) -> Result<(), DriverError> {
        Ok(())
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
    const NAME: &'static CStr = c"panics-on-read";
    fn misbehave() -> Result<DeviceState, DriverError> {
        panic!("simulated bug: finger index out of range");
    }
}

pub struct Hangs;
impl Misbehaviour for Hangs {
    const NAME: &'static CStr = c"hangs-on-read";
    fn misbehave() -> Result<DeviceState, DriverError> {
        loop {
            std::thread::sleep(Duration::from_secs(3600));
        }
    }
}

pub struct Faults;
impl Misbehaviour for Faults {
    const NAME: &'static CStr = c"faults-on-read";
    fn misbehave() -> Result<DeviceState, DriverError> {
        Err(DriverError::new("encoder fault on finger 2 (simulated)"))
    }
}

tendon_plugin_api::export_plugin! {
    name: "tendon-plugin-faulty-test",
    drivers: [FaultyHand<Panics>, FaultyHand<Hangs>, FaultyHand<Faults>],
}
