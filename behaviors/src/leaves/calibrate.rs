//! `CollectCalibration`: records a calibration set of a finger's proximity sensors on a rig
//! (000 §III-A: readings of a reference surface at a grid of known surface poses) and saves
//! it, for `EstimatePose` and `PreTouchClose` to load.
//!
//! The reference surface is a flat, matte card of known pose (`surface`: its frame, +z out
//! of the face the finger sees), small enough to stand between the fingers: a BH8's pads
//! face into the hand, so a surface seen from a pad at 0–4 cm lies inside the hand. The finger is held at a fixed actuator position
//! (`posture`) with the other fingers open, and the arm moves the palm so that the
//! surface appears from the finger's pad at each grid pose in turn, d fastest
//! ([`CalibrationRecorder`]); at each the leaf averages `samples` fresh readings of sensors
//! 1–3. The palm is the arm's tool frame through the hand's mount (`mounted_on`). A pose the arm refuses (out of reach, the
//! safety envelope) fails the leaf with the pose named: choose a reachable surface pose or a
//! smaller grid.

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use tendon::transport::api::JointTargets;
use tendon::transport::{CommandId, TreeTransport};
use tendon::tree::leaf::StatefulAction;
use tendon::tree::node::{Ctx, Halt, Status};
use tendon::tree::ports::{Input, Output};
use tendon::tree::registry::BuildArgs;
use tendon::tree::value::Pose;

use super::device_moves::{TOOL_RAMP_S, halted, ramp, transport};
use super::pretouch::hand_view::HandView;
use crate::hands::bh8::FINGERS;
use crate::pretouch::SurfacePose;
use crate::pretouch::calibration::{CONSTELLATION_SENSORS, CalibrationRecorder, Readings};
use crate::pretouch::pose_grid::{Axis, PoseGrid};

/// The pad pose (world) from which a surface with frame `surface` (+z out of it) is seen at
/// `s`: the surface's normal away from the finger is `m(s)` in the pad frame, and the pad
/// normal meets the surface at the surface frame's origin, `d` from the pad.
pub fn pad_pose_seeing(surface: &Isometry3<f64>, s: &SurfacePose) -> Isometry3<f64> {
    // m(s) = R_x(x_rot) R_z(z_rot) ŷ; a fixed turn maps ŷ to −ẑ (into the surface).
    let q = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), s.x_rot)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), s.z_rot);
    let y_to_minus_z =
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -std::f64::consts::FRAC_PI_2);
    let rotation = surface.rotation * y_to_minus_z * q.inverse();
    let origin = surface.translation.vector - rotation * Vector3::new(0.0, s.d, 0.0);
    Isometry3::from_parts(Translation3::from(origin), rotation)
}

/// Whether a device has come to rest after the command `id` took effect: `applied_from` is
/// the first reading that reflects it, from the host's ack.
fn settled(
    link: &tendon::transport::DeviceLink,
    id: CommandId,
    applied_from: &mut Option<u64>,
    sequence: u64,
    moving: bool,
) -> Result<bool, String> {
    if let Some(e) = link.rejection_since(id) {
        return Err(e.to_string());
    }
    if applied_from.is_none()
        && let Some(Ok(from)) = link.ack(id)
    {
        *applied_from = Some(from);
    }
    Ok(applied_from.is_some_and(|from| sequence >= from && !moving))
}

/// How long to wait for a device to settle or a reading to arrive before giving up.
const PATIENCE: Duration = Duration::from_secs(10);
/// How often a move is re-sent while the arm moves (the host's watchdog).
const RESEND_EVERY: Duration = Duration::from_millis(100);
/// Time to reach it (s): twice the other tool moves' ramp, because these moves turn the
/// fingertip by tens of degrees over a few centimetres, and the wrist's acceleration grows
/// with that turn per metre.
const RAMP_S: f64 = 2.0 * TOOL_RAMP_S;

/// One move of the arm on the way to a grid pose.
#[derive(Debug, Clone, PartialEq)]
enum Leg {
    /// Back to the joints the leaf started from, in joint space. A 7-joint arm reaching
    /// thousands of tool poses in straight lines drifts in its redundant joint: each line's
    /// inverse kinematics starts where the last one ended. Returning home at every row's
    /// wrap starts each row from the same joints, so no row ends at a joint limit.
    Home,
    /// The palm to this pose (world), in a straight line.
    Palm(Isometry3<f64>),
}

/// Joint speed of the return home (rad/s).
const HOME_SPEED: f64 = 0.5;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// Waiting for the hand to reach the posture.
    Posture,
    /// Waiting for the arm to reach the pose being recorded.
    Moving,
    /// Averaging readings at the pose.
    Sampling,
}

