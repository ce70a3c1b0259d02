//! Speed-limited motion: a trapezoidal velocity profile on a path parameter s ∈ [0, 1],
//! used for straight lines in joint space (all joints arrive together, none exceeds its
//! speed or acceleration) and for straight Cartesian lines (position lerp + orientation
//! slerp, each step solved by IK from the previous joint values).

use nalgebra::{Isometry3, Translation3};

use super::JointLimit;

/// A trapezoidal (or triangular, for short moves) profile of s from 0 to 1, starting at
/// speed `v0` (0 from rest; a streamed goal that replaces a line under way starts at the
/// speed the tool already has, as a real arm's Cartesian streaming does).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrapezoidProfile {
    /// Speed of s at the start [1/s].
    pub v0: f64,
    /// Peak speed of s [1/s].
    pub v: f64,
    /// Acceleration of s [1/s²].
    pub a: f64,
    /// Deceleration of s in the last phase [1/s²] (`a`, unless the start speed needs more
    /// to stop by s = 1).
    pub d: f64,
    /// Time spent accelerating [s].
    pub t_accel: f64,
    /// Time spent cruising at `v` [s].
    pub t_cruise: f64,
    /// Total duration [s].
    pub duration: f64,
}

impl TrapezoidProfile {
    /// A profile from rest with peak speed `v` and acceleration `a` (both > 0) over a unit
    /// path.
    pub fn new(v: f64, a: f64) -> Self {
        Self::with_start_speed(v, a, 0.0)
    }

    /// A profile that starts at speed `v0` (clamped to [0, `v`]).
    pub fn with_start_speed(v: f64, a: f64, v0: f64) -> Self {
        let v = if v.is_finite() && v > 0.0 { v } else { 1e9 };
        let a = if a.is_finite() && a > 0.0 { a } else { 1e9 };
        let v0 = if v0.is_finite() {
            v0.clamp(0.0, v)
        } else {
            0.0
        };
        if v0 * v0 / (2.0 * a) >= 1.0 {
            // Too fast to stop by s = 1 at `a`: brake harder, straight away.
            let d = 0.5 * v0 * v0;
            return Self {
                v0,
                v: v0,
                a,
                d,
                t_accel: 0.0,
                t_cruise: 0.0,
                duration: v0 / d,
            };
        }
        // Peak speed: v, or less when accelerating to v and braking from it needs more path
        // than there is ((vp² − v0²) / 2a + vp² / 2a = 1).
        let vp = v.min((a + 0.5 * v0 * v0).sqrt());
        let t_accel = (vp - v0) / a;
        let s_accel = (vp * vp - v0 * v0) / (2.0 * a);
        let s_decel = vp * vp / (2.0 * a);
        let t_cruise = ((1.0 - s_accel - s_decel) / vp).max(0.0);
        Self {
            v0,
            v: vp,
            a,
            d: a,
            t_accel,
            t_cruise,
            duration: t_accel + t_cruise + vp / a,
        }
    }

    /// s at time t (clamped to [0, 1]).
    pub fn s(&self, t: f64) -> f64 {
        if t <= 0.0 {
            return 0.0;
        }
        if t >= self.duration {
            return 1.0;
        }
        let ta = self.t_accel;
        let tc = ta + self.t_cruise;
        let s = if t < ta {
            self.v0 * t + 0.5 * self.a * t * t
        } else if t <= tc {
            self.v0 * ta + 0.5 * self.a * ta * ta + self.v * (t - ta)
        } else {
            let tr = self.duration - t;
            1.0 - 0.5 * self.d * tr * tr
        };
        s.clamp(0.0, 1.0)
    }

    /// ds/dt at time t.
    pub fn speed(&self, t: f64) -> f64 {
        if t < 0.0 || t >= self.duration {
            return 0.0;
        }
        let tc = self.t_accel + self.t_cruise;
        if t < self.t_accel {
            self.v0 + self.a * t
        } else if t <= tc {
            self.v
        } else {
            self.d * (self.duration - t)
        }
    }
}

