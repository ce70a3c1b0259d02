//! `MeasureReflectivity`: a new object's IR reflectivity, measured on the rig as 000 §III-A
//! does — "the peak reading seen on a new object when a finger is parallel to it" — over the
//! calibration surface's peak, the scale the forward model is multiplied by.
//!
//! One finger is held where its pad looks sideways ([`crate::hands::Bh8::sideways_actuator`]),
//! the others open; the palm, above the object (after `Approach`), moves slowly along that
//! pad's normal until the pad meets the object's side, then back. The sensors sit inset
//! behind the pad, so their reading grows all the way to the touch ([`ParallelProfile`]'s
//! far field), and the peak is the reading at the touch, where the calibration's is taken.
//! The touch is the finger's drive effort, or the reading no longer growing over `plateau`
//! of travel (a light object slid ahead of the pad), once the reading is well above the
//! noise.
//!
//! [`ParallelProfile`]: crate::pretouch::finger_distance::ParallelProfile

use std::sync::Arc;
use std::time::Duration;

use nalgebra::{Isometry3, Translation3, Vector3};
use tendon::transport::TreeTransport;
use tendon::tree::leaf::StatefulAction;
use tendon::tree::node::{Ctx, Halt, Status};
use tendon::tree::ports::Output;
use tendon::tree::registry::BuildArgs;

use crate::hands::bh8::FINGERS;
use crate::leaves::device_moves::{TOOL_RAMP_S, transport};

use super::hand_view::HandView;
use super::model::ProximityModel;
use super::opening::{self, Opening};
use super::{calibration, fail};

/// How close the finger must be to its sideways posture, and the palm to a goal, to count
/// as there (rad, m).
const POSTURE_TOLERANCE: f64 = 0.01;
const ARRIVED: f64 = 0.001;
/// Speed of the hand's posture moves (rad/s) and of the retreat (m/s).
const POSTURE_RATE: f64 = 1.0;
const RETREAT_SPEED: f64 = 0.05;
/// Longest the fingers may take to reach the measuring posture.
const POSTURE_TIME: Duration = Duration::from_secs(3);
/// Time a palm move may take beyond its distance over its speed (s).
const SLACK_S: f64 = 2.0;

enum Phase {
    /// Bringing the finger to its sideways posture, the others open.
    Posture,
    /// Moving the palm towards the object along the pad normal.
    Approach {
        start: Isometry3<f64>,
        goal: Isometry3<f64>,
        /// Palm travel when the peak last grew (m).
        grew_at: f64,
    },
    /// Back to the start with the measurement.
    Retreat {
        start: Isometry3<f64>,
        reflectivity: f64,
    },
    /// Opening the hand before the leaf ends, so no motion outlives its command (the
    /// keep-alive contract): the next leaf finds the hand open and still.
    Opening { reflectivity: f64 },
}

/// `MeasureReflectivity` (see the module docs).
pub struct MeasureReflectivity {
    name: String,
    transport: TreeTransport,
    view: HandView,
    model: Arc<ProximityModel>,
    finger: usize,
    speed: f64,
    max_travel: f64,
    plateau: f64,
    contact_effort: f64,
    detection_floor: f64,
    force: f64,
    reflectivity: Output<f64>,
    phase: Phase,
    /// When the current phase began.
    since: Duration,
    posture: [f64; FINGERS + 1],
    peak: f64,
    /// The hand opening after the measurement failed or was halted ([`Opening`]).
    opening: Option<Opening>,
}

/// Builds a `MeasureReflectivity` leaf.
pub fn measure_reflectivity(a: BuildArgs) -> Result<MeasureReflectivity, String> {
    let transport = transport(&a)?;
    let finger: i64 = a.literal("finger")?;
    Ok(MeasureReflectivity {
        name: a.name.to_string(),
        view: HandView::new(&a, &transport)?,
        transport,
        model: calibration(&a)?,
        finger: (finger.clamp(1, FINGERS as i64) - 1) as usize,
        speed: a.literal("speed")?,
        max_travel: a.literal("max_travel")?,
        plateau: a.literal("plateau")?,
        contact_effort: a.literal("contact_effort")?,
        detection_floor: a.literal("detection_floor")?,
        force: a.literal("force")?,
        reflectivity: a.output("reflectivity")?,
        phase: Phase::Posture,
        since: Duration::ZERO,
        posture: [0.0; FINGERS + 1],
        peak: 0.0,
        opening: None,
    })
}

