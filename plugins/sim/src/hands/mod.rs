//! Hands: finger kinematics, actuation and their sensors.
//!
//! Every hand of the four documents is a set of planar serial fingers on a palm. A finger
//! is driven by one actuator coordinate `s` (motor angle) through per-joint transmission
//! rates; the rule that makes underactuated fingers wrap around objects (003, 004, 002 Fig.
//! 13) — and the BH8's TorqueSwitch (000) — is the same: **a link that touches stops itself
//! and every joint proximal to it; the joints distal to it keep moving at their "wrap"
//! rates; when no joint can move the finger is stalled and further actuator travel turns
//! into grip force** through the series stiffness of drive and object, up to the actuator's
//! force limit, where the actuator itself stalls (002's t1: target − actual > 20°). A drive
//! with a clutch before the proximal link ([`ActuatorModel::breakaway`], the TorqueSwitch)
//! first presses a touching proximal link on up to the clutch's breakaway force, and only
//! then lets the distal links wrap. The T42's fingers are the exception: tendon-driven, they
//! take the tendon's equilibrium instead ([`tendon`]).
//!
//! Frames. Palm frame: origin at the palm centre, z the approach direction (out of the
//! palm), the palm surface at z = 0. Finger base frame: origin at the proximal joint, y the
//! joint axis, a link at angle φ points along (sin φ, 0, cos φ) so positive flexion curls it
//! towards +x, the inner side. Link frame: z along the link, +x the inner pad normal.
//!
//! Free objects resting on the table give way to a link or the palm that presses on them
//! hard enough: they slide or are knocked over ([`push`]), and the link keeps its motion.
//!
//! Simplifications (documented in the crate docs): link contact stops a joint instantly (no
//! finger dynamics); the spread stops on contact but pushes nothing; a distal-only contact stops
//! the proximal joint as well; a stopped link stays stopped if the object is later pushed
//! away from it (until the finger opens).

pub mod bh8;
pub mod push;
pub mod reflex_sf;
pub mod robotiq3f;
pub mod t42;
pub mod tendon;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;

use crate::geometry::{Geometry, Primitive};
use crate::sensors::noise::gaussian;
use crate::sensors::proximity::{self, ProximityMount};
use crate::sensors::tactile::{self, TactileCell};

use push::{PushCtx, Pusher};
pub use push::{PushEvent, Pushable, Tilt};

/// Which hand a model is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum HandKind {
    /// Barrett BH8 (000).
    Bh8,
    /// ReFlex SF (003).
    ReflexSf,
    /// Two ReFlex fingers on an OpenHand T42 base (002).
    T42,
    /// Robotiq 3-finger adaptive gripper (004).
    Robotiq3f,
}

/// One link of a finger and the joint before it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkModel {
    /// Length from this joint to the next [m].
    pub length: f64,
    /// Capsule radius (half the finger thickness) [m].
    pub radius: f64,
    /// Constant angle added at this joint [rad] (e.g. the BH8 fingertip's built-in bend).
    pub fixed_offset: f64,
    /// Joint range [rad].
    pub limit: (f64, f64),
    /// dθ/ds while every joint is free.
    pub free_rate: f64,
    /// dθ/ds once a more proximal link has stopped.
    pub wrap_rate: f64,
    /// Share of the tendon/drive force that appears as normal force on this link.
    pub force_gain: f64,
}

/// The finger's actuator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorModel {
    /// Actuator range [rad].
    pub range: (f64, f64),
    /// Speed [rad/s].
    pub speed: f64,
    /// Largest drive force at the contact [N] (torque limit over the lever).
    pub max_force: f64,
    /// Drive + pad stiffness at the contact [N/m].
    pub stiffness: f64,
    /// Contact travel per actuator radian once stalled [m/rad].
    pub lever: f64,
    /// Drive force while wrapping (springs of the free joints) [N].
    pub preload: f64,
    /// Whether a load on the finger can drive the actuator back. A backdrivable finger
    /// gives way once the load along its contact normal exceeds its force limit; one that is
    /// not (the BH8's worm drives) holds its position against any load the grasp model puts
    /// on it — which adds no friction: that still comes from the squeeze alone.
    pub backdrivable: bool,
    /// A clutch between the drive and the proximal link (the BH8's TorqueSwitch): the
    /// proximal link's contact force at which it slips [N]. Until then a proximal link that
    /// touches presses on with the drive (and the distal ones do not move); once it slips
    /// that link holds where it stopped, pressing with this force, while the distal links
    /// close on, until the finger opens. `None`: the drive has no such clutch.
    pub breakaway: Option<f64>,
}

/// Spread / pre-shape: the finger base turns about the palm normal through `pivot`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpreadCoupling {
    /// Pivot in the palm frame.
    pub pivot: Vector3<f64>,
    /// +1 or −1 (fingers spread symmetrically).
    pub sign: f64,
    /// Fraction of the spread coordinate applied to this finger.
    pub ratio: f64,
}

/// A finger.
#[derive(Debug, Clone, PartialEq)]
pub struct FingerModel {
    /// Name (as the documents number them).
    pub name: &'static str,
    /// Base frame in the palm frame at zero spread.
    pub base: Isometry3<f64>,
    /// Spread coupling, if the finger spreads.
    pub spread: Option<SpreadCoupling>,
    /// Angle of the first link at zero flexion [rad].
    pub zero_angle: f64,
    /// Links, proximal first.
    pub links: Vec<LinkModel>,
    /// Its actuator.
    pub actuator: ActuatorModel,
    /// Proximity sensors.
    pub proximity: Vec<ProximityMount>,
    /// Tactile cells.
    pub tactile: Vec<TactileCell>,
    /// A tendon-driven two-link finger's transmission: its joints then follow the tendon's
    /// equilibrium ([`tendon`]) instead of stopping link by link on contact.
    pub tendon: Option<tendon::TendonModel>,
}

/// A hand model.
#[derive(Debug, Clone, PartialEq)]
pub struct HandModel {
    /// Which hand.
    pub kind: HandKind,
    /// Fingers.
    pub fingers: Vec<FingerModel>,
    /// Palm box half extents (the palm occupies z ∈ [−2·half.z, 0]).
    pub palm_half: Vector3<f64>,
    /// Hand mass [kg] (seen by the wrist F/T).
    pub mass: f64,
    /// Hand centre of mass in the palm frame [m].
    pub com: Vector3<f64>,
    /// Spread range [rad] (zero width: no spread).
    pub spread_range: (f64, f64),
    /// Spread speed [rad/s].
    pub spread_speed: f64,
    /// Friction coefficient of the finger pads.
    pub pad_friction: f64,
    /// Whether the actuator positions are reported (T42: no joint sensors, but the
    /// Dynamixel reports its own position; Robotiq: one encoder per finger).
    pub reports_actuators: bool,
}

