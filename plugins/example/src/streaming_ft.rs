//! A simulated force/torque sensor that streams faster than it is read, as an ATI Net F/T's
//! RDT stream does (up to 7 kHz), and may lose samples on the way, as UDP does.
//!
//! The example of a batched driver: each `read` delivers every sample the device took since
//! the last one, numbered and dated by the device, and a sample lost on the way shows as a
//! jump in the device's numbers, which the host counts.

use std::time::Instant;

use serde::Deserialize;
use tendon_plugin_api::{
    CellLayout, DeviceCommand, DeviceDescription, DeviceKind, DeviceState, Driver, DriverError,
    Rates, Reading, SensorCommand, SensorLayout, Wrench,
};

/// The rig file's `config: (...)` for `streaming-ft`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StreamingFtConfig {
    /// How often the sensor takes a sample (Hz).
    pub sample_hz: f64,
    /// Loses every `lose_every`-th sample on the way (a lossy link), if set.
    #[serde(default)]
    pub lose_every: Option<u64>,
    /// How many samples the receive buffer holds (a socket's buffer): samples beyond it,
    /// when reads fall behind, are lost. 1024 unless set.
    #[serde(default)]
    pub buffer: Option<u64>,
}

/// A simulated streaming F/T sensor. Its wrench is a function of the sample's number, so a
/// reader can check that each sample is the one its number says: force x is the number in
/// mN, force z a 50 Hz sine of the device time. A tare (`SensorCommand::Tare`) subtracts the
/// last sample the driver delivered before it from every later one, as a Net F/T's bias
/// does.
pub struct StreamingFt {
    config: StreamingFtConfig,
    started: Option<Instant>,
    /// The number of the next sample the device will send.
    next: u64,
    /// The wrench taken as zero, if tared.
    bias: Option<Wrench>,
}

/// The wrench of sample `number`, taken at `time_s` (see [`StreamingFt`]).
pub fn streamed_wrench(number: u64, time_s: f64) -> Wrench {
    Wrench {
        force: [
            number as f64 * 1e-3,
            0.0,
            (2.0 * std::f64::consts::PI * 50.0 * time_s).sin(),
        ],
        torque: [0.0; 3],
    }
}

impl Driver for StreamingFt {
    const NAME: &'static std::ffi::CStr = c"streaming-ft";
    const KIND: DeviceKind = DeviceKind::Wrench;
    const CONFIG_SCHEMA: &'static std::ffi::CStr =
        c"(sample_hz: f64, lose_every: Option<u64>, buffer: Option<u64>)";
    type Config = StreamingFtConfig;

    fn open(config: StreamingFtConfig) -> Result<Self, DriverError> {
        if !(config.sample_hz > 0.0 && config.sample_hz <= 100_000.0) {
            return Err(DriverError::new(format!(
                "sample_hz must be above 0 and at most 100000, not {}",
                config.sample_hz
            )));
        }
        if config.lose_every == Some(0) || config.buffer == Some(0) {
            return Err(DriverError::new("lose_every and buffer must be at least 1"));
        }
        Ok(StreamingFt {
            config,
            started: None,
            next: 1,
            bias: None,
        })
    }

    fn start(&mut self) -> Result<(), DriverError> {
        self.started = Some(Instant::now());
        self.next = 1;
        Ok(())
    }

    fn read(&mut self, readings: &mut Vec<Reading>) -> Result<(), DriverError> {
        let started = self
            .started
            .ok_or_else(|| DriverError::new("read before start"))?;
        let period_s = 1.0 / self.config.sample_hz;
        // Samples 1..=sent have left the device by now.
        let sent = (started.elapsed().as_secs_f64() * self.config.sample_hz) as u64;
        // Those the buffer could not hold were overwritten before this read.
        let buffer = self.config.buffer.unwrap_or(1024);
        self.next = self.next.max((sent + 1).saturating_sub(buffer));
        for number in self.next..=sent {
            if self.config.lose_every.is_some_and(|n| number % n == 0) {
                continue;
            }
            let time_s = number as f64 * period_s;
            let mut wrench = streamed_wrench(number, time_s);
            if let Some(bias) = self.bias {
                for i in 0..3 {
                    wrench.force[i] -= bias.force[i];
                    wrench.torque[i] -= bias.torque[i];
                }
            }
            readings.push(Reading::new(
                DeviceState::Wrench(wrench),
                (time_s * 1e9) as u64,
                number,
            ));
        }
        self.next = self.next.max(sent + 1);
        Ok(())
    }