impl MeasureReflectivity {
    fn hold_posture(&self) -> Result<(), String> {
        self.view.command(self.posture, POSTURE_RATE, self.force)
    }

    fn move_palm(&self, goal: &Isometry3<f64>, speed: f64) -> Result<(), String> {
        self.view.move_palm(goal, speed, TOOL_RAMP_S).map(|_| ())
    }

    fn open_hand(&self) {
        self.view.open(POSTURE_RATE, self.force);
    }

    /// Fails the measurement with `reason` once the hand is open and the arm still
    /// ([`Opening`]).
    fn failed(&mut self, ctx: &Ctx, reason: &str) -> Status {
        opening::fail_once_open(
            &mut self.opening,
            &self.view,
            ctx,
            (POSTURE_RATE, self.force),
            reason,
        )
    }
}

impl StatefulAction for MeasureReflectivity {
    fn on_start(&mut self, ctx: &mut Ctx) -> Status {
        let snap = match self.view.read() {
            Ok(s) => s,
            Err(e) => return fail(&self.transport, &self.name, &e),
        };
        self.posture = [0.0; FINGERS + 1];
        self.posture[self.finger] = self.view.kin.sideways_actuator(self.finger, snap.spread);
        self.posture[FINGERS] = snap.spread;
        self.peak = 0.0;
        self.phase = Phase::Posture;
        self.since = ctx.now;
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
            Err(e) => return self.failed(ctx, &e),
        };
        let f = self.finger;
        let elapsed = ctx.now.saturating_sub(self.since);
        let travelled = |start: &Isometry3<f64>| {
            (snap.palm.translation.vector - start.translation.vector).norm()
        };
        // Re-sent every tick until the hand opens (the keep-alive contract): the finger
        // pressed on the object's side moves back to its posture while the palm retreats.
        if !matches!(self.phase, Phase::Opening { .. })
            && let Err(e) = self.hold_posture()
        {
            return self.failed(ctx, &e);
        }
        match &mut self.phase {
            Phase::Posture => {
                let there = (0..FINGERS)
                    .all(|g| (snap.actuators[g] - self.posture[g]).abs() < POSTURE_TOLERANCE);
                if !there && elapsed > POSTURE_TIME {
                    return self.failed(
                        ctx,
                        &format!(
                            "the fingers did not reach the measuring posture {:.2?} in {} s (at \
                         {:.2?}: blocked by something they touch?)",
                            &self.posture[..FINGERS],
                            POSTURE_TIME.as_secs_f64(),
                            snap.actuators
                        ),
                    );
                }
                if there {
                    // Along the pad normal, in the palm's plane: towards the object's side.
                    let palm_z = snap.palm.rotation * Vector3::z();
                    let n = snap.pads[f].rotation * Vector3::y();
                    let Some(dir) = (n - palm_z * n.dot(&palm_z)).try_normalize(1e-9) else {
                        return self.failed(ctx, "the finger's pad faces along the palm normal");
                    };
                    let goal = Translation3::from(dir * self.max_travel) * snap.palm;
                    self.phase = Phase::Approach {
                        start: snap.palm,
                        goal,
                        grew_at: 0.0,
                    };
                    self.since = ctx.now;
                }
                Status::Running
            }
            Phase::Approach {
                start,
                goal,
                grew_at,
            } => {
                let (start, goal) = (*start, *goal);
                let brightest = snap.raw[f].iter().copied().fold(0.0, f64::max);
                let d = travelled(&start);
                tracing::debug!(leaf = %self.name, travelled = d, brightest, peak = self.peak,
                    effort = snap.efforts[f], actuator = snap.actuators[f], "measuring reflectivity");
                if brightest > self.peak {
                    self.peak = brightest;
                    *grew_at = d;
                }
                // Noise before the side comes into view (the brightest of three noisy
                // readings tops the floor now and then) does not start the plateau.
                let plateaued =
                    self.peak > 2.0 * self.detection_floor && d - *grew_at > self.plateau;
                // The calibration's peak is its reading at the pad (d = 0), so the object's
                // is the reading at the touch; a plateau is the touch of a sliding object.
                let touched = snap.efforts[f] > self.contact_effort;
                if touched || plateaued {
                    let _ = self.view.arm.stop();
                    if touched {
                        self.peak = brightest;
                    }
                    self.phase = Phase::Retreat {
                        start,
                        reflectivity: self.peak / self.model.reference.peak,
                    };
                    self.since = ctx.now;
                    return Status::Running;
                }
                // The palm should arrive in max_travel / speed; an arm that stops short
                // (out of reach, blocked) ends the measurement too.
                let allowed = self.max_travel / self.speed + SLACK_S;
                if travelled(&goal) < ARRIVED || elapsed.as_secs_f64() > allowed {
                    let reason = if self.peak <= self.detection_floor {
                        format!(
                            "finger F{} saw no optical return over {d:.3} m of travel towards the \
                             object: nothing within reach, or a transparent or mirror-like \
                             surface (it may have pushed one)",
                            f + 1
                        )
                    } else {
                        format!(
                            "the palm moved {d:.3} m of {} m towards the object without finger \
                             F{} touching it",
                            self.max_travel,
                            f + 1
                        )
                    };
                    return self.failed(ctx, &reason);
                }
                match self.move_palm(&goal, self.speed) {
                    Ok(()) => Status::Running,
                    Err(e) => self.failed(ctx, &e),
                }
            }
            Phase::Retreat {
                start,
                reflectivity,
            } => {
                let (start, reflectivity) = (*start, *reflectivity);
                let allowed = self.max_travel / RETREAT_SPEED + SLACK_S;
                if elapsed.as_secs_f64() > allowed {
                    return self.failed(ctx, &format!(
                        "the palm did not get back to where the measurement began in {allowed:.1} s"
                    ));
                }
                if travelled(&start) < ARRIVED {
                    let _ = self.view.arm.stop();
                    self.open_hand();
                    self.phase = Phase::Opening { reflectivity };
                    self.since = ctx.now;
                    return Status::Running;
                }
                match self.move_palm(&start, RETREAT_SPEED) {
                    Ok(()) => Status::Running,
                    Err(e) => self.failed(ctx, &e),
                }
            }
            Phase::Opening { reflectivity } => {
                let reflectivity = *reflectivity;
                let open = snap.actuators.iter().all(|a| a.abs() < POSTURE_TOLERANCE);
                if !open || snap.moving {
                    if elapsed > POSTURE_TIME {
                        return self.failed(
                            ctx,
                            &format!(
                                "the fingers did not open in {} s (at {:.2?})",
                                POSTURE_TIME.as_secs_f64(),
                                snap.actuators
                            ),
                        );
                    }
                    self.open_hand();
                    return Status::Running;
                }
                if let Err(e) = self.reflectivity.set(ctx.bb, reflectivity) {
                    return fail(&self.transport, &self.name, &e.to_string());
                }
                if self.peak <= self.detection_floor {
                    return fail(
                        &self.transport,
                        &self.name,
                        &format!(
                            "finger F{} touched the object without an optical return \
                             (reflectivity {reflectivity:.3}): a transparent or mirror-like \
                             surface, which pre-touch sensing cannot grasp",
                            f + 1
                        ),
                    );
                }
                Status::Success
            }
        }
    }

    fn on_halted(&mut self, ctx: &mut Ctx) -> Halt {
        // As a failure leaves it: the arm still, the hand open.
        opening::halt(&mut self.opening, &self.view, ctx, POSTURE_RATE, self.force)
    }
}
