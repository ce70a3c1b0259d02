//! The world: table, objects, robots (arm + hand + wrist F/T + palm mouse), scripted agents,
//! stepped in lock-step by `step(dt)`. A run is a pure function of (world file, seed,
//! command sequence): all randomness comes from ChaCha streams seeded from the u64 seed
//! (stream 0: placement noise at construction; stream 1: sensor noise), every loop runs in
//! a fixed order over vectors, and nothing reads the wall clock.
//!
//! Step order: agents' scheduled events → arms → held objects follow their palms → hands
//! (fingers close, stop on contact or push free objects resting on the table aside or over,
//! sense) → grasp model per object (hold, slip, release, take-over, fall) → free objects fall
//! onto the table → wrist F/T and mouse sensors → truth flags.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector2, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::agents::{AgentSpec, ReceiverState, profile_force};
use crate::arms::{Arm, ArmModel};
use crate::geometry::Geometry;
use crate::grasp::{self, GraspContact};
use crate::hands::{self, Hand, HandReadings, Obstacle, ObstacleId, PALM, Pushable, Tilt};
use crate::kinematics::KinematicsError;
use crate::objects::{Object, ObjectMotion, TableSpec};
use crate::placement;
use crate::sensors::ft::{self, Wrench, WrenchAccumulator};
use crate::sensors::mouse::MouseSensor;
use crate::sensors::noise::gaussian;
use crate::sensors::proximity::SensorInstance;
use crate::sensors::tactile::TactileInstance;
use crate::truth::{ContactTruth, LIFT_HEIGHT, ObjectTruth, Truth};
use crate::world_file::{FtSpec, MouseSpec, WorldFileError, WorldSpec};

/// Errors of world construction and commands.
#[derive(Debug, Clone, PartialEq)]
pub enum WorldError {
    /// A bad world file.
    File(WorldFileError),
    /// No device of that name (and kind).
    NoSuchDevice(String),
    /// A rejected arm command.
    Kinematics(KinematicsError),
    /// A bad step size.
    BadStep(f64),
    /// A motion commanded to an arm in a protective stop (the reason).
    ProtectiveStop(String),
}

impl std::fmt::Display for WorldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::File(e) => e.fmt(f),
            Self::NoSuchDevice(n) => write!(f, "no device named \"{n}\" in this world"),
            Self::Kinematics(e) => e.fmt(f),
            Self::BadStep(dt) => write!(f, "step size must be positive and finite, got {dt}"),
            Self::ProtectiveStop(why) => write!(f, "the arm takes no motion: {why}"),
        }
    }
}

impl std::error::Error for WorldError {}

impl From<KinematicsError> for WorldError {
    fn from(e: KinematicsError) -> Self {
        Self::Kinematics(e)
    }
}

/// Stiffness of the table top for contacts [N/m] (a rigid slab).
pub const TABLE_STIFFNESS: f64 = 1e6;

/// A robot: arm, hand and wrist sensors.
#[derive(Debug, Clone)]
pub struct Robot {
    /// Arm device name.
    pub name: String,
    /// The arm.
    pub arm: Arm,
    /// Hand device name and hand.
    pub hand: Option<(String, Hand)>,
    /// Palm frame relative to the flange.
    pub mount: Isometry3<f64>,
    /// F/T spec and its last reading.
    pub ft: Option<(FtSpec, Wrench)>,
    /// Mouse spec and sensor.
    pub mouse: Option<(MouseSpec, MouseSensor)>,
    palm_prev: Option<Isometry3<f64>>,
    palm_velocity: Vector3<f64>,
    palm_acceleration: Vector3<f64>,
    push: Vector3<f64>,
    /// The F/T's force zero, drifted so far [N] (sensor frame).
    ft_drift: Vector3<f64>,
    /// Why the arm is in a protective stop, if it is: it carried more than its rated payload
    /// (see [`World::carried_mass`]).
    protective_stop: Option<String>,
}

impl Robot {
    /// Why the arm is in a protective stop (it carried more than its rated payload), if it is.
    pub fn protective_stop(&self) -> Option<&str> {
        self.protective_stop.as_deref()
    }

    /// Palm pose in the world.
    pub fn palm_pose(&self) -> Isometry3<f64> {
        self.arm.tool_pose() * self.mount
    }

    /// Palm linear velocity [m/s] (finite difference over the last step).
    pub fn palm_velocity(&self) -> Vector3<f64> {
        self.palm_velocity
    }

