//! `PreTouchClose`: 000's reactive grasp closure controller, as a leaf.

use std::sync::Arc;
use std::time::Duration;

use nalgebra::{Isometry3, Point3, Vector3};
use tendon::transport::TreeTransport;
use tendon::tree::leaf::StatefulAction;
use tendon::tree::node::{Ctx, Halt, Status};
use tendon::tree::ports::{Input, Output};
use tendon::tree::registry::BuildArgs;
use tendon::tree::value::{Pose, Value};

use crate::hands::Bh8;
use crate::hands::bh8::{FINGERS, INNER_MAX};
use crate::leaves::device_moves::{TOOL_RAMP_S, transport};
use crate::pretouch::SurfacePose;
use crate::pretouch::blind_finger::{
    BlindAction, BlindFailure, BlindFinger, Pad, SeekPull, arrived, blind_action, seek_budget,
    seek_pull,
};
use crate::pretouch::finger_distance::{
    FingerDistanceController, GapMeasurement, GapSchedule, GapSource, joint_rate,
};
use crate::pretouch::kinematic_configuration::KinematicConfigurationController;

use super::hand_view::HandView;
use super::model::ProximityModel;
use super::opening::{self, Opening};
use super::surfaces::{FingerSurface, SurfaceEstimate};
use super::{calibration, reflectivity};

/// How far ahead of the current actuator position a closing command aims, as time at the
/// commanded rate: long enough to keep the finger moving between cycles, short enough that
/// a finger stops near where the controller last wanted it.
const COMMAND_HORIZON_S: f64 = 0.05;
/// Fastest actuator rate the close commands (rad/s).
const MAX_ACTUATOR_RATE: f64 = 1.0;
/// Arm speed of the kinematic configuration controller's moves (m/s).
const RECONFIGURE_SPEED: f64 = 0.05;
/// How far blind fingers may move the palm the way they face in one close (m), counted as the
/// palm's motion; while a blind finger is pulled sideways towards a seeing finger beside it,
/// all blind fingers may go that finger's offset further (`SeekPull::lateral_reach`). Chosen by
/// measurement, not from the sensors' 4 cm range: on the grasp experiment at σ 4 cm (10 seeds,
/// Table I's six objects, before the sideways pull was the hand's, the touch latch and the
/// Schmitt trigger on the floor) 0.5 / 1 / 4 cm held 44 / 48 / 44 of 60. A longer seek carries
/// the hand past a box's side; the fingers closing on find the object as well.
const SEEK_DISTANCE: f64 = 0.01;

/// A finger that sees its surface stops seeing it when its brightest reading falls under this
/// fraction of `detection_floor` (and its belief is not confident): a Schmitt trigger on the
/// floor (9 counts at the default 12: 4.5 times the simulated sensor's noise). Chosen by
/// measurement on the grasp experiment (10 seeds, Table I's six objects, σ 2 / 4 cm): without
/// it 59 / 54 of 60, with 0.75 60 / 56, with 0.5 55 / 54 (the black box, read at a quarter of
/// the calibration's brightness, gets gaps from readings in the noise and its closes time out).
const RELEASE_FLOOR: f64 = 0.75;
/// The gap schedule starts where the object's parallel reading is this many times the
/// detection floor, if that is nearer than `initial_gap` ([`GapSchedule::starting_within`]):
/// a dark object read at the floor flickers in and out of view.
const VISIBLE_MARGIN: f64 = 2.0;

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
    /// Fingers that saw their surface last cycle.
    seeing: [bool; FINGERS],
    /// Fingers that have touched something in this close.
    touched: [bool; FINGERS],
    /// How far blind fingers have moved the palm towards their sides in this close (m).
    sought: f64,
    /// The palm's position last cycle.
    last_palm: Option<Vector3<f64>>,
    peak: f64,
    last: Option<(u64, Duration)>,
    /// The hand opening after the close failed or was halted ([`Opening`]).
    opening: Option<Opening>,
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
        seeing: [false; FINGERS],
        touched: [false; FINGERS],
        sought: 0.0,
        last_palm: None,
        peak: 0.0,
        last: None,
        opening: None,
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

    /// Fails the close with `reason` once it has left its safe state: the arm still and the
    /// hand open ([`Opening`]), rather than closing on until the host's watchdog stops it.
    fn abort(&mut self, ctx: &Ctx, reason: &str) -> Status {
        opening::fail_once_open(
            &mut self.opening,
            &self.view,
            ctx,
            (MAX_ACTUATOR_RATE, self.force),
            reason,
        )
    }
}

