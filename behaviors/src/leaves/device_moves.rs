//! Generic device leaves: move an arm's joints, move a hand's joints. They are the simplest
//! real users of the typed device clients and the way tree files drive a rig without a
//! grasping algorithm (tests, demos, bring-up).
//!
//! Both follow one protocol: send the command on start; resend it every 0.1 s of the tree's
//! clock while the motion lasts (so the host's watchdog, which stops a moving device that gets
//! no command for `command_timeout_s`, sees the tree alive); succeed once a reading taken after the host
//! accepted the command shows the device at rest, writing the joint positions reached to
//! `reached`. They fail — with the reason reported to the transport — when the host rejects
//! the command (safety envelope, faulted device), when the device's liveliness goes, or when
//! its latest reading is stale. Halting sends `Stop`.

use std::sync::Arc;

use tendon::transport::{ArmClient, CommandId, DeviceError, HandClient, TreeTransport};
use tendon::tree::node::{Ctx, Halt, Status};
use tendon::tree::ports::Output;
use tendon::tree::registry::BuildArgs;

use nalgebra::{Isometry3, Translation3, Vector3};
use tendon::host::Mount;
use tendon::transport::api::JointTargets;
use tendon::transport::{DeviceLink, messages::Health};

/// Why the host brought the device to its safe state, if it did.
pub(crate) fn halted(link: &DeviceLink) -> Option<String> {
    match link.health() {
        Health::SafeStopped(reason) => Some(reason),
        _ => None,
    }
}

/// The state of a device reading as the move leaves need it.
struct Reading {
    /// Why the host brought the device to its safe state, if it did.
    halted: Option<String>,
    sequence: u64,
    moving: bool,
    positions: Vec<f64>,
}

/// What differs between the arm and the hand.
trait Mover: Send {
    fn link(&self) -> &DeviceLink;
    fn send(&self) -> Result<CommandId, DeviceError>;
    fn read(&self) -> Result<Reading, DeviceError>;
    fn stop(&self) -> Result<CommandId, DeviceError>;

    /// Called when the move starts, before the first send: a move whose goal depends on
    /// where the device is, or on the blackboard, works it out here. An error fails the
    /// leaf with that reason.
    fn begin(&mut self, _ctx: &Ctx) -> Result<(), String> {
        Ok(())
    }
    /// Called when the device has come to rest at the current goal: `true` if there is a
    /// next goal (sent at once), `false` if the move is done.
    fn advance(&mut self) -> bool {
        false
    }

    fn device(&self) -> &str {
        self.link().device()
    }
    fn rejection_since(&self, id: CommandId) -> Option<DeviceError> {
        self.link().rejection_since(id)
    }
    fn acked(&self, id: CommandId) -> Option<Result<u64, DeviceError>> {
        self.link().ack(id)
    }
}

/// An arm's reading as the moves need it.
fn arm_reading(client: &ArmClient) -> Result<Reading, DeviceError> {
    let s = client.state()?;
    Ok(Reading {
        halted: halted(client.link()),
        sequence: s.sequence,
        moving: s.value.moving,
        positions: s.value.joints.positions,
    })
}

/// How long the algorithm leaves' tool moves take to reach their speed from rest (s): they
/// ramp at `speed / TOOL_RAMP_S`, as `MoveTool` does unless its `ramp_s` says otherwise.
pub const TOOL_RAMP_S: f64 = 0.25;

/// The acceleration that reaches `speed` from rest in `ramp_s`: every arm command states
/// its acceleration, and the host's envelope holds it to the rig's limit.
pub fn ramp(speed: f64, ramp_s: f64) -> f64 {
    speed / ramp_s
}

struct ArmJoints {
    client: ArmClient,
    positions: Vec<f64>,
    speed: f64,
    ramp_s: f64,
}