    fn write(&mut self, command: &DeviceCommand) -> Result<(), DriverError> {
        match command {
            DeviceCommand::Sensor(SensorCommand::Tare) => {
                // The last sample delivered is the zero.
                let last = self.next.saturating_sub(1);
                let period_s = 1.0 / self.config.sample_hz;
                self.bias = Some(streamed_wrench(last, last as f64 * period_s));
                Ok(())
            }
            DeviceCommand::Sensor(SensorCommand::ClearTare) => {
                self.bias = None;
                Ok(())
            }
            DeviceCommand::Sensor(SensorCommand::SelectCalibration(n)) => Err(
                DriverError::rejected(format!("streaming-ft has one calibration (0), not {n}")),
            ),
            other => Err(DriverError::new(format!(
                "streaming-ft takes sensor commands only (got a {} command)",
                other.kind_name()
            ))),
        }
    }

    fn stop(&mut self) -> Result<(), DriverError> {
        Ok(())
    }

    fn describe(&self) -> DeviceDescription {
        DeviceDescription {
            kind: DeviceKind::Wrench,
            model: "streaming-ft".into(),
            joints: Vec::new(),
            fingers: Vec::new(),
            sensors: vec![SensorLayout {
                name: "ft".into(),
                mounted_on: "wrist".into(),
                role: tendon_plugin_api::SensorRole::Wrench,
                finger: None,
                cells: CellLayout::Single,
            }],
            rates: Rates {
                default_hz: 1000.0,
                max_hz: 2000.0,
                sample_hz: Some(self.config.sample_hz),
            },
            kinematics: None,
            open_envelope: Vec::new(),
            linkage: Vec::new(),
            grasp_modes: Vec::new(),
            needs_activation: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn open(config: StreamingFtConfig) -> StreamingFt {
        let mut ft = StreamingFt::open(config).unwrap();
        ft.start().unwrap();
        ft
    }

    fn numbers(readings: &[Reading]) -> Vec<u64> {
        readings.iter().map(|r| r.device_sequence).collect()
    }

    #[test]
    fn each_read_delivers_every_sample_since_the_last_one_once() {
        let mut ft = open(StreamingFtConfig {
            sample_hz: 7000.0,
            lose_every: None,
            buffer: None,
        });
        let mut all = Vec::new();
        for _ in 0..5 {
            std::thread::sleep(std::time::Duration::from_millis(3));
            ft.read(&mut all).unwrap();
        }
        let numbers = numbers(&all);
        assert!(
            numbers.len() >= 7 * 15,
            "{} samples in 15 ms",
            numbers.len()
        );
        let expected: Vec<u64> = (1..=numbers.len() as u64).collect();
        assert_eq!(numbers, expected, "every sample, once, in order");
        for reading in &all {
            let DeviceState::Wrench(w) = &reading.state else {
                panic!("a wrench")
            };
            assert_eq!(w.force[0], reading.device_sequence as f64 * 1e-3);
        }
    }

    #[test]
    fn lost_samples_leave_gaps_in_the_numbers() {
        let mut ft = open(StreamingFtConfig {
            sample_hz: 7000.0,
            lose_every: Some(10),
            buffer: Some(8),
        });
        std::thread::sleep(std::time::Duration::from_millis(20));
        let mut readings = Vec::new();
        ft.read(&mut readings).unwrap();
        let numbers = numbers(&readings);
        // A full buffer keeps the newest 8; one of those 8 may be a multiple of 10.
        assert!((7..=8).contains(&numbers.len()), "{numbers:?}");
        assert!(numbers.iter().all(|n| n % 10 != 0), "{numbers:?}");
        assert!(numbers[0] > 100, "the oldest were overwritten: {numbers:?}");
    }
}
