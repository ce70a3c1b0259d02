//! Opening the hand when a pre-touch leaf ends on a failure or a halt: the safe state these
//! leaves leave the hand in (the arm still, the fingers open, the spread where it is).
//!
//! The open is a motion like any other, in force until the hand is open and still, so it is
//! commanded again every tick until then (the keep-alive contract of
//! `engine/src/transport/README.md`). A leaf that sent it once and ended left the hand
//! opening with nobody commanding it: the host's watchdog stopped it half open after
//! `command_timeout_s`, and the next leaf (a retry's approach) came down with the fingers
//! half closed. A leaf failing keeps running while its hand opens and reports the failure
//! once it is open; a leaf halted answers `Halt::Pending` until then.

use std::time::Duration;

use tendon::transport::TreeTransport;
use tendon::tree::node::{Ctx, Halt, Status};

use super::hand_view::HandView;

/// How near its open end each flexion actuator must be for the hand to count as open [rad].
const OPEN_TOLERANCE: f64 = 0.02;

/// Longest the fingers may take to open before the leaf gives up on them (and the host's
/// watchdog has them) [s of the tree's clock]: from the end of the flexion range at the
/// slowest rate a pre-touch leaf opens at, with margin.
const OPEN_PATIENCE: Duration = Duration::from_secs(5);

/// A hand being opened, and why (the failure to report once it is open, if any).
pub(crate) struct Opening {
    began: Duration,
    rate: f64,
    force: f64,
    /// The failure the leaf reports when the hand is open (`None` for a halt).
    reason: Option<String>,
}

impl Opening {
    /// Stops the arm and starts opening the fingers at `rate` [rad/s] with at most `force`.
    fn begin(view: &HandView, ctx: &Ctx, rate: f64, force: f64, reason: Option<String>) -> Self {
        let _ = view.arm.stop();
        view.open(rate, force);
        Opening {
            began: ctx.now,
            rate,
            force,
            reason,
        }
    }

    /// Whether the hand is open and still, or cannot be read, or the patience ran out; if
    /// not, the open is commanded again.
    pub(crate) fn done(&self, view: &HandView, ctx: &Ctx) -> bool {
        let Ok(snap) = view.read() else {
            // A hand that cannot be reached is being brought to its safe state by its host.
            return true;
        };
        let open = snap.actuators.iter().all(|a| a.abs() < OPEN_TOLERANCE);
        if (open && !snap.moving) || ctx.now.saturating_sub(self.began) > OPEN_PATIENCE {
            return true;
        }
        view.open(self.rate, self.force);
        false
    }
}

/// Begins opening the hand (at `rate`, with at most `force`) for a leaf that fails with
/// `reason` once it is open: the leaf's status meanwhile, `Running`.
pub(crate) fn fail_once_open(
    slot: &mut Option<Opening>,
    view: &HandView,
    ctx: &Ctx,
    (rate, force): (f64, f64),
    reason: &str,
) -> Status {
    *slot = Some(Opening::begin(
        view,
        ctx,
        rate,
        force,
        Some(reason.to_string()),
    ));
    Status::Running
}

/// A leaf's tick while `slot` holds its hand's opening: `Running` until the hand is open,
/// then `Failure`, with the opening's reason reported as leaf `name`'s failure. `None` when
/// the leaf is not opening its hand.
pub(crate) fn tick(
    slot: &mut Option<Opening>,
    view: &HandView,
    ctx: &Ctx,
    transport: &TreeTransport,
    name: &str,
) -> Option<Status> {
    let opening = slot.as_ref()?;
    if !opening.done(view, ctx) {
        return Some(Status::Running);
    }
    let reason = opening.reason.clone().unwrap_or_default();
    *slot = None;
    Some(super::fail(transport, name, &reason))
}

/// A leaf's halt: it opens the hand at `rate` with at most `force` (or goes on with the
/// opening a failure began, whose failure is then not reported) and is done when the hand
/// is open.
pub(crate) fn halt(
    slot: &mut Option<Opening>,
    view: &HandView,
    ctx: &Ctx,
    rate: f64,
    force: f64,
) -> Halt {
    let opening = slot.get_or_insert_with(|| Opening::begin(view, ctx, rate, force, None));
    if opening.done(view, ctx) {
        *slot = None;
        Halt::Done
    } else {
        Halt::Pending
    }
}