impl Mover for ArmJoints {
    fn link(&self) -> &DeviceLink {
        self.client.link()
    }
    fn send(&self) -> Result<CommandId, DeviceError> {
        let n = self.positions.len();
        self.client.move_joints(
            self.positions.clone(),
            vec![self.speed; n],
            vec![ramp(self.speed, self.ramp_s); n],
        )
    }
    fn read(&self) -> Result<Reading, DeviceError> {
        arm_reading(&self.client)
    }
    fn stop(&self) -> Result<CommandId, DeviceError> {
        self.client.stop()
    }
}

struct HandJoints {
    client: HandClient,
    positions: Vec<f64>,
    speed: f64,
    force: f64,
}

impl Mover for HandJoints {
    fn link(&self) -> &DeviceLink {
        self.client.link()
    }
    fn send(&self) -> Result<CommandId, DeviceError> {
        let n = self.positions.len();
        self.client.move_to(JointTargets {
            positions: self.positions.clone(),
            velocities: vec![self.speed; n],
            efforts: vec![self.force; n],
        })
    }
    fn read(&self) -> Result<Reading, DeviceError> {
        let s = self.client.state()?;
        Ok(Reading {
            halted: halted(self.client.link()),
            sequence: s.sequence,
            moving: s.value.moving,
            positions: s.value.joints.positions,
        })
    }
    fn stop(&self) -> Result<CommandId, DeviceError> {
        self.client.stop()
    }
}

/// A device move as a stateful action.
pub struct DeviceMove {
    name: String,
    transport: TreeTransport,
    mover: Box<dyn Mover>,
    reached: Output<Arc<[f64]>>,
    first: Option<CommandId>,
    /// The first reading (sequence) that reflects the command, from the host's ack.
    baseline: Option<u64>,
    /// When the command was last sent (tree clock).
    sent_at: std::time::Duration,
}

impl DeviceMove {
    /// A move that has not started, writing what it reached to the `reached` port.
    fn new(a: &BuildArgs, transport: TreeTransport, mover: Box<dyn Mover>) -> Result<Self, String> {
        Ok(DeviceMove {
            name: a.name.to_string(),
            transport,
            mover,
            reached: a.output("reached")?,
            first: None,
            baseline: None,
            sent_at: std::time::Duration::ZERO,
        })
    }

    fn fail(&self, e: DeviceError) -> Status {
        self.transport.report_failure(&self.name, &e.to_string());
        Status::Failure
    }
}

impl tendon::tree::leaf::StatefulAction for DeviceMove {
    fn on_start(&mut self, ctx: &mut Ctx) -> Status {
        self.baseline = None;
        if let Err(reason) = self.mover.begin(ctx) {
            self.transport.report_failure(&self.name, &reason);
            return Status::Failure;
        }
        match self.mover.send() {
            Ok(id) => {
                self.first = Some(id);
                self.sent_at = ctx.now;
                self.on_running(ctx)
            }
            Err(e) => self.fail(e),
        }
    }

    fn on_running(&mut self, ctx: &mut Ctx) -> Status {
        let Some(first) = self.first else {
            return Status::Failure;
        };
        if let Some(e) = self.mover.rejection_since(first) {
            return self.fail(e);
        }
        let reading = match self.mover.read() {
            Ok(r) => r,
            Err(e) => return self.fail(e),
        };
        if let (Some(b), Some(reason)) = (self.baseline, &reading.halted)
            && reading.sequence >= b
        {
            // Halted by the host (e-stop, watchdog, a tree gone) after accepting the move:
            // at rest, but not where it was sent.
            let e = format!(
                "device `{}` was halted by its host: {reason}",
                self.mover.device()
            );
            self.transport.report_failure(&self.name, &e);
            return Status::Failure;
        }
        match self.baseline {
            None => {
                if let Some(Ok(applied_from)) = self.mover.acked(first) {
                    self.baseline = Some(applied_from);
                }
            }
            Some(b) if reading.sequence >= b && !reading.moving => {
                if !self.mover.advance() {
                    if let Err(e) = self.reached.set(ctx.bb, reading.positions.into()) {
                        self.transport.report_failure(&self.name, &e.to_string());
                        return Status::Failure;
                    }
                    return Status::Success;
                }
                // The next goal: send it now and wait for its own ack.
                self.baseline = None;
                match self.mover.send() {
                    Ok(id) => {
                        self.first = Some(id);
                        self.sent_at = ctx.now;
                    }
                    Err(e) => return self.fail(e),
                }
                return Status::Running;
            }
            Some(_) => {}
        }
        // Keep commanding while the motion lasts, as a heartbeat for the host's watchdog
        // (which stops a moving device that gets no command for `command_timeout_s`, 0.5 s
        // by default): the same command again every 0.1 s of the tree's clock.
        if ctx.now.saturating_sub(self.sent_at) >= RESEND_EVERY {
            if let Err(e) = self.mover.send() {
                return self.fail(e);
            }
            self.sent_at = ctx.now;
        }
        Status::Running
    }

