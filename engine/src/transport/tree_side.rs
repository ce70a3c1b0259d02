//! Tree side: [`TreeTransport`], the resource leaves get their device clients from, and what
//! a running tree publishes under `tendon/<rig>/tree/<tree>/...`.
//!
//! Put a [`TreeTransport`] into `Registry::resources` before loading a tree; a leaf's factory
//! takes it with `args.resources.get::<TreeTransport>()` and asks it for a client of the
//! device its port names ([`TreeTransport::arm`], ...). Clients of one device share one
//! [`DeviceLink`]. The transport also holds the tree's liveliness token (the host halts every
//! device when it goes), turns an e-stop into a stop request for the runner, and collects
//! the reasons device leaves failed with ([`TreeTransport::report_failure`]).

use std::{
    collections::HashMap,
    sync::{
        Arc, Mutex, MutexGuard,
        atomic::{AtomicBool, Ordering},
    },
    time::Duration,
};

use zenoh::{
    Session, Wait,
    liveliness::LivelinessToken,
    pubsub::{Publisher, Subscriber},
};

use super::{
    clients::{
        ArmClient, DeviceError, DeviceLink, HandClient, MotionClient, ProximityClient,
        TactileClient, WrenchClient,
    },
    keys::{BadName, RigKeys},
    messages::{
        BlackboardMsg, EstopMsg, EstopStateMsg, FailureMsg, SessionGrantMsg, SessionMsg,
        TreeStatusMsg, decode, encode,
    },
};
use crate::tree::{Blackboard, NodeId, NodeInfo, Observer, Status, blackboard::ChangeTracker};

