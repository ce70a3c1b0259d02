//! The simulated arms: UR5 (CB3), Barrett WAM 7-DOF and a Baxter arm, with their DH tables
//! (`reference/hardware-protocols.md` §10), joint ranges and speeds, and a position-
//! controlled joint servo.
//!
//! A motion (a joint move, a Cartesian line, a speed command, a timed trajectory, a servo
//! stream) is planned as a **reference**, the setpoint the arm's controller generates; the
//! joints follow it through a second-order servo per joint ([`Servo`]): a PD loop with the
//! reference's velocity fed forward, `q̈ = ω²(r − q) + 2ζω(ṙ − q̇)`. On a smooth reference the
//! joints lag by about `r̈/ω²`; where the reference turns abruptly (a new goal, a streamed
//! setpoint, a stop) they lag, overshoot by `exp(−ζπ/√(1−ζ²))` of the step and settle. A
//! motion is over once its reference has ended and the joints have settled on it; settled,
//! they hold the reference exactly, as a servo holds its encoder count. A stop ramps the
//! reference to rest at each joint's acceleration limit, along the path it was on, and the
//! joints follow. The joints stay within their ranges (hard stops). The
//! gains are stated assumptions, not the vendors' (none publish them): stiff for the UR5,
//! softer for the cable-driven WAM, softest for Baxter's series-elastic joints, whose ±5 mm
//! accuracy (003) is otherwise not modelled as error.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::Isometry3;

use crate::kinematics::{
    CartesianMotion, DhChain, DhLink, IkOptions, IkSolution, JointLimit, JointMotion,
    KinematicsError, TimedMotion, centring_step, resolve_caps, solve_ik, solve_ik_best,
};

/// Which arm a model is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ArmKind {
    /// Universal Robots UR5 (CB3), 6 DOF (004).
    Ur5,
    /// Barrett WAM, 7 DOF (000).
    Wam7,
    /// One 7-DOF Baxter arm (003), in its own mount frame.
    Baxter,
}

/// An arm's kinematic model and limits.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmModel {
    /// Which arm.
    pub kind: ArmKind,
    /// Joint names, base to wrist.
    pub joint_names: Vec<&'static str>,
    /// The DH chain (base = mount in the world, tool = flange to tool frame).
    pub chain: DhChain,
    /// Per-joint ranges and speeds.
    pub limits: Vec<JointLimit>,
    /// Cartesian speed limit used for straight-line moves [m/s].
    pub max_linear_speed: f64,
    /// Payload limit [kg] (Baxter 2.2 kg, 003; UR5 5 kg; WAM 4 kg).
    pub payload: f64,
    /// How the joints follow the reference.
    pub servo: Servo,
}

/// A joint servo's loop: its natural frequency and damping ratio (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Servo {
    /// Natural frequency ω [rad/s].
    pub frequency: f64,
    /// Damping ratio ζ (below 1: a step overshoots).
    pub damping: f64,
}

/// Joints count as settled on their reference within this [rad]...
pub const SETTLED_POSITION: f64 = 1e-4;
/// ...and this speed [rad/s].
pub const SETTLED_SPEED: f64 = 2e-3;
/// The longest integration step of the servo [s].
const SERVO_STEP: f64 = 5e-4;

fn lim(lower: f64, upper: f64, max_speed: f64, max_accel: f64) -> JointLimit {
    JointLimit {
        lower,
        upper,
        max_speed,
        max_accel,
    }
}

/// UR5 DH table, hardware-protocols.md §10.1 (UR's published nominal values).
pub const UR5_DH: [DhLink; 6] = [
    DhLink::new(0.0, FRAC_PI_2, 0.089159, 0.0),
    DhLink::new(-0.425, 0.0, 0.0, 0.0),
    DhLink::new(-0.39225, 0.0, 0.0, 0.0),
    DhLink::new(0.0, FRAC_PI_2, 0.10915, 0.0),
    DhLink::new(0.0, -FRAC_PI_2, 0.09465, 0.0),
    DhLink::new(0.0, 0.0, 0.0823, 0.0),
];

/// WAM 7-DOF DH table, hardware-protocols.md §10.3 (libbarrett `wam7w.conf`, d7 = 0.0609).
pub const WAM7_DH: [DhLink; 7] = [
    DhLink::new(0.0, -FRAC_PI_2, 0.0, 0.0),
    DhLink::new(0.0, FRAC_PI_2, 0.0, 0.0),
    DhLink::new(0.045, -FRAC_PI_2, 0.55, 0.0),
    DhLink::new(-0.045, FRAC_PI_2, 0.0, 0.0),
    DhLink::new(0.0, -FRAC_PI_2, 0.30, 0.0),
    DhLink::new(0.0, FRAC_PI_2, 0.0, 0.0),
    DhLink::new(0.0, 0.0, 0.0609, 0.0),
];

/// Baxter arm DH table, hardware-protocols.md §10.4 (from `baxter.urdf`; w2's d includes
/// the 0.11355 m hand adapter).
pub const BAXTER_DH: [DhLink; 7] = [
    DhLink::new(0.069, -FRAC_PI_2, 0.27035, 0.0),
    DhLink::new(0.0, FRAC_PI_2, 0.0, FRAC_PI_2),
    DhLink::new(0.069, -FRAC_PI_2, 0.36442, 0.0),
    DhLink::new(0.0, FRAC_PI_2, 0.0, 0.0),
    DhLink::new(0.010, -FRAC_PI_2, 0.37429, 0.0),
    DhLink::new(0.0, FRAC_PI_2, 0.0, 0.0),
    DhLink::new(0.0, 0.0, 0.229525, 0.0),
];