    fn on_halted(&mut self, _ctx: &mut Ctx) -> Halt {
        // A device that cannot take the stop (lost, faulted) is being brought to its safe
        // state by its host (tree liveliness, watchdog); nothing more to do from here.
        let _ = self.mover.stop();
        self.first = None;
        self.baseline = None;
        Halt::Done
    }
}

/// How often a move resends its command while the device moves.
const RESEND_EVERY: std::time::Duration = std::time::Duration::from_millis(100);

pub(crate) fn transport(a: &BuildArgs) -> Result<TreeTransport, String> {
    a.resources.get::<TreeTransport>().cloned().ok_or_else(|| {
        "device leaves need a rig: give the tree a rig (or --rig) so that tendon connects it"
            .to_string()
    })
}

fn positions(a: &BuildArgs) -> Result<Vec<f64>, String> {
    let p: Arc<[f64]> = a.literal("positions")?;
    if p.iter().any(|x| !x.is_finite()) {
        return Err("`positions` must be finite numbers".to_string());
    }
    Ok(p.to_vec())
}

/// Builds a `MoveArmJoints` leaf.
pub fn move_arm_joints(a: BuildArgs) -> Result<DeviceMove, String> {
    let t = transport(&a)?;
    let device: Arc<str> = a.literal("arm")?;
    let client = t.arm(&device).map_err(|e| e.to_string())?;
    let mover = ArmJoints {
        client,
        positions: positions(&a)?,
        speed: a.literal("speed")?,
        ramp_s: a.literal("ramp_s")?,
    };
    DeviceMove::new(&a, t, Box::new(mover))
}

/// Builds a `MoveHand` leaf.
pub fn move_hand(a: BuildArgs) -> Result<DeviceMove, String> {
    let t = transport(&a)?;
    let device: Arc<str> = a.literal("hand")?;
    let client = t.hand(&device).map_err(|e| e.to_string())?;
    let mover = HandJoints {
        client,
        positions: positions(&a)?,
        speed: a.literal("speed")?,
        force: a.literal("force")?,
    };
    DeviceMove::new(&a, t, Box::new(mover))
}

/// Tool poses between the arm's report (position and unit quaternion `[x, y, z, w]`) and
/// nalgebra: the host's own conversions, so leaf and envelope read a pose alike.
pub use tendon::host::kinematics::{isometry as pose_from_api, pose as pose_to_api};

/// The arm's current tool pose, from its latest checked reading.
pub fn tool_pose(client: &ArmClient) -> Result<Isometry3<f64>, String> {
    let s = client.state().map_err(|e| e.to_string())?;
    s.value
        .tool
        .as_ref()
        .and_then(pose_from_api)
        .ok_or_else(|| format!("arm `{}` reports no usable tool pose", client.device()))
}