/// Why the tree side could not start.
#[derive(Debug, thiserror::Error)]
pub enum TreeTransportError {
    #[error("{0}")]
    Name(#[from] BadName),
    #[error("zenoh: {0}")]
    Zenoh(String),
}

fn z(e: impl std::fmt::Display) -> TreeTransportError {
    TreeTransportError::Zenoh(e.to_string())
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// Options of the tree side.
#[derive(Debug, Clone)]
pub struct TreeOptions {
    /// How long to wait for a device's info when a leaf is built.
    pub connect_timeout: Duration,
    /// Overrides every device's maximum age.
    pub max_age: Option<Duration>,
}

impl Default for TreeOptions {
    fn default() -> Self {
        TreeOptions {
            connect_timeout: Duration::from_secs(3),
            max_age: None,
        }
    }
}

struct Inner {
    session: Session,
    keys: RigKeys,
    tree: String,
    /// The origin the rig's host issued this run, asked for with the first device link.
    origin: Mutex<Option<u64>>,
    options: TreeOptions,
    links: Mutex<HashMap<String, Arc<DeviceLink>>>,
    /// Set while a [`SimLink`] of this run steps the world: only then are a simulated rig's
    /// readings fresh by step rather than by wall time.
    lock_step: Arc<AtomicBool>,
    failures: Mutex<Vec<FailureMsg>>,
    failure_pub: Publisher<'static>,
    estop: Arc<Mutex<Option<String>>>,
    token: Mutex<Option<LivelinessToken>>,
    _estop_sub: Subscriber<()>,
    _latch_sub: Subscriber<()>,
}

/// The tree's side of the transport (cheap to clone).
#[derive(Clone)]
pub struct TreeTransport(Arc<Inner>);

impl TreeTransport {
    /// The tree side for tree `tree` on rig `rig`. `stop` is set on an e-stop (give it to the
    /// runner, which then halts the tree). Declares the tree's liveliness token.
    pub fn new(
        session: &Session,
        rig: &str,
        tree: &str,
        stop: Arc<AtomicBool>,
        options: TreeOptions,
    ) -> Result<TreeTransport, TreeTransportError> {
        let keys = RigKeys::new(rig)?;
        let estop = Arc::new(Mutex::new(None));
        let e = estop.clone();
        let s = stop.clone();
        let estop_sub = session
            .declare_subscriber(keys.estop())
            .callback(move |sample| {
                let reason = match decode::<EstopMsg>(&sample.payload().to_bytes()) {
                    Ok(m) => format!("e-stop from {}: {}", m.origin, m.reason),
                    Err(err) => format!("e-stop (undecodable: {err})"),
                };
                tracing::warn!("{reason}");
                lock(&e).get_or_insert(reason);
                s.store(true, Ordering::Release);
            })
            .wait()
            .map_err(z)?;
        // An e-stop pressed as a query reaches the host only; its latch reaches the tree.
        let e = estop.clone();
        let latch_sub = session
            .declare_subscriber(keys.estop_state())
            .callback(move |sample| {
                if let Ok(EstopStateMsg {
                    latched: Some(reason),
                    ..
                }) = decode::<EstopStateMsg>(&sample.payload().to_bytes())
                {
                    lock(&e).get_or_insert(reason);
                    stop.store(true, Ordering::Release);
                }
            })
            .wait()
            .map_err(z)?;
        let failure_pub = session
            .declare_publisher(keys.tree_failure(tree))
            .wait()
            .map_err(z)?;
        let token = session
            .liveliness()
            .declare_token(keys.tree(tree))
            .wait()
            .map_err(z)?;
        Ok(TreeTransport(Arc::new(Inner {
            session: session.clone(),
            keys,
            tree: tree.to_string(),
            origin: Mutex::new(None),
            options,
            links: Mutex::new(HashMap::new()),
            lock_step: Arc::new(AtomicBool::new(false)),
            failures: Mutex::new(Vec::new()),
            failure_pub,
            estop,
            token: Mutex::new(Some(token)),
            _estop_sub: estop_sub,
            _latch_sub: latch_sub,
        })))
    }

    pub fn keys(&self) -> &RigKeys {
        &self.0.keys
    }

    pub fn tree(&self) -> &str {
        &self.0.tree
    }

    /// The link to `device`, made on first use (blocks up to the connect timeout: call it
    /// while building the tree).
    pub fn link(&self, device: &str) -> Result<Arc<DeviceLink>, DeviceError> {
        if let Some(link) = lock(&self.0.links).get(device) {
            return Ok(link.clone());
        }
        let origin = self.origin(device)?;
        let link = Arc::new(
            DeviceLink::connect(
                &self.0.session,
                &self.0.keys,
                device,
                origin,
                self.0.options.connect_timeout,
                self.0.options.max_age,
            )?
            .stepped_by(self.0.lock_step.clone()),
        );
        lock(&self.0.links).insert(device.to_string(), link.clone());
        Ok(link)
    }

    /// The origin the rig's host issued this run: asked for once (blocking up to the connect
    /// timeout; `device` names the link that needs it, for the error).
    fn origin(&self, device: &str) -> Result<u64, DeviceError> {
        let mut origin = lock(&self.0.origin);
        if let Some(o) = *origin {
            return Ok(o);
        }
        let unreachable = |message: String| DeviceError::Unreachable {
            rig: self.0.keys.rig().to_string(),
            device: device.to_string(),
            message,
        };
        let timeout = self.0.options.connect_timeout;
        let request = SessionMsg {
            tree: self.0.tree.clone(),
        };
        let asked = super::query::ask::<_, SessionGrantMsg>(
            &self.0.session,
            &self.0.keys.session(),
            &request,
            timeout,
        )
        .map_err(unreachable)?;
        let Some(grant) = asked.answers.into_iter().next() else {
            let mut message = format!(
                "no host issued this run an origin on `{}` within {:.1} s (is its host running, \
                 and reachable from here? On a secure host: may this user run trees?)",
                self.0.keys.session(),
                timeout.as_secs_f64()
            );
            for problem in asked.problems {
                message.push_str("; ");
                message.push_str(&problem);
            }
            return Err(unreachable(message));
        };
        tracing::debug!("origin {:#x} issued by {}", grant.origin, grant.host);
        *origin = Some(grant.origin);
        Ok(grant.origin)
    }

    pub fn hand(&self, device: &str) -> Result<HandClient, DeviceError> {
        HandClient::new(self.link(device)?)
    }
    pub fn arm(&self, device: &str) -> Result<ArmClient, DeviceError> {
        ArmClient::new(self.link(device)?)
    }
    pub fn wrench(&self, device: &str) -> Result<WrenchClient, DeviceError> {
        WrenchClient::new(self.link(device)?)
    }
    pub fn motion(&self, device: &str) -> Result<MotionClient, DeviceError> {
        MotionClient::new(self.link(device)?)
    }
    pub fn proximity(&self, device: &str) -> Result<ProximityClient, DeviceError> {
        ProximityClient::new(self.link(device)?)
    }
    pub fn tactile(&self, device: &str) -> Result<TactileClient, DeviceError> {
        TactileClient::new(self.link(device)?)
    }

    /// Waits until every linked device has sent a reading (call after building the tree,
    /// before the first tick), so that a leaf's first read finds data.
    pub fn wait_for_readings(&self, timeout: Duration) -> Result<(), DeviceError> {
        let links: Vec<Arc<DeviceLink>> = lock(&self.0.links).values().cloned().collect();
        let deadline = std::time::Instant::now() + timeout;
        for link in links {
            while !link.has_reading() {
                link.check()?;
                if std::time::Instant::now() >= deadline {
                    return Err(DeviceError::NoData {
                        device: link.device().to_string(),
                    });
                }
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        Ok(())
    }

    /// Waits until each named device's latest reading has at least the given sequence (the
    /// readings a simulation step produced). Devices this tree has no link to are skipped.
    pub fn wait_for_sequences(
        &self,
        readings: &[(String, u64)],
        timeout: Duration,
    ) -> Result<(), DeviceError> {
        let deadline = std::time::Instant::now() + timeout;
        for (device, sequence) in readings {
            let Some(link) = lock(&self.0.links).get(device).cloned() else {
                continue;
            };
            while link.sequence() < *sequence {
                link.check()?;
                if std::time::Instant::now() >= deadline {
                    return Err(DeviceError::NoData {
                        device: device.clone(),
                    });
                }
                std::thread::yield_now();
            }
        }
        Ok(())
    }

    /// True when the rig is simulated (its host steps it over `sim/step`).
    pub fn is_simulated(&self) -> bool {
        lock(&self.0.links).values().any(|l| l.info().simulated)
    }

    /// Whether any device runs free in real time (hardware, or a driver that simulates a
    /// device on the wall clock): such a rig is ticked on the wall clock.
    pub fn has_real_time_devices(&self) -> bool {
        lock(&self.0.links).values().any(|l| !l.info().simulated)
    }

    /// Records and publishes why node `node` failed; logged as an error.
    pub fn report_failure(&self, node: &str, reason: &str) {
        tracing::error!(%node, "{reason}");
        let msg = FailureMsg {
            tree: self.0.tree.clone(),
            node: node.to_string(),
            reason: reason.to_string(),
        };
        let _ = self.0.failure_pub.put(encode(&msg)).wait();
        lock(&self.0.failures).push(msg);
    }

    /// Every failure reported so far, oldest first; clears them.
    pub fn take_failures(&self) -> Vec<FailureMsg> {
        std::mem::take(&mut *lock(&self.0.failures))
    }

    /// The e-stop that stopped the tree, if one did.
    pub fn estop(&self) -> Option<String> {
        lock(&self.0.estop).clone()
    }

    /// Publishes every blackboard entry that has a value (at the end of a run).
    pub fn publish_blackboard(&self, bb: &Blackboard) {
        for (slot, name, value) in bb.entries() {
            if let Some(value) = value {
                self.publish_entry(name, bb.version(slot), value);
            }
        }
    }

    /// Publishes one blackboard entry on `tree/<tree>/bb/<key>`.
    fn publish_entry(&self, name: &str, version: u64, value: &crate::tree::Value) {
        let msg = BlackboardMsg {
            tree: self.0.tree.clone(),
            key: name.to_string(),
            version,
            value_json: value.to_json().to_string(),
        };
        let _ = self
            .0
            .session
            .put(self.0.keys.blackboard(&self.0.tree, name), encode(&msg))
            .wait();
    }

    /// Drops the tree's liveliness token and every device link (the host then halts the
    /// rig's devices). Called at the end of a run; idempotent.
    pub fn finish(&self) {
        lock(&self.0.token).take();
        lock(&self.0.links).clear();
    }
}

/// An [`Observer`] that publishes every node status transition on `tree/<tree>/status`.
/// Also publishes the blackboard entries each tick wrote, after the tick.
pub struct StatusPublisher {
    tree: String,
    paths: Vec<String>,
    publisher: Publisher<'static>,
    transport: TreeTransport,
    changes: ChangeTracker,
}

impl StatusPublisher {
    pub fn new(
        transport: &TreeTransport,
        nodes: &[NodeInfo],
    ) -> Result<StatusPublisher, TreeTransportError> {
        let publisher = transport
            .0
            .session
            .declare_publisher(transport.0.keys.tree_status(&transport.0.tree))
            .wait()
            .map_err(z)?;
        Ok(StatusPublisher {
            tree: transport.0.tree.clone(),
            paths: nodes.iter().map(|n| n.path.clone()).collect(),
            publisher,
            transport: transport.clone(),
            changes: ChangeTracker::default(),
        })
    }
}

impl Observer for StatusPublisher {
    fn on_status(&mut self, node: NodeId, from: Status, to: Status, now: Duration) {
        let msg = TreeStatusMsg {
            tree: self.tree.clone(),
            clock_s: now.as_secs_f64(),
            node: node.0,
            path: self.paths.get(node.0 as usize).cloned().unwrap_or_default(),
            from: from.as_str().to_string(),
            to: to.as_str().to_string(),
        };
        let _ = self.publisher.put(encode(&msg)).wait();
    }

    fn after_tick(&mut self, bb: &Blackboard, _now: Duration) {
        for (slot, name, value) in self.changes.changed(bb) {
            self.transport.publish_entry(name, bb.version(slot), value);
        }
    }
}

// The lock-step link reads the simulated world's ground truth: public only with the
// `ground-truth` feature (the CLI, the engine's own tests), never to behaviours.
mod sim_link;
#[cfg(feature = "ground-truth")]
pub use sim_link::SimLink;
#[cfg(not(feature = "ground-truth"))]
pub(crate) use sim_link::SimLink;
