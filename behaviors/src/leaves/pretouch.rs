//! The pre-touch leaves of 000 — `Approach`, `EstimatePose`, `PreTouchClose` — binding the
//! algorithms of [`crate::pretouch`] to a hand with fingertip proximity sensors and its arm.
//!
//! A reactive grasp in a tree (`trees/pretouch_grasp.ron`):
//!
//! ```text
//! Sequence
//!   Retry(attempts: 2)              a failed close opens the hand; try again from {palm}
//!     Approach                      pre-grasp pose, then the straight final segment
//!     Timeout(Parallel(success_count: 1))
//!       EstimatePose  ──{surfaces}──► PreTouchClose     both end when the close succeeds
//!   MoveHand                        close on the object
//!   MoveTool                        lift
//! ```
//!
//! The hand is a Barrett BH8 ([`crate::hands::Bh8`]): its state gives the three flexion
//! actuators and the spread, and its last three sensor arrays are the fingertips' proximity
//! sensors 1–4 (sensor 4 is not used for pose, as in 000). The arm's tool frame must be the
//! palm frame (the rig's tool frame set to the palm), since the pad frames are computed from
//! it. The calibration file is loaded once per process and tabulated for the default belief
//! grid ([`PoseGrid::default_belief`]); its path is relative to the working directory, like
//! the world files of simulated rigs.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};
use tendon::transport::api::JointTargets;
use tendon::transport::{ArmClient, HandClient, TreeTransport};
use tendon::tree::leaf::StatefulAction;
use tendon::tree::node::{Ctx, Halt, Status};
use tendon::tree::ports::{Input, Output};
use tendon::tree::registry::BuildArgs;
use tendon::tree::value::{Pose, Value};

use super::device_moves::{self, DeviceMove, pose_to_api, tool_pose, transport};
use crate::hands::Bh8;
use crate::hands::bh8::{self, FINGERS, INNER_MAX};
use crate::pretouch::approach::{ApproachSpec, plan_approach};
use crate::pretouch::calibration::{CalibrationSet, Readings, Reflectivity};
use crate::pretouch::finger_distance::{
    FingerDistanceController, GapMeasurement, GapSchedule, GapSource, ParallelProfile, joint_rate,
};
use crate::pretouch::kinematic_configuration::KinematicConfigurationController;
use crate::pretouch::{
    BeliefFilter, BeliefParams, ForwardModel, ForwardTable, PoseGrid, SurfacePose,
};

/// The blackboard type name of [`SurfaceEstimate`].
pub const SURFACE_ESTIMATE: &str = "SurfaceEstimate";

/// What `EstimatePose` writes each cycle: per finger, the belief's estimate of the surface
/// in front of it (`None` until the finger's sensors have seen something).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SurfaceEstimate {
    pub fingers: Vec<Option<FingerSurface>>,
}

/// One finger's surface estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FingerSurface {
    /// Observations combined so far.
    pub updates: u64,
    /// The expected surface pose seen from the finger's pad now: distance (m), x_rot, z_rot
    /// (rad) (000 §III).
    pub d: f64,
    pub x_rot: f64,
    pub z_rot: f64,
    /// The same in the finger's pad frame at its first observation, the frame the belief
    /// lives in (000 eq. 3).
    pub reference: [f64; 3],
    /// Standard deviations of (d, x_rot, z_rot) under the belief: the estimate's spread.
    pub spread: [f64; 3],
    /// A point of the estimated plane and its unit normal (towards the finger), world.
    pub point: [f64; 3],
    pub normal: [f64; 3],
}

impl SurfaceEstimate {
    /// The estimate on a blackboard value, if it holds one.
    pub fn from_value(v: &Value) -> Option<&SurfaceEstimate> {
        match v {
            Value::Data(_, d) => d.as_any().downcast_ref(),
            _ => None,
        }
    }
}

/// A calibration, with everything precomputed from it that the leaves need.
pub struct ProximityModel {
    pub model: ForwardModel,
    pub table: ForwardTable,
    pub profile: ParallelProfile,
    pub reference: Reflectivity,
    pub grid: PoseGrid,
}

