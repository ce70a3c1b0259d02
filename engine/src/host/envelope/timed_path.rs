//! Arm motions given in time rather than as a goal: a speed command (joints turning at set
//! velocities for a while, UR `speedj`) and a timed trajectory (points the joints pass at
//! set times, cubic between them). Each joint's motion is a piecewise polynomial in time, so
//! the envelope checks its range, speed and acceleration exactly, at the polynomial's
//! extremes; the tool is checked against the workspace box at samples along the motion.

use tendon_plugin_api::{JointStates, TrajectoryPoint};

use super::arm_path::JOINT_PATH_STEP_RAD;
use super::{SafetyEnvelope, Violation, no_reading, violation};

/// A trajectory has at most this many points.
pub const MAX_TRAJECTORY_POINTS: usize = 10_000;
/// A timed command runs at most this long (s): the watchdog waits out what it states, so a
/// longer one would leave the device unwatched.
pub const MAX_TIMED_S: f64 = 600.0;
/// A trajectory's points are at least this far apart in time (s): closer, a cubic's
/// coefficients lose their meaning in rounding.
const MIN_PIECE_S: f64 = 1e-3;
/// The tool is checked at no more samples than this along a timed motion; one that needs
/// more is refused, to be sent in parts.
const MAX_TIMED_SAMPLES: usize = 20_000;
/// A joint turning slower than this (rad/s) is at rest, for a trajectory's start and end.
const AT_REST_RAD_S: f64 = 1e-3;
/// Limits are met within this much (relative), for rounding in a client's own planner.
const SLACK: f64 = 1e-9;

/// One joint's motion over `[0, duration]`: `q(τ) = c0 + c1 τ + c2 τ² + c3 τ³` on each piece,
/// `τ` the time since the piece began.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Piece {
    duration: f64,
    c: [f64; 4],
}

impl Piece {
    /// Constant acceleration `a` from `q0` at `v0`.
    fn ramp(q0: f64, v0: f64, a: f64, duration: f64) -> Piece {
        Piece {
            duration,
            c: [q0, v0, a / 2.0, 0.0],
        }
    }

    /// The cubic through `(p0, v0)` at its start and `(p1, v1)` after `h` (Hermite).
    fn hermite(p0: f64, v0: f64, p1: f64, v1: f64, h: f64) -> Piece {
        let c2 = (3.0 * (p1 - p0) / h - 2.0 * v0 - v1) / h;
        let c3 = (2.0 * (p0 - p1) / h + v0 + v1) / (h * h);
        Piece {
            duration: h,
            c: [p0, v0, c2, c3],
        }
    }

    fn position(&self, t: f64) -> f64 {
        let [c0, c1, c2, c3] = self.c;
        c0 + t * (c1 + t * (c2 + t * c3))
    }

    fn velocity(&self, t: f64) -> f64 {
        let [_, c1, c2, c3] = self.c;
        c1 + t * (2.0 * c2 + 3.0 * c3 * t)
    }

    fn acceleration(&self, t: f64) -> f64 {
        2.0 * self.c[2] + 6.0 * self.c[3] * t
    }

    /// Whether every coefficient is a number: a piece from extreme points may overflow.
    fn is_finite(&self) -> bool {
        self.duration.is_finite() && self.c.iter().all(|c| c.is_finite())
    }

    /// The times in the piece where `f` (a quadratic `a τ² + b τ + c`) is zero, with its ends
    /// (a root outside the piece is replaced by its start); the roots by the stable form (no
    /// cancellation when `a` is small).
    fn critical_times(&self, a: f64, b: f64, c: f64) -> [f64; 4] {
        let (r1, r2) = if a == 0.0 {
            if b == 0.0 { (0.0, 0.0) } else { (-c / b, 0.0) }
        } else {
            let d = b * b - 4.0 * a * c;
            if d < 0.0 {
                (0.0, 0.0)
            } else {
                let q = -0.5 * (b + b.signum() * d.sqrt());
                if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) }
            }
        };
        let inside = |t: f64| if t > 0.0 && t < self.duration { t } else { 0.0 };
        [0.0, self.duration, inside(r1), inside(r2)]
    }

    /// The lowest and highest position: at an end or where the velocity is zero.
    fn position_range(&self) -> (f64, f64) {
        let [_, c1, c2, c3] = self.c;
        self.critical_times(3.0 * c3, 2.0 * c2, c1)
            .into_iter()
            .map(|t| self.position(t))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), q| {
                (lo.min(q), hi.max(q))
            })
    }

    /// The fastest speed and when: at an end or where the acceleration is zero.
    fn top_speed(&self) -> (f64, f64) {
        let [_, _, c2, c3] = self.c;
        self.critical_times(0.0, 6.0 * c3, 2.0 * c2)
            .into_iter()
            .map(|t| (self.velocity(t).abs(), t))
            .fold((0.0, 0.0), |best, x| if x.0 > best.0 { x } else { best })
    }

    /// The largest acceleration and when: at an end (it is linear in time).
    fn top_acceleration(&self) -> (f64, f64) {
        let (start, end) = (
            self.acceleration(0.0).abs(),
            self.acceleration(self.duration).abs(),
        );
        if end > start {
            (end, self.duration)
        } else {
            (start, 0.0)
        }
    }
}