    /// Palm linear acceleration [m/s²].
    pub fn palm_acceleration(&self) -> Vector3<f64> {
        self.palm_acceleration
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct ObjectFlags {
    ever_held: bool,
    ever_lifted: bool,
    dropped: bool,
    handed_over: bool,
    agent_dropped: bool,
    caught: bool,
    slipping: bool,
    /// Moved by a push while free on the table.
    pushed: bool,
    /// Knocked over by a push.
    knocked_over: bool,
    /// A tip in progress (pushed about a support edge, not yet past it).
    tilt: Option<Tilt>,
    slip_velocity: Vector3<f64>,
    /// Force the holding hand applies to the object, world frame (for the F/T).
    hand_force: Vector3<f64>,
}

/// The simulated world.
#[derive(Debug, Clone)]
pub struct World {
    /// The spec it was built from.
    pub spec: WorldSpec,
    /// The seed.
    pub seed: u64,
    time: f64,
    steps: u64,
    gravity: Vector3<f64>,
    table: TableSpec,
    table_geom: Geometry,
    table_pose: Isometry3<f64>,
    objects: Vec<Object>,
    prev_poses: Vec<Isometry3<f64>>,
    flags: Vec<ObjectFlags>,
    /// Per object, the contact forces that last held it (the grasp model's fast path).
    certificates: Vec<Option<grasp::Certificate>>,
    /// Grasp evaluations the solver could not answer (expected: none).
    grasp_solver_failures: u64,
    /// Grasp conic programs solved (the rest were certified by the last solution).
    grasp_solves: u64,
    robots: Vec<Robot>,
    receivers: Vec<(usize, ReceiverState)>,
    sensor_rng: ChaCha8Rng,
    drift_rng: ChaCha8Rng,
}

impl World {
    /// Parse a world file's text and build the world.
    pub fn from_str(text: &str, file: &str, seed: u64) -> Result<Self, WorldError> {
        let spec = crate::world_file::parse_world(text, file).map_err(WorldError::File)?;
        Self::new(spec, seed)
    }

    /// Load a world file and build the world.
    pub fn load(path: &std::path::Path, seed: u64) -> Result<Self, WorldError> {
        Self::new(
            crate::world_file::load_world(path).map_err(WorldError::File)?,
            seed,
        )
    }

    /// Build from a validated spec.
    pub fn new(spec: WorldSpec, seed: u64) -> Result<Self, WorldError> {
        let invalid = |(_, message): (String, String)| {
            WorldError::File(WorldFileError {
                file: spec.name.clone(),
                line: 0,
                col: 0,
                message,
            })
        };
        spec.validate().map_err(invalid)?;
        let mut place_rng = ChaCha8Rng::seed_from_u64(seed);
        let mut sensor_rng = ChaCha8Rng::seed_from_u64(seed);
        sensor_rng.set_stream(1);
        // Drifts have a stream of their own, so that adding one leaves the noise draws of
        // every other sensor as they were.
        let mut drift_rng = ChaCha8Rng::seed_from_u64(seed);
        drift_rng.set_stream(2);
        let (table_geom, table_pose) = spec.table.body();
        // Object properties on stream 3 (objects::drawn_properties).
        let drawn = crate::objects::drawn_properties(&spec.objects, seed);
        let objects = placement::place_objects(&drawn, spec.table.height, |o| {
            let n = o.placement_noise;
            (
                gaussian(&mut place_rng, n.xy),
                gaussian(&mut place_rng, n.xy),
                gaussian(&mut place_rng, n.yaw),
            )
        })
        .map_err(invalid)?;
        let mut robots = Vec::with_capacity(spec.robots.len());
        for r in &spec.robots {
            let mut model = ArmModel::of(r.arm);
            model.chain.base = r.base.isometry();
            let arm = Arm::new(model, &r.joints)?;
            let hand = r.hand.as_ref().map(|h| {
                let mut hand = Hand::new(hands::model_for(h.model));
                hand.proximity_noise = h.proximity_noise;
                let pairs = hand.proximity_sensors.gain.len();
                hand.proximity_sensors = SensorInstance::draw(h.serial, pairs);
                hand.ambient_ir = spec.ambient_ir;
                hand.tactile_noise = h.tactile_noise;
                let cells = hand.tactile_sensors.dead.len();
                hand.tactile_sensors = TactileInstance::draw(h.serial, cells);
                (h.name.clone(), hand)
            });
            let mount = r
                .hand
                .as_ref()
                .map_or(Isometry3::identity(), |h| h.mount.isometry());
            robots.push(Robot {
                name: r.name.clone(),
                arm,
                hand,
                mount,
                ft: r.ft.clone().map(|f| (f, Wrench::default())),
                mouse: r.mouse.clone().map(|m| {
                    let mut s = MouseSensor::new(m.cpi, m.range, m.idle_after);
                    s.noise = m.noise_counts;
                    (m, s)
                }),
                palm_prev: None,
                ft_drift: Vector3::zeros(),
                protective_stop: None,
                palm_velocity: Vector3::zeros(),
                palm_acceleration: Vector3::zeros(),
                push: Vector3::zeros(),
            });
        }
        let receivers = spec
            .agents
            .iter()
            .enumerate()
            .filter_map(|(i, a)| match a {
                AgentSpec::Receiver { object, .. } => objects
                    .iter()
                    .position(|o| &o.spec.name == object)
                    .map(|idx| {
                        (
                            i,
                            ReceiverState {
                                object: idx,
                                holding_since: None,
                            },
                        )
                    }),
                _ => None,
            })
            .collect();
        let prev_poses = objects.iter().map(|o| o.pose).collect();
        let flags = vec![ObjectFlags::default(); objects.len()];
        let certificates = vec![None; objects.len()];
        let mut world = Self {
            gravity: Vector3::new(0.0, 0.0, -spec.gravity),
            table: spec.table,
            spec,
            seed,
            time: 0.0,
            steps: 0,
            table_geom,
            table_pose,
            objects,
            prev_poses,
            flags,
            certificates,
            grasp_solver_failures: 0,
            grasp_solves: 0,
            robots,
            receivers,
            sensor_rng,
            drift_rng,
        };
        // Initial sensing without motion, so readings exist before the first step.
        world.sense_hands(0.0);
        Ok(world)
    }

    /// Simulated time [s].
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The robots.
    pub fn robots(&self) -> &[Robot] {
        &self.robots
    }

    /// The objects.
    pub fn objects(&self) -> &[Object] {
        &self.objects
    }

    fn robot_index(&self, arm: &str) -> Result<usize, WorldError> {
        self.robots
            .iter()
            .position(|r| r.name == arm)
            .ok_or_else(|| WorldError::NoSuchDevice(arm.into()))
    }

    fn hand_index(&self, hand: &str) -> Result<usize, WorldError> {
        self.robots
            .iter()
            .position(|r| r.hand.as_ref().is_some_and(|(n, _)| n == hand))
            .ok_or_else(|| WorldError::NoSuchDevice(hand.into()))
    }

    /// The arm named `name`.
    pub fn arm(&self, name: &str) -> Result<&Arm, WorldError> {
        Ok(&self.robots[self.robot_index(name)?].arm)
    }

    /// The arm named `name`, mutable (commands).
    pub fn arm_mut(&mut self, name: &str) -> Result<&mut Arm, WorldError> {
        let i = self.robot_index(name)?;
        Ok(&mut self.robots[i].arm)
    }

    /// The robot of arm `arm`, for a motion command: refused while the arm is in a protective
    /// stop.
    fn robot_to_move(&self, arm: &str) -> Result<usize, WorldError> {
        let i = self.robot_index(arm)?;
        match &self.robots[i].protective_stop {
            Some(why) => Err(WorldError::ProtectiveStop(why.clone())),
            None => Ok(i),
        }
    }

    /// The arm `arm`, for a motion command (see [`Self::robot_to_move`]).
    fn arm_to_move(&mut self, arm: &str) -> Result<&mut Arm, WorldError> {
        let i = self.robot_to_move(arm)?;
        Ok(&mut self.robots[i].arm)
    }

    /// Start a joint-space move with each joint within its (speed, acceleration) cap.
    pub fn command_arm_joints(
        &mut self,
        arm: &str,
        goal: &[f64],
        caps: &[(f64, f64)],
    ) -> Result<(), WorldError> {
        Ok(self.arm_to_move(arm)?.command_joints_capped(goal, caps)?)
    }

    /// Start a straight-line move of the arm's tool (flange) frame at `speed` [m/s],
    /// ramping at `accel` [m/s²].
    pub fn command_arm_pose(
        &mut self,
        arm: &str,
        goal: Isometry3<f64>,
        speed: f64,
        accel: f64,
    ) -> Result<(), WorldError> {
        Ok(self
            .arm_to_move(arm)?
            .command_pose_paced(goal, speed, accel)?)
    }

    /// One setpoint of a servo stream: be at `goal` `period` [s] from now.
    pub fn command_arm_servo(
        &mut self,
        arm: &str,
        goal: &[f64],
        period: f64,
    ) -> Result<(), WorldError> {
        Ok(self.arm_to_move(arm)?.command_servo(goal, period)?)
    }

    /// Start a speed command: joint velocities reached at `accelerations`, held for
    /// `duration` [s], then a stop.
    pub fn command_arm_speed(
        &mut self,
        arm: &str,
        velocities: &[f64],
        accelerations: &[f64],
        duration: f64,
    ) -> Result<(), WorldError> {
        Ok(self
            .arm_to_move(arm)?
            .command_speed(velocities, accelerations, duration)?)
    }

    /// Start a timed joint trajectory (knots: time [s], positions, velocities).
    pub fn command_arm_trajectory(
        &mut self,
        arm: &str,
        knots: &[(f64, Vec<f64>, Vec<f64>)],
    ) -> Result<(), WorldError> {
        Ok(self.arm_to_move(arm)?.command_trajectory(knots)?)
    }

    /// Start a straight-line move that brings the palm of `arm`'s hand to `palm_goal`.
    pub fn command_palm_pose(
        &mut self,
        arm: &str,
        palm_goal: Isometry3<f64>,
        speed: f64,
    ) -> Result<(), WorldError> {
        let i = self.robot_to_move(arm)?;
        let flange_goal = palm_goal * self.robots[i].mount.inverse();
        Ok(self.robots[i].arm.command_pose(flange_goal, speed)?)
    }

    /// A straight-line move of the palm of `arm`'s hand to `palm_goal` at `speed` [m/s],
    /// ramping at `accel` [m/s²].
    pub fn command_palm_pose_paced(
        &mut self,
        arm: &str,
        palm_goal: Isometry3<f64>,
        speed: f64,
        accel: f64,
    ) -> Result<(), WorldError> {
        let i = self.robot_to_move(arm)?;
        let flange_goal = palm_goal * self.robots[i].mount.inverse();
        Ok(self.robots[i]
            .arm
            .command_pose_paced(flange_goal, speed, accel)?)
    }

    /// Bring the palm of `arm`'s hand to `palm_goal` by a joint-space move.
    pub fn command_palm_pose_via_joints(
        &mut self,
        arm: &str,
        palm_goal: Isometry3<f64>,
        speed_scale: f64,
    ) -> Result<(), WorldError> {
        let i = self.robot_to_move(arm)?;
        let flange_goal = palm_goal * self.robots[i].mount.inverse();
        Ok(self.robots[i]
            .arm
            .command_pose_via_joints(flange_goal, speed_scale)?)
    }

    /// The hand named `name`.
    pub fn hand(&self, name: &str) -> Result<&Hand, WorldError> {
        let i = self.hand_index(name)?;
        self.robots[i]
            .hand
            .as_ref()
            .map(|(_, h)| h)
            .ok_or_else(|| WorldError::NoSuchDevice(name.into()))
    }

    /// The hand named `name`, mutable (commands).
    pub fn hand_mut(&mut self, name: &str) -> Result<&mut Hand, WorldError> {
        let i = self.hand_index(name)?;
        self.robots[i]
            .hand
            .as_mut()
            .map(|(_, h)| h)
            .ok_or_else(|| WorldError::NoSuchDevice(name.into()))
    }

    /// The hand's sensor readings after the last step.
    pub fn hand_state(&self, name: &str) -> Result<&HandReadings, WorldError> {
        Ok(&self.hand(name)?.readings)
    }

    /// Palm pose of the hand named `name`.
    pub fn palm_pose(&self, hand: &str) -> Result<Isometry3<f64>, WorldError> {
        Ok(self.robots[self.hand_index(hand)?].palm_pose())
    }

    /// Last F/T reading of the sensor named `name` (sensor frame).
    pub fn ft_reading(&self, name: &str) -> Result<Wrench, WorldError> {
        self.robots
            .iter()
            .find_map(|r| {
                r.ft.as_ref()
                    .filter(|(s, _)| s.name == name)
                    .map(|(_, w)| *w)
            })
            .ok_or_else(|| WorldError::NoSuchDevice(name.into()))
    }

    /// Read and clear the mouse counts of the sensor named `name`.
    pub fn mouse_read(&mut self, name: &str) -> Result<(i32, i32), WorldError> {
        self.robots
            .iter_mut()
            .find_map(|r| {
                r.mouse
                    .as_mut()
                    .filter(|(s, _)| s.name == name)
                    .map(|(_, m)| m.take_counts())
            })
            .ok_or_else(|| WorldError::NoSuchDevice(name.into()))
    }

    fn sense_hands(&mut self, dt: f64) {
        // Disjoint field borrows: objects and table are read while robots are mutated.
        let table = Obstacle {
            id: ObstacleId::Table,
            geometry: &self.table_geom,
            pose: self.table_pose,
            stiffness: TABLE_STIFFNESS,
            optics: self.table.optics(),
        };
        let gravity = self.gravity.norm();
        let mut near: Vec<Obstacle<'_>> = Vec::with_capacity(self.objects.len() + 1);
        let mut pushable: Vec<Option<Pushable>> = Vec::with_capacity(self.objects.len() + 1);
        // What a pushed object can run into: every other object not in a receiver's hands.
        let blockers: Vec<Obstacle<'_>> = self
            .objects
            .iter()
            .enumerate()
            .filter(|(_, o)| o.motion != ObjectMotion::WithReceiver)
            .map(|(i, o)| Obstacle {
                id: ObstacleId::Object(i),
                geometry: &o.geometry,
                pose: o.pose,
                stiffness: o.spec.stiffness,
                optics: o.spec.optics(),
            })
            .collect();
        let mut moved: Vec<(usize, Isometry3<f64>, bool, Option<Tilt>)> = Vec::new();
        for r in &mut self.robots {
            let palm = r.arm.tool_pose() * r.mount;
            let Some((_, h)) = r.hand.as_mut() else {
                continue;
            };
            // Broad phase: only objects whose bounding sphere can meet the hand this step.
            near.clear();
            near.push(table);
            pushable.clear();
            pushable.push(None);
            let reach = h.reach() + 0.02;
            for (i, o) in self.objects.iter().enumerate() {
                if o.motion == ObjectMotion::WithReceiver {
                    continue;
                }
                let d = (o.pose.translation.vector - palm.translation.vector).norm();
                if d <= reach + o.bounding_radius {
                    near.push(Obstacle {
                        id: ObstacleId::Object(i),
                        geometry: &o.geometry,
                        pose: o.pose,
                        stiffness: o.spec.stiffness,
                        optics: o.spec.optics(),
                    });
                    pushable.push(pushable_on(o, &self.table, gravity, self.flags[i].tilt));
                }
            }
            let events = h.step_pushing(
                dt,
                &palm,
                &mut near,
                &pushable,
                &blockers,
                &mut self.sensor_rng,
            );
            for e in events {
                if let (ObstacleId::Object(i), Some(o)) =
                    (e.obstacle, near.iter().find(|o| o.id == e.obstacle))
                {
                    moved.push((i, o.pose, e.knocked_over, e.tilt));
                }
            }
        }
        drop(near);
        drop(blockers);
        // Tips not pushed on this step: held by a hand as they are, or set back upright.
        for (i, (o, f)) in self.objects.iter_mut().zip(&mut self.flags).enumerate() {
            let Some(t) = f.tilt else {
                continue;
            };
            if moved.iter().any(|m| m.0 == i) {
                continue;
            }
            let touched = self.robots.iter().any(|r| {
                r.hand.as_ref().is_some_and(|(_, h)| {
                    h.contacts
                        .iter()
                        .any(|c| c.obstacle == ObstacleId::Object(i))
                })
            });
            if o.motion != ObjectMotion::Resting {
                f.tilt = None;
            } else if !touched {
                o.pose = Translation3::from(t.edge.coords)
                    * UnitQuaternion::from_axis_angle(&t.axis, -t.angle)
                    * Translation3::from(-t.edge.coords)
                    * o.pose;
                f.tilt = None;
            }
        }
        for (i, pose, knocked, tilt) in moved {
            let o = &mut self.objects[i];
            let f = &mut self.flags[i];
            o.pose = pose;
            f.pushed = true;
            f.tilt = tilt;
            if knocked {
                f.knocked_over = true;
                // It now rests lying down: lifts are measured from there.
                o.rest_z = pose.translation.z;
            }
            let c = o.com_world();
            if !self.table.covers(c.x, c.y) {
                // Pushed off the edge.
                o.motion = ObjectMotion::Falling;
            }
        }
    }

    /// Grasp evaluations whose conic program the solver could not answer since the start
    /// (each counted as a slip without acceleration). Expected to stay 0.
    pub fn grasp_solver_failures(&self) -> u64 {
        self.grasp_solver_failures
    }

    /// Grasp conic programs solved since the start (a grasp the last solution still
    /// certifies costs none).
    pub fn grasp_solves(&self) -> u64 {
        self.grasp_solves
    }

    /// Advance the world by `dt` seconds.
    pub fn step(&mut self, dt: f64) -> Result<(), WorldError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(WorldError::BadStep(dt));
        }
        self.time += dt;
        self.steps += 1;
        let t = self.time;
        self.prev_poses.clear();
        self.prev_poses.extend(self.objects.iter().map(|o| o.pose));

        // 1. Scheduled agent events.
        for r in &mut self.robots {
            r.push = Vector3::zeros();
        }
        for a in &self.spec.agents {
            match a {
                AgentSpec::Drop {
                    object,
                    at,
                    pose,
                    velocity,
                } if *at > t - dt && *at <= t => {
                    if let Some(i) = self
                        .objects
                        .iter()
                        .position(|o| &o.spec.name == object && !o.spec.fixed)
                    {
                        let o = &mut self.objects[i];
                        o.pose = pose.isometry();
                        o.velocity = Vector3::new(velocity.0, velocity.1, velocity.2);
                        o.motion = ObjectMotion::Falling;
                        o.in_hand = None;
                        self.flags[i].agent_dropped = true;
                    }
                }
                AgentSpec::Push {
                    robot,
                    start,
                    duration,
                    force,
                } if t >= *start && t <= start + duration => {
                    if let Some(r) = self.robots.iter_mut().find(|r| &r.name == robot) {
                        r.push += Vector3::new(force.0, force.1, force.2);
                    }
                }
                _ => {}
            }
        }

        // 2. Arms, palm kinematics.
        for r in &mut self.robots {
            r.arm.step(dt);
            let palm = r.palm_pose();
            let v = r.palm_prev.map_or(Vector3::zeros(), |p| {
                (palm.translation.vector - p.translation.vector) / dt
            });
            r.palm_acceleration = if r.palm_prev.is_some() {
                (v - r.palm_velocity) / dt
            } else {
                Vector3::zeros()
            };
            r.palm_velocity = v;
            r.palm_prev = Some(palm);
        }

        // 3. Held objects follow their palm (with any slip).
        for (i, o) in self.objects.iter_mut().enumerate() {
            if let (ObjectMotion::Held { hand }, Some(rel)) = (o.motion, o.in_hand) {
                let palm = self.robots[hand].palm_pose();
                let slip_local = palm.rotation.inverse() * (self.flags[i].slip_velocity * dt);
                let rel = Translation3::from(slip_local) * rel;
                o.in_hand = Some(rel);
                o.pose = palm * rel;
            }
        }

        // 4. Hands.
        self.sense_hands(dt);

        // 5. Grasp model per object.
        let receivers: Vec<(Vector3<f64>, bool, usize)> = self.receiver_forces(t);
        for i in 0..self.objects.len() {
            self.update_object(i, dt, &receivers);
        }

        // 6. Wrist sensors.
        self.update_wrist_sensors(dt);

        // 7. Payloads.
        self.check_payloads();

        // 8. Truth flags.
        for (o, f) in self.objects.iter().zip(self.flags.iter_mut()) {
            if let ObjectMotion::Held { .. } = o.motion {
                f.ever_held = true;
                if o.pose.translation.z - o.rest_z > LIFT_HEIGHT {
                    f.ever_lifted = true;
                }
                if f.agent_dropped {
                    f.caught = true;
                }
            }
        }
        Ok(())
    }