/// A synchronised straight line in joint space.
#[derive(Debug, Clone, PartialEq)]
pub struct JointMotion {
    /// Start joint values.
    pub start: Vec<f64>,
    /// Goal joint values.
    pub goal: Vec<f64>,
    /// Profile of the path parameter.
    pub profile: TrapezoidProfile,
    /// Each joint's speed and acceleration caps it was planned at (within its limits).
    pub caps: Vec<(f64, f64)>,
}

/// Each joint's (speed, acceleration) cap within its limits: a cap that is missing, not
/// positive or not finite is the joint's limit.
pub fn resolve_caps(limits: &[JointLimit], caps: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let within = |cap: f64, limit: f64| {
        if cap.is_finite() && cap > 0.0 {
            cap.min(limit)
        } else {
            limit
        }
    };
    limits
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let (v, a) = caps.get(i).copied().unwrap_or((0.0, 0.0));
            (within(v, l.max_speed), within(a, l.max_accel))
        })
        .collect()
}

impl JointMotion {
    /// Plan from `start` to `goal` at `speed_scale` (0, 1] of each joint's speed and
    /// acceleration limits.
    pub fn plan(start: &[f64], goal: &[f64], limits: &[JointLimit], speed_scale: f64) -> Self {
        let s = speed_scale.clamp(1e-3, 1.0);
        let caps: Vec<(f64, f64)> = limits
            .iter()
            .map(|l| (l.max_speed * s, l.max_accel * s))
            .collect();
        Self::plan_capped(start, goal, limits, &caps)
    }

    /// Plan with each joint within its own speed and acceleration cap (see
    /// [`resolve_caps`]): the path parameter takes the rate of the joint that needs the most
    /// time, as a synchronised move's leading axis does, so no joint exceeds its caps.
    pub fn plan_capped(
        start: &[f64],
        goal: &[f64],
        limits: &[JointLimit],
        caps: &[(f64, f64)],
    ) -> Self {
        let caps = resolve_caps(limits, caps);
        let mut v: f64 = f64::INFINITY;
        let mut a: f64 = f64::INFINITY;
        for ((s, g), &(speed, accel)) in start.iter().zip(goal).zip(&caps) {
            let dq = (g - s).abs();
            if dq > 1e-12 {
                v = v.min(speed / dq);
                a = a.min(accel / dq);
            }
        }
        Self {
            start: start.to_vec(),
            goal: goal.to_vec(),
            profile: TrapezoidProfile::new(v, a),
            caps,
        }
    }

    /// One servo step (UR `servoj`): from `start` to `goal` at the constant speed that takes
    /// `period` (s), or slower where a joint's speed limit says so; a servo controller
    /// follows its setpoints without ramps of its own.
    pub fn servo(start: &[f64], goal: &[f64], limits: &[JointLimit], period: f64) -> Self {
        let mut v = 1.0 / period.max(1e-6);
        for ((s, g), l) in start.iter().zip(goal).zip(limits) {
            let dq = (g - s).abs();
            if dq > 1e-12 {
                v = v.min(l.max_speed / dq);
            }
        }
        Self {
            start: start.to_vec(),
            goal: goal.to_vec(),
            profile: TrapezoidProfile::with_start_speed(v, 1e9, v),
            caps: resolve_caps(limits, &[]),
        }
    }

    /// Joint values at time t since the start.
    pub fn sample(&self, t: f64, out: &mut [f64]) {
        let s = self.profile.s(t);
        for ((o, a), b) in out.iter_mut().zip(&self.start).zip(&self.goal) {
            *o = a + (b - a) * s;
        }
    }

    /// Duration [s].
    pub fn duration(&self) -> f64 {
        self.profile.duration
    }
}

/// A straight Cartesian line of the tool frame.
#[derive(Debug, Clone, PartialEq)]
pub struct CartesianMotion {
    /// Start tool pose.
    pub start: Isometry3<f64>,
    /// Goal tool pose.
    pub goal: Isometry3<f64>,
    /// Profile of the path parameter.
    pub profile: TrapezoidProfile,
}

impl CartesianMotion {
    /// Plan a line at `linear_speed` [m/s] and `angular_speed` [rad/s], with accelerations.
    pub fn plan(
        start: Isometry3<f64>,
        goal: Isometry3<f64>,
        linear_speed: f64,
        angular_speed: f64,
        linear_accel: f64,
        angular_accel: f64,
    ) -> Self {
        Self::plan_from_speed(
            start,
            goal,
            linear_speed,
            angular_speed,
            linear_accel,
            angular_accel,
            0.0,
        )
    }