/// Every joint's motion, piece by piece; every joint has its pieces at the same times.
struct Motion {
    joints: Vec<Vec<Piece>>,
    /// When each piece starts (s from the command).
    starts: Vec<f64>,
}

impl Motion {
    /// Every joint's position at time `t` of the motion.
    fn at(&self, t: f64) -> Vec<f64> {
        let k = self.starts.partition_point(|&s| s <= t).saturating_sub(1);
        self.joints
            .iter()
            .map(|pieces| {
                let piece = &pieces[k];
                piece.position((t - self.starts[k]).clamp(0.0, piece.duration))
            })
            .collect()
    }

    /// Samples close enough that no joint moves more than the joint-path step between two,
    /// piece by piece, each with its time; `None` if that takes more than
    /// [`MAX_TIMED_SAMPLES`].
    fn samples(&self) -> Option<Vec<(f64, Vec<f64>)>> {
        let mut times = vec![0.0];
        for (k, &start) in self.starts.iter().enumerate() {
            let pieces = self.joints.iter().map(|pieces| pieces[k]);
            let duration = self.joints[0][k].duration;
            let top = pieces.map(|p| p.top_speed().0).fold(0.0, f64::max);
            let n = ((top * duration / JOINT_PATH_STEP_RAD).ceil() as usize).max(1);
            if times.len() + n > MAX_TIMED_SAMPLES {
                return None;
            }
            times.extend((1..=n).map(|i| start + duration * i as f64 / n as f64));
        }
        Some(times.into_iter().map(|t| (t, self.at(t))).collect())
    }
}