    /// What robot `robot`'s arm carries [kg]: its hand and the objects the hand holds — what a
    /// payload rating counts (everything past the flange), statically: the dynamic load of a
    /// shake is not counted against it.
    pub fn carried_mass(&self, robot: usize) -> f64 {
        let hand = self.robots[robot]
            .hand
            .as_ref()
            .map_or(0.0, |(_, h)| h.model.mass);
        let held: f64 = self
            .objects
            .iter()
            .filter(|o| o.motion == ObjectMotion::Held { hand: robot })
            .map(|o| o.spec.mass)
            .sum();
        hand + held
    }

    /// An arm that carries more than its rated payload protective-stops, as its controller
    /// would (a UR5 or a WAM faults on the joint torques it cannot hold): it stops where it
    /// is, and stays stopped until [`World::reset_protective_stop`] finds the load within
    /// the rating (the hand let go).
    fn check_payloads(&mut self) {
        for i in 0..self.robots.len() {
            let (carried, rated) = (self.carried_mass(i), self.robots[i].arm.model.payload);
            let robot = &mut self.robots[i];
            if robot.protective_stop.is_none() && carried > rated {
                robot.arm.stop();
                robot.protective_stop = Some(format!(
                    "protective stop: the arm carries {carried:.2} kg (its hand and what the hand \
                     holds), more than its rated payload of {rated} kg"
                ));
            }
        }
    }