impl FingerModel {
    /// Base frame in the palm frame at a spread value.
    pub fn base_at(&self, spread: f64) -> Isometry3<f64> {
        match self.spread {
            None => self.base,
            Some(c) => {
                let r =
                    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), c.sign * c.ratio * spread);
                Translation3::from(c.pivot) * r * Translation3::from(-c.pivot) * self.base
            }
        }
    }

    /// Link frames (origin at each link's joint) in the palm frame.
    pub fn link_frames(&self, spread: f64, joints: &[f64]) -> Vec<Isometry3<f64>> {
        let base = self.base_at(spread);
        let mut out = Vec::with_capacity(self.links.len());
        let mut phi = self.zero_angle;
        let mut p = Vector3::zeros();
        for (l, &q) in self.links.iter().zip(joints) {
            phi += q + l.fixed_offset;
            let rot = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), phi);
            out.push(base * Isometry3::from_parts(Translation3::from(p), rot));
            p += Vector3::new(phi.sin(), 0.0, phi.cos()) * l.length;
        }
        out
    }

    /// The joints of a finger at `joints` once its actuator has opened back to `s`: each
    /// joint no further closed than free motion at `s` allows (the springs open them).
    pub fn opened_joints(&self, joints: &[f64], s: f64) -> Vec<f64> {
        joints
            .iter()
            .zip(self.free_joints(s))
            .map(|(q, f)| q.min(f))
            .collect()
    }

    /// Free-motion joint values at actuator position `s`.
    pub fn free_joints(&self, s: f64) -> Vec<f64> {
        let t = s - self.actuator.range.0;
        self.links
            .iter()
            .map(|l| (l.free_rate * t).clamp(l.limit.0, l.limit.1))
            .collect()
    }
}

/// What a link touches.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub enum ObstacleId {
    /// The table.
    Table,
    /// World object by index.
    Object(usize),
}

/// Something fingers can touch, as the world hands it to the hand.
#[derive(Debug, Clone, Copy)]
pub struct Obstacle<'a> {
    /// Which.
    pub id: ObstacleId,
    /// Geometry.
    pub geometry: &'a Geometry,
    /// Pose in the world.
    pub pose: Isometry3<f64>,
    /// Contact stiffness [N/m].
    pub stiffness: f64,
    /// What the proximity sensors' light does at its surface.
    pub optics: proximity::Surface,
}

impl<'a> Obstacle<'a> {
    /// An obstacle with a plain matte grey surface, for rigs whose hands have no
    /// proximity sensors (what the light does there does not matter).
    pub fn matte(
        id: ObstacleId,
        geometry: &'a Geometry,
        pose: Isometry3<f64>,
        stiffness: f64,
    ) -> Self {
        Self {
            id,
            geometry,
            pose,
            stiffness,
            optics: proximity::Surface::matte(0.5),
        }
    }
}

/// A link (or palm) contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkContact {
    /// Finger index (`usize::MAX` for the palm).
    pub finger: usize,
    /// Link index within the finger.
    pub link: usize,
    /// What is touched.
    pub obstacle: ObstacleId,
    /// Contact point on the obstacle surface, world frame.
    pub point: Point3<f64>,
    /// Unit normal from the hand into the obstacle, world frame.
    pub normal: Vector3<f64>,
    /// Normal force the hand applies [N] (palm contacts: 0, a passive support).
    pub force: f64,
    /// Signed separation [m] (≤ 0 touching).
    pub distance: f64,
    /// Contact position along the link from its joint [m].
    pub along: f64,
    /// Contact position along the joint axis [m].
    pub across: f64,
}

/// Palm finger index marker in `LinkContact::finger`.
pub const PALM: usize = usize::MAX;
/// Separation below which a link counts as touching [m].
pub const TOUCH_TOLERANCE: f64 = 0.0005;
/// Largest joint increment per collision sub-step [rad].
const SUBSTEP_ANGLE: f64 = 0.01;
/// Pushes tried per finger sub-step before the link stops anyway.
const MAX_PUSHES_PER_SUBSTEP: usize = 4;

/// One finger's state.
#[derive(Debug, Clone, PartialEq)]
pub struct FingerState {
    /// Actuator position [rad].
    pub actuator: f64,
    /// Actuator target [rad].
    pub target: f64,
    /// Joint angles [rad].
    pub joints: Vec<f64>,
    /// Most distal link that has stopped on contact.
    pub stopped_upto: Option<usize>,
    /// Actuator travel since the finger stalled [rad] (elastic stretch).
    pub excess: f64,
    /// Drive force [N].
    pub drive_force: f64,
    /// Whether the actuator is stalled at its force limit.
    pub force_limited: bool,
    /// The grip force this finger may exert, as commanded (≤ the drive's limit) [N].
    pub force_limit: f64,
    /// The finger's own speed as a fraction of its actuator's (0, 1].
    pub speed_scale: f64,
    /// Its proximal clutch ([`ActuatorModel::breakaway`]) has slipped: the proximal link is
    /// held where it stopped until the finger opens.
    pub clutch_slipped: bool,
    /// A tendon-driven finger stalled at this torque limit (N·m) and has not moved since:
    /// until the limit or what it presses on changes, nothing does.
    pub stalled_at_torque: Option<f64>,
}

/// Readings a hand's own sensors produce each step.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct HandReadings {
    /// Actuator positions [rad] (encoders / servo feedback), if the hand reports them.
    pub actuator_positions: Vec<f64>,
    /// Actuator targets [rad].
    pub actuator_targets: Vec<f64>,
    /// Spread / pre-shape [rad].
    pub spread: f64,
    /// Proximity readings per finger, 10-bit counts (empty if the hand has none).
    pub proximity: Vec<Vec<u16>>,
    /// Tactile cell forces per finger [N] (empty if none).
    pub tactile: Vec<Vec<f64>>,
    /// Whether each finger has stopped moving (reached target, stalled or at its limit).
    pub finger_done: Vec<bool>,
}

/// What one finger's last contact query saw, so an unchanged configuration (finger still,
/// obstacles fixed relative to the palm — a held object) reuses it instead of querying again.
#[derive(Debug, Clone, Default)]
struct ContactCache {
    joints: Vec<f64>,
    spread: f64,
    palm: Option<Isometry3<f64>>,
    relative: Vec<(ObstacleId, Isometry3<f64>)>,
    contacts: Vec<LinkContact>,
}