impl ProximityModel {
    /// The model for a calibration set, tabulated for the default belief grid.
    pub fn new(set: &CalibrationSet) -> Self {
        let model = ForwardModel::new(set);
        let grid = PoseGrid::default_belief();
        let table = model.tabulate(model.table_grid_for(&grid));
        Self {
            profile: ParallelProfile::from_model(&model),
            reference: Reflectivity::of_reference(set),
            model,
            table,
            grid,
        }
    }

    /// The model of the calibration file at `path`, loaded and tabulated once per process.
    pub fn load(path: &Path) -> Result<Arc<ProximityModel>, String> {
        static CACHE: OnceLock<Mutex<Vec<(PathBuf, Arc<ProximityModel>)>>> = OnceLock::new();
        let cache = CACHE.get_or_init(Default::default);
        let key = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        let mut cached = cache.lock().unwrap_or_else(|p| p.into_inner());
        if let Some((_, m)) = cached.iter().find(|(p, _)| *p == key) {
            return Ok(m.clone());
        }
        let set = CalibrationSet::load(path).map_err(|e| e.to_string())?;
        let m = Arc::new(ProximityModel::new(&set));
        cached.push((key, m.clone()));
        Ok(m)
    }
}

/// When a finger's belief may start: once its readings put the surface well inside the
/// belief grid's distances, for a few readings in a row. The belief lives in the pad frame
/// of its first observation; a surface beyond the grid there (a first return that is only
/// noise, or a dim far field) could never be represented, and "nothing seen" would pull the
/// belief to the grid's far end.
#[derive(Debug, Clone, Copy, Default)]
pub struct StartGate {
    in_a_row: u32,
}

impl StartGate {
    /// Readings in a row that must agree.
    pub const READINGS: u32 = 3;
    /// The apparent distance (a parallel surface giving the brightest reading) must be
    /// under this fraction of the grid's largest distance.
    pub const GRID_FRACTION: f64 = 0.8;

    /// Takes one reading; `true` once the belief may start (and from then on).
    pub fn admit(&mut self, model: &ProximityModel, refl: &Reflectivity, raw: &Readings) -> bool {
        if self.in_a_row >= Self::READINGS {
            return true;
        }
        let near = model
            .profile
            .nearest_apparent_distance(&refl.normalise(raw))
            .is_some_and(|d| d < Self::GRID_FRACTION * model.grid.d.max);
        self.in_a_row = if near { self.in_a_row + 1 } else { 0 };
        self.in_a_row >= Self::READINGS
    }

    /// Whether the belief has started.
    pub fn open(&self) -> bool {
        self.in_a_row >= Self::READINGS
    }
}

/// One consistent view of the hand and the arm.
struct Snapshot {
    hand_sequence: u64,
    actuators: [f64; FINGERS],
    spread: f64,
    efforts: [f64; FINGERS],
    palm: Isometry3<f64>,
    pads: [Isometry3<f64>; FINGERS],
    raw: [Readings; FINGERS],
    /// Sensor 4 of each fingertip (tilted towards the tip), if the hand has it.
    tip: [Option<f64>; FINGERS],
}

/// The hand and arm a pre-touch leaf reads.
struct HandView {
    hand: HandClient,
    arm: ArmClient,
    kin: Bh8,
}

impl HandView {
    fn new(a: &BuildArgs, t: &TreeTransport) -> Result<Self, String> {
        let hand: Arc<str> = a.literal("hand")?;
        let arm: Arc<str> = a.literal("arm")?;
        Ok(Self {
            hand: t.hand(&hand).map_err(|e| e.to_string())?,
            arm: t.arm(&arm).map_err(|e| e.to_string())?,
            kin: Bh8,
        })
    }