    /// Ends arm `arm`'s protective stop if what it carries is within its rated payload now;
    /// otherwise says why not.
    pub fn reset_protective_stop(&mut self, arm: &str) -> Result<(), String> {
        let i = self.load_within_rating(arm)?;
        self.robots[i].protective_stop = None;
        Ok(())
    }

    /// The index of arm `arm`'s robot if what the arm carries is within its rated payload;
    /// otherwise why not.
    pub fn load_within_rating(&self, arm: &str) -> Result<usize, String> {
        let i = self
            .robots
            .iter()
            .position(|r| r.name == arm)
            .ok_or_else(|| format!("no arm named \"{arm}\""))?;
        let (carried, rated) = (self.carried_mass(i), self.robots[i].arm.model.payload);
        if carried > rated {
            return Err(format!(
                "the arm still carries {carried:.2} kg, more than its rated payload of {rated} \
                 kg: open the hand first"
            ));
        }
        Ok(i)
    }

    /// Per receiver agent: (force on the object, holding, object index).
    fn receiver_forces(&mut self, t: f64) -> Vec<(Vector3<f64>, bool, usize)> {
        let mut out = Vec::with_capacity(self.receivers.len());
        for (agent, st) in &mut self.receivers {
            let AgentSpec::Receiver {
                start,
                direction,
                profile,
                weight_share,
                ..
            } = &self.spec.agents[*agent]
            else {
                continue;
            };
            let o = &self.objects[st.object];
            let held = matches!(
                o.motion,
                ObjectMotion::Held { .. } | ObjectMotion::WithReceiver
            );
            if st.holding_since.is_none() && t >= *start && held {
                st.holding_since = Some(t);
            }
            let Some(since) = st.holding_since else {
                out.push((Vector3::zeros(), false, st.object));
                continue;
            };
            let d = Vector3::new(direction.0, direction.1, direction.2).normalize();
            let f =
                d * profile_force(profile, t - since) - self.gravity * o.spec.mass * *weight_share;
            out.push((f, true, st.object));
        }
        out
    }