/// The `CollectCalibration` leaf (module docs).
pub struct CollectCalibration {
    name: String,
    transport: TreeTransport,
    /// The hand, its arm, and the hand's channels and mount.
    view: HandView,
    finger: usize,
    posture: f64,
    grid: PoseGrid,
    samples: u32,
    /// Tool speed between poses (m/s).
    speed: f64,
    file: PathBuf,
    description: String,
    surface: Input<Pose>,
    recorded: Output<i64>,
    recorder: Option<CalibrationRecorder>,
    phase: Phase,
    command: Option<(CommandId, Duration)>,
    applied_from: Option<u64>,
    since: Duration,
    sum: Readings,
    taken: u32,
    last_sequence: u64,
    /// The move under way.
    goal: Leg,
    /// The moves still to make before the grid pose's goal is reached.
    route: VecDeque<Leg>,
    /// The arm's joints when the leaf started, which every row's wrap returns to.
    home: Vec<f64>,
    /// The grid pose recorded last.
    last_pose: Option<SurfacePose>,
    /// When the hand's posture was last sent.
    hand_sent: Duration,
}

/// Builds a `CollectCalibration` leaf.
pub fn collect_calibration(a: BuildArgs) -> Result<CollectCalibration, String> {
    let t = transport(&a)?;
    let finger: i64 = a.literal("finger")?;
    let finger = usize::try_from(finger - 1)
        .ok()
        .filter(|f| *f < FINGERS)
        .ok_or_else(|| format!("`finger` must be 1, 2 or 3 (the BH8's F1–F3), not {finger}"))?;
    let d_max: f64 = a.literal("max_distance")?;
    let d_count: i64 = a.literal("distances")?;
    let distances = usize::try_from(d_count)
        .ok()
        .filter(|n| *n >= 2)
        .ok_or_else(|| format!("`distances` must be at least 2, not {d_count}"))?;
    let step: f64 = a.literal("angle_step")?;
    let rotation = |port: &str| -> Result<Axis, String> {
        let range: Arc<[f64]> = a.literal(port)?;
        let &[lo, hi] = &*range else {
            return Err(format!(
                "`{port}` must be [least, largest] in degrees, not {range:?}"
            ));
        };
        let steps = (hi - lo) / step;
        if !(lo > -90.0 && hi < 90.0 && steps >= 1.0 && (steps - steps.round()).abs() < 1e-6) {
            return Err(format!(
                "`{port}` [{lo}, {hi}] must lie within (-90, 90) degrees and span a whole number of `angle_step`s ({step})"
            ));
        }
        Axis::new(lo.to_radians(), hi.to_radians(), steps.round() as usize + 1)
    };
    let grid = PoseGrid::new(
        Axis::new(0.0, d_max, distances)?,
        rotation("x_rot")?,
        rotation("z_rot")?,
    )?;
    let samples: i64 = a.literal("samples")?;
    let file: Arc<str> = a.literal("file")?;
    let description: Arc<str> = a.literal("description")?;
    Ok(CollectCalibration {
        name: a.name.to_string(),
        view: HandView::new(&a, &t)?,
        transport: t,
        finger,
        posture: a.literal("posture")?,
        grid,
        samples: u32::try_from(samples.max(1)).unwrap_or(1),
        speed: a.literal("speed")?,
        file: PathBuf::from(&*file),
        description: description.to_string(),
        surface: a.input("surface")?,
        recorded: a.output("recorded")?,
        recorder: None,
        phase: Phase::Posture,
        command: None,
        applied_from: None,
        since: Duration::ZERO,
        sum: [0.0; CONSTELLATION_SENSORS],
        taken: 0,
        last_sequence: 0,
        goal: Leg::Palm(Isometry3::identity()),
        route: VecDeque::new(),
        home: Vec::new(),
        last_pose: None,
        hand_sent: Duration::ZERO,
    })
}

impl CollectCalibration {
    fn fail(&self, reason: &str) -> Status {
        self.transport.report_failure(&self.name, reason);
        Status::Failure
    }

    /// The finger at its posture, the others open and the spread at 0.
    fn posture_command(&self) -> JointTargets {
        let mut flexion = [0.0; FINGERS];
        flexion[self.finger] = self.posture;
        self.view.targets(flexion, [1.0; FINGERS], (0.0, 1.0), 5.0)
    }

    /// The palm pose from which the surface is seen at `s`.
    fn goal_for(&self, surface: &Isometry3<f64>, s: &SurfacePose) -> Isometry3<f64> {
        let pad_in_palm = self.view.kin.pad_in_palm(self.finger, self.posture, 0.0);
        pad_pose_seeing(surface, s) * pad_in_palm.inverse()
    }