    fn read(&self) -> Result<Snapshot, String> {
        let s = self.hand.state().map_err(|e| e.to_string())?;
        let palm = tool_pose(&self.arm)?;
        let device = self.hand.device();
        let j = &s.value.joints.positions;
        if j.len() < FINGERS + 1 || j.iter().any(|v| !v.is_finite()) {
            return Err(format!(
                "hand `{device}` reports {} joint positions; a BH8 has {} (three flexion \
                 actuators and the spread)",
                j.len(),
                FINGERS + 1
            ));
        }
        let arrays = &s.value.sensors;
        if arrays.len() < FINGERS
            || arrays[arrays.len() - FINGERS..]
                .iter()
                .any(|a| a.values.len() < 3)
        {
            return Err(format!(
                "hand `{device}` reports no fingertip proximity arrays (three arrays of at \
                 least three sensors expected as its last sensor arrays)"
            ));
        }
        let prox = &arrays[arrays.len() - FINGERS..];
        let actuators = [j[0], j[1], j[2]];
        let spread = j[FINGERS];
        let effort = |f: usize| s.value.joints.efforts.get(f).copied().unwrap_or(0.0);
        Ok(Snapshot {
            hand_sequence: s.sequence,
            actuators,
            spread,
            efforts: [effort(0), effort(1), effort(2)],
            palm,
            pads: std::array::from_fn(|f| palm * self.kin.pad_in_palm(f, actuators[f], spread)),
            tip: std::array::from_fn(|f| prox[f].values.get(3).copied()),
            raw: std::array::from_fn(|f| {
                let v = &prox[f].values;
                [v[0], v[1], v[2]]
            }),
        })
    }
}

fn calibration(a: &BuildArgs) -> Result<Arc<ProximityModel>, String> {
    let path: Arc<str> = a.literal("calibration")?;
    ProximityModel::load(Path::new(&*path)).map_err(|e| format!("`calibration`: {e}"))
}

/// The object's reflectivity from the `reflectivity` port (relative to the calibration
/// surface), as the model's peak reading scaled by it.
fn reflectivity(
    model: &ProximityModel,
    port: &Input<f64>,
    ctx: &Ctx,
) -> Result<Reflectivity, String> {
    let relative = port.get(ctx.bb).map_err(|e| e.to_string())?;
    Reflectivity::from_peak(model.reference.peak * relative).ok_or_else(|| {
        format!("`reflectivity` must be a positive brightness relative to the calibration surface, not {relative}")
    })
}

fn fail(t: &TreeTransport, name: &str, reason: &str) -> Status {
    t.report_failure(name, reason);
    Status::Failure
}

// ---------------------------------------------------------------------------------------
// EstimatePose

/// `EstimatePose`: the belief-state filter of 000 §IV per finger, fed every new reading of
/// the hand with the pad poses of the moment; runs until halted, writing the estimates.
pub struct EstimatePose {
    name: String,
    transport: TreeTransport,
    view: HandView,
    model: Arc<ProximityModel>,
    filters: Vec<BeliefFilter>,
    gates: [StartGate; FINGERS],
    reflectivity: Input<f64>,
    surfaces: Output<Value>,
    last_sequence: Option<u64>,
}

/// Builds an `EstimatePose` leaf.
pub fn estimate_pose(a: BuildArgs) -> Result<EstimatePose, String> {
    let transport = transport(&a)?;
    let model = calibration(&a)?;
    let forgetting: f64 = a.literal("forgetting")?;
    let params = BeliefParams {
        forgetting,
        ..BeliefParams::default()
    };
    let filters = (0..FINGERS)
        .map(|_| BeliefFilter::new(model.grid, params, &model.table))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| e.to_string())?;
    Ok(EstimatePose {
        name: a.name.to_string(),
        view: HandView::new(&a, &transport)?,
        transport,
        model,
        filters,
        gates: [StartGate::default(); FINGERS],
        reflectivity: a.input("reflectivity")?,
        surfaces: a.output("surfaces")?,
        last_sequence: None,
    })
}

impl StatefulAction for EstimatePose {
    fn on_start(&mut self, ctx: &mut Ctx) -> Status {
        for f in &mut self.filters {
            f.reset();
        }
        self.gates = [StartGate::default(); FINGERS];
        self.last_sequence = None;
        self.on_running(ctx)
    }