impl ArmModel {
    /// UR5: every joint ±2π at 180°/s (UR5 CB3 data sheet [recall]; the wrist joints are
    /// also 180°/s on the CB3 [recall]).
    pub fn ur5() -> Self {
        let l = lim(-2.0 * PI, 2.0 * PI, PI, 2.0 * PI);
        Self {
            kind: ArmKind::Ur5,
            joint_names: vec![
                "shoulder_pan",
                "shoulder_lift",
                "elbow",
                "wrist_1",
                "wrist_2",
                "wrist_3",
            ],
            chain: DhChain::new(UR5_DH.to_vec()),
            limits: vec![l; 6],
            max_linear_speed: 1.0,
            payload: 5.0,
            // Assumed: a stiff industrial position loop.
            servo: Servo {
                frequency: 40.0,
                damping: 0.7,
            },
        }
    }

    /// WAM 7-DOF: joint ranges from the WAM manual / libbarrett `wam7w.conf` [recall];
    /// speeds are the conservative values of libbarrett's velocity safety limits [recall].
    pub fn wam7() -> Self {
        Self {
            kind: ArmKind::Wam7,
            joint_names: vec!["j1", "j2", "j3", "j4", "j5", "j6", "j7"],
            chain: DhChain::new(WAM7_DH.to_vec()),
            limits: vec![
                lim(-2.6, 2.6, 2.0, 6.0),
                lim(-2.0, 2.0, 2.0, 6.0),
                lim(-2.8, 2.8, 2.0, 6.0),
                lim(-0.9, 3.1, 2.0, 6.0),
                lim(-4.76, 1.24, 3.0, 10.0),
                lim(-1.6, 1.6, 3.0, 10.0),
                lim(-3.0, 3.0, 3.0, 10.0),
            ],
            max_linear_speed: 1.0,
            payload: 4.0,
            // Assumed: softer, cable drives.
            servo: Servo {
                frequency: 30.0,
                damping: 0.6,
            },
        }
    }

    /// Baxter arm (left/right share the chain; the mount differs): ranges and speed limits
    /// from `baxter.urdf` [recall: s0,s1,e0,e1 2.0 rad/s; w0,w1,w2 4.0 rad/s].
    pub fn baxter() -> Self {
        Self {
            kind: ArmKind::Baxter,
            joint_names: vec!["s0", "s1", "e0", "e1", "w0", "w1", "w2"],
            chain: DhChain::new(BAXTER_DH.to_vec()),
            limits: vec![
                lim(-1.70167, 1.70167, 2.0, 4.0),
                lim(-2.147, 1.047, 2.0, 4.0),
                lim(-3.0541, 3.0541, 2.0, 4.0),
                lim(-0.05, 2.618, 2.0, 4.0),
                lim(-3.059, 3.059, 4.0, 8.0),
                lim(-FRAC_PI_2, 2.094, 4.0, 8.0), // URDF: −1.5707
                lim(-3.059, 3.059, 4.0, 8.0),
            ],
            max_linear_speed: 0.5,
            payload: 2.2,
            // Assumed: softest, series-elastic actuators.
            servo: Servo {
                frequency: 15.0,
                damping: 0.5,
            },
        }
    }

    /// The model of a kind.
    pub fn of(kind: ArmKind) -> Self {
        match kind {
            ArmKind::Ur5 => Self::ur5(),
            ArmKind::Wam7 => Self::wam7(),
            ArmKind::Baxter => Self::baxter(),
        }
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.chain.dof()
    }

    /// Check a joint target against length, finiteness and ranges.
    pub fn check_joints(&self, q: &[f64]) -> Result<(), KinematicsError> {
        if q.len() != self.dof() {
            return Err(KinematicsError::WrongJointCount {
                expected: self.dof(),
                got: q.len(),
            });
        }
        for (i, (&v, l)) in q.iter().zip(&self.limits).enumerate() {
            if !v.is_finite() {
                return Err(KinematicsError::NonFinite);
            }
            if !l.contains(v) {
                return Err(KinematicsError::OutOfRange {
                    joint: i,
                    value: v,
                    lower: l.lower,
                    upper: l.upper,
                });
            }
        }
        Ok(())
    }
}

/// Cartesian tracking error that aborts a straight-line move [m].
pub const TRACKING_FAULT_POSITION: f64 = 1e-3;
/// Cartesian tracking orientation error that aborts a straight-line move [rad].
pub const TRACKING_FAULT_ORIENTATION: f64 = 1e-2;

/// Fastest joint motion [rad/s] a redundant arm makes in its null space, while following a
/// Cartesian line, to centre its joints in their ranges (well under the joint speed limits).
pub const CENTRING_SPEED: f64 = 0.3;

/// What the arm is doing.
#[derive(Debug, Clone, PartialEq)]
pub enum ArmMotion {
    /// Holding its joints.
    Idle,
    /// Following a joint-space line.
    Joint(JointMotion),
    /// Following a Cartesian line of the tool frame.
    Cartesian(CartesianMotion),
    /// Following a speed command or a timed trajectory.
    Timed(TimedMotion),
}

/// A simulated arm: model, joint state, the reference the joints follow, and the motion
/// that generates it.
#[derive(Debug, Clone)]
pub struct Arm {
    /// Kinematics and limits.
    pub model: ArmModel,
    q: Vec<f64>,
    qd: Vec<f64>,
    /// The servo's setpoint and its velocity.
    reference: Vec<f64>,
    reference_velocity: Vec<f64>,
    motion: ArmMotion,
    t_motion: f64,
    /// The speed the Cartesian motion under way was commanded at [m/s].
    cartesian_speed: f64,
    /// The acceleration it was commanded at [m/s²].
    cartesian_accel: f64,
    fault: Option<String>,
    ik: IkOptions,
}