/// Where `hand`'s palm is in `arm`'s tool frame, as the rig mounts it (`mounted_on`, through
/// any devices between, such as a wrist F/T): the identity for a hand the rig mounts
/// nowhere, whose palm is the arm's tool frame.
pub fn palm_in_tool(
    t: &TreeTransport,
    hand: &DeviceLink,
    arm: &str,
) -> Result<Isometry3<f64>, String> {
    let own = hand.info().mounted_on.clone();
    mount_in(hand.device(), own, arm, |device| {
        t.link(device)
            .map(|link| link.info().mounted_on.clone())
            .map_err(|e| e.to_string())
    })
}

/// Devices mounted on devices mounted on … this many at most.
const MAX_MOUNT_CHAIN: usize = 8;

/// `hand`'s frame in `arm`'s, from its own `mount` and `mount_of` each device it is mounted
/// on (see [`palm_in_tool`]).
fn mount_in(
    hand: &str,
    mount: Option<Mount>,
    arm: &str,
    mut mount_of: impl FnMut(&str) -> Result<Option<Mount>, String>,
) -> Result<Isometry3<f64>, String> {
    let Some(mut mount) = mount else {
        return Ok(Isometry3::identity());
    };
    let mut in_arm = Isometry3::identity();
    let mut chain = vec![hand.to_string()];
    for _ in 0..MAX_MOUNT_CHAIN {
        let step = pose_from_api(&mount.transform)
            .ok_or_else(|| format!("`{}` has no usable mount", chain[chain.len() - 1]))?;
        in_arm = step * in_arm;
        chain.push(mount.device.clone());
        if mount.device == arm {
            return Ok(in_arm);
        }
        match mount_of(&mount.device)? {
            Some(next) => mount = next,
            None => break,
        }
    }
    Err(format!(
        "hand `{hand}` is mounted on {}, not on the arm `{arm}` that moves it",
        chain[1..].join(" on ")
    ))
}

/// Plans a tool move when it starts: from the blackboard and the tool's pose then, the
/// straight-line segments (goal, speed) to follow.
pub type ToolPlan =
    Box<dyn FnMut(&Ctx, &Isometry3<f64>) -> Result<Vec<(Isometry3<f64>, f64)>, String> + Send>;

/// Straight-line tool moves through a list of goals, planned at start.
struct ArmTool {
    client: ArmClient,
    plan: ToolPlan,
    goals: Vec<(Isometry3<f64>, f64)>,
    index: usize,
    /// Each segment reaches its speed in this long (s).
    ramp_s: f64,
}

impl Mover for ArmTool {
    fn link(&self) -> &DeviceLink {
        self.client.link()
    }
    fn begin(&mut self, ctx: &Ctx) -> Result<(), String> {
        let now = tool_pose(&self.client)?;
        self.goals = (self.plan)(ctx, &now)?;
        self.index = 0;
        if self.goals.is_empty() {
            return Err("the move has no goal".into());
        }
        Ok(())
    }
    fn advance(&mut self) -> bool {
        self.index += 1;
        self.index < self.goals.len()
    }
    fn send(&self) -> Result<CommandId, DeviceError> {
        let (goal, speed) = self.goals[self.index.min(self.goals.len() - 1)];
        self.client
            .move_tool(pose_to_api(&goal), speed, ramp(speed, self.ramp_s))
    }
    fn read(&self) -> Result<Reading, DeviceError> {
        arm_reading(&self.client)
    }
    fn stop(&self) -> Result<CommandId, DeviceError> {
        self.client.stop()
    }
}

/// A leaf that moves the arm's tool in straight lines through the goals `plan` gives when
/// it starts, each reaching its speed in `ramp_s` (device port `arm`, output `reached`).
pub fn tool_move(a: BuildArgs, plan: ToolPlan, ramp_s: f64) -> Result<DeviceMove, String> {
    let t = transport(&a)?;
    let device: Arc<str> = a.literal("arm")?;
    let client = t.arm(&device).map_err(|e| e.to_string())?;
    let mover = ArmTool {
        client,
        plan,
        goals: Vec::new(),
        index: 0,
        ramp_s,
    };
    DeviceMove::new(&a, t, Box::new(mover))
}