    fn on_running(&mut self, ctx: &mut Ctx) -> Status {
        let snap = match self.view.read() {
            Ok(s) => s,
            Err(e) => return fail(&self.transport, &self.name, &e),
        };
        if self.last_sequence == Some(snap.hand_sequence) {
            return Status::Running;
        }
        self.last_sequence = Some(snap.hand_sequence);
        let refl = match reflectivity(&self.model, &self.reflectivity, ctx) {
            Ok(r) => r,
            Err(e) => return fail(&self.transport, &self.name, &e),
        };
        let mut out = SurfaceEstimate {
            fingers: vec![None; FINGERS],
        };
        for f in 0..FINGERS {
            let raw = snap.raw[f];
            if !self.gates[f].admit(&self.model, &refl, &raw) {
                continue;
            }
            let filter = &mut self.filters[f];
            if let Err(e) = filter.update(&self.model.table, &refl.normalise(&raw), &snap.pads[f]) {
                return fail(&self.transport, &self.name, &e.to_string());
            }
            let est = filter.estimate();
            let (Some(now), Some((point, normal))) = (
                filter.seen_now(&est.mean, &snap.pads[f]),
                filter.plane_in_world(&est.mean),
            ) else {
                continue;
            };
            out.fingers[f] = Some(FingerSurface {
                updates: est.updates,
                d: now.d,
                x_rot: now.x_rot,
                z_rot: now.z_rot,
                reference: [est.mean.d, est.mean.x_rot, est.mean.z_rot],
                spread: [est.spread.d, est.spread.x_rot, est.spread.z_rot],
                point: point.coords.into(),
                normal: normal.into(),
            });
        }
        self.surfaces
            .set(ctx.bb, Value::Data(SURFACE_ESTIMATE, Arc::new(out)));
        Status::Running
    }

    fn on_halted(&mut self, _ctx: &mut Ctx) -> Halt {
        Halt::Done
    }
}

// ---------------------------------------------------------------------------------------
// PreTouchClose

/// How far ahead of the current actuator position a closing command aims, as time at the
/// commanded rate: long enough to keep the finger moving between cycles, short enough that
/// a finger stops near where the controller last wanted it.
const COMMAND_HORIZON_S: f64 = 0.05;
/// Fastest actuator rate the close commands (rad/s).
const MAX_ACTUATOR_RATE: f64 = 1.0;
/// Arm speed of the kinematic configuration controller's moves (m/s).
const RECONFIGURE_SPEED: f64 = 0.05;

/// `PreTouchClose`: the reactive grasp closure controller of 000 §V.
pub struct PreTouchClose {
    name: String,
    transport: TreeTransport,
    view: HandView,
    model: Arc<ProximityModel>,
    controller: FingerDistanceController,
    configuration: KinematicConfigurationController,
    schedule_spec: GapSchedule,
    schedule: GapSchedule,
    reconfigure: bool,
    detection_floor: f64,
    contact_effort: f64,
    force: f64,
    reflectivity: Input<f64>,
    surfaces: Input<Value>,
    observed_peak: Output<f64>,
    palm: Output<Pose>,
    seen: [bool; FINGERS],
    peak: f64,
    last: Option<(u64, Duration)>,
}

/// Builds a `PreTouchClose` leaf.
pub fn pretouch_close(a: BuildArgs) -> Result<PreTouchClose, String> {
    let transport = transport(&a)?;
    let model = calibration(&a)?;
    let schedule = GapSchedule::new(
        a.literal("initial_gap")?,
        a.literal("final_gap")?,
        a.literal("gap_rate")?,
        a.literal("sync_tolerance")?,
    )?;
    let controller = FingerDistanceController {
        max_speed: a.literal("max_speed")?,
        search_speed: a.literal("search_speed")?,
        ..FingerDistanceController::default()
    };
    let configuration = KinematicConfigurationController {
        // Centre the hand and turn it about its approach axis; the distance along the
        // approach is the finger distance controller's (000 §V-B: "fingers bent equally,
        // hand centred on the object").
        free: [true, true, false, false, false, true],
        max_translation_step: 0.0005,
        max_rotation_step: 0.005,
        ..KinematicConfigurationController::default()
    };
    Ok(PreTouchClose {
        name: a.name.to_string(),
        view: HandView::new(&a, &transport)?,
        transport,
        model,
        controller,
        configuration,
        schedule_spec: schedule,
        schedule,
        reconfigure: a.literal("reconfigure")?,
        detection_floor: a.literal("detection_floor")?,
        contact_effort: a.literal("contact_effort")?,
        force: a.literal("force")?,
        reflectivity: a.input("reflectivity")?,
        surfaces: a.input("surfaces")?,
        observed_peak: a.output("observed_peak")?,
        palm: a.output("palm")?,
        seen: [false; FINGERS],
        peak: 0.0,
        last: None,
    })
}

const FINGER_NAMES: [&str; FINGERS] = ["F1", "F2", "F3"];

fn world_pose(iso: &Isometry3<f64>) -> Pose {
    Pose {
        frame: "world".into(),
        iso: *iso,
    }
}