/// Pose tolerance under which a configuration counts as unchanged [m, rad].
const CACHE_TOLERANCE: f64 = 1e-12;

fn same_pose(a: &Isometry3<f64>, b: &Isometry3<f64>) -> bool {
    (a.translation.vector - b.translation.vector).amax() <= CACHE_TOLERANCE
        && (a.rotation.coords - b.rotation.coords).amax() <= CACHE_TOLERANCE
}

/// A simulated hand.
#[derive(Debug, Clone)]
pub struct Hand {
    /// Model.
    pub model: HandModel,
    /// Finger states.
    pub fingers: Vec<FingerState>,
    /// Spread [rad].
    pub spread: f64,
    /// Spread target [rad].
    pub spread_target: f64,
    /// Speed scale (0, 1] of the spread drive (each finger has its own,
    /// [`FingerState::speed_scale`]).
    pub speed_scale: f64,
    /// Contacts after the last step.
    pub contacts: Vec<LinkContact>,
    /// Sensor readings after the last step.
    pub readings: HandReadings,
    /// Noise of the proximity sensors [counts].
    pub proximity_noise: f64,
    /// This hand's own proximity sensors (their gains): ideal for a bare `Hand::new`; a
    /// world draws them from the hand's serial.
    pub proximity_sensors: proximity::SensorInstance,
    /// Ambient IR the proximity detectors see [counts].
    pub ambient_ir: f64,
    /// Noise of the tactile cells [N].
    pub tactile_noise: f64,
    /// This hand's own tactile cells (dead cells, crosstalk): ideal for a bare `Hand::new`; a
    /// world draws them from the hand's serial.
    pub tactile_sensors: tactile::TactileInstance,
    link_geoms: Vec<Vec<Geometry>>,
    palm_geom: Geometry,
    cache: Vec<ContactCache>,
    /// Normal force each finger pushed a free object with during this step [N].
    push_force: Vec<f64>,
}

/// The finger's proximal link has stopped on contact behind a clutch that has not slipped
/// ([`ActuatorModel::breakaway`]): the drive presses it on and turns nothing else.
fn clutch_holds(m: &FingerModel, st: &FingerState) -> bool {
    m.actuator.breakaway.is_some() && st.stopped_upto == Some(0) && !st.clutch_slipped
}

fn series(a: f64, b: f64) -> f64 {
    if a <= 0.0 || b <= 0.0 {
        0.0
    } else {
        a * b / (a + b)
    }
}

impl Hand {
    /// A hand, open.
    pub fn new(model: HandModel) -> Self {
        let fingers = model
            .fingers
            .iter()
            .map(|f| FingerState {
                actuator: f.actuator.range.0,
                target: f.actuator.range.0,
                joints: f.free_joints(f.actuator.range.0),
                stopped_upto: None,
                excess: 0.0,
                drive_force: 0.0,
                force_limited: false,
                force_limit: f.actuator.max_force,
                speed_scale: 1.0,
                clutch_slipped: false,
                stalled_at_torque: None,
            })
            .collect();
        let link_geoms: Vec<Vec<Geometry>> = model
            .fingers
            .iter()
            .map(|f| {
                f.links
                    .iter()
                    .map(|l| {
                        Geometry::single(Primitive::Capsule {
                            radius: l.radius,
                            half_height: l.length / 2.0,
                        })
                    })
                    .collect()
            })
            .collect();
        let palm_geom = Geometry::single(Primitive::Cuboid {
            half: model.palm_half,
        });
        let spread = model.spread_range.0;
        let pairs = model.fingers.iter().map(|f| f.proximity.len()).sum();
        let cells = model.fingers.iter().map(|f| f.tactile.len()).sum();
        Self {
            model,
            fingers,
            spread,
            spread_target: spread,
            speed_scale: 1.0,
            contacts: Vec::new(),
            readings: HandReadings::default(),
            proximity_noise: proximity::DEFAULT_NOISE_COUNTS,
            proximity_sensors: proximity::SensorInstance::ideal(pairs),
            ambient_ir: proximity::DEFAULT_AMBIENT_COUNTS,
            tactile_noise: tactile::TAKKTILE_RESOLUTION,
            tactile_sensors: tactile::TactileInstance::ideal(cells),
            cache: vec![ContactCache::default(); link_geoms.len()],
            push_force: vec![0.0; link_geoms.len()],
            link_geoms,
            palm_geom,
        }
    }

    /// Command actuator targets [rad], one per finger (clamped to the ranges; extra or
    /// missing values leave fingers unchanged). Non-finite values are ignored.
    pub fn command_actuators(&mut self, targets: &[f64]) {
        for ((f, m), t) in self
            .fingers
            .iter_mut()
            .zip(&self.model.fingers)
            .zip(targets)
        {
            if t.is_finite() {
                f.target = t.clamp(m.actuator.range.0, m.actuator.range.1);
            }
        }
    }

    /// Command every finger to the same fraction of its actuator range (0 open, 1 closed).
    pub fn command_closure(&mut self, fraction: f64) {
        let targets: Vec<f64> = self
            .model
            .fingers
            .iter()
            .map(|m| {
                m.actuator.range.0
                    + fraction.clamp(0.0, 1.0) * (m.actuator.range.1 - m.actuator.range.0)
            })
            .collect();
        self.command_actuators(&targets);
    }

    /// Command the spread / pre-shape [rad].
    pub fn command_spread(&mut self, target: f64) {
        if target.is_finite() {
            self.spread_target = target.clamp(self.model.spread_range.0, self.model.spread_range.1);
        }
    }

    /// Speed scale (0, 1] of every actuator and the spread.
    pub fn set_speed_scale(&mut self, scale: f64) {
        if scale.is_finite() {
            self.speed_scale = scale.clamp(1e-3, 1.0);
            for f in &mut self.fingers {
                f.speed_scale = self.speed_scale;
            }
        }
    }

    /// The spread drive's speed scale (0, 1]; a non-finite value leaves it unchanged.
    pub fn set_spread_speed_scale(&mut self, scale: f64) {
        if scale.is_finite() {
            self.speed_scale = scale.clamp(1e-3, 1.0);
        }
    }

    /// Each finger's own speed scale (0, 1], one per finger (missing or non-finite values
    /// leave a finger unchanged).
    pub fn set_finger_speed_scales(&mut self, scales: &[f64]) {
        for (f, s) in self.fingers.iter_mut().zip(scales) {
            if s.is_finite() {
                f.speed_scale = s.clamp(1e-3, 1.0);
            }
        }
    }