    /// Like [`CartesianMotion::plan`], with the tool already moving at `start_speed` [m/s]
    /// along the new line.
    pub fn plan_from_speed(
        start: Isometry3<f64>,
        goal: Isometry3<f64>,
        linear_speed: f64,
        angular_speed: f64,
        linear_accel: f64,
        angular_accel: f64,
        start_speed: f64,
    ) -> Self {
        let dist = (goal.translation.vector - start.translation.vector).norm();
        let angle = start.rotation.angle_to(&goal.rotation);
        let mut v: f64 = f64::INFINITY;
        let mut a: f64 = f64::INFINITY;
        if dist > 1e-12 {
            v = v.min(linear_speed / dist);
            a = a.min(linear_accel / dist);
        }
        if angle > 1e-12 {
            v = v.min(angular_speed / angle);
            a = a.min(angular_accel / angle);
        }
        let v0 = if dist > 1e-12 {
            start_speed / dist
        } else {
            0.0
        };
        Self {
            start,
            goal,
            profile: TrapezoidProfile::with_start_speed(v, a, v0),
        }
    }

    /// Tool pose at time t since the start.
    pub fn sample(&self, t: f64) -> Isometry3<f64> {
        let s = self.profile.s(t);
        let p = self
            .start
            .translation
            .vector
            .lerp(&self.goal.translation.vector, s);
        let r = self.start.rotation.slerp(&self.goal.rotation, s);
        Isometry3::from_parts(Translation3::from(p), r)
    }

    /// Duration [s].
    pub fn duration(&self) -> f64 {
        self.profile.duration
    }