impl StatefulAction for PreTouchClose {
    fn on_start(&mut self, ctx: &mut Ctx) -> Status {
        self.schedule = self.schedule_spec;
        self.seen = [false; FINGERS];
        self.seeing = [false; FINGERS];
        self.touched = [false; FINGERS];
        self.sought = 0.0;
        self.last_palm = None;
        self.peak = 0.0;
        self.last = None;
        self.opening = None;
        self.on_running(ctx)
    }

    fn on_running(&mut self, ctx: &mut Ctx) -> Status {
        if let Some(status) = opening::tick(
            &mut self.opening,
            &self.view,
            ctx,
            &self.transport,
            &self.name,
        ) {
            return status;
        }
        let snap = match self.view.read() {
            Ok(s) => s,
            Err(e) => return self.abort(ctx, &e),
        };
        let dt = match self.last {
            Some((seq, _)) if seq == snap.hand_sequence => return Status::Running,
            Some((_, t)) => ctx.now.saturating_sub(t).as_secs_f64(),
            None => 0.0,
        };
        let first_cycle = self.last.is_none();
        self.last = Some((snap.hand_sequence, ctx.now));
        let refl = match reflectivity(&self.model, &self.reflectivity, ctx) {
            Ok(r) => r,
            Err(e) => return self.abort(ctx, &e),
        };
        if first_cycle {
            // Start the gap no farther out than this object is seen: where its parallel
            // reading (the calibration's, scaled by its reflectivity) is `VISIBLE_MARGIN`
            // times the detection floor on every sensor.
            let floor = refl.normalise_one(VISIBLE_MARGIN * self.detection_floor);
            self.schedule = self
                .schedule_spec
                .starting_within(self.model.profile.seen_within(floor));
        }
        // Each finger's estimate, copied out of the blackboard.
        let estimate: [Option<FingerSurface>; FINGERS] = {
            let e = self
                .surfaces
                .value(ctx.bb)
                .ok()
                .and_then(SurfaceEstimate::from_value);
            std::array::from_fn(|f| e.and_then(|e| e.fingers.get(f).copied().flatten()))
        };
        let mut errors = [None; FINGERS];
        let mut speeds = [0.0; FINGERS];
        let mut touching = [false; FINGERS];
        let mut gaps: [Option<GapMeasurement>; FINGERS] = [None; FINGERS];
        let mut planes = Vec::with_capacity(FINGERS);
        for f in 0..FINGERS {
            let raw = snap.raw[f];
            let brightest = raw.iter().copied().fold(0.0, f64::max);
            let tip = snap.tip[f].filter(|o| o.is_finite() && *o > self.detection_floor);
            if brightest > self.detection_floor || tip.is_some() {
                self.seen[f] = true;
            }
            self.peak = self.peak.max(brightest);
            // A touch holds for the rest of the close. At contact the drive effort hovers
            // around the threshold and the flag flickers; a finger that has touched has
            // arrived, and closing on between flickers would push the object away.
            self.touched[f] |= snap.efforts[f] > self.contact_effort;
            touching[f] = self.touched[f];
            let surface = estimate[f];
            let belief = surface.map(|s| (s.d, s.spread[0]));
            // A finger that saw its surface last cycle keeps seeing it while its belief is
            // confident (the belief holds every reading so far), or while its brightest reading
            // stays above `RELEASE_FLOOR` of the floor, also when a reading dips under the
            // floor. Without it, a surface read around the floor flickers a finger between the
            // distance controller and the blind-finger rule from cycle to cycle, and the gap
            // schedule, waiting for every finger, stalls.
            let believed = self.seeing[f]
                && (belief.is_some_and(|b| self.controller.confident(b))
                    || brightest > RELEASE_FLOOR * self.detection_floor);
            let along = (brightest > self.detection_floor || believed)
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
            gaps[f] = measured;
            self.seeing[f] = measured.is_some();
        }
        // Each finger's speed: the distance controller's on a finger that sees its surface;
        // the blind-finger rule (`pretouch::blind_finger`) on one that does not.
        let mut seek = Vector3::zeros();
        let mut holding = false;
        let palm_z = snap.palm.rotation * Vector3::z();
        let pad = |g: usize| Pad {
            position: snap.pads[g].translation.vector,
            normal: snap.pads[g].rotation * Vector3::y(),
        };
        // Each blind finger's pull, and the seek budget they share (`seek_budget`: while one
        // is pulled sideways, the others hold too). Not for a finger that has arrived (touched,
        // or at the end of its range): it no longer pulls.
        let range_end = 0.95 * INNER_MAX;
        let pulls: [Option<SeekPull>; FINGERS] = std::array::from_fn(|f| {
            (gaps[f].is_none() && !arrived(touching[f], snap.actuators[f], range_end)).then(|| {
                let seeing = (0..FINGERS).filter(|&g| g != f && gaps[g].is_some());
                seek_pull(&palm_z, &pad(f), self.seen[f], seeing.map(pad))
            })
        });
        let seek_left = self.sought < seek_budget(SEEK_DISTANCE, pulls.iter().flatten());
        for f in 0..FINGERS {
            let action = match gaps[f] {
                Some(_) if touching[f] => BlindAction::Done,
                Some(_) => {
                    let command = self.controller.command(gaps[f], self.schedule.target());
                    errors[f] = command.error;
                    speeds[f] = command.closing_speed;
                    continue;
                }
                None => blind_action(&BlindFinger {
                    touching: touching[f],
                    others_see: (0..FINGERS).any(|g| g != f && gaps[g].is_some()),
                    seen_before: self.seen[f],
                    others_seen_before: (0..FINGERS).any(|g| g != f && self.seen[g]),
                    actuator: snap.actuators[f],
                    sideways: self.view.kin.sideways_actuator(f, snap.spread),
                    range_end,
                    seek_left,
                }),
            };
            match action {
                BlindAction::Search => {
                    speeds[f] = self
                        .controller
                        .command(None, self.schedule.target())
                        .closing_speed;
                }
                BlindAction::Hold => {
                    holding = true;
                    seek += pulls[f].map_or_else(Vector3::zeros, |p| p.direction);
                }
                BlindAction::Done => errors[f] = Some(0.0),
                BlindAction::Fail(why) => {
                    let reason = match why {
                        // A touch while no finger sees anything: the finger met something
                        // that returns no light (000 §V-C: a transparent cup, a shiny can), or
                        // the edge of an object far off its expected pose before any sensor
                        // faced it. Pre-touch cannot work on the first; stop, safely.
                        BlindFailure::TouchedUnseen => format!(
                            "finger {} touched something before any finger's proximity sensors \
                             saw a surface: no optical return from it (a transparent or \
                             mirror-like surface), or an edge out of the sensors' view (an \
                             object far off its expected pose); the pre-touch close stops",
                            FINGER_NAMES[f]
                        ),
                        BlindFailure::RangeExhausted => format!(
                            "finger {} closed to the end of its range without its proximity \
                             sensors seeing a surface (nothing within range, or no optical \
                             return)",
                            FINGER_NAMES[f]
                        ),
                    };
                    // The close fails either way; a refused write only loses the palm pose.
                    let _ = self.palm.set(ctx.bb, world_pose(&snap.palm));
                    return self.abort(ctx, &reason);
                }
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
            palm = ?snap.palm.translation.vector.as_slice(),
            sought = self.sought,
            "pre-touch close cycle"
        );
        let done = self.schedule.finished()
            && errors
                .iter()
                .all(|e| e.is_some_and(|e| e.abs() <= self.schedule.sync_tolerance));
        if done {
            let _ = self.view.hand.stop();
            let _ = self.view.arm.stop();
            if let Err(e) = self.palm.set(ctx.bb, world_pose(&snap.palm)) {
                return self.abort(ctx, &e.to_string());
            }
            // Blind fingers count as arrived, so the close can end with the object beside
            // the hand rather than in it: a grasp needs two fingers that face each other,
            // each seeing or touching the object.
            let on_object = |f: usize| gaps[f].is_some() || touching[f];
            let normal = |f: usize| snap.pads[f].rotation * Vector3::y();
            let opposed = (0..FINGERS).any(|f| {
                (f + 1..FINGERS)
                    .any(|g| on_object(f) && on_object(g) && normal(f).dot(&normal(g)) < 0.0)
            });
            if !opposed {
                let seeing: Vec<&str> = (0..FINGERS)
                    .filter(|&f| on_object(f))
                    .map(|f| FINGER_NAMES[f])
                    .collect();
                let reason = format!(
                    "the close ended without two opposed fingers seeing or touching the object \
                     (on it: {}): it is not between the fingers",
                    if seeing.is_empty() {
                        "none".to_string()
                    } else {
                        seeing.join(", ")
                    }
                );
                return self.abort(ctx, &reason);
            }
            if let Err(e) = self
                .observed_peak
                .set(ctx.bb, self.peak / self.model.reference.peak)
            {
                return self.abort(ctx, &e.to_string());
            }
            return Status::Success;
        }
        // Finger distance controller: each finger's closing speed as an actuator target a
        // short horizon ahead.
        let mut positions = [0.0; FINGERS];
        let mut velocities = [0.0; FINGERS];
        for f in 0..FINGERS {
            let a = snap.actuators[f];
            let pad_speed = self.view.kin.pad_normal_speed(f, a, snap.spread);
            let rate = joint_rate(speeds[f], pad_speed)
                .unwrap_or(0.0)
                .clamp(-MAX_ACTUATOR_RATE, MAX_ACTUATOR_RATE);
            positions[f] = (a + rate * COMMAND_HORIZON_S).clamp(0.0, INNER_MAX);
            velocities[f] = rate.abs().max(1e-3);
        }
        let command = self.view.targets(
            positions,
            velocities,
            (snap.spread, MAX_ACTUATOR_RATE),
            self.force,
        );
        if let Err(e) = self.view.hand.move_to(command) {
            return self.abort(ctx, &e.to_string());
        }
        // Kinematic configuration controller, on every finger that sees a surface; a
        // blind finger holding at its sideways posture moves the palm towards its side
        // instead of the controller's translation (the rotation stays the controller's).
        let step = (self.reconfigure && !planes.is_empty())
            .then(|| {
                self.configuration
                    .step(&snap.palm, |p| self.kappa(p, snap.spread, &planes))
            })
            .flatten();
        if let Some(step) = &step {
            tracing::debug!(
                leaf = %self.name,
                palm = ?snap.palm.translation.vector.as_slice(),
                kappa = step.error,
                twist = ?step.twist.as_slice(),
                "kinematic configuration step"
            );
        }
        // The seek distance is spent by how far the palm has moved since the last cycle
        // while any finger holds (a streamed goal leads the palm by a step, but the arm,
        // ready to stop at each goal, moves slower than the step per cycle). When the holding
        // fingers' pulls cancel (two blind fingers facing each other) the palm does not move:
        // they wait out the time the arm would have taken at its reconfiguration speed.
        let step_length = self.configuration.max_translation_step;
        let seek = (self.reconfigure && holding)
            .then(|| seek.try_normalize(1e-9))
            .flatten();
        let palm_now = snap.palm.translation.vector;
        if holding {
            self.sought += match (seek, self.last_palm) {
                (Some(_), Some(before)) => (palm_now - before).norm(),
                _ => RECONFIGURE_SPEED * dt,
            };
        }
        self.last_palm = Some(palm_now);
        let seek = seek.map(|dir| dir * step_length);
        let goal = match (step, seek) {
            (Some(step), Some(seek)) => Some(Isometry3::from_parts(
                (snap.palm.translation.vector + seek).into(),
                step.pose.rotation,
            )),
            (None, Some(seek)) => Some(Isometry3::from_parts(
                (snap.palm.translation.vector + seek).into(),
                snap.palm.rotation,
            )),
            (Some(step), None) => {
                let moves = step.twist.fixed_rows::<3>(0).norm() > 1e-5
                    || step.twist.fixed_rows::<3>(3).norm() > 1e-4;
                moves.then_some(step.pose)
            }
            (None, None) => None,
        };
        if let Some(goal) = goal
            && let Err(e) = self.view.move_palm(&goal, RECONFIGURE_SPEED, TOOL_RAMP_S)
        {
            return self.abort(ctx, &e);
        }
        Status::Running
    }

    fn on_halted(&mut self, ctx: &mut Ctx) -> Halt {
        // The safe state of a pre-touch close: the arm still, the hand open. A halt while
        // failing takes over that failure's opening (its failure is not reported).
        opening::halt(
            &mut self.opening,
            &self.view,
            ctx,
            MAX_ACTUATOR_RATE,
            self.force,
        )
    }
}
