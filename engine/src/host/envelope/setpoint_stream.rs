//! Servo streams: the speed and acceleration a stream of setpoints implies.
//!
//! A servo setpoint (UR `servoj`) asks the arm to be at its positions `period_s` from now,
//! so each one implies a joint speed, `(q − q_prev) / period_s`, and two in a row imply an
//! acceleration, `(v − v_prev) / period_s`. A stream whose every setpoint is in range can
//! still whip a joint: the envelope holds the implied speed to `max_speed` and the implied
//! acceleration to `max_acceleration`, and the step's tool path to the workspace box.
//!
//! `q_prev` is the stream's last setpoint *taken for the driver* (a device takes one command
//! per cycle, so a setpoint replaced in its mailbox never moved the arm), while the stream
//! runs: the next setpoint comes within [`STREAM_GAP_PERIODS`] of that one's period (in the
//! device's clock: simulated time for a simulated device). Otherwise — the first setpoint,
//! one after a pause, after any other command, a halt, a stop or a refused setpoint — the step
//! starts from the arm's latest reading, at the speed that reading shows. A period shorter
//! than the device's own is refused: setpoints would be lost between its cycles. The
//! controller's smoothing (lookahead, gain) only softens a step, so the raw step is checked.

use tendon_plugin_api::{ArmCommand, DeviceCommand, JointStates};

use super::{SafetyEnvelope, Violation, no_reading, violation};

/// A setpoint continues the stream when it comes within this many of the previous one's
/// periods; later, the step is taken from the arm's reading.
pub const STREAM_GAP_PERIODS: f64 = 2.0;
/// No servo period, lookahead or smoothing time is longer than this (s): a longer "step" is a
/// joint move and should say so.
const MAX_SERVO_TIME_S: f64 = 1.0;

/// A setpoint taken for the driver: where the next step starts.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Setpoint {
    positions: Vec<f64>,
    /// The speed of the step that ended here (rad/s).
    velocities: Vec<f64>,
    /// When it was let through, in the device's clock (s).
    at_s: f64,
    period_s: f64,
}

/// What the envelope let through, to go with the command to the device loop: for a servo
/// setpoint, the step it makes and the stream it was checked against (see
/// [`SafetyEnvelope::taken`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Admitted {
    setpoint: Option<Setpoint>,
    /// The envelope's stream epoch when it was checked: a stream ended since (a halt, a
    /// refused setpoint, a watchdog stop) makes the step's start wrong.
    epoch: u64,
    /// How long the command's own motion lasts (s), from where the arm was when it was
    /// checked: a trajectory's, a speed command's until rest; 0 for the others.
    runs_for_s: f64,
}

impl Admitted {
    pub(super) fn servo(setpoint: Setpoint, epoch: u64) -> Admitted {
        Admitted {
            setpoint: Some(setpoint),
            epoch,
            runs_for_s: 0.0,
        }
    }
    pub(super) fn other(epoch: u64, runs_for_s: f64) -> Admitted {
        Admitted {
            setpoint: None,
            epoch,
            runs_for_s,
        }
    }
    /// How long the command's own motion lasts, as checked (the watchdog waits it out).
    pub fn runs_for(&self) -> std::time::Duration {
        std::time::Duration::try_from_secs_f64(self.runs_for_s).unwrap_or_default()
    }
    /// A servo setpoint checked against a stream that has ended since.
    pub(super) fn is_stale_setpoint(&self, epoch: u64) -> bool {
        self.setpoint.is_some() && self.epoch != epoch
    }
    /// The stream's new start, if this was a setpoint, as taken at `now_s`.
    pub(super) fn into_setpoint(self, now_s: f64) -> Option<Setpoint> {
        self.setpoint.map(|s| Setpoint { at_s: now_s, ..s })
    }
}

/// One servo command's values.
#[derive(Debug, Clone, Copy)]
pub(super) struct ServoStep<'a> {
    pub positions: &'a [f64],
    pub period_s: f64,
    pub lookahead_s: f64,
    pub gain: f64,
}

