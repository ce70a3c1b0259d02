//! `sim-ft` (wrist wrench, sensor frame) and `sim-mouse` (palm motion counts since the last
//! read, as a USB mouse reports them).

use tendon_plugin_api::{
    CellLayout, DeviceCommand, DeviceDescription, DeviceKind, DeviceState, Driver, DriverError,
    MotionCounts, Rates, Reading, SensorCommand, SensorLayout, SensorRole, Wrench,
};

use super::{Attachment, CONFIG_SCHEMA, Role, SimDeviceConfig, lock};

/// A simulated wrist F/T sensor. Its tare is the driver's: the bias the driver subtracts
/// from every later reading (as the Net F/T's own bias does).
pub struct SimWrench {
    device: Attachment,
    /// The reading taken as zero, if tared; and the last reading, to tare at.
    bias: Option<Wrench>,
    last: Wrench,
}

/// A simulated palm mouse sensor.
pub struct SimMotion {
    device: Attachment,
}

/// `raw` less `bias`, component by component.
fn minus(raw: Wrench, bias: Option<Wrench>) -> Wrench {
    let Some(b) = bias else { return raw };
    Wrench {
        force: std::array::from_fn(|i| raw.force[i] - b.force[i]),
        torque: std::array::from_fn(|i| raw.torque[i] - b.torque[i]),
    }
}

fn no_commands(kind: &str, c: &DeviceCommand) -> Result<(), DriverError> {
    Err(DriverError::new(format!(
        "{kind} takes no commands (got a {} command)",
        c.kind_name()
    )))
}

fn single(name: &str, kind: DeviceKind, role: SensorRole, hz: f64) -> DeviceDescription {
    let rates = Rates {
        default_hz: hz,
        max_hz: hz.max(1000.0),
        sample_hz: None,
    };
    let mut d = DeviceDescription::new(kind, name, rates);
    d.sensors.push(SensorLayout {
        name: name.to_string(),
        mounted_on: "wrist".into(),
        role,
        finger: None,
        cells: CellLayout::Single,
    });
    d
}

impl Driver for SimWrench {
    const NAME: &'static std::ffi::CStr = c"sim-ft";
    const KIND: DeviceKind = DeviceKind::Wrench;
    const CONFIG_SCHEMA: &'static std::ffi::CStr = CONFIG_SCHEMA;
    type Config = SimDeviceConfig;

    fn open(config: SimDeviceConfig) -> Result<Self, DriverError> {
        Ok(Self {
            device: Attachment::open(&config, Role::Wrench)?,
            bias: None,
            last: Wrench::default(),
        })
    }
    fn start(&mut self) -> Result<(), DriverError> {
        Ok(())
    }
    fn read(&mut self, readings: &mut Vec<Reading>) -> Result<(), DriverError> {
        let (w, time) = {
            let world = lock(&self.device.world)?;
            let w = world
                .ft_reading(&self.device.name)
                .map_err(|e| DriverError::new(e.to_string()))?;
            (w, world.time())
        };
        let raw = Wrench {
            force: [w.force.x, w.force.y, w.force.z],
            torque: [w.torque.x, w.torque.y, w.torque.z],
        };
        self.last = raw;
        let state = DeviceState::Wrench(minus(raw, self.bias));
        readings.push(self.device.reading(state, time));
        Ok(())
    }
    fn write(&mut self, command: &DeviceCommand) -> Result<(), DriverError> {
        match command {
            DeviceCommand::Sensor(SensorCommand::Tare) => self.bias = Some(self.last),
            DeviceCommand::Sensor(SensorCommand::ClearTare) => self.bias = None,
            DeviceCommand::Sensor(SensorCommand::SelectCalibration(n)) => {
                return Err(DriverError::rejected(format!(
                    "sim-ft has one calibration (0), not {n}"
                )));
            }
            other => return no_commands("sim-ft", other),
        }
        Ok(())
    }
    fn stop(&mut self) -> Result<(), DriverError> {
        Ok(())
    }
    fn describe(&self) -> DeviceDescription {
        single("sim-ft", DeviceKind::Wrench, SensorRole::Wrench, 1000.0)
    }
}

impl Driver for SimMotion {
    const NAME: &'static std::ffi::CStr = c"sim-mouse";
    const KIND: DeviceKind = DeviceKind::Motion;
    const CONFIG_SCHEMA: &'static std::ffi::CStr = CONFIG_SCHEMA;
    type Config = SimDeviceConfig;

    fn open(config: SimDeviceConfig) -> Result<Self, DriverError> {
        Ok(Self {
            device: Attachment::open(&config, Role::Mouse)?,
        })
    }
    fn start(&mut self) -> Result<(), DriverError> {
        Ok(())
    }
    fn read(&mut self, readings: &mut Vec<Reading>) -> Result<(), DriverError> {
        let (dx, dy, time) = {
            let mut w = lock(&self.device.world)?;
            let (dx, dy) = w
                .world_mut()
                .mouse_read(&self.device.name)
                .map_err(|e| DriverError::new(e.to_string()))?;
            (dx, dy, w.time())
        };
        let state = DeviceState::Motion(MotionCounts {
            dx,
            dy,
            surface_quality: None,
        });
        readings.push(self.device.reading(state, time));
        Ok(())
    }
    fn write(&mut self, command: &DeviceCommand) -> Result<(), DriverError> {
        no_commands("sim-mouse", command)
    }
    fn stop(&mut self) -> Result<(), DriverError> {
        Ok(())
    }
    fn describe(&self) -> DeviceDescription {
        single(
            "sim-mouse (ADNS-2051)",
            DeviceKind::Motion,
            SensorRole::Motion,
            100.0,
        )
    }
}