impl SafetyEnvelope {
    /// A speed command: each joint ramps from its present velocity to `velocities` at its
    /// acceleration, turns at it until `duration_s`, then ramps down to rest (as a UR's
    /// `speedj` ends). Its speeds and accelerations within the limits, and everywhere the
    /// joints pass before they stop within range and with the tool in the box.
    pub(super) fn check_speed(
        &self,
        velocities: &[f64],
        accelerations: &[f64],
        duration_s: f64,
        joints: Option<&JointStates>,
    ) -> Result<f64, Violation> {
        self.check_lengths("velocities", velocities.len())?;
        for (joint, &v) in self.limits.joints.iter().zip(velocities) {
            if !v.is_finite() || v.abs() > joint.max_speed {
                return violation(format!(
                    "joint `{}` velocity {v} exceeds its limit ±{}",
                    joint.name, joint.max_speed
                ));
            }
        }
        self.check_accelerations(accelerations)?;
        if !(duration_s > 0.0 && duration_s <= MAX_TIMED_S) {
            return violation(format!(
                "speed duration {duration_s} s must be > 0 and at most {MAX_TIMED_S} s"
            ));
        }
        let Some(now) = joints.filter(|j| j.positions.len() == velocities.len()) else {
            return no_reading("a speed command's motion");
        };
        if now.velocities.len() != velocities.len() {
            return violation(
                "a speed command starts from the joints' velocities, and the arm reports none"
                    .to_string(),
            );
        }
        // Per joint: ramp to v, hold until the duration, ramp to rest; each joint has its own
        // breakpoints, so the box is sampled on one clock below.
        let profiles: Vec<[Piece; 3]> = (0..velocities.len())
            .map(|i| {
                let (q0, v0, v, a) = (
                    now.positions[i],
                    now.velocities[i],
                    velocities[i],
                    accelerations[i],
                );
                let t1 = ((v - v0).abs() / a).min(duration_s);
                let ramp = Piece::ramp(q0, v0, a * (v - v0).signum(), t1);
                let v1 = ramp.velocity(t1);
                let hold = Piece::ramp(ramp.position(t1), v1, 0.0, duration_s - t1);
                let q2 = hold.position(duration_s - t1);
                let down = Piece::ramp(q2, v1, -a * v1.signum(), v1.abs() / a);
                [ramp, hold, down]
            })
            .collect();
        let end = profiles
            .iter()
            .map(|p| p.iter().map(|x| x.duration).sum::<f64>())
            .fold(0.0, f64::max);
        if !(end <= MAX_TIMED_S) || profiles.iter().flatten().any(|p| !p.is_finite()) {
            return violation(format!(
                "the speed command would take {end} s to come to rest, more than {MAX_TIMED_S} s"
            ));
        }
        for (i, pieces) in profiles.iter().enumerate() {
            let joint = &self.limits.joints[i];
            let (lo, hi) = pieces
                .iter()
                .map(Piece::position_range)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (a, b)| {
                    (lo.min(a), hi.max(b))
                });
            if !(lo >= joint.min && hi <= joint.max) {
                return violation(format!(
                    "joint `{}` would reach {:.4} before the speed command brings it to rest, \
                     outside its range [{}, {}]",
                    joint.name,
                    if lo < joint.min { lo } else { hi },
                    joint.min,
                    joint.max
                ));
            }
        }
        let Some(workspace) = self.limits.workspace else {
            return Ok(end);
        };
        let Some(chain) = self.chain_for("tool path")? else {
            return Ok(end);
        };
        // Sampled on one clock: each joint's own pieces, evaluated at common times.
        let top = velocities
            .iter()
            .zip(&now.velocities)
            .map(|(a, b)| a.abs().max(b.abs()))
            .fold(0.0, f64::max);
        let n = ((top * end / JOINT_PATH_STEP_RAD).ceil() as usize).max(1);
        if n > MAX_TIMED_SAMPLES {
            return too_long_to_check();
        }
        let samples = (0..=n).map(|k| {
            let t = end * k as f64 / n as f64;
            let q = profiles
                .iter()
                .map(|pieces| {
                    let mut left = t;
                    for piece in pieces {
                        if left <= piece.duration {
                            return piece.position(left);
                        }
                        left -= piece.duration;
                    }
                    let last = &pieces[2];
                    last.position(last.duration)
                })
                .collect();
            (t, q)
        });
        self.check_tool_in_box(chain, &workspace, samples, |t| {
            format!("{t:.3} s into the speed command")
        })?;
        Ok(end)
    }

    /// A timed trajectory: from the arm at rest at its present joints, through each point at
    /// its time, cubic between points, at rest at the last. Its times increase, every point is
    /// in range, and along the whole motion every joint stays in range and within its speed
    /// and acceleration, and the tool in the box.
    pub(super) fn check_trajectory(
        &self,
        points: &[TrajectoryPoint],
        joints: Option<&JointStates>,
    ) -> Result<f64, Violation> {
        if points.is_empty() || points.len() > MAX_TRAJECTORY_POINTS {
            return violation(format!(
                "a trajectory has 1 to {MAX_TRAJECTORY_POINTS} points, not {}",
                points.len()
            ));
        }
        let dof = self.limits.joints.len();
        let mut last_time = 0.0;
        for (k, point) in points.iter().enumerate() {
            self.check_positions(&point.positions)
                .map_err(|v| Violation(format!("trajectory point {k}: {v}")))?;
            if point.velocities.len() != dof {
                return violation(format!("trajectory point {k} needs {dof} velocities"));
            }
            for (joint, v) in self.limits.joints.iter().zip(&point.velocities) {
                if !(v.abs() <= joint.max_speed) {
                    return violation(format!(
                        "trajectory point {k}: joint `{}` velocity {v} exceeds its limit ±{}",
                        joint.name, joint.max_speed
                    ));
                }
            }
            if !(point.time_s >= last_time + MIN_PIECE_S) {
                return violation(format!(
                    "trajectory point {k} at {} s does not come at least {MIN_PIECE_S} s after \
                     {last_time} s",
                    point.time_s
                ));
            }
            last_time = point.time_s;
        }
        if !(last_time <= MAX_TIMED_S) {
            return violation(format!(
                "the trajectory lasts {last_time} s, more than {MAX_TIMED_S} s: send it in parts"
            ));
        }
        let end = &points[points.len() - 1];
        if end.velocities.iter().any(|v| v.abs() > AT_REST_RAD_S) {
            return violation(format!(
                "a trajectory ends at rest, and its last point has velocities {:?}",
                end.velocities
            ));
        }
        let Some(now) = joints.filter(|j| j.positions.len() == dof) else {
            return no_reading("a trajectory");
        };
        if now.velocities.len() != dof {
            return violation(
                "a trajectory starts from the arm at rest, and the arm reports no velocities"
                    .to_string(),
            );
        }
        if now.velocities.iter().any(|v| !(v.abs() <= AT_REST_RAD_S)) {
            return violation(
                "a trajectory starts from the arm at rest, and the arm is moving".to_string(),
            );
        }
        let motion = hermite_motion(&now.positions, points);
        for (i, pieces) in motion.joints.iter().enumerate() {
            let joint = &self.limits.joints[i];
            let limit = self.max_acceleration(i)?;
            for (k, piece) in pieces.iter().enumerate() {
                let start = motion.starts[k];
                if !piece.is_finite() {
                    return violation(format!(
                        "between {start:.3} s and {:.3} s joint `{}`'s motion is out of range of \
                         numbers",
                        start + piece.duration,
                        joint.name
                    ));
                }
                let (lo, hi) = piece.position_range();
                if !(lo >= joint.min && hi <= joint.max) {
                    return violation(format!(
                        "between {start:.3} s and {:.3} s joint `{}` reaches {:.4}, outside \
                         its range [{}, {}]",
                        start + piece.duration,
                        joint.name,
                        if lo < joint.min { lo } else { hi },
                        joint.min,
                        joint.max
                    ));
                }
                let (speed, at) = piece.top_speed();
                if !(speed <= joint.max_speed * (1.0 + SLACK)) {
                    return violation(format!(
                        "at {:.3} s the trajectory turns joint `{}` at {speed:.3} rad/s, over its \
                         {} rad/s limit",
                        start + at,
                        joint.name,
                        joint.max_speed
                    ));
                }
                let (acceleration, at) = piece.top_acceleration();
                if !(acceleration <= limit * (1.0 + SLACK)) {
                    return violation(format!(
                        "at {:.3} s the trajectory accelerates joint `{}` at {acceleration:.3} \
                         rad/s², over its {limit} rad/s² limit",
                        start + at,
                        joint.name
                    ));
                }
            }
        }
        let Some(workspace) = self.limits.workspace else {
            return Ok(last_time);
        };
        let Some(chain) = self.chain_for("tool path")? else {
            return Ok(last_time);
        };
        let Some(samples) = motion.samples() else {
            return too_long_to_check();
        };
        self.check_tool_in_box(chain, &workspace, samples.into_iter(), |t| {
            format!("{t:.3} s into the motion")
        })?;
        Ok(last_time)
    }
}