impl<'a> ServoStep<'a> {
    /// A servo command's values, if `command` is one.
    pub(super) fn of(command: &'a DeviceCommand) -> Option<ServoStep<'a>> {
        match command {
            DeviceCommand::Arm(ArmCommand::Servo {
                positions,
                period_s,
                lookahead_s,
                gain,
            }) => Some(ServoStep {
                positions,
                period_s: *period_s,
                lookahead_s: *lookahead_s,
                gain: *gain,
            }),
            _ => None,
        }
    }
}

impl SafetyEnvelope {
    /// Checks one setpoint of a stream whose last accepted setpoint is `previous` (see the
    /// module docs), from `joints` (the latest reading) when the stream does not continue;
    /// returns the setpoint the next step starts from.
    pub(super) fn check_servo(
        &self,
        step: ServoStep<'_>,
        previous: Option<&Setpoint>,
        joints: Option<&JointStates>,
        now_s: f64,
    ) -> Result<Setpoint, Violation> {
        let ServoStep {
            positions: goal,
            period_s,
            lookahead_s,
            gain,
        } = step;
        for (what, value) in [("period_s", period_s), ("lookahead_s", lookahead_s)] {
            if !(value > 0.0 && value <= MAX_SERVO_TIME_S) {
                return violation(format!(
                    "servo {what} {value} must be more than 0 and at most {MAX_SERVO_TIME_S} s"
                ));
            }
        }
        if !(gain.is_finite() && gain > 0.0) {
            return violation(format!("servo gain {gain} must be finite and > 0"));
        }
        // A period from a Duration (33 333 333 ns at 30 Hz) may fall a rounding short.
        if period_s < self.device_period_s * (1.0 - 1e-9) {
            return violation(format!(
                "servo period_s {period_s} is shorter than the device's period ({} s at its \
                 rate_hz): it takes one command per cycle, so setpoints would be lost",
                self.device_period_s
            ));
        }
        self.check_positions(goal)?;
        let continues = previous.filter(|p| {
            p.positions.len() == goal.len()
                && now_s >= p.at_s
                && now_s - p.at_s <= STREAM_GAP_PERIODS * p.period_s
        });
        let (start, start_speed, from): (&[f64], Vec<f64>, &str) = match (continues, joints) {
            (Some(p), _) => (&p.positions, p.velocities.clone(), "the previous setpoint"),
            (None, Some(j)) if j.positions.len() == goal.len() => {
                let speed = if j.velocities.len() == goal.len() {
                    j.velocities.clone()
                } else {
                    vec![0.0; goal.len()]
                };
                (&j.positions, speed, "where the arm is")
            }
            (None, _) => {
                return no_reading("a servo stream");
            }
        };
        let mut velocities = Vec::with_capacity(goal.len());
        for (i, joint) in self.limits.joints.iter().enumerate() {
            let change = goal[i] - start[i];
            let speed = change / period_s;
            if speed.abs() > joint.max_speed {
                return violation(format!(
                    "the servo setpoint moves joint `{}` {:.4} rad from {from} in {period_s} s: \
                     {:.3} rad/s, over its {} rad/s limit",
                    joint.name,
                    change.abs(),
                    speed.abs(),
                    joint.max_speed
                ));
            }
            let limit = self.max_acceleration(i)?;
            let acceleration = (speed - start_speed[i]).abs() / period_s;
            if acceleration > limit {
                return violation(format!(
                    "the servo setpoint takes joint `{}` from {:.3} to {:.3} rad/s in {period_s} \
                     s: {acceleration:.2} rad/s², over its {limit} rad/s² limit",
                    joint.name, start_speed[i], speed
                ));
            }
            velocities.push(speed);
        }
        self.check_joint_path(goal, Some(start))?;
        Ok(Setpoint {
            positions: goal.to_vec(),
            velocities,
            at_s: now_s,
            period_s,
        })
    }
}