    /// Whether the arm should reach grid pose `s` by way of its starting joints ([`Leg::Home`])
    /// and the square pose at its distance: for the first pose, and wherever a rotation jumps
    /// by more than one grid step (a row's wrap). A straight line across such a jump can sweep
    /// the wrist past its range, and the host's envelope refuses it; from the square pose each
    /// line is one tilt.
    fn needs_waypoint(&self, s: &SurfacePose) -> bool {
        let (x_jump, z_jump) = (1.5 * self.grid.x_rot.step(), 1.5 * self.grid.z_rot.step());
        self.last_pose.is_none_or(|last| {
            (s.x_rot - last.x_rot).abs() > x_jump || (s.z_rot - last.z_rot).abs() > z_jump
        })
    }

    fn send_goal(&self) -> Result<CommandId, String> {
        match &self.goal {
            Leg::Palm(goal) => self.view.move_palm(goal, self.speed, RAMP_S),
            Leg::Home => {
                let n = self.home.len();
                self.view
                    .arm
                    .move_joints(
                        self.home.clone(),
                        vec![HOME_SPEED; n],
                        vec![ramp(HOME_SPEED, RAMP_S); n],
                    )
                    .map_err(|e| e.to_string())
            }
        }
    }
}

impl StatefulAction for CollectCalibration {
    fn on_start(&mut self, ctx: &mut Ctx) -> Status {
        self.recorder = match CalibrationRecorder::new(self.description.clone(), self.grid) {
            Ok(r) => Some(r),
            Err(e) => return self.fail(&e.to_string()),
        };
        self.home = match self.view.arm.state() {
            Ok(s) => s.value.joints.positions,
            Err(e) => return self.fail(&format!("no reading of the arm's joints: {e}")),
        };
        self.phase = Phase::Posture;
        self.applied_from = None;
        self.since = ctx.now;
        match self.view.hand.move_to(self.posture_command()) {
            Ok(id) => self.command = Some((id, ctx.now)),
            Err(e) => return self.fail(&e.to_string()),
        }
        self.hand_sent = ctx.now;
        self.on_running(ctx)
    }