impl Arm {
    /// An arm at joint values `q` (clamped into range).
    pub fn new(model: ArmModel, q: &[f64]) -> Result<Self, KinematicsError> {
        model.check_joints(q)?;
        let n = model.dof();
        Ok(Self {
            model,
            q: q.to_vec(),
            qd: vec![0.0; n],
            reference: q.to_vec(),
            reference_velocity: vec![0.0; n],
            motion: ArmMotion::Idle,
            t_motion: 0.0,
            cartesian_speed: 0.0,
            cartesian_accel: 0.0,
            fault: None,
            // Per servo step the target moves little: a few iterations from the last joints.
            ik: IkOptions {
                max_iterations: 50,
                ..IkOptions::default()
            },
        })
    }

    /// Joint positions [rad].
    pub fn joints(&self) -> &[f64] {
        &self.q
    }

    /// Joint velocities [rad/s].
    pub fn joint_velocities(&self) -> &[f64] {
        &self.qd
    }

    /// Tool pose in the world.
    pub fn tool_pose(&self) -> Isometry3<f64> {
        // q has the right length and finite values by construction.
        self.model
            .chain
            .forward(&self.q)
            .unwrap_or(self.model.chain.base)
    }

    /// Whether a motion is in progress: its reference still moving, or the joints not yet
    /// settled on it.
    pub fn is_moving(&self) -> bool {
        !matches!(self.motion, ArmMotion::Idle) || !self.settled()
    }

    /// Whether the joints are at rest on the reference.
    fn settled(&self) -> bool {
        self.q
            .iter()
            .zip(&self.reference)
            .all(|(q, r)| (q - r).abs() <= SETTLED_POSITION)
            && self.qd.iter().all(|v| v.abs() <= SETTLED_SPEED)
    }

    /// The joints that put the tool at `goal`, searched from the reference (a full IK solve).
    fn solve_from_reference(&self, goal: &Isometry3<f64>) -> Result<IkSolution, KinematicsError> {
        let full = IkOptions {
            max_iterations: 300,
            ..self.ik
        };
        solve_ik(
            &self.model.chain,
            &self.model.limits,
            goal,
            &self.reference,
            &full,
        )
    }

    /// The tool pose the reference puts the arm in (where the controller's plan has it).
    fn reference_pose(&self) -> Isometry3<f64> {
        self.model
            .chain
            .forward(&self.reference)
            .unwrap_or(self.model.chain.base)
    }

    /// The last motion fault (IK failure along a Cartesian line), if any.
    pub fn fault(&self) -> Option<&str> {
        self.fault.as_deref()
    }

    /// Start a joint-space move to `goal` at `speed_scale` of the joint speed and
    /// acceleration limits.
    pub fn command_joints(
        &mut self,
        goal: &[f64],
        speed_scale: f64,
    ) -> Result<(), KinematicsError> {
        let s = speed_scale.clamp(1e-3, 1.0);
        let caps: Vec<(f64, f64)> = self
            .model
            .limits
            .iter()
            .map(|l| (l.max_speed * s, l.max_accel * s))
            .collect();
        self.command_joints_capped(goal, &caps)
    }

    /// Start a joint-space move to `goal` with each joint within its (speed, acceleration)
    /// cap (see [`resolve_caps`]), as a controller given per-joint speeds and accelerations.
    pub fn command_joints_capped(
        &mut self,
        goal: &[f64],
        caps: &[(f64, f64)],
    ) -> Result<(), KinematicsError> {
        self.model.check_joints(goal)?;
        // The same goal again (a controller re-sending its setpoint to keep the watchdog
        // fed) continues the motion under way instead of restarting it from rest.
        if let ArmMotion::Joint(m) = &self.motion
            && m.caps == resolve_caps(&self.model.limits, caps)
            && m.goal.len() == goal.len()
            && m.goal.iter().zip(goal).all(|(a, b)| (a - b).abs() < 1e-9)
        {
            return Ok(());
        }
        self.begin(ArmMotion::Joint(JointMotion::plan_capped(
            &self.reference,
            goal,
            &self.model.limits,
            caps,
        )));
        Ok(())
    }

    /// Start a straight-line move of the tool frame to `goal` at `speed` [m/s] (capped by
    /// the arm's limit), reaching it in a quarter of a second.
    pub fn command_pose(
        &mut self,
        goal: Isometry3<f64>,
        speed: f64,
    ) -> Result<(), KinematicsError> {
        self.command_pose_paced(goal, speed, 4.0 * speed)
    }