    fn update_object(&mut self, i: usize, dt: f64, receivers: &[(Vector3<f64>, bool, usize)]) {
        if self.objects[i].motion == ObjectMotion::Fixed {
            // Immovable: no grasp, no gravity (hands stop on it as on the table).
            return;
        }
        let agent_force: Vector3<f64> = receivers.iter().filter(|r| r.2 == i).map(|r| r.0).sum();
        let receiver_holds = receivers.iter().any(|r| r.2 == i && r.1);
        let mass = self.objects[i].spec.mass;
        let mu = self.objects[i].spec.friction;
        let stiffness = self.objects[i].spec.stiffness;
        let com = self.objects[i].com_world();
        let gyration = self.objects[i].bounding_radius / 2.0;
        let v_before = self.objects[i].velocity;
        // Contacts of each hand with this object; the holding hand first.
        let mut best: Option<(usize, grasp::GraspEvaluation)> = None;
        let order: Vec<usize> = match self.objects[i].motion {
            ObjectMotion::Held { hand } => std::iter::once(hand)
                .chain((0..self.robots.len()).filter(|&h| h != hand))
                .collect(),
            _ => (0..self.robots.len()).collect(),
        };
        for h in order {
            let r = &self.robots[h];
            let Some((_, hand)) = r.hand.as_ref() else {
                continue;
            };
            let contacts: Vec<GraspContact> = hand
                .contacts
                .iter()
                .filter(|c| c.obstacle == ObstacleId::Object(i))
                .map(|c| {
                    let max = if c.finger == PALM {
                        0.0
                    } else if hand.model.fingers[c.finger].actuator.backdrivable {
                        hand.fingers[c.finger].force_limit
                    } else {
                        f64::INFINITY
                    };
                    let patch = crate::sensors::tactile::patch_radius(c.force, stiffness);
                    GraspContact::from_link(c, max, patch)
                })
                .collect();
            if contacts.is_empty() {
                continue;
            }
            let mu_eff = (mu * hand.model.pad_friction).sqrt();
            let load = grasp::Load {
                force: (r.palm_acceleration - self.gravity) * mass - agent_force,
                com,
                mass,
                gyration,
            };
            let e = grasp::evaluate(&contacts, mu_eff, &load, &mut self.certificates[i]);
            self.grasp_solver_failures += u64::from(e.solver_failed);
            self.grasp_solves += u64::from(e.solves);
            if e.pressed {
                best = Some((h, e));
                break;
            }
        }
        let o = &mut self.objects[i];
        let f = &mut self.flags[i];
        f.slipping = false;
        f.hand_force = Vector3::zeros();
        match (o.motion, best) {
            (ObjectMotion::Held { hand }, Some((h, e))) if h == hand => {
                f.hand_force = e.applied;
                if e.holds {
                    f.slip_velocity = Vector3::zeros();
                    o.in_hand_spin = Vector3::zeros();
                } else {
                    f.slipping = true;
                    f.slip_velocity += e.slip_acceleration * dt;
                    // Turn in the hand about the contacts' centroid.
                    o.in_hand_spin += e.spin_acceleration * dt;
                    let angle = o.in_hand_spin * dt;
                    if angle.norm() > 0.0 {
                        let turn = UnitQuaternion::from_scaled_axis(angle);
                        let about = e.pivot.coords;
                        o.pose =
                            Translation3::from(about) * turn * Translation3::from(-about) * o.pose;
                        o.in_hand = Some(self.robots[hand].palm_pose().inverse() * o.pose);
                    }
                }
                o.velocity = self.robots[hand].palm_velocity + f.slip_velocity;
            }
            (ObjectMotion::Held { hand }, _) => {
                // The hand no longer presses on it: released (or pulled out).
                o.in_hand = None;
                o.in_hand_spin = Vector3::zeros();
                f.slip_velocity = Vector3::zeros();
                if receiver_holds {
                    o.motion = ObjectMotion::WithReceiver;
                    o.velocity = Vector3::zeros();
                    f.handed_over = true;
                } else {
                    o.motion = ObjectMotion::Falling;
                    o.velocity = self.robots[hand].palm_velocity;
                    if f.ever_held {
                        f.dropped = true;
                    }
                }
            }
            (ObjectMotion::Resting | ObjectMotion::Falling, Some((h, e))) if e.carries => {
                let palm = self.robots[h].palm_pose();
                o.in_hand = Some(palm.inverse() * o.pose);
                o.motion = ObjectMotion::Held { hand: h };
                o.velocity = self.robots[h].palm_velocity;
                f.slip_velocity = Vector3::zeros();
                f.hand_force = e.applied;
            }
            _ => {}
        }
        // Free fall and landing.
        if o.motion == ObjectMotion::Falling {
            o.velocity += self.gravity * dt;
            o.pose.translation.vector += o.velocity * dt;
            let lowest = o.geometry.min_z(&o.pose);
            let c = o.com_world();
            let floor = if self.table.covers(c.x, c.y) && lowest > self.table.height - 0.05 {
                self.table.height
            } else {
                0.0
            };
            if lowest <= floor {
                // It comes to rest on the face nearest below it: an object that lands tilted
                // (released by a grasp that held it tipped) falls flat, as it does once
                // nothing holds it up.
                o.pose.rotation = resting_rotation(&o.pose.rotation);
                o.pose.translation.z += floor - o.geometry.min_z(&o.pose);
                o.velocity = Vector3::zeros();
                o.motion = ObjectMotion::Resting;
                if f.ever_held && !f.handed_over {
                    f.dropped = true;
                }
            }
        }
        let prev = self.prev_poses[i].translation.vector;
        let v_now = (o.pose.translation.vector - prev) / dt;
        if let ObjectMotion::Held { .. } = o.motion {
            o.velocity = v_now;
        }
        o.acceleration = (v_now - v_before) / dt;
    }