    /// The grip force each finger may exert [N], one per finger, held to its drive's limit
    /// (+∞ is the limit itself; missing or NaN values leave a finger unchanged; negative
    /// ones are 0).
    pub fn set_force_limits(&mut self, limits: &[f64]) {
        for ((f, m), l) in self.fingers.iter_mut().zip(&self.model.fingers).zip(limits) {
            if !l.is_nan() {
                f.force_limit = l.clamp(0.0, m.actuator.max_force);
            }
        }
    }

    /// World pose of every finger link (palm pose given).
    pub fn link_poses(&self, palm: &Isometry3<f64>, finger: usize) -> Vec<Isometry3<f64>> {
        let f = &self.model.fingers[finger];
        f.link_frames(self.spread, &self.fingers[finger].joints)
            .into_iter()
            .map(|t| palm * t)
            .collect()
    }

    fn capsule_pose(frame: &Isometry3<f64>, link: &LinkModel) -> Isometry3<f64> {
        frame * Translation3::new(0.0, 0.0, link.length / 2.0)
    }

    /// Deepest contact of one link against the obstacles.
    fn link_contact(
        &self,
        finger: usize,
        link: usize,
        frame: &Isometry3<f64>,
        obstacles: &[Obstacle<'_>],
    ) -> Option<(ObstacleId, crate::geometry::ContactPoint)> {
        let mut best: Option<(ObstacleId, crate::geometry::ContactPoint)> = None;
        for o in obstacles {
            if let Some(c) = self.link_contact_with(finger, link, frame, o)
                && best.is_none_or(|(_, b)| c.distance < b.distance)
            {
                best = Some((o.id, c));
            }
        }
        best
    }

    /// The contact of one link with one obstacle, if they are within the touch tolerance.
    fn link_contact_with(
        &self,
        finger: usize,
        link: usize,
        frame: &Isometry3<f64>,
        o: &Obstacle<'_>,
    ) -> Option<crate::geometry::ContactPoint> {
        let lm = &self.model.fingers[finger].links[link];
        // Broad phase: the link's bounding box against the obstacle's.
        let a = frame.translation.vector;
        let b = (frame * Point3::new(0.0, 0.0, lm.length)).coords;
        let pad = Vector3::repeat(lm.radius + TOUCH_TOLERANCE);
        let (lo, hi) = (a.inf(&b) - pad, a.sup(&b) + pad);
        let (olo, ohi) = o.geometry.aabb(&o.pose);
        if (0..3).any(|k| hi[k] < olo[k] || lo[k] > ohi[k]) {
            return None;
        }
        let pose = Self::capsule_pose(frame, lm);
        self.link_geoms[finger][link].contact(&pose, o.geometry, &o.pose, TOUCH_TOLERANCE)
    }

    /// Σ ½ k p² over finger `i`'s links at `joints`: every link pressing `p` into an
    /// obstacle, `k` the pad in series with the obstacle (the tendon finger's contact
    /// energy, [`tendon`]).
    fn contact_energy(
        &self,
        i: usize,
        joints: &[f64],
        pad: f64,
        palm: &Isometry3<f64>,
        obstacles: &[Obstacle<'_>],
    ) -> f64 {
        let frames = self.model.fingers[i].link_frames(self.spread, joints);
        let mut e = 0.0;
        for (j, fr) in frames.iter().enumerate() {
            let frame = palm * fr;
            for o in obstacles {
                if let Some(c) = self.link_contact_with(i, j, &frame, o)
                    && c.distance < 0.0
                {
                    e += 0.5 * series(pad, o.stiffness) * c.distance * c.distance;
                }
            }
        }
        e
    }

    /// One step of a tendon-driven finger: the servo moves towards its target at its speed
    /// while its torque stays within the limit (a commanded effort below the finger's
    /// largest scales that limit down), and the joints take the tendon's equilibrium.
    fn step_tendon_finger(
        &mut self,
        i: usize,
        t: tendon::TendonModel,
        dt: f64,
        palm: &Isometry3<f64>,
        obstacles: &[Obstacle<'_>],
    ) {
        let m = &self.model.fingers[i];
        let st = &self.fingers[i];
        let max_move = m.actuator.speed * st.speed_scale * dt;
        let to = st.actuator + (st.target - st.actuator).clamp(-max_move, max_move);
        let effort = (st.force_limit / m.actuator.max_force).clamp(0.0, 1.0);
        let t = tendon::TendonModel {
            torque_limit: t.torque_limit * effort,
            ..t
        };
        // Stalled at this limit against something that has not moved relative to the hand:
        // nothing changes. (A raised effort presses on.)
        if st.stalled_at_torque == Some(t.torque_limit)
            && to >= st.actuator
            && self.cache_holds(i, palm, obstacles)
        {
            return;
        }
        let limits = [m.links[0].limit, m.links[1].limit];
        let energy = |th: [f64; 2]| self.contact_energy(i, &th, t.pad_stiffness, palm, obstacles);
        let result = t.advance(st.actuator, to, limits, st.joints[0], energy);
        let st = &mut self.fingers[i];
        st.stopped_upto = None;
        st.excess = 0.0;
        match result {
            Some((phi, e, stalled)) => {
                st.actuator = phi;
                st.joints = e.joints.to_vec();
                st.drive_force = e.tension;
                st.force_limited = stalled;
                st.stalled_at_torque = stalled.then_some(t.torque_limit);
            }
            // The joints cannot take up even the present excursion (both at their limits):
            // the servo holds where it is.
            None => {
                st.force_limited = true;
                st.stalled_at_torque = Some(t.torque_limit);
            }
        }
    }

    /// Advance actuators, spread and fingers by `dt` with the palm at `palm` (world), then
    /// recompute contacts and sensor readings. Every obstacle is immovable (see
    /// [`Hand::step_pushing`] for free objects that give way).
    pub fn step<R: Rng + ?Sized>(
        &mut self,
        dt: f64,
        palm: &Isometry3<f64>,
        obstacles: &[Obstacle<'_>],
        rng: &mut R,
    ) {
        let mut obstacles = obstacles.to_vec();
        self.step_pushing(dt, palm, &mut obstacles, &[], &[], rng);
    }

    /// [`Hand::step`] where some obstacles are free objects resting on the table
    /// (`pushable[k]` describes how `obstacles[k]` resists; `None`: immovable): a link or the
    /// palm pressing on one hard enough pushes or knocks it over ([`push`]) and keeps its
    /// motion. Moved obstacles get their new pose in `obstacles`; a pushed object stops
    /// against any of `blockers` (other objects, matched by id). Returns the pushes.
    pub fn step_pushing<R: Rng + ?Sized>(
        &mut self,
        dt: f64,
        palm: &Isometry3<f64>,
        obstacles: &mut [Obstacle<'_>],
        pushable: &[Option<Pushable>],
        blockers: &[Obstacle<'_>],
        rng: &mut R,
    ) -> Vec<PushEvent> {
        self.push_force.iter_mut().for_each(|f| *f = 0.0);
        let pushing = dt > 0.0 && pushable.iter().any(Option::is_some);
        let mut ctx = PushCtx {
            pushable,
            blockers,
            events: Vec::new(),
            tilts: pushable.iter().map(|p| p.and_then(|p| p.tilt)).collect(),
            yielding: Vec::new(),
        };
        if dt > 0.0 {
            self.advance_spread(dt, palm, obstacles);
            for i in 0..self.fingers.len() {
                let push = if pushing { Some(&mut ctx) } else { None };
                self.step_finger(i, dt, palm, obstacles, push);
                self.give_way_all(&mut ctx, palm, obstacles);
            }
        }
        self.update_contacts(palm, obstacles);
        if pushing && self.push_carried(palm, obstacles, &mut ctx) {
            self.give_way_all(&mut ctx, palm, obstacles);
            self.update_contacts(palm, obstacles);
        }
        self.sense(palm, obstacles, rng);
        ctx.events
    }

    /// The fingers a push moved an object into give way to it ([`Hand::give_way`]).
    fn give_way_all(
        &mut self,
        ctx: &mut PushCtx<'_, '_>,
        palm: &Isometry3<f64>,
        obstacles: &[Obstacle<'_>],
    ) {
        for j in std::mem::take(&mut ctx.yielding) {
            self.give_way(j, palm, obstacles);
        }
    }

    /// Moves the spread towards its target by at most its speed over `dt`, stopping where a
    /// spreading finger's link would press into an obstacle deeper than it does now: the
    /// spread drive stops on contact as the finger drives do (and, like them, pushes again
    /// once the obstacle has gone). Every obstacle is immovable to the spread: it pushes
    /// nothing.
    fn advance_spread(&mut self, dt: f64, palm: &Isometry3<f64>, obstacles: &[Obstacle<'_>]) {
        let ds = self.model.spread_speed * self.speed_scale * dt;
        let step = (self.spread_target - self.spread).clamp(-ds, ds);
        if step == 0.0 {
            return;
        }
        let now = self.spread;
        // No link deeper than it presses now, and none into anything it does not already press
        // into (a tolerance here would let it creep through an obstacle a step at a time).
        let allowed: Vec<f64> = self
            .spread_penetrations(now, palm, obstacles)
            .into_iter()
            .map(|d| d.max(0.0))
            .collect();
        let blocked = |s: f64| {
            self.spread_penetrations(s, palm, obstacles)
                .iter()
                .zip(&allowed)
                .any(|(d, a)| d > a)
        };
        if !blocked(now + step) {
            self.spread = now + step;
            return;
        }
        // Bisect the increment to the contact (2⁻¹² of a step's travel).
        let (mut free, mut hit) = (0.0, 1.0);
        for _ in 0..12 {
            let mid = 0.5 * (free + hit);
            if blocked(now + step * mid) {
                hit = mid;
            } else {
                free = mid;
            }
        }
        self.spread = now + step * free;
    }

    /// How deep each link of the spreading fingers presses into the obstacles at spread
    /// `spread` [m], link by link (the deepest obstacle for each): negative where it touches
    /// nothing.
    fn spread_penetrations(
        &self,
        spread: f64,
        palm: &Isometry3<f64>,
        obstacles: &[Obstacle<'_>],
    ) -> Vec<f64> {
        let mut depths = Vec::new();
        for (i, m) in self.model.fingers.iter().enumerate() {
            if m.spread.is_none() {
                continue;
            }
            for (j, frame) in m
                .link_frames(spread, &self.fingers[i].joints)
                .iter()
                .enumerate()
            {
                depths.push(
                    self.link_contact(i, j, &(palm * frame), obstacles)
                        .map_or(f64::NEG_INFINITY, |(_, c)| -c.distance),
                );
            }
        }
        depths
    }

    fn step_finger(
        &mut self,
        i: usize,
        dt: f64,
        palm: &Isometry3<f64>,
        obstacles: &mut [Obstacle<'_>],
        mut push: Option<&mut PushCtx<'_, '_>>,
    ) {
        if let Some(t) = self.model.fingers[i].tendon {
            self.step_tendon_finger(i, t, dt, palm, obstacles);
            return;
        }
        let m = &self.model.fingers[i];
        let st = &self.fingers[i];
        let max_move = m.actuator.speed * st.speed_scale * dt;
        let delta = (st.target - st.actuator).clamp(-max_move, max_move);
        if delta < 0.0 {
            // Opening: first the elastic stretch unloads, then the springs open the joints.
            let st = &mut self.fingers[i];
            let unload = (-delta).min(st.excess);
            st.excess -= unload;
            st.actuator += delta;
            if -delta > unload {
                st.joints = m.opened_joints(&st.joints, st.actuator);
                st.stopped_upto = None;
                st.clutch_slipped = false;
            }
            st.force_limited = false;
            return;
        }
        if delta == 0.0 {
            return;
        }
        // A finger stopped on something that has since moved away (released and settled, or
        // pushed by another finger) closes on, as a drive does once nothing resists it. When
        // nothing moved relative to the finger since the last contact query (a held object
        // lifted with the hand), that query's contacts answer. A proximal link held by a
        // slipped clutch stays where it is.
        let held = self.fingers[i].clutch_slipped.then_some(0);
        if let Some(j) = self.fingers[i].stopped_upto
            && Some(j) != held
        {
            let touches = if self.cache_holds(i, palm, obstacles) {
                self.cache[i].contacts.iter().any(|c| c.link == j)
            } else {
                let frame = palm * m.link_frames(self.spread, &self.fingers[i].joints)[j];
                self.link_contact(i, j, &frame, obstacles)
                    .is_some_and(|(_, c)| c.distance <= TOUCH_TOLERANCE)
            };
            if !touches {
                let st = &mut self.fingers[i];
                st.stopped_upto = held;
                st.excess = 0.0;
                st.force_limited = false;
            }
        }
        // Closing. Sub-step so no joint moves more than SUBSTEP_ANGLE between checks.
        let max_rate = m
            .links
            .iter()
            .map(|l| l.free_rate.abs().max(l.wrap_rate.abs()))
            .fold(0.0, f64::max);
        let n = ((delta * max_rate / SUBSTEP_ANGLE).ceil() as usize).clamp(1, 200);
        let d = delta / n as f64;
        let mut stall_k: Option<f64> = None;
        for _ in 0..n {
            if self.finger_stalled(i) {
                let k = *stall_k.get_or_insert_with(|| self.stall_stiffness(i, palm, obstacles));
                let m = &self.model.fingers[i];
                let st = &mut self.fingers[i];
                let force = m.actuator.preload + k * m.actuator.lever * (st.excess + d);
                if let Some(b) = m.actuator.breakaway
                    && clutch_holds(m, st)
                    && force >= b
                    && b < st.force_limit
                {
                    // The proximal link presses with the clutch's breakaway force: it slips,
                    // and the drive turns the distal links from here on.
                    st.clutch_slipped = true;
                    st.excess = 0.0;
                    st.actuator += d;
                    continue;
                }
                if force >= st.force_limit {
                    // Travel only as far as the force limit, not the whole sub-step.
                    let k_lever = k * m.actuator.lever;
                    if k_lever > 0.0 {
                        let reach = ((st.force_limit - m.actuator.preload) / k_lever - st.excess)
                            .clamp(0.0, d);
                        st.excess += reach;
                        st.actuator += reach;
                    }
                    st.force_limited = true;
                    break;
                }
                st.excess += d;
                st.actuator += d;
                continue;
            }
            self.close_substep(i, d, palm, obstacles, push.as_deref_mut());
        }
    }

    /// Move the free joints by one actuator increment `d`; if a link would penetrate, and
    /// the obstacle does not give way to the push ([`push`]), bisect the increment so it
    /// stops just at the surface, and stop it.
    fn close_substep(
        &mut self,
        i: usize,
        d: f64,
        palm: &Isometry3<f64>,
        obstacles: &mut [Obstacle<'_>],
        mut push: Option<&mut PushCtx<'_, '_>>,
    ) {
        let m = &self.model.fingers[i];
        let st = &self.fingers[i];
        let first_free = st.stopped_upto.map_or(0, |j| j + 1);
        let wrapping = st.stopped_upto.is_some();
        let saved = st.joints.clone();
        let rates: Vec<f64> = m
            .links
            .iter()
            .map(|l| if wrapping { l.wrap_rate } else { l.free_rate })
            .collect();
        let config = |f: f64| -> Vec<f64> {
            saved
                .iter()
                .zip(&m.links)
                .zip(&rates)
                .enumerate()
                .map(|(j, ((q, l), r))| {
                    if j >= first_free {
                        (q + r * d * f).clamp(l.limit.0, l.limit.1)
                    } else {
                        *q
                    }
                })
                .collect()
        };
        // Most distal moving link that penetrates in a configuration.
        let penetrating = |hand: &Self, obstacles: &[Obstacle<'_>], joints: &[f64]| {
            let frames = m.link_frames(hand.spread, joints);
            (first_free..m.links.len()).rev().find(|&j| {
                hand.link_contact(i, j, &(palm * frames[j]), obstacles)
                    .is_some_and(|(_, c)| c.distance <= 0.0)
            })
        };
        let full = config(1.0);
        let mut pushes = 0;
        let mut push_force: f64 = 0.0;
        let hit = loop {
            let Some(j) = penetrating(self, obstacles, &full) else {
                break None;
            };
            let Some(ctx) = push.as_deref_mut() else {
                break Some(j);
            };
            if pushes >= MAX_PUSHES_PER_SUBSTEP {
                break Some(j);
            }
            // The deepest contact of that link: does its obstacle give way?
            let frame = palm * m.link_frames(self.spread, &full)[j];
            let Some((id, c)) = self.link_contact(i, j, &frame, obstacles) else {
                break Some(j);
            };
            let Some(k) = obstacles.iter().position(|o| o.id == id) else {
                break Some(j);
            };
            let pusher = Pusher {
                finger: i,
                force_limit: self.link_force_limit(i, j),
                point: c.point2,
                normal: c.normal1,
                distance: c.distance,
            };
            match self.try_push(k, &pusher, palm, obstacles, ctx) {
                Some(f) => push_force = push_force.max(f),
                None => break Some(j),
            }
            pushes += 1;
        };
        self.push_force[i] = self.push_force[i].max(push_force);
        let Some(mut hit) = hit else {
            let st = &mut self.fingers[i];
            st.joints = full;
            st.actuator += d;
            return;
        };
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..5 {
            let mid = 0.5 * (lo + hi);
            match penetrating(self, obstacles, &config(mid)) {
                Some(j) => {
                    hi = mid;
                    hit = j;
                }
                None => lo = mid,
            }
        }
        let st = &mut self.fingers[i];
        st.joints = config(lo);
        st.actuator += d;
        st.stopped_upto = Some(st.stopped_upto.map_or(hit, |s| s.max(hit)));
    }

    /// The largest normal force link `j` of finger `i` can press with while it moves [N]:
    /// the finger's force limit, or for a proximal link behind a clutch that has not slipped,
    /// the clutch's breakaway force if that is lower.
    fn link_force_limit(&self, i: usize, j: usize) -> f64 {
        let st = &self.fingers[i];
        match self.model.fingers[i].actuator.breakaway {
            Some(b) if j == 0 && !st.clutch_slipped => st.force_limit.min(b),
            _ => st.force_limit,
        }
    }

    /// No joint of the finger can move: the last link stopped, every free joint is at its
    /// limit, or the proximal link stopped behind a clutch that has not slipped (the drive
    /// presses it on, and turns nothing else, until the clutch slips).
    fn finger_stalled(&self, i: usize) -> bool {
        let m = &self.model.fingers[i];
        let st = &self.fingers[i];
        if clutch_holds(m, st) {
            return true;
        }
        let first_free = st.stopped_upto.map_or(0, |j| j + 1);
        let wrapping = st.stopped_upto.is_some();
        m.links.iter().enumerate().skip(first_free).all(|(j, l)| {
            let rate = if wrapping { l.wrap_rate } else { l.free_rate };
            (rate > 0.0 && st.joints[j] >= l.limit.1)
                || (rate < 0.0 && st.joints[j] <= l.limit.0)
                || rate == 0.0
        })
    }

    /// Series stiffness of drive and the softest obstacle the finger touched at the last
    /// contact update (a finger stalled on its joint limits only sees the drive). Using the
    /// previous step's contacts saves a second round of geometry queries per step.
    fn stall_stiffness(&self, i: usize, _palm: &Isometry3<f64>, obstacles: &[Obstacle<'_>]) -> f64 {
        let m = &self.model.fingers[i];
        let k_obj = self
            .contacts
            .iter()
            .filter(|c| c.finger == i)
            .filter_map(|c| {
                obstacles
                    .iter()
                    .find(|o| o.id == c.obstacle)
                    .map(|o| o.stiffness)
            })
            .fold(f64::INFINITY, f64::min);
        if k_obj.is_finite() {
            series(m.actuator.stiffness, k_obj)
        } else {
            m.actuator.stiffness
        }
    }

    /// Whether finger `i`'s cached contacts still hold: its joints and the spread are those
    /// of the last query, and every obstacle sits where it was relative to the palm.
    fn cache_holds(&self, i: usize, palm: &Isometry3<f64>, obstacles: &[Obstacle<'_>]) -> bool {
        let cached = &self.cache[i];
        let palm_inv = palm.inverse();
        cached.palm.is_some()
            && cached.spread == self.spread
            && cached.joints == self.fingers[i].joints
            && cached.relative.len() == obstacles.len()
            && cached
                .relative
                .iter()
                .zip(obstacles)
                .all(|(a, o)| a.0 == o.id && same_pose(&a.1, &(palm_inv * o.pose)))
    }

    fn update_contacts(&mut self, palm: &Isometry3<f64>, obstacles: &[Obstacle<'_>]) {
        let mut contacts = Vec::new();
        for i in 0..self.fingers.len() {
            let stalled = self.finger_stalled(i);
            let m = &self.model.fingers[i];
            let st = &self.fingers[i];
            let first = contacts.len();
            let mut k_obj = f64::INFINITY;
            let cached = &self.cache[i];
            let unchanged = self.cache_holds(i, palm, obstacles);
            if unchanged {
                // Everything the finger touches moved rigidly with the palm: carry the
                // contacts along instead of querying again.
                let motion = palm * cached.palm.map_or(Isometry3::identity(), |p| p.inverse());
                for c in &cached.contacts {
                    let mut c = *c;
                    c.point = motion * c.point;
                    c.normal = motion.rotation * c.normal;
                    if let Some(o) = obstacles.iter().find(|o| o.id == c.obstacle) {
                        k_obj = k_obj.min(o.stiffness);
                    }
                    contacts.push(c);
                }
            }
            let frames = if unchanged {
                Vec::new()
            } else {
                m.link_frames(self.spread, &st.joints)
            };
            for (j, fr) in frames.iter().enumerate() {
                let frame = palm * fr;
                if let Some((id, c)) = self.link_contact(i, j, &frame, obstacles)
                    && c.distance <= TOUCH_TOLERANCE
                {
                    if let Some(o) = obstacles.iter().find(|o| o.id == id) {
                        k_obj = k_obj.min(o.stiffness);
                    }
                    let local = frame.inverse() * c.point1;
                    contacts.push(LinkContact {
                        finger: i,
                        link: j,
                        obstacle: id,
                        point: c.point2,
                        normal: c.normal1,
                        force: 0.0,
                        distance: c.distance,
                        along: local.z,
                        across: local.y,
                    });
                }
            }
            if !unchanged {
                let palm_inv = palm.inverse();
                self.cache[i] = ContactCache {
                    joints: st.joints.clone(),
                    spread: self.spread,
                    palm: Some(*palm),
                    relative: obstacles
                        .iter()
                        .map(|o| (o.id, palm_inv * o.pose))
                        .collect(),
                    contacts: contacts[first..].to_vec(),
                };
            } else {
                // Keep the reference relative poses of the actual query (no drift); move
                // the stored contacts with the palm.
                self.cache[i].palm = Some(*palm);
                self.cache[i].contacts = contacts[first..].to_vec();
            }
            let any = contacts.len() > first;
            if let Some(t) = m.tendon {
                // A tendon finger's links press as deep as its equilibrium put them.
                for c in &mut contacts[first..] {
                    let k = obstacles
                        .iter()
                        .find(|o| o.id == c.obstacle)
                        .map_or(t.pad_stiffness, |o| series(t.pad_stiffness, o.stiffness));
                    c.force = k * (-c.distance).max(0.0);
                }
                if !any {
                    self.fingers[i].drive_force = 0.0;
                }
                continue;
            }
            let k = if k_obj.is_finite() {
                series(m.actuator.stiffness, k_obj)
            } else {
                m.actuator.stiffness
            };
            let drive = if stalled {
                (m.actuator.preload + k * m.actuator.lever * st.excess).min(st.force_limit)
            } else if st.stopped_upto.is_some() {
                m.actuator.preload
            } else {
                0.0
            };
            // A finger that pushed a free object presses with the friction limit.
            let drive = drive.max(self.push_force[i]);
            // The drive force is shared by the touching links in proportion to their gains;
            // a proximal link held by a slipped clutch presses with the breakaway force
            // instead, and the drive acts on the distal links alone.
            let held = match m.actuator.breakaway {
                Some(b) if st.clutch_slipped => Some(b.min(st.force_limit)),
                _ => None,
            };
            let driven = |c: &LinkContact| held.is_none() || c.link > 0;
            let gains: f64 = contacts[first..]
                .iter()
                .filter(|c| driven(c))
                .map(|c: &LinkContact| m.links[c.link].force_gain)
                .sum();
            let held_contacts = contacts[first..].iter().filter(|c| !driven(c)).count();
            for c in &mut contacts[first..] {
                if !driven(c) {
                    c.force = held.unwrap_or(0.0) / held_contacts as f64;
                } else if gains > 0.0 {
                    c.force = drive * m.links[c.link].force_gain / gains;
                }
            }
            self.fingers[i].drive_force = if any { drive } else { 0.0 };
        }
        // Palm: a passive support.
        let palm_pose = palm * Translation3::new(0.0, 0.0, -self.model.palm_half.z);
        let (plo, phi) = self.palm_geom.aabb(&palm_pose);
        for o in obstacles {
            let (olo, ohi) = o.geometry.aabb(&o.pose);
            if (0..3)
                .any(|k| phi[k] + TOUCH_TOLERANCE < olo[k] || plo[k] - TOUCH_TOLERANCE > ohi[k])
            {
                continue;
            }
            if let Some(c) =
                self.palm_geom
                    .contact(&palm_pose, o.geometry, &o.pose, TOUCH_TOLERANCE)
                && c.distance <= TOUCH_TOLERANCE
            {
                contacts.push(LinkContact {
                    finger: PALM,
                    link: 0,
                    obstacle: o.id,
                    point: c.point2,
                    normal: c.normal1,
                    force: 0.0,
                    distance: c.distance,
                    along: 0.0,
                    across: 0.0,
                });
            }
        }
        self.contacts = contacts;
    }

    fn sense<R: Rng + ?Sized>(
        &mut self,
        palm: &Isometry3<f64>,
        obstacles: &[Obstacle<'_>],
        rng: &mut R,
    ) {
        let mut r = HandReadings {
            actuator_positions: if self.model.reports_actuators {
                self.fingers.iter().map(|f| f.actuator).collect()
            } else {
                Vec::new()
            },
            actuator_targets: self.fingers.iter().map(|f| f.target).collect(),
            spread: self.spread,
            proximity: Vec::new(),
            tactile: Vec::new(),
            finger_done: Vec::new(),
        };
        let has_prox = self.model.fingers.iter().any(|f| !f.proximity.is_empty());
        let has_tact = self.model.fingers.iter().any(|f| !f.tactile.is_empty());
        let mut first_pair = 0;
        let mut first_cell = 0;
        for i in 0..self.fingers.len() {
            let m = &self.model.fingers[i];
            let st = &self.fingers[i];
            r.finger_done.push(
                (st.target - st.actuator).abs() < 1e-9
                    || st.force_limited
                    || self.finger_stalled(i) && st.target > st.actuator,
            );
            let frames: Vec<Isometry3<f64>> = m
                .link_frames(self.spread, &st.joints)
                .into_iter()
                .map(|t| palm * t)
                .collect();
            if has_prox {
                let mut v = Vec::with_capacity(m.proximity.len());
                for (k, s) in m.proximity.iter().enumerate() {
                    let fr = &frames[s.link.min(frames.len() - 1)];
                    let light = self.proximity_sensors.gain(first_pair + k)
                        * proximity_reading(&s.pair_in(fr), obstacles);
                    v.push(proximity::read_pair(
                        rng,
                        light,
                        self.ambient_ir,
                        self.proximity_noise,
                    ));
                }
                first_pair += m.proximity.len();
                r.proximity.push(v);
            }
            if has_tact {
                let mut v = vec![0.0; m.tactile.len()];
                for c in self.contacts.iter().filter(|c| c.finger == i) {
                    let k = obstacles
                        .iter()
                        .find(|o| o.id == c.obstacle)
                        .map_or(f64::INFINITY, |o| o.stiffness);
                    let a = tactile::patch_radius(c.force, k);
                    for (cell, out) in m.tactile.iter().zip(v.iter_mut()) {
                        if cell.link == c.link {
                            let rr = ((cell.along - c.along).powi(2)
                                + (cell.across - c.across).powi(2))
                            .sqrt();
                            *out += tactile::cell_force(c.force, a, rr, cell.area);
                        }
                    }
                }
                let mut v = self.tactile_sensors.read(first_cell, &m.tactile, &v);
                for (k, out) in v.iter_mut().enumerate() {
                    let noise = gaussian(rng, self.tactile_noise);
                    if !self
                        .tactile_sensors
                        .dead
                        .get(first_cell + k)
                        .copied()
                        .unwrap_or(false)
                    {
                        *out = (*out + noise).max(0.0);
                    }
                }
                first_cell += m.tactile.len();
                r.tactile.push(v);
            }
        }
        self.readings = r;
    }

    /// Radius about the palm origin that contains the palm and every finger at any pose [m].
    pub fn reach(&self) -> f64 {
        let palm = self.model.palm_half.norm() * 2.0;
        let fingers = self
            .model
            .fingers
            .iter()
            .map(|f| {
                let base = f.base.translation.vector.norm()
                    + f.spread
                        .map_or(0.0, |s| (f.base.translation.vector - s.pivot).norm());
                base + f.links.iter().map(|l| l.length + l.radius).sum::<f64>()
            })
            .fold(0.0, f64::max);
        palm.max(fingers) + crate::sensors::proximity::MAX_RANGE
    }

    /// Hand's total drive force [N] (sum over fingers in contact).
    pub fn grip_force(&self) -> f64 {
        self.fingers.iter().map(|f| f.drive_force).sum()
    }
}

/// An ideal proximity pair's reading (counts; no gain, offset, ambient light or noise) of
/// whatever its emitter's rays meet first among `obstacles`.
pub fn proximity_reading(pair: &proximity::Pair, obstacles: &[Obstacle<'_>]) -> f64 {
    proximity::ideal_counts(pair, |origin, dir| {
        let mut best: Option<proximity::Hit> = None;
        for o in obstacles {
            if let Some(h) = o
                .geometry
                .cast_ray(&o.pose, origin, dir, proximity::MAX_RANGE)
                && best.is_none_or(|b| h.distance < b.distance)
            {
                best = Some(proximity::Hit {
                    distance: h.distance,
                    normal: h.normal,
                    surface: o.optics,
                });
            }
        }
        best
    })
}

/// Build a hand model from its kind and (Robotiq) tactile layout.
pub fn model_for(spec: crate::world_file::HandModelSpec) -> HandModel {
    use crate::world_file::HandModelSpec as S;
    match spec {
        S::Bh8 => bh8::model(),
        S::ReflexSf => reflex_sf::model(),
        S::T42 => t42::model(),
        S::Robotiq3f { pads } => robotiq3f::model(pads),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bh8_inner_link_presses_free_objects_with_no_more_than_the_breakaway_force() {
        let b = bh8::BREAKAWAY_FORCE;
        let mut hand = Hand::new(bh8::model());
        // Clutch engaged: the inner link pushes with the breakaway force at most, the
        // fingertip with the finger's whole limit.
        assert_eq!(hand.link_force_limit(0, 0), b);
        assert_eq!(hand.link_force_limit(0, 1), 15.0);
        // A finger commanded below the breakaway presses its inner link with its own limit.
        hand.set_force_limits(&[3.0, 15.0, 15.0]);
        assert_eq!(hand.link_force_limit(0, 0), 3.0);
        // Once the clutch has slipped the inner link is held, not driven by the clutch.
        hand.fingers[1].clutch_slipped = true;
        assert_eq!(hand.link_force_limit(1, 0), 15.0);
        // Hands without a clutch: every link the finger's limit.
        let reflex = Hand::new(reflex_sf::model());
        assert_eq!(reflex.link_force_limit(0, 0), reflex.fingers[0].force_limit);
    }
}