    fn on_running(&mut self, ctx: &mut Ctx) -> Status {
        if ctx.now.saturating_sub(self.since) > PATIENCE {
            let what = match self.phase {
                Phase::Posture => "the hand to reach its posture".to_string(),
                Phase::Moving => match &self.goal {
                    Leg::Palm(goal) => {
                        format!("the arm to reach {:?}", goal.translation.vector.as_slice())
                    }
                    Leg::Home => "the arm to return to its starting joints".to_string(),
                },
                Phase::Sampling => "fresh readings".to_string(),
            };
            return self.fail(&format!("waited {} s for {what}", PATIENCE.as_secs()));
        }
        let surface = match self.surface.get(ctx.bb) {
            Ok(p) => p.iso,
            Err(e) => return self.fail(&e.to_string()),
        };
        for (device, link) in [
            ("hand", self.view.hand.link()),
            ("arm", self.view.arm.link()),
        ] {
            if let Some(reason) = halted(link) {
                return self.fail(&format!("the {device} was halted by its host: {reason}"));
            }
        }
        // The posture is held all along: re-sent as the host's watchdog expects of a
        // commanded device (a finger touching the card counts as moving).
        if ctx.now.saturating_sub(self.hand_sent) >= RESEND_EVERY {
            if let Err(e) = self.view.hand.move_to(self.posture_command()) {
                return self.fail(&e.to_string());
            }
            self.hand_sent = ctx.now;
        }
        match self.phase {
            Phase::Posture => {
                let Some((id, _)) = self.command else {
                    return Status::Failure;
                };
                let state = match self.view.hand.state() {
                    Ok(s) => s,
                    Err(e) => return self.fail(&e.to_string()),
                };
                match settled(
                    self.view.hand.link(),
                    id,
                    &mut self.applied_from,
                    state.sequence,
                    state.value.moving,
                ) {
                    Err(e) => return self.fail(&e),
                    Ok(false) => return Status::Running,
                    Ok(true) => {}
                }
                self.start_next(ctx, &surface)
            }
            Phase::Moving => {
                let Some((id, sent)) = self.command else {
                    return Status::Failure;
                };
                let state = match self.view.arm.state() {
                    Ok(s) => s,
                    Err(e) => return self.fail(&e.to_string()),
                };
                match settled(
                    self.view.arm.link(),
                    id,
                    &mut self.applied_from,
                    state.sequence,
                    state.value.moving,
                ) {
                    Err(e) => {
                        let pose = self.recorder.as_ref().and_then(|r| r.next_pose());
                        return self.fail(&format!("the arm refused the pose for {pose:?}: {e}"));
                    }
                    Ok(false) => {
                        if ctx.now.saturating_sub(sent) >= RESEND_EVERY {
                            if let Err(e) = self.send_goal() {
                                return self.fail(&e);
                            }
                            // Acks are awaited for the first send; the rest keep it alive.
                            self.command = Some((id, ctx.now));
                        }
                        return Status::Running;
                    }
                    Ok(true) => {}
                }
                if let Some(goal) = self.route.pop_front() {
                    // At a waypoint: on to the next leg.
                    self.goal = goal;
                    self.applied_from = None;
                    self.since = ctx.now;
                    match self.send_goal() {
                        Ok(id) => self.command = Some((id, ctx.now)),
                        Err(e) => return self.fail(&e),
                    }
                    return Status::Running;
                }
                // Only hand readings taken after the arm came to rest count: the hand's
                // stream has its own sequence numbers, so note where it stands now.
                self.last_sequence = match self.view.hand.state() {
                    Ok(s) => s.sequence,
                    Err(e) => return self.fail(&e.to_string()),
                };
                self.phase = Phase::Sampling;
                self.since = ctx.now;
                self.sum = [0.0; CONSTELLATION_SENSORS];
                self.taken = 0;
                Status::Running
            }
            Phase::Sampling => {
                let state = match self.view.hand.state() {
                    Ok(s) => s,
                    Err(e) => return self.fail(&e.to_string()),
                };
                if state.sequence <= self.last_sequence {
                    return Status::Running;
                }
                self.last_sequence = state.sequence;
                let Some(values) = self
                    .view
                    .proximity(&state.value, self.finger)
                    .filter(|v| v.len() >= CONSTELLATION_SENSORS)
                else {
                    return self.fail("the hand reports no proximity sensors for the finger");
                };
                for (s, v) in self.sum.iter_mut().zip(values.iter()) {
                    *s += v;
                }
                self.taken += 1;
                if self.taken < self.samples {
                    return Status::Running;
                }
                let mean = self.sum.map(|v| v / f64::from(self.taken));
                if let Some(r) = self.recorder.as_mut()
                    && let Err(e) = r.record(mean)
                {
                    return self.fail(&e.to_string());
                }
                self.start_next(ctx, &surface)
            }
        }
    }

    fn on_halted(&mut self, _ctx: &mut Ctx) -> Halt {
        let _ = self.view.arm.stop();
        Halt::Done
    }
}

impl CollectCalibration {
    /// Moves on to the next grid pose, or saves the set when every pose is recorded.
    fn start_next(&mut self, ctx: &mut Ctx, surface: &Isometry3<f64>) -> Status {
        let next = self.recorder.as_ref().and_then(|r| r.next_pose());
        match next {
            Some(s) => {
                let goal = Leg::Palm(self.goal_for(surface, &s));
                self.route.clear();
                if self.needs_waypoint(&s) {
                    let square = SurfacePose {
                        d: s.d,
                        x_rot: 0.0,
                        z_rot: 0.0,
                    };
                    self.goal = Leg::Home;
                    self.route
                        .push_back(Leg::Palm(self.goal_for(surface, &square)));
                    self.route.push_back(goal);
                } else {
                    self.goal = goal;
                }
                self.last_pose = Some(s);
                self.phase = Phase::Moving;
                self.applied_from = None;
                self.since = ctx.now;
                match self.send_goal() {
                    Ok(id) => self.command = Some((id, ctx.now)),
                    Err(e) => return self.fail(&e),
                }
                Status::Running
            }
            None => {
                let Some(recorder) = self.recorder.take() else {
                    return Status::Failure;
                };
                let (n, _) = recorder.progress();
                let set = match recorder.finish() {
                    Ok(s) => s,
                    Err(e) => return self.fail(&e.to_string()),
                };
                let header = format!(
                    "Calibration set recorded by tendon's CollectCalibration ({} poses).",
                    n
                );
                if let Some(dir) = self.file.parent().filter(|d| !d.as_os_str().is_empty())
                    && let Err(e) = std::fs::create_dir_all(dir)
                {
                    return self.fail(&format!("cannot create {}: {e}", dir.display()));
                }
                if let Err(e) = set.save(&self.file, &header) {
                    return self.fail(&e.to_string());
                }
                match self.recorded.set(ctx.bb, n as i64) {
                    Ok(()) => Status::Success,
                    Err(e) => self.fail(&e.to_string()),
                }
            }
        }
    }
}