    fn update_wrist_sensors(&mut self, dt: f64) {
        for ri in 0..self.robots.len() {
            let palm = self.robots[ri].palm_pose();
            // F/T: the wrench the hand exerts on the sensor.
            if let Some(spec) = self.robots[ri].ft.as_ref().map(|(s, _)| s.clone()) {
                let r = &self.robots[ri];
                let mut acc = WrenchAccumulator::default();
                if let Some((_, hand)) = r.hand.as_ref() {
                    let com = palm * Point3::from(hand.model.com);
                    acc.add((self.gravity - r.palm_acceleration) * hand.model.mass, &com);
                    // The table and fixed objects push back on the hand.
                    for c in hand.contacts.iter().filter(|c| match c.obstacle {
                        ObstacleId::Table => true,
                        ObstacleId::Object(i) => self.objects[i].motion == ObjectMotion::Fixed,
                    }) {
                        acc.add(-c.normal * c.force, &c.point);
                    }
                }
                acc.add(r.push, &Point3::from(palm.translation.vector));
                for (o, f) in self.objects.iter().zip(&self.flags) {
                    if o.motion == (ObjectMotion::Held { hand: ri }) {
                        acc.add(-f.hand_force, &o.com_world());
                    }
                }
                let sensor_frame = r.arm.tool_pose();
                let truth = acc.in_frame(&Isometry3::from_parts(
                    sensor_frame.translation,
                    palm.rotation,
                ));
                let drift = &mut self.robots[ri].ft_drift;
                ft::drift_step(drift, spec.force_drift, dt, &mut self.drift_rng);
                let (b, o) = (spec.force_bias, spec.thermal_offset);
                let bias = Vector3::new(b.0, b.1, b.2)
                    + ft::warm_up_offset(&Vector3::new(o.0, o.1, o.2), spec.warm_up_s, self.time)
                    + *drift;
                let w = ft::measure(
                    &truth,
                    &bias,
                    spec.force_noise,
                    spec.torque_noise,
                    &mut self.sensor_rng,
                );
                if let Some((_, reading)) = self.robots[ri].ft.as_mut() {
                    *reading = w;
                }
            }
            // Mouse: surface motion in front of the palm.
            if let Some((spec, _)) = self.robots[ri].mouse.as_ref() {
                let origin = palm * Point3::new(spec.position.0, spec.position.1, 0.0);
                let axis = palm.rotation * Vector3::z();
                let prev_palm = palm; // palm motion over the step from its velocity
                let palm_disp = self.robots[ri].palm_velocity * dt;
                let mut best: Option<(f64, Vector3<f64>, f64)> = None;
                let th = self
                    .table_geom
                    .cast_ray(&self.table_pose, &origin, &axis, 0.05);
                if let Some(h) = th {
                    best = Some((h.distance, Vector3::zeros(), self.table.texture));
                }
                for (i, o) in self.objects.iter().enumerate() {
                    if let Some(h) = o.geometry.cast_ray(&o.pose, &origin, &axis, 0.05)
                        && best.is_none_or(|b| h.distance < b.0)
                    {
                        let p = origin + axis * h.distance;
                        let local = o.pose.inverse() * p;
                        let disp = (o.pose * local) - (self.prev_poses[i] * local);
                        best = Some((h.distance, disp, o.spec.texture));
                    }
                }
                let surface = best.map(|(d, disp, tex)| {
                    let rel = prev_palm.rotation.inverse() * (disp - palm_disp);
                    (Vector2::new(rel.x, rel.y), d, tex)
                });
                if let Some((_, m)) = self.robots[ri].mouse.as_mut() {
                    m.step(dt, surface, &mut self.sensor_rng);
                }
            }
        }
    }