/// In finger `f`'s pad frame, the normal (pointing away from the finger) of a surface
/// parallel to the palm normal and facing the finger: the side of an object grasped top-down.
fn side_normal_in_pad(kin: &Bh8, f: usize, actuator: f64, spread: f64) -> Vector3<f64> {
    let pad = kin.pad_in_palm(f, actuator, spread);
    let n = pad.rotation * Vector3::y();
    let side = Vector3::new(n.x, n.y, 0.0)
        .try_normalize(1e-9)
        .unwrap_or_else(|| n.normalize());
    pad.rotation.inverse() * side
}

impl PreTouchClose {
    /// κ at palm pose `palm`: each finger that sees a surface at the actuator position that
    /// puts its pad at the current target gap from that surface's plane (finger, point,
    /// normal towards the finger; world) (000 §V-B).
    fn kappa(
        &self,
        palm: &Isometry3<f64>,
        spread: f64,
        planes: &[(usize, Point3<f64>, Vector3<f64>)],
    ) -> Option<f64> {
        let range = self.view.kin.flexion_range();
        let inv = palm.inverse();
        let mut kappa = 0.0;
        for &(f, point, normal) in planes {
            let p = (inv * point).coords;
            let n = inv.rotation * normal;
            let a = self.view.kin.actuator_for_gap(
                f,
                spread,
                &p,
                &n,
                self.schedule.target(),
                (0.0, INNER_MAX),
            )?;
            kappa += range.kinematic_error(a).powi(2);
        }
        Some(kappa)
    }

    fn open_hand(&self) {
        let _ = self.view.hand.move_to(JointTargets {
            positions: vec![0.0; FINGERS]
                .into_iter()
                .chain([self.last_spread()])
                .collect(),
            velocities: vec![MAX_ACTUATOR_RATE; FINGERS + 1],
            efforts: vec![self.force; FINGERS + 1],
        });
    }

    fn last_spread(&self) -> f64 {
        self.view
            .hand
            .state()
            .ok()
            .and_then(|s| s.value.joints.positions.get(FINGERS).copied())
            .unwrap_or(0.0)
    }
}

impl StatefulAction for PreTouchClose {
    fn on_start(&mut self, ctx: &mut Ctx) -> Status {
        self.schedule = self.schedule_spec;
        self.seen = [false; FINGERS];
        self.peak = 0.0;
        self.last = None;
        self.on_running(ctx)
    }

