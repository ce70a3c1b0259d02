//! The lock-step link to a simulated world (a child of `tree_side` so that it can use the
//! transport's internals while staying out of the public API without `ground-truth`).

use std::{sync::atomic::Ordering, time::Duration};

use zenoh::Wait;

use super::super::host_side::LocalSimulation;
use super::super::messages::{
    SimMsg, SimReplyMsg, SimResetMsg, SimStepMsg, SimTruthMsg, decode, encode,
};
use super::{TreeTransport, TreeTransportError};
use crate::runtime::TickHook;

/// Steps a simulated world served by a host ([`crate::transport::SimControl`]) in lock-step:
/// a [`TickHook`] that asks `sim/step` before every tick and waits for the answer, and then
/// for the readings of the new step to arrive, so the tick reads the world as of the step.
///
/// The step request travels at the commands' priority, behind them on the same link, so the
/// host has taken every command of the last tick before it steps.
pub struct SimLink {
    transport: TreeTransport,
    /// The world of a host in this process, stepped without a query.
    local: Option<LocalSimulation>,
    timeout: Duration,
    step: u64,
    /// The first error, after which the world is no longer stepped.
    pub error: Option<String>,
}

impl SimLink {
    pub fn new(
        transport: &TreeTransport,
        timeout: Duration,
    ) -> Result<SimLink, TreeTransportError> {
        Ok(SimLink {
            transport: transport.clone(),
            local: None,
            timeout,
            step: 0,
            error: None,
        })
    }

    /// Steps (and resets) the world of `local`, a host in this process that shares the tree's
    /// session, by a call instead of a query: the same reply, without the query's trip
    /// through zenoh's runtime threads (which took about 6% of the flagship task's CPU
    /// samples under `perf record`).
    pub fn stepping_locally(mut self, local: Option<LocalSimulation>) -> SimLink {
        self.local = local;
        self
    }

    fn ask(&self, key: String, request: SimMsg) -> Result<u64, String> {
        let reply = match &self.local {
            Some(local) => {
                let what = match request {
                    SimMsg::Reset(_) => "reset",
                    _ => "step",
                };
                local.0.serve(&request, what)
            }
            None => self.query(&key, encode(&request))?,
        };
        let steps = reply.result.map_err(|e| format!("{key}: {e}"))?;
        self.transport
            .wait_for_sequences(&reply.readings, self.timeout)
            .map_err(|e| format!("{key}: {e}"))?;
        self.transport.0.lock_step.store(true, Ordering::Release);
        Ok(steps)
    }

    fn query(&self, key: &str, payload: Vec<u8>) -> Result<SimReplyMsg, String> {
        let replies = self
            .transport
            .0
            .session
            .get(key)
            .payload(payload)
            .priority(zenoh::qos::Priority::InteractiveHigh)
            .timeout(self.timeout)
            .wait()
            .map_err(|e| format!("{key}: {e}"))?;
        let reply = match replies.recv() {
            Ok(reply) => match reply.result() {
                Ok(sample) => match decode::<SimMsg>(&sample.payload().to_bytes()) {
                    Ok(SimMsg::Reply(r)) => r,
                    Ok(other) => return Err(format!("{key}: expected a reply, got {other:?}")),
                    Err(e) => return Err(format!("{key}: {e}")),
                },
                Err(e) => {
                    return Err(format!(
                        "{key}: {}",
                        e.payload().try_to_string().unwrap_or_default()
                    ));
                }
            },
            Err(_) => {
                return Err(format!(
                    "{key}: no simulated world answered within {:.1} s",
                    self.timeout.as_secs_f64()
                ));
            }
        };
        Ok(reply)
    }

    /// Starts a trial: the tree side chooses the world (its text) and the seed.
    pub fn reset(&mut self, world: Option<String>, seed: u64) -> Result<u64, String> {
        self.step = 0;
        self.error = None;
        let reset = self.ask(
            self.transport.0.keys.sim_reset(),
            SimMsg::Reset(SimResetMsg { world, seed }),
        );
        if reset.is_err() {
            // Not stepped by this run: its readings age by the wall clock.
            self.transport.0.lock_step.store(false, Ordering::Release);
        }
        reset
    }

    /// The world's ground truth now (JSON text), asked of the host's `sim/truth`.
    pub fn truth(&mut self) -> Option<String> {
        let key = self.transport.0.keys.sim_truth();
        let replies = self
            .transport
            .0
            .session
            .get(key)
            .timeout(self.timeout)
            .wait()
            .ok()?;
        let reply = replies.recv().ok()?;
        let sample = reply.result().ok()?;
        decode::<SimTruthMsg>(&sample.payload().to_bytes())
            .ok()
            .map(|t| t.json)
    }
}

impl TickHook for SimLink {
    fn before_tick(&mut self, _now: Duration, dt: Duration) {
        if self.error.is_some() {
            return;
        }
        self.step += 1;
        let msg = SimStepMsg {
            step: self.step,
            dt_ns: dt.as_nanos() as u64,
        };
        if let Err(e) = self.ask(self.transport.0.keys.sim_step(), SimMsg::Step(msg)) {
            tracing::error!("{e}");
            // The world is no longer stepped: its readings age by the wall clock again.
            self.transport.0.lock_step.store(false, Ordering::Release);
            self.error = Some(e);
        }
    }
}