    /// Start a straight-line move of the tool frame to `goal` at `speed` [m/s], ramping at
    /// `accel` [m/s²]. The goal is checked for reachability by IK before the move starts.
    pub fn command_pose_paced(
        &mut self,
        goal: Isometry3<f64>,
        speed: f64,
        accel: f64,
    ) -> Result<(), KinematicsError> {
        let v = speed.clamp(1e-4, self.model.max_linear_speed);
        let accel = if accel.is_finite() && accel > 0.0 {
            accel
        } else {
            4.0 * v
        };
        // The same goal again (a controller re-sending its setpoint to keep the watchdog
        // fed) continues the line under way instead of restarting it from rest.
        if let ArmMotion::Cartesian(m) = &self.motion
            && self.cartesian_speed == v
            && self.cartesian_accel == accel
            && (m.goal.translation.vector - goal.translation.vector).norm() < 1e-9
            && m.goal.rotation.angle_to(&goal.rotation) < 1e-9
        {
            return Ok(());
        }
        // The goal of a line that has ended, again (a controller keeping its watchdog fed
        // while the joints settle): the reference is there within the IK's tolerance, and
        // a new line would only stir it (a redundant arm's centring moves it on).
        let there = self.reference_pose();
        if matches!(self.motion, ArmMotion::Idle)
            && (there.translation.vector - goal.translation.vector).norm()
                <= self.ik.position_tolerance
            && there.rotation.angle_to(&goal.rotation) <= self.ik.orientation_tolerance
        {
            return Ok(());
        }
        self.solve_from_reference(&goal)?;
        // A new goal while a line is under way (a controller streaming setpoints) starts
        // from the tool's current speed along the new line instead of from rest; otherwise
        // a goal replaced every tick would never get the tool moving.
        let start = self.reference_pose();
        let start_speed = match &self.motion {
            ArmMotion::Cartesian(m) => {
                let dir = (goal.translation.vector - start.translation.vector)
                    .try_normalize(1e-12)
                    .unwrap_or_default();
                m.linear_velocity(self.t_motion).dot(&dir).clamp(0.0, v)
            }
            _ => 0.0,
        };
        self.cartesian_speed = v;
        self.cartesian_accel = accel;
        self.begin(ArmMotion::Cartesian(CartesianMotion::plan_from_speed(
            start,
            goal,
            v,
            1.0,
            accel,
            4.0,
            start_speed,
        )));
        Ok(())
    }

    /// Move the tool to `goal` in joint space (IK once, then a synchronised joint move at
    /// `speed_scale`): the path is not straight, but it never passes a singularity the way
    /// a long Cartesian line may.
    pub fn command_pose_via_joints(
        &mut self,
        goal: Isometry3<f64>,
        speed_scale: f64,
    ) -> Result<(), KinematicsError> {
        let sol = self.solve_from_reference(&goal)?;
        self.command_joints(&sol.q, speed_scale)
    }

    /// One setpoint of a servo stream: be at `goal` `period` [s] from now (see
    /// [`JointMotion::servo`]).
    pub fn command_servo(&mut self, goal: &[f64], period: f64) -> Result<(), KinematicsError> {
        self.model.check_joints(goal)?;
        self.begin(ArmMotion::Joint(JointMotion::servo(
            &self.reference,
            goal,
            &self.model.limits,
            period,
        )));
        Ok(())
    }

    /// Turns the joints at `velocities` (rad/s), ramping at `accelerations` (rad/s²), for
    /// `duration` (s), then ramps them to rest (UR `speedj`); from the joints' present
    /// velocities. Refused if a speed is over its joint's limit or the joints would leave
    /// their ranges before they stop, as a controller's protective checks refuse it.
    pub fn command_speed(
        &mut self,
        velocities: &[f64],
        accelerations: &[f64],
        duration: f64,
    ) -> Result<(), KinematicsError> {
        let n = self.model.dof();
        let caps = resolve_caps(
            &self.model.limits,
            &accelerations.iter().map(|a| (0.0, *a)).collect::<Vec<_>>(),
        );
        let bad = velocities.len() != n
            || velocities
                .iter()
                .zip(&self.model.limits)
                .any(|(v, l)| !(v.abs() <= l.max_speed));
        if bad || !(duration.is_finite() && duration > 0.0) {
            return Err(KinematicsError::Refused(format!(
                "speed command {velocities:?} for {duration} s is outside the joints' speeds"
            )));
        }
        let motion = TimedMotion::Speed {
            start: self.reference.clone(),
            v0: self.reference_velocity.clone(),
            v: velocities.to_vec(),
            a: caps.iter().map(|c| c.1).collect(),
            hold_until: duration,
        };
        // Every 10 ms until rest, and at rest: the joints may pass a limit on the way.
        let duration = motion.duration();
        let mut q = vec![0.0; n];
        let steps = (duration / 0.01).ceil().clamp(1.0, 1e6) as usize;
        for k in 0..=steps {
            motion.sample(duration * k as f64 / steps as f64, &mut q);
            self.model.check_joints(&q)?;
        }
        self.begin(ArmMotion::Timed(motion));
        Ok(())
    }

    /// Follows `knots` (time, positions, velocities) from the joints where they are, cubic
    /// between knots (a timed trajectory). Every knot must be in range.
    pub fn command_trajectory(
        &mut self,
        knots: &[(f64, Vec<f64>, Vec<f64>)],
    ) -> Result<(), KinematicsError> {
        let n = self.model.dof();
        if knots.is_empty() {
            return Err(KinematicsError::Refused(
                "a trajectory needs at least one point".into(),
            ));
        }
        let mut all = vec![(0.0, self.reference.clone(), vec![0.0; n])];
        for (t, q, v) in knots {
            self.model.check_joints(q)?;
            if v.len() != n || !(*t > all[all.len() - 1].0) {
                return Err(KinematicsError::Refused(format!(
                    "trajectory knot at {t} s is out of order or has {} velocities",
                    v.len()
                )));
            }
            all.push((*t, q.clone(), v.clone()));
        }
        self.begin(ArmMotion::Timed(TimedMotion::Cubic { knots: all }));
        Ok(())
    }

    /// Starts `motion` from now, clearing the last motion's fault.
    fn begin(&mut self, motion: ArmMotion) {
        self.motion = motion;
        self.t_motion = 0.0;
        self.fault = None;
    }