    fn on_running(&mut self, ctx: &mut Ctx) -> Status {
        let snap = match self.view.read() {
            Ok(s) => s,
            Err(e) => return fail(&self.transport, &self.name, &e),
        };
        let dt = match self.last {
            Some((seq, _)) if seq == snap.hand_sequence => return Status::Running,
            Some((_, t)) => ctx.now.saturating_sub(t).as_secs_f64(),
            None => 0.0,
        };
        self.last = Some((snap.hand_sequence, ctx.now));
        let refl = match reflectivity(&self.model, &self.reflectivity, ctx) {
            Ok(r) => r,
            Err(e) => return fail(&self.transport, &self.name, &e),
        };
        let estimate = self
            .surfaces
            .value(ctx.bb)
            .ok()
            .and_then(SurfaceEstimate::from_value)
            .cloned();
        let mut errors = [None; FINGERS];
        let mut speeds = [0.0; FINGERS];
        let mut touching = [false; FINGERS];
        let mut planes = Vec::with_capacity(FINGERS);
        for f in 0..FINGERS {
            let raw = snap.raw[f];
            let brightest = raw.iter().copied().fold(0.0, f64::max);
            let tip = snap.tip[f].filter(|o| o.is_finite() && *o > self.detection_floor);
            if brightest > self.detection_floor || tip.is_some() {
                self.seen[f] = true;
            }
            self.peak = self.peak.max(brightest);
            touching[f] = snap.efforts[f] > self.contact_effort;
            let surface = estimate
                .as_ref()
                .and_then(|e| e.fingers.get(f).copied().flatten());
            let belief = surface.map(|s| (s.d, s.spread[0]));
            let along = (brightest > self.detection_floor)
                .then(|| {
                    self.controller
                        .measure(&self.model.profile, &refl.normalise(&raw), belief)
                })
                .flatten();
            // The surface the measurement implies, in the pad frame (normal pointing away
            // from the finger): the estimated plane on the belief; on raw readings, what a
            // top-down grasp meets — a side parallel to the approach axis, facing the finger.
            let normal = match (along.map(|m| m.source), surface) {
                (Some(GapSource::Belief), Some(s)) => {
                    SurfacePose::new(s.d, s.x_rot, s.z_rot).normal()
                }
                _ => side_normal_in_pad(&self.view.kin, f, snap.actuators[f], snap.spread),
            };
            // That plane in the world, for the configuration controller.
            match (along, surface) {
                (Some(m), Some(s)) if m.source == GapSource::Belief => planes.push((
                    f,
                    Point3::from(Vector3::from(s.point)),
                    Vector3::from(s.normal),
                )),
                (Some(m), _) => {
                    let pad = &snap.pads[f];
                    let point = pad * Point3::new(0.0, m.gap, 0.0);
                    planes.push((f, point, -(pad.rotation * normal)));
                }
                (None, _) => {}
            }
            // The controlled gap is the pad face's nearest point's.
            let measured = along.map(|mut m| {
                m.gap = self.view.kin.pad_face_gap(m.gap, &normal);
                m
            });
            // Sensor 4 looks ahead of the fingertip (000 §II: "for a wider field of view"):
            // not used for pose, but a curled finger's tip meets a surface before sensors
            // 1–3 see it, so until the belief takes over its apparent distance (read
            // through sensor 3's parallel profile) bounds the gap.
            let tip_gap = tip.and_then(|o| {
                self.model
                    .profile
                    .apparent_distance(2, refl.normalise_one(o))
            });
            let measured = match (measured, tip_gap) {
                (Some(m), _) if m.source == GapSource::Belief => Some(m),
                (Some(m), Some(g)) => Some(GapMeasurement {
                    gap: m.gap.min(g),
                    ..m
                }),
                (Some(m), None) => Some(m),
                (None, Some(g)) => Some(GapMeasurement {
                    gap: g,
                    source: GapSource::Raw,
                }),
                (None, None) => None,
            };
            // A touch while the finger's sensors see nothing: the finger met something that
            // returns no light (000 §V-C: a transparent cup, a shiny can). Pre-touch cannot
            // work on it; stop, safely. (A touch while the sensors see the surface, however
            // dimly — a curled fingertip meeting a side at an angle — counts as arrived.)
            if touching[f] && measured.is_none() {
                let reason = format!(
                    "finger {} touched something its proximity sensors do not see: no optical \
                     return from it (a transparent or mirror-like surface); the pre-touch \
                     close stops",
                    FINGER_NAMES[f]
                );
                self.palm.set(ctx.bb, world_pose(&snap.palm));
                self.open_hand();
                return fail(&self.transport, &self.name, &reason);
            }
            let command = self.controller.command(measured, self.schedule.target());
            errors[f] = if touching[f] {
                Some(0.0)
            } else {
                command.error
            };
            speeds[f] = if touching[f] {
                0.0
            } else {
                command.closing_speed
            };
            if !self.seen[f] && snap.actuators[f] >= 0.95 * INNER_MAX {
                let reason = format!(
                    "finger {} closed to the end of its range without its proximity sensors \
                     seeing a surface (nothing within range, or no optical return)",
                    FINGER_NAMES[f]
                );
                self.palm.set(ctx.bb, world_pose(&snap.palm));
                self.open_hand();
                return fail(&self.transport, &self.name, &reason);
            }
        }
        self.schedule.advance(dt, &errors);
        tracing::debug!(
            leaf = %self.name,
            target_gap = self.schedule.target(),
            actuators = ?snap.actuators,
            raw = ?snap.raw,
            errors = ?errors,
            speeds = ?speeds,
            touching = ?touching,
            "pre-touch close cycle"
        );
        let done = self.schedule.finished()
            && errors
                .iter()
                .all(|e| e.is_some_and(|e| e.abs() <= self.schedule.sync_tolerance));
        if done {
            let _ = self.view.hand.stop();
            let _ = self.view.arm.stop();
            self.observed_peak
                .set(ctx.bb, self.peak / self.model.reference.peak);
            self.palm.set(ctx.bb, world_pose(&snap.palm));
            return Status::Success;
        }
        // Finger distance controller: each finger's closing speed as an actuator target a
        // short horizon ahead.
        let mut positions = Vec::with_capacity(FINGERS + 1);
        let mut velocities = Vec::with_capacity(FINGERS + 1);
        for f in 0..FINGERS {
            let a = snap.actuators[f];
            let pad_speed = self.view.kin.pad_normal_speed(f, a, snap.spread);
            let rate = joint_rate(speeds[f], pad_speed)
                .unwrap_or(0.0)
                .clamp(-MAX_ACTUATOR_RATE, MAX_ACTUATOR_RATE);
            positions.push((a + rate * COMMAND_HORIZON_S).clamp(0.0, INNER_MAX));
            velocities.push(rate.abs().max(1e-3));
        }
        positions.push(snap.spread);
        velocities.push(MAX_ACTUATOR_RATE);
        let command = JointTargets {
            positions,
            velocities,
            efforts: vec![self.force; FINGERS + 1],
        };
        if let Err(e) = self.view.hand.move_to(command) {
            return fail(&self.transport, &self.name, &e.to_string());
        }
        // Kinematic configuration controller, on every finger that sees a surface: with one
        // side seen and the other not, it moves the hand away from the seen side — towards
        // the object's centre.
        if self.reconfigure && !planes.is_empty() {
            let step = self
                .configuration
                .step(&snap.palm, |p| self.kappa(p, snap.spread, &planes));
            if let Some(step) = step {
                let moves = step.twist.fixed_rows::<3>(0).norm() > 1e-5
                    || step.twist.fixed_rows::<3>(3).norm() > 1e-4;
                if moves
                    && let Err(e) = self
                        .view
                        .arm
                        .move_tool(pose_to_api(&step.pose), RECONFIGURE_SPEED)
                {
                    return fail(&self.transport, &self.name, &e.to_string());
                }
            }
        }
        Status::Running
    }