fn too_long_to_check<T>() -> Result<T, Violation> {
    violation(format!(
        "the motion covers too much ground to check its tool path in {MAX_TIMED_SAMPLES} \
         samples; send it in parts"
    ))
}

/// The cubic motion from `start` at rest through `points`.
fn hermite_motion(start: &[f64], points: &[TrajectoryPoint]) -> Motion {
    let mut starts = Vec::with_capacity(points.len());
    let mut joints = vec![Vec::with_capacity(points.len()); start.len()];
    let (mut t0, mut from, mut from_v) = (0.0, start.to_vec(), vec![0.0; start.len()]);
    for point in points {
        starts.push(t0);
        let h = point.time_s - t0;
        for (i, pieces) in joints.iter_mut().enumerate() {
            pieces.push(Piece::hermite(
                from[i],
                from_v[i],
                point.positions[i],
                point.velocities[i],
                h,
            ));
        }
        t0 = point.time_s;
        from.clone_from(&point.positions);
        from_v.clone_from(&point.velocities);
    }
    Motion { joints, starts }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hermite_piece_meets_its_ends() {
        let p = Piece::hermite(0.2, 0.5, 1.0, -0.3, 2.0);
        assert!((p.position(0.0) - 0.2).abs() < 1e-12);
        assert!((p.velocity(0.0) - 0.5).abs() < 1e-12);
        assert!((p.position(2.0) - 1.0).abs() < 1e-12);
        assert!((p.velocity(2.0) + 0.3).abs() < 1e-12);
    }

    #[test]
    fn a_pieces_extremes_are_found_between_its_ends() {
        // Rest to rest: the speed peaks mid-way at 1.5 × the mean.
        let p = Piece::hermite(0.0, 0.0, 1.0, 0.0, 1.0);
        let (speed, at) = p.top_speed();
        assert!((speed - 1.5).abs() < 1e-12 && (at - 0.5).abs() < 1e-12);
        assert_eq!(p.top_acceleration().0, 6.0);
        // Overshoot: leaving upwards fast, the piece rises above its end before it arrives.
        let p = Piece::hermite(0.0, 4.0, 1.0, 0.0, 1.0);
        let (lo, hi) = p.position_range();
        assert_eq!(lo, 0.0);
        let sampled = (0..=1000)
            .map(|k| p.position(k as f64 / 1000.0))
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(hi > 1.0 && (hi - sampled).abs() < 1e-5, "{hi} vs {sampled}");
    }
}