    /// Stop: the reference ramps from its speed to rest at each joint's acceleration limit
    /// (a controlled stop, along the path it was on) and the joints follow it to rest. The
    /// last motion's fault, if any, stays.
    pub fn stop(&mut self) {
        self.motion = ArmMotion::Timed(TimedMotion::Speed {
            start: self.reference.clone(),
            v0: self.reference_velocity.clone(),
            v: self.reference_velocity.clone(),
            a: self.model.limits.iter().map(|l| l.max_accel).collect(),
            hold_until: 0.0,
        });
        self.t_motion = 0.0;
    }

    /// Advance the reference and the servo by `dt`.
    pub fn step(&mut self, dt: f64) {
        if dt <= 0.0 {
            return;
        }
        let prev = self.reference.clone();
        if self.advance_reference(dt) {
            self.motion = ArmMotion::Idle;
        }
        for ((v, r), p) in self
            .reference_velocity
            .iter_mut()
            .zip(&self.reference)
            .zip(&prev)
        {
            *v = (r - p) / dt;
        }
        self.follow(&prev, dt);
        if matches!(self.motion, ArmMotion::Idle) && self.settled() {
            // At rest on the reference: the servo holds it (as a real one holds its encoder
            // count), rather than creeping towards it for ever.
            self.q.clone_from(&self.reference);
            self.qd.iter_mut().for_each(|v| *v = 0.0);
        }
    }

    /// Moves the reference along the motion by `dt`; whether the motion is over.
    fn advance_reference(&mut self, dt: f64) -> bool {
        self.t_motion += dt;
        match &self.motion {
            ArmMotion::Idle => false,
            ArmMotion::Joint(m) => {
                m.sample(self.t_motion, &mut self.reference);
                self.t_motion >= m.duration()
            }
            ArmMotion::Timed(m) => {
                m.sample(self.t_motion, &mut self.reference);
                self.t_motion >= m.duration()
            }
            ArmMotion::Cartesian(m) => {
                let target = m.sample(self.t_motion);
                let ended = self.t_motion >= m.duration();
                // A redundant arm spends its spare freedom on staying clear of its joint
                // limits (the IK below corrects the tool for the step's first-order drift).
                let start = centring_step(
                    &self.model.chain,
                    &self.model.limits,
                    &self.reference,
                    CENTRING_SPEED * dt,
                )
                .unwrap_or_else(|_| self.reference.clone());
                // Track with the best iterate; fault only if it strays beyond a
                // repeatability-scale bound (the goal itself was checked at command time).
                match solve_ik_best(
                    &self.model.chain,
                    &self.model.limits,
                    &target,
                    &start,
                    &self.ik,
                ) {
                    Ok(sol)
                        if sol.position_error <= TRACKING_FAULT_POSITION
                            && sol.orientation_error <= TRACKING_FAULT_ORIENTATION =>
                    {
                        self.reference = sol.q;
                        ended
                    }
                    Ok(sol) => {
                        let e = KinematicsError::IkNotConverged {
                            position_error: sol.position_error,
                            orientation_error: sol.orientation_error,
                            iterations: sol.iterations,
                        };
                        self.fault = Some(e.to_string());
                        true
                    }
                    Err(e) => {
                        self.fault = Some(e.to_string());
                        true
                    }
                }
            }
        }
    }

    /// The joints follow the reference over `dt` (from `from`, linear across the step)
    /// through the servo loop, in steps of at most [`SERVO_STEP`], within their speed limits,
    /// stopped at their ranges.
    fn follow(&mut self, from: &[f64], dt: f64) {
        let Servo {
            frequency: w,
            damping: z,
        } = self.model.servo;
        let n = (dt / SERVO_STEP).ceil().max(1.0);
        let h = dt / n;
        for j in 0..self.q.len() {
            let (rd, limit) = (self.reference_velocity[j], self.model.limits[j]);
            let (mut q, mut v) = (self.q[j], self.qd[j]);
            for k in 1..=(n as usize) {
                let r = from[j] + rd * h * k as f64;
                let a = w * w * (r - q) + 2.0 * z * w * (rd - v);
                // The drives saturate at the joint's speed limit.
                v = (v + a * h).clamp(-limit.max_speed, limit.max_speed);
                q += v * h;
                if q < limit.lower || q > limit.upper {
                    q = q.clamp(limit.lower, limit.upper);
                    v = 0.0;
                }
            }
            self.q[j] = q;
            self.qd[j] = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    fn assert_close(a: &Vector3<f64>, b: &Vector3<f64>, tol: f64) {
        assert!((a - b).norm() < tol, "{a:?} vs {b:?}");
    }

    /// Steps `arm` at 2 ms until it stops, calling `every_100ms` each 0.1 s; the time taken.
    fn time_to_arrive(arm: &mut Arm, mut every_100ms: impl FnMut(&mut Arm)) -> f64 {
        let mut t = 0.0;
        for i in 1..=50_000 {
            arm.step(0.002);
            t += 0.002;
            if !arm.is_moving() {
                return t;
            }
            if i % 50 == 0 {
                every_100ms(arm);
            }
        }
        panic!("the arm did not arrive in 100 s");
    }

    #[test]
    fn resending_the_same_joint_goal_continues_the_motion_instead_of_restarting_it() {
        let goal = [0.8, -1.2, 1.0, -1.0, -1.2, 0.3];
        let start = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0];
        let mut once = Arm::new(ArmModel::ur5(), &start).unwrap();
        once.command_joints(&goal, 0.5).unwrap();
        let t_once = time_to_arrive(&mut once, |_| {});
        let mut resent = Arm::new(ArmModel::ur5(), &start).unwrap();
        resent.command_joints(&goal, 0.5).unwrap();
        let t_resent = time_to_arrive(&mut resent, |a| a.command_joints(&goal, 0.5).unwrap());
        assert!(
            (t_once - t_resent).abs() < 1e-9,
            "{t_once} s vs {t_resent} s"
        );
        // A new goal does restart the plan.
        let mut changed = Arm::new(ArmModel::ur5(), &start).unwrap();
        changed.command_joints(&goal, 0.5).unwrap();
        let other = [0.7, -1.2, 1.0, -1.0, -1.2, 0.3];
        let t_changed = time_to_arrive(&mut changed, |a| a.command_joints(&other, 0.5).unwrap());
        assert!(t_changed > t_once, "{t_changed} s vs {t_once} s");
        assert!((changed.joints()[0] - 0.7).abs() <= SETTLED_POSITION);
    }

    #[test]
    fn a_joint_move_takes_longer_at_a_lower_acceleration() {
        let goal = [0.8, -1.2, 1.0, -1.0, -1.2, 0.3];
        let start = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0];
        let timed = |accel_scale| {
            let mut arm = Arm::new(ArmModel::ur5(), &start).unwrap();
            let caps: Vec<(f64, f64)> = arm
                .model
                .limits
                .iter()
                .map(|l| (0.5 * l.max_speed, accel_scale * l.max_accel))
                .collect();
            arm.command_joints_capped(&goal, &caps).unwrap();
            time_to_arrive(&mut arm, |_| {})
        };
        let (brisk, gentle) = (timed(0.5), timed(0.05));
        assert!(gentle > brisk + 0.5, "{gentle} s vs {brisk} s");
    }

