//! One sample as the device took it: the state, and when, which and how the device says it
//! took it. Drivers deliver every sample, never only the latest, so nothing a device measured
//! is lost between it and the leaf: a mouse's deltas add up, a 7 kHz F/T stream is not
//! decimated, and tactile frames of different pads do not overwrite each other.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::DeviceState;

/// One sample of a device, as its driver delivers it (see [`Driver::read`](crate::Driver::read)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reading {
    /// When the device took the sample (ns, on the device's own monotonic clock, arbitrary
    /// origin): the device's timestamp where it sends one (an evdev event's time, a UR's
    /// controller time, a simulated world's time), else the driver's monotonic clock when the
    /// sample arrived. Never decreases.
    pub device_time_ns: u64,
    /// The sample's number in the device's stream, strictly increasing: the device's own
    /// counter where it has one (an RDT packet's sequence, extended past its wrap to 64
    /// bits), else the driver's count of the samples it delivered. A jump says the device
    /// sent samples that never reached the driver; the host counts them as lost.
    pub device_sequence: u64,
    /// The device's status word for this sample, 0 when it has nothing to report (an RDT
    /// packet's status, a Robotiq's fault register). Its bits are the driver's own, and the
    /// driver documents them.
    pub status: u32,
    pub state: DeviceState,
}

impl Reading {
    /// A sample with a clear status word.
    pub fn new(state: DeviceState, device_time_ns: u64, device_sequence: u64) -> Reading {
        Reading {
            device_time_ns,
            device_sequence,
            status: 0,
            state,
        }
    }

    /// The same sample with the device's status word.
    pub fn with_status(mut self, status: u32) -> Reading {
        self.status = status;
        self
    }
}

/// Numbers the samples of a device that has no counter of its own, from 1, and dates those
/// of a device that has no clock either.
#[derive(Debug, Clone)]
pub struct ReadingCounter {
    delivered: u64,
    /// The origin of [`ReadingCounter::now`]'s device times.
    made: Instant,
}

impl Default for ReadingCounter {
    fn default() -> Self {
        ReadingCounter {
            delivered: 0,
            made: Instant::now(),
        }
    }
}

impl ReadingCounter {
    /// The next sample: `state`, taken at `device_time_ns`, numbered one past the last.
    pub fn next(&mut self, state: DeviceState, device_time_ns: u64) -> Reading {
        self.delivered += 1;
        Reading::new(state, device_time_ns, self.delivered)
    }

    /// The next sample, taken now by the driver's monotonic clock (ns since this counter was
    /// made): for a device without a clock of its own.
    pub fn now(&mut self, state: DeviceState) -> Reading {
        let now = self.made.elapsed().as_nanos() as u64;
        self.next(state, now)
    }
}