    /// Linear velocity of the tool at time t since the start [m/s].
    pub fn linear_velocity(&self, t: f64) -> nalgebra::Vector3<f64> {
        (self.goal.translation.vector - self.start.translation.vector) * self.profile.speed(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_profile_with_a_start_speed_starts_at_it_and_ends_at_rest_on_the_goal() {
        for (v, a, v0) in [
            (2.0, 4.0, 0.0),
            (2.0, 4.0, 1.5),
            (100.0, 400.0, 100.0),
            (1.0, 1.0, 1.0),
        ] {
            let p = TrapezoidProfile::with_start_speed(v, a, v0);
            assert!((p.speed(0.0) - v0).abs() < 1e-9, "{p:?}");
            assert!((p.s(p.duration) - 1.0).abs() < 1e-12);
            assert!(p.speed(p.duration) == 0.0);
            // Continuous and monotonic, never faster than the peak.
            let n = 1000;
            let mut last = 0.0;
            for i in 1..=n {
                let t = p.duration * i as f64 / n as f64;
                let s = p.s(t);
                assert!(s >= last - 1e-12 && s - last < p.v.max(v0) * p.duration / n as f64 + 1e-9);
                last = s;
            }
        }
        // From rest it is the plain trapezoid.
        assert_eq!(
            TrapezoidProfile::with_start_speed(2.0, 4.0, 0.0),
            TrapezoidProfile::new(2.0, 4.0)
        );
    }
}

/// Joints each following their own function of time: a speed command (UR `speedj`) or a
/// timed trajectory, as a controller executes them.
#[derive(Debug, Clone, PartialEq)]
pub enum TimedMotion {
    /// Each joint from `start` at `v0` ramps to `v` at `a`, holds it until `hold_until`,
    /// then ramps down to rest at `a`.
    Speed {
        start: Vec<f64>,
        v0: Vec<f64>,
        v: Vec<f64>,
        a: Vec<f64>,
        hold_until: f64,
    },
    /// Cubic (Hermite) between `knots`: each knot's time, positions and velocities, the first
    /// the arm at rest where it was.
    Cubic {
        knots: Vec<(f64, Vec<f64>, Vec<f64>)>,
    },
}

/// One joint under a speed command at time `t`: position and velocity.
fn speed_joint(q0: f64, v0: f64, v: f64, a: f64, hold_until: f64, t: f64) -> (f64, f64) {
    let ramp = ((v - v0).abs() / a).min(hold_until);
    let sign = (v - v0).signum();
    let tr = t.min(ramp);
    let mut q = q0 + v0 * tr + 0.5 * sign * a * tr * tr;
    let v1 = v0 + sign * a * ramp;
    let mut speed = v0 + sign * a * tr;
    if t > ramp {
        let th = t.min(hold_until) - ramp;
        q += v1 * th;
        speed = v1;
    }
    if t > hold_until {
        let down = v1.abs() / a;
        let td = (t - hold_until).min(down);
        q += v1 * td - 0.5 * v1.signum() * a * td * td;
        speed = v1 - v1.signum() * a * td;
    }
    (q, speed)
}

impl TimedMotion {
    /// Duration [s]: until every joint is at rest.
    pub fn duration(&self) -> f64 {
        match self {
            TimedMotion::Speed {
                v0,
                v,
                a,
                hold_until,
                ..
            } => v0
                .iter()
                .zip(v)
                .zip(a)
                .map(|((v0, v), a)| {
                    let ramp = ((v - v0).abs() / a).min(*hold_until);
                    let v1 = v0 + (v - v0).signum() * a * ramp;
                    hold_until + v1.abs() / a
                })
                .fold(*hold_until, f64::max),
            TimedMotion::Cubic { knots } => knots.last().map_or(0.0, |k| k.0),
        }
    }

    /// Joint values at time `t` since the start.
    pub fn sample(&self, t: f64, out: &mut [f64]) {
        match self {
            TimedMotion::Speed {
                start,
                v0,
                v,
                a,
                hold_until,
            } => {
                for (i, o) in out.iter_mut().enumerate() {
                    *o = speed_joint(start[i], v0[i], v[i], a[i], *hold_until, t).0;
                }
            }
            TimedMotion::Cubic { knots } => {
                let t = t.clamp(0.0, self.duration());
                let k = knots
                    .partition_point(|knot| knot.0 <= t)
                    .clamp(1, knots.len() - 1);
                let ((t0, p0, v0), (t1, p1, v1)) = (&knots[k - 1], &knots[k]);
                let h = t1 - t0;
                let s = (t - t0) / h;
                let (h00, h10, h01, h11) = (
                    2.0 * s.powi(3) - 3.0 * s * s + 1.0,
                    s.powi(3) - 2.0 * s * s + s,
                    -2.0 * s.powi(3) + 3.0 * s * s,
                    s.powi(3) - s * s,
                );
                for (i, o) in out.iter_mut().enumerate() {
                    *o = h00 * p0[i] + h10 * h * v0[i] + h01 * p1[i] + h11 * h * v1[i];
                }
            }
        }
    }
}

#[cfg(test)]
mod timed_tests {
    use super::*;

    #[test]
    fn a_speed_command_ramps_holds_and_stops() {
        let m = TimedMotion::Speed {
            start: vec![0.0],
            v0: vec![0.0],
            v: vec![1.0],
            a: vec![2.0],
            hold_until: 1.0,
        };
        // 0.5 s ramp (0.25 rad), 0.5 s hold (0.5 rad), 0.5 s down (0.25 rad).
        assert!((m.duration() - 1.5).abs() < 1e-12);
        let mut q = [0.0];
        m.sample(0.5, &mut q);
        assert!((q[0] - 0.25).abs() < 1e-12, "{q:?}");
        m.sample(1.0, &mut q);
        assert!((q[0] - 0.75).abs() < 1e-12, "{q:?}");
        m.sample(5.0, &mut q);
        assert!((q[0] - 1.0).abs() < 1e-12, "{q:?}");
    }

    #[test]
    fn a_cubic_passes_its_knots() {
        let m = TimedMotion::Cubic {
            knots: vec![
                (0.0, vec![0.0], vec![0.0]),
                (1.0, vec![0.5], vec![0.4]),
                (2.0, vec![1.0], vec![0.0]),
            ],
        };
        let mut q = [0.0];
        for (t, want) in [(0.0, 0.0), (1.0, 0.5), (2.0, 1.0), (9.0, 1.0)] {
            m.sample(t, &mut q);
            assert!((q[0] - want).abs() < 1e-12, "{t}: {q:?}");
        }
    }
}