    fn on_halted(&mut self, _ctx: &mut Ctx) -> Halt {
        // The safe state of a pre-touch close: the arm still, the hand open.
        let _ = self.view.arm.stop();
        self.open_hand();
        Halt::Done
    }
}

// ---------------------------------------------------------------------------------------
// Approach

/// The open BH8 as spheres in the palm frame, for checking the final segment: the palm and
/// each open fingertip.
pub fn bh8_open_hand_spheres() -> Vec<crate::pretouch::approach::HandSphere> {
    use crate::pretouch::approach::HandSphere;
    let kin = Bh8;
    let mut s = vec![HandSphere {
        centre: Point3::new(0.0, 0.0, -0.02),
        radius: 0.045,
    }];
    for f in 0..FINGERS {
        let tip = kin.outer_link(f, 0.0, 0.0) * Point3::new(0.0, 0.0, 0.04);
        s.push(HandSphere {
            centre: tip,
            radius: bh8::FINGER_RADIUS + 0.005,
        });
    }
    s
}

/// Builds an `Approach` leaf: the palm to the pre-grasp pose `standoff` back from `target`
/// along `approach_axis`, then straight in to the target, refusing a final segment that
/// would bring the open hand below `support_height` (the table top).
pub fn approach(a: BuildArgs) -> Result<DeviceMove, String> {
    let target: Input<Pose> = a.input("target")?;
    let axis: Vector3<f64> = a.literal("approach_axis")?;
    let spec = ApproachSpec {
        standoff: a.literal("standoff")?,
        approach_axis: axis,
    };
    let speed: f64 = a.literal("speed")?;
    let final_speed: f64 = a.literal("final_speed")?;
    let support: f64 = a.literal("support_height")?;
    let spheres = bh8_open_hand_spheres();
    // Checked now, so a bad spec is a build error, not a failure at run time.
    plan_approach(&Isometry3::identity(), &spec).map_err(|e| e.to_string())?;
    device_moves::tool_move(
        a,
        Box::new(move |ctx, _now| {
            let target = target.get(ctx.bb).map_err(|e| e.to_string())?;
            let segment = plan_approach(&target.iso, &spec).map_err(|e| e.to_string())?;
            segment
                .check_clear(&spheres, 0.002, |p| p.z - support)
                .map_err(|e| format!("{e} (support surface at z = {support} m)"))?;
            Ok(vec![(segment.start, speed), (segment.end, final_speed)])
        }),
    )
}