    /// Ground truth now, with its outcome verdicts: for every object lifted in a hand, a
    /// lift-and-shake test with the default [`crate::outcomes::ShakeTest`] on a clone of this
    /// world (so a truth with a held object costs a few thousand steps of the clone; this
    /// world is not changed). What `sim/truth` and reports serve.
    pub fn truth(&self) -> Truth {
        let mut t = self.state_truth();
        t.outcomes = crate::outcomes::outcomes(self, &t, &crate::outcomes::ShakeTest::default());
        t
    }

    /// Ground truth now without the lift-and-shake verdicts (`shake_*` are `None`; handover
    /// and fall caught are filled in): the cheap per-step snapshot for scripted motions and
    /// tests.
    pub fn state_truth(&self) -> Truth {
        let objects = self
            .objects
            .iter()
            .zip(&self.flags)
            .map(|(o, f)| {
                let h = o.pose.translation.z - o.rest_z;
                ObjectTruth {
                    name: o.spec.name.clone(),
                    pose: o.pose,
                    velocity: o.velocity,
                    motion: o.motion,
                    height_above_rest: h,
                    lifted: matches!(o.motion, ObjectMotion::Held { .. }) && h > LIFT_HEIGHT,
                    ever_lifted: f.ever_lifted,
                    dropped: f.dropped,
                    handed_over: f.handed_over,
                    caught: f.caught,
                    slipping: f.slipping,
                    displacement: o.com_world() - o.initial_pose * com_local(o),
                    pushed: f.pushed,
                    knocked_over: f.knocked_over,
                }
            })
            .collect();
        let mut contacts = Vec::new();
        let mut finger_joints = Vec::new();
        for r in &self.robots {
            if let Some((name, hand)) = r.hand.as_ref() {
                for c in &hand.contacts {
                    contacts.push(ContactTruth {
                        hand: name.clone(),
                        finger: if c.finger == PALM {
                            "palm".into()
                        } else {
                            hand.model.fingers[c.finger].name.into()
                        },
                        link: c.link,
                        obstacle: c.obstacle,
                        point: c.point,
                        force: c.force,
                    });
                }
                finger_joints.push((
                    name.clone(),
                    hand.fingers.iter().map(|f| f.joints.clone()).collect(),
                ));
            }
        }
        let mut t = Truth {
            time: self.time,
            steps: self.steps,
            objects,
            contacts,
            finger_joints,
            outcomes: crate::truth::Outcomes::default(),
        };
        t.outcomes = crate::outcomes::outcomes_without_shake(&t);
        t
    }
}