    #[test]
    fn a_servo_stream_is_followed_with_the_servos_lag_and_overshoot_within_the_joints_speeds() {
        let start = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0];
        let mut arm = Arm::new(ArmModel::ur5(), &start).unwrap();
        // 0.5 rad/s on the base, a setpoint every 8 ms (4 steps of 2 ms).
        let mut goal = start;
        let mut lags = Vec::new();
        for _ in 0..50 {
            goal[0] += 0.5 * 0.008;
            arm.command_servo(&goal, 0.008).unwrap();
            for _ in 0..4 {
                arm.step(0.002);
            }
            lags.push(goal[0] - arm.joints()[0]);
        }
        // The joint trails the stream: most at its start (a step in speed), then less as the
        // servo catches up with the fed-forward speed.
        let first = lags[..5].iter().cloned().fold(0.0, f64::max);
        assert!(first > 1e-3 && first < 0.02, "{lags:?}");
        assert!(lags[49].abs() < 0.2 * first, "{lags:?}");
        // A stream that stops: the joint runs past the last setpoint, comes back and settles
        // on it, at rest.
        let mut past: f64 = 0.0;
        for _ in 0..1000 {
            arm.step(0.002);
            past = past.max(arm.joints()[0] - goal[0]);
            if !arm.is_moving() {
                break;
            }
        }
        assert!(past > 1e-5 && past < 0.01, "overshoot {past}");
        assert!(!arm.is_moving());
        assert!((arm.joints()[0] - goal[0]).abs() <= SETTLED_POSITION);
        // A setpoint the base cannot reach in one period at its π rad/s is followed at that
        // speed: 8 ms later its reference is 8 ms × π on; the joint follows behind it.
        let mut far = goal;
        far[0] += 0.5;
        let before = arm.joints()[0];
        arm.command_servo(&far, 0.008).unwrap();
        for _ in 0..4 {
            arm.step(0.002);
        }
        let moved = arm.joints()[0] - before;
        assert!(moved > 0.0 && moved < PI * 0.008, "{moved}");
        assert!(arm.is_moving());
    }

    #[test]
    fn a_step_overshoots_as_the_servos_damping_says_and_a_stop_coasts_to_rest() {
        // A step of the reference 0.01 rad away: the UR5's 40 rad/s loop, damped 0.7,
        // overshoots it by exp(−ζπ/√(1−ζ²)) ≈ 4.6%, then settles on it.
        let start = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0];
        let mut arm = Arm::new(ArmModel::ur5(), &start).unwrap();
        arm.reference[0] = 0.01;
        let mut peak: f64 = 0.0;
        for _ in 0..1000 {
            let held = arm.reference.clone();
            arm.follow(&held, 0.002);
            peak = peak.max(arm.joints()[0]);
        }
        let z: f64 = 0.7;
        let expected = 0.01 * (1.0 + (-z * PI / (1.0 - z * z).sqrt()).exp());
        assert!(
            (peak - expected).abs() < 0.1 * (expected - 0.01),
            "{peak} vs {expected}"
        );
        assert!(!arm.is_moving());
        // A stop at speed: the joint ramps down at its acceleration limit and comes to rest
        // that far on (v²/2a), give or take the servo's lag. Stopped while it cruises, so that
        // the joint moves at the reference's speed.
        arm.command_joints(&[3.0, -1.57, 1.57, -1.57, -1.57, 0.0], 1.0)
            .unwrap();
        for _ in 0..400 {
            arm.step(0.002);
        }
        let (at, speed) = (arm.joints()[0], arm.joint_velocities()[0]);
        assert!(speed > 0.5, "{speed}");
        arm.stop();
        let mut last = at;
        for _ in 0..1000 {
            arm.step(0.002);
            assert!(
                arm.joint_velocities()[0] <= speed + 1e-9,
                "a stop never speeds up"
            );
            last = arm.joints()[0];
            if !arm.is_moving() {
                break;
            }
        }
        assert!(!arm.is_moving());
        let ramp = speed * speed / (2.0 * arm.model.limits[0].max_accel);
        assert!(
            (last - at - ramp).abs() < speed / 40.0,
            "{at} → {last}, ramp {ramp}"
        );
    }

    #[test]
    fn ur5_flange_at_zero_joints_matches_the_dh_table() {
        // By hand from §10.1: x = a2 + a3, y = −(d4 + d6), z = d1 − d5.
        let p = ArmModel::ur5()
            .chain
            .forward(&[0.0; 6])
            .unwrap()
            .translation
            .vector;
        assert_close(
            &p,
            &Vector3::new(-0.425 - 0.39225, -0.10915 - 0.0823, 0.089159 - 0.09465),
            1e-12,
        );
    }

    #[test]
    fn ur5_shoulder_lifted_points_the_upper_arm_up() {
        // q2 = −π/2 turns links 2 and 3 vertical; the wrist offsets rotate about y0.
        let p = ArmModel::ur5()
            .chain
            .forward(&[0.0, -FRAC_PI_2, 0.0, 0.0, 0.0, 0.0])
            .unwrap()
            .translation
            .vector;
        assert_close(
            &p,
            &Vector3::new(-0.09465, -0.19145, 0.089159 + 0.425 + 0.39225),
            1e-9,
        );
    }

    #[test]
    fn base_joint_rotates_the_flange_about_z() {
        for model in [ArmModel::ur5(), ArmModel::wam7(), ArmModel::baxter()] {
            let mut q = vec![0.3; model.dof()];
            let p0 = model.chain.forward(&q).unwrap().translation.vector;
            q[0] += 0.5;
            let p1 = model.chain.forward(&q).unwrap().translation.vector;
            let r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.5);
            assert_close(&p1, &(r * p0), 1e-9);
        }
    }

    #[test]
    fn wam_at_zero_joints_stands_straight_up() {
        // §10.3: the a3/a4 offsets cancel; height d3 + d5 + d7.
        let t = ArmModel::wam7().chain.forward(&[0.0; 7]).unwrap();
        assert_close(
            &t.translation.vector,
            &Vector3::new(0.0, 0.0, 0.55 + 0.30 + 0.0609),
            1e-12,
        );
        assert!(t.rotation.angle() < 1e-12);
    }

    #[test]
    fn wam_elbow_bend_moves_the_forearm_forward() {
        // q4 = π/2: the forearm (d5 + d7) turns to horizontal along +x of the elbow frame.
        let p = ArmModel::wam7()
            .chain
            .forward(&[0.0, 0.0, 0.0, FRAC_PI_2, 0.0, 0.0, 0.0])
            .unwrap()
            .translation
            .vector;
        // Elbow at (0.045, 0, 0.55); link 4's a = −0.045 now points down z; forearm along x.
        assert_close(
            &p,
            &Vector3::new(0.045 + 0.30 + 0.0609, 0.0, 0.55 + 0.045),
            1e-9,
        );
    }

    #[test]
    fn baxter_at_zero_joints_stretches_forward() {
        // §10.4 by hand: x = a1 + d3 + d5 + d7, z = d1 − a3 − a5.
        let p = ArmModel::baxter()
            .chain
            .forward(&[0.0; 7])
            .unwrap()
            .translation
            .vector;
        assert_close(
            &p,
            &Vector3::new(
                0.069 + 0.36442 + 0.37429 + 0.229525,
                0.0,
                0.27035 - 0.069 - 0.010,
            ),
            1e-9,
        );
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        for model in [ArmModel::ur5(), ArmModel::wam7(), ArmModel::baxter()] {
            let q: Vec<f64> = (0..model.dof()).map(|i| 0.2 + 0.1 * i as f64).collect();
            let j = model.chain.jacobian(&q).unwrap();
            let h = 1e-7;
            for c in 0..model.dof() {
                let mut qp = q.clone();
                qp[c] += h;
                let a = model.chain.forward(&q).unwrap().translation.vector;
                let b = model.chain.forward(&qp).unwrap().translation.vector;
                let fd = (b - a) / h;
                for r in 0..3 {
                    assert!(
                        (fd[r] - j[(r, c)]).abs() < 1e-5,
                        "{:?} joint {c}",
                        model.kind
                    );
                }
            }
        }
    }

    #[test]
    fn ik_recovers_the_pose_of_known_joint_values() {
        for model in [ArmModel::ur5(), ArmModel::wam7(), ArmModel::baxter()] {
            let q_true: Vec<f64> = (0..model.dof()).map(|i| 0.4 - 0.15 * i as f64).collect();
            let target = model.chain.forward(&q_true).unwrap();
            let q0: Vec<f64> = q_true.iter().map(|v| v + 0.15).collect();
            let sol = solve_ik(
                &model.chain,
                &model.limits,
                &target,
                &q0,
                &IkOptions::default(),
            )
            .unwrap_or_else(|e| panic!("{:?}: {e}", model.kind));
            let got = model.chain.forward(&sol.q).unwrap();
            assert!((got.translation.vector - target.translation.vector).norm() < 1e-5);
            assert!(got.rotation.angle_to(&target.rotation) < 1e-4);
            for (v, l) in sol.q.iter().zip(&model.limits) {
                assert!(l.contains(*v));
            }
        }
    }

    #[test]
    fn ik_reports_an_unreachable_target() {
        let model = ArmModel::ur5();
        let far =
            Isometry3::from_parts(Translation3::new(3.0, 0.0, 0.0), UnitQuaternion::identity());
        let r = solve_ik(
            &model.chain,
            &model.limits,
            &far,
            &[0.0, -1.0, 1.0, 0.0, 1.0, 0.0],
            &IkOptions::default(),
        );
        assert!(matches!(r, Err(KinematicsError::IkNotConverged { .. })));
    }

    #[test]
    fn joint_motion_respects_speed_limits_and_arrives() {
        let mut arm = Arm::new(ArmModel::baxter(), &[0.0; 7]).unwrap();
        let goal = [0.5, -0.5, 0.3, 1.0, -0.4, 0.6, 0.2];
        arm.command_joints(&goal, 1.0).unwrap();
        let dt = 0.002;
        for _ in 0..5000 {
            arm.step(dt);
            for (v, l) in arm.joint_velocities().iter().zip(&arm.model.limits) {
                assert!(v.abs() <= l.max_speed * 1.001, "{v} > {}", l.max_speed);
            }
            if !arm.is_moving() {
                break;
            }
        }
        assert!(!arm.is_moving());
        for (a, b) in arm.joints().iter().zip(goal) {
            assert!((a - b).abs() <= SETTLED_POSITION);
        }
    }

    #[test]
    fn out_of_range_joint_command_is_rejected() {
        let mut arm = Arm::new(ArmModel::baxter(), &[0.0; 7]).unwrap();
        let r = arm.command_joints(&[0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0], 1.0);
        assert!(matches!(
            r,
            Err(KinematicsError::OutOfRange { joint: 3, .. })
        ));
        assert!(!arm.is_moving());
    }

    #[test]
    fn cartesian_motion_follows_a_straight_line() {
        let q0 = [0.0, -1.2, 1.4, -1.77, -1.57, 0.0];
        let mut arm = Arm::new(ArmModel::ur5(), &q0).unwrap();
        let start = arm.tool_pose();
        let goal = Translation3::new(0.0, 0.0, -0.15) * start;
        arm.command_pose(goal, 0.25).unwrap();
        let dir = (goal.translation.vector - start.translation.vector).normalize();
        for _ in 0..2000 {
            arm.step(0.004);
            let p = arm.tool_pose().translation.vector - start.translation.vector;
            let off_line = (p - dir * p.dot(&dir)).norm();
            assert!(off_line < 5e-4, "left the line by {off_line}");
            if !arm.is_moving() {
                break;
            }
        }
        assert!(arm.fault().is_none());
        assert!((arm.tool_pose().translation.vector - goal.translation.vector).norm() < 3e-4);
    }
    #[test]
    fn a_goal_streamed_ahead_every_tick_keeps_the_tool_moving_at_speed() {
        // A controller (PreTouchClose's configuration controller) sends a new goal 0.5 mm
        // ahead of the tool every 10 ms. Each goal is a place to stop, so the tool settles
        // where it can still stop within 0.5 mm at the line's deceleration (4 × 0.05 m/s²):
        // v = √(2 · 0.2 · 0.0005) ≈ 1.41 cm/s. Restarting each line from rest, as the arm
        // did, gave 0.5 · 0.2 · 0.01² = 10 µm a tick: 1 mm/s.
        let q0 = [0.0, -1.2, 1.4, -1.77, -1.57, 0.0];
        let mut arm = Arm::new(ArmModel::ur5(), &q0).unwrap();
        let start = arm.tool_pose().translation.vector;
        for _ in 0..100 {
            let goal = Translation3::new(0.0005, 0.0, 0.0) * arm.tool_pose();
            arm.command_pose(goal, 0.05).unwrap();
            for _ in 0..5 {
                arm.step(0.002);
            }
        }
        let travelled = arm.tool_pose().translation.vector.x - start.x;
        // 1 s of streaming at up to 1.41 cm/s, less the first ticks' acceleration.
        assert!(travelled > 0.010, "travelled {travelled} m in 1 s");
        assert!(travelled < 0.0142, "travelled {travelled} m in 1 s");
        assert!(arm.fault().is_none());
    }

    #[test]
    fn centring_moves_the_joints_towards_mid_range_and_leaves_the_tool_where_it_is() {
        let model = ArmModel::wam7();
        let q = [0.9, 0.6, -0.4, 1.9, -2.7, 1.5, 2.8];
        let cost = |q: &[f64]| -> f64 {
            q.iter()
                .zip(&model.limits)
                .map(|(q, l)| {
                    let half = 0.5 * (l.upper - l.lower);
                    ((q - 0.5 * (l.upper + l.lower)) / half).powi(2)
                })
                .sum()
        };
        let tool = model.chain.forward(&q).unwrap();
        let next = centring_step(&model.chain, &model.limits, &q, 1e-3).unwrap();
        let moved = next
            .iter()
            .zip(&q)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(moved > 0.0 && moved <= 1e-3 + 1e-12, "moved {moved}");
        assert!(cost(&next) < cost(&q));
        let after = model.chain.forward(&next).unwrap();
        // First order in the null space: the tool moves by far less than the joints do.
        assert!((after.translation.vector - tool.translation.vector).norm() < 1e-5);
        // A 6-DOF arm has no spare freedom: no change.
        let ur5 = ArmModel::ur5();
        let q6 = [0.0, -1.2, 1.4, -1.77, -1.57, 0.0];
        assert_eq!(
            centring_step(&ur5.chain, &ur5.limits, &q6, 1e-3).unwrap(),
            q6.to_vec()
        );
    }
}