/// Builds a `MoveTool` leaf: the tool moves by `offset` (world frame) from where it is.
pub fn move_tool(a: BuildArgs) -> Result<DeviceMove, String> {
    let offset: Vector3<f64> = a.literal("offset")?;
    let speed: f64 = a.literal("speed")?;
    let ramp_s: f64 = a.literal("ramp_s")?;
    if !offset.iter().all(|v| v.is_finite()) {
        return Err("`offset` must be finite".into());
    }
    tool_move(
        a,
        Box::new(move |_, now| {
            Ok(vec![(
                Isometry3::from_parts(
                    Translation3::from(now.translation.vector + offset),
                    now.rotation,
                ),
                speed,
            )])
        }),
        ramp_s,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use tendon::transport::api::CartesianPose;

    fn mount(on: &str, position: [f64; 3], orientation: [f64; 4]) -> Mount {
        Mount {
            device: on.into(),
            transform: CartesianPose {
                position,
                orientation,
            },
        }
    }

    const IDENTITY: [f64; 4] = [0.0, 0.0, 0.0, 1.0];

    #[test]
    fn a_hands_mount_puts_its_palm_in_its_arms_tool_frame() {
        let nothing = |_: &str| -> Result<Option<Mount>, String> { Ok(None) };
        assert_eq!(
            mount_in("hand", None, "arm", nothing),
            Ok(Isometry3::identity())
        );
        // A palm 12 cm out along the tool's z, turned a quarter about it.
        let (s, c) = std::f64::consts::FRAC_PI_4.sin_cos();
        let on_arm = mount("arm", [0.0, 0.0, 0.12], [0.0, 0.0, s, c]);
        let palm = mount_in("hand", Some(on_arm.clone()), "arm", nothing).unwrap();
        let tool = Isometry3::translation(0.5, 0.0, 1.0);
        let at = (tool * palm).translation.vector;
        assert!((at - Vector3::new(0.5, 0.0, 1.12)).norm() < 1e-12, "{at}");
        // A goal for the palm sends the tool where the mount brings the palm to it.
        let goal = Isometry3::translation(0.3, 0.2, 0.9);
        let tool_goal = goal * palm.inverse();
        assert!(((tool_goal * palm).translation.vector - goal.translation.vector).norm() < 1e-12);
        let err = mount_in("hand", Some(on_arm), "other_arm", nothing).unwrap_err();
        assert_eq!(
            err,
            "hand `hand` is mounted on arm, not on the arm `other_arm` that moves it"
        );
    }

    #[test]
    fn a_hand_on_a_wrist_sensor_on_the_arm_is_placed_through_both() {
        // The F/T 4 cm out of the flange, turned half about z; the palm 6 cm out of the F/T.
        let ft_on_arm = mount("arm", [0.0, 0.0, 0.04], [0.0, 0.0, 1.0, 0.0]);
        let hand_on_ft = mount("ft", [0.01, 0.0, 0.06], IDENTITY);
        let lookup = |device: &str| -> Result<Option<Mount>, String> {
            Ok((device == "ft").then(|| ft_on_arm.clone()))
        };
        let palm = mount_in("hand", Some(hand_on_ft.clone()), "arm", lookup).unwrap();
        // The F/T's half turn sends the palm's 1 cm x offset to −x.
        let at = palm.translation.vector;
        assert!((at - Vector3::new(-0.01, 0.0, 0.10)).norm() < 1e-12, "{at}");
        let unmounted = |_: &str| -> Result<Option<Mount>, String> { Ok(None) };
        let err = mount_in("hand", Some(hand_on_ft), "arm", unmounted).unwrap_err();
        assert!(err.contains("mounted on ft, not on the arm `arm`"), "{err}");
    }
}