fn com_local(o: &Object) -> Point3<f64> {
    Point3::new(o.spec.com.0, o.spec.com.1, o.spec.com.2)
}

/// How a free object resists a push, if it rests on the table (not held, not falling, not
/// on the floor).
fn pushable_on(
    o: &Object,
    table: &TableSpec,
    gravity: f64,
    tilt: Option<Tilt>,
) -> Option<Pushable> {
    if o.motion != ObjectMotion::Resting {
        return None;
    }
    let c = o.com_world();
    if !table.covers(c.x, c.y) || (o.geometry.min_z(&o.pose) - table.height).abs() > 1e-3 {
        return None;
    }
    Some(Pushable {
        weight: o.spec.mass * gravity,
        mu: (o.spec.friction * table.friction).sqrt(),
        com: com_local(o),
        table_z: table.height,
        can_topple: !o
            .geometry
            .parts
            .iter()
            .all(|p| matches!(p.primitive, crate::geometry::Primitive::Sphere { .. })),
        radius: o.bounding_radius,
        tilt,
    })
}

/// `rotation` turned the least way that brings the object axis (±x, ±y or ±z of its frame)
/// nearest the vertical to vertical: the orientation in which it rests on the face nearest
/// below it.
fn resting_rotation(rotation: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    let nearest = [Vector3::x(), Vector3::y(), Vector3::z()]
        .into_iter()
        .map(|a| rotation * a)
        .map(|a| if a.z < 0.0 { -a } else { a })
        .max_by(|a, b| a.z.total_cmp(&b.z))
        .unwrap_or_else(Vector3::z);
    UnitQuaternion::rotation_between(&nearest, &Vector3::z())
        .map_or(*rotation, |turn| turn * rotation)
}
