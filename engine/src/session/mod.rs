//! Running a tree as a library call: load → link the rig → reset the world → run → a typed
//! [`Trial`] report.
//!
//! A [`Session`] validates the tree against its rig before anything moves, starts the rig's
//! devices (plugins loaded and every driver opened) and links them to the tree over zenoh:
//! an in-process session with no network socket (with [`Options::stop_socket`], one local
//! Unix-domain listener for `tendon stop`), unless the options connect elsewhere. Each
//! [`Session::run`] then builds the tree afresh, resets a simulated world to the trial's
//! seed, ticks the tree to its end on the rig's clock and reports what happened. The CLI
//! (`tendon run`), the experiments and the tests all run trees through it. Sessions may run
//! side by side in one process as long as no two use one plugin (a plugin's state, such as
//! the sim plugin's world, is shared within a process): a second is refused with the reason.
//!
//! ```no_run
//! # fn main() -> Result<(), tendon::session::Error> {
//! use tendon::session::{Options, Session};
//! let mut session = Session::open(tendon::tree::Registry::with_builtins(), Options::new("trees/demo.ron"))?;
//! let trial = session.run(1, None)?;
//! println!("{}: {:?} after {} ticks", trial.main, trial.status, trial.ticks);
//! session.close();
//! # Ok(()) }
//! ```

mod report;

pub use report::{Failure, Report, Totals, Trial, WatchdogStop};

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use crate::file::{self, DeviceCatalog, LoadError};
use crate::host::{DriverHost, PluginSearch, Rig};
use crate::runtime::{Clock, Runner, SimClock, TickHook, WallClock};
use crate::trace::{Tee, TimeoutWatch, TraceWriter};
use crate::transport::{
    self, BridgeOptions, HostBridge, SessionOptions, SimLink, StatusPublisher, TreeOptions,
    TreeTransport,
};
use crate::tree::{Observer, Registry, Status};

/// What to run, and how.
#[derive(Debug, Clone)]
pub struct Options {
    pub tree: PathBuf,
    /// The rig file; default: the tree file's `rig`.
    pub rig: Option<PathBuf>,
    /// The world file of a simulated rig; default: the tree file's `world`.
    pub world: Option<PathBuf>,
    /// Tick rate; default: the tree file's `rate_hz`, else 100 Hz.
    pub rate_hz: Option<f64>,
    /// Halt the tree after this many seconds of its clock.
    pub time_limit_s: f64,
    /// Tick on the wall clock even for a simulated rig (a rig whose devices run in real
    /// time always does).
    pub wall_clock: bool,
    /// Blackboard values set after the tree is built: key and literal text.
    pub sets: Vec<(String, String)>,
    /// Where else to look for plugins.
    pub plugin_dirs: Vec<PathBuf>,
    /// The zenoh session (in-process by default).
    pub network: SessionOptions,
    /// The rig's devices are served elsewhere (`tendon host`): do not start them here.
    pub remote: bool,
    /// Readings older than this are stale (default: the transport's).
    pub max_age_s: Option<f64>,
    /// Set to halt the running tree to a safe state (Ctrl-C).
    pub stop: Arc<AtomicBool>,
    /// For an in-process run: listen on a local socket (never the network), so that
    /// `tendon stop` from another shell reaches it (see [`transport::stop_socket`]).
    pub stop_socket: bool,
}

impl Options {
    pub fn new(tree: impl Into<PathBuf>) -> Self {
        Options {
            tree: tree.into(),
            rig: None,
            world: None,
            rate_hz: None,
            time_limit_s: 600.0,
            wall_clock: false,
            sets: Vec::new(),
            plugin_dirs: Vec::new(),
            network: SessionOptions::default(),
            remote: false,
            max_age_s: None,
            stop: Arc::new(AtomicBool::new(false)),
            stop_socket: false,
        }
    }
}

/// Why a session could not open or a trial could not run.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The tree file has errors (render them with [`LoadError::render`]).
    #[error("{}", .0.render())]
    Tree(LoadError),
    /// Anything else: the rig, the plugins, the transport, the world, an option.
    #[error("{0}")]
    Setup(String),
}

impl From<LoadError> for Error {
    fn from(e: LoadError) -> Self {
        Error::Tree(e)
    }
}

fn setup(e: impl std::fmt::Display) -> Error {
    Error::Setup(e.to_string())
}

/// The plugins in use in this process, with the rig using each: a plugin's state is
/// shared by everything that loads it in a process (the sim plugin keeps its worlds and its
/// lock-step control there), so one session at a time uses a plugin.
static IN_USE: std::sync::Mutex<Vec<(String, String)>> = std::sync::Mutex::new(Vec::new());

/// The plugins a session holds; released when dropped.
struct PluginClaim(Vec<String>);

impl PluginClaim {
    fn take(rig: &Rig) -> Result<PluginClaim, Error> {
        let mut in_use = IN_USE.lock().unwrap_or_else(|p| p.into_inner());
        let mut plugins: Vec<String> = rig.devices().iter().map(|d| d.plugin.clone()).collect();
        plugins.sort();
        plugins.dedup();
        if let Some((plugin, other)) = in_use.iter().find(|(p, _)| plugins.contains(p)) {
            return Err(setup(format!(
                "plugin `{plugin}` is in use by another session of this process (rig `{other}`); a plugin's state, such as a simulated world, is shared within a process, so one session at a time uses it"
            )));
        }
        in_use.extend(plugins.iter().map(|p| (p.clone(), rig.name.clone())));
        Ok(PluginClaim(plugins))
    }
}

impl Drop for PluginClaim {
    fn drop(&mut self) {
        let mut in_use = IN_USE.lock().unwrap_or_else(|p| p.into_inner());
        in_use.retain(|(p, _)| !self.0.contains(p));
    }
}

/// A tree linked to its rig, ready to run trials.
pub struct Session {
    registry: Registry,
    options: Options,
    rig: Option<Rig>,
    rig_path: Option<PathBuf>,
    world: Option<PathBuf>,
    link: Option<Link>,
    world_link: Option<SimLink>,
    trials_run: u64,
    /// Released after the link has closed (fields drop in order).
    _claim: Option<PluginClaim>,
}

/// The zenoh side: the session, the in-process host (unless remote) and the tree's
/// transport, closed in that order's reverse.
struct Link {
    session: zenoh::Session,
    bridge: Option<HostBridge>,
    transport: TreeTransport,
}

impl Session {
    /// Validates the tree against its rig, then starts and links the rig's devices.
    pub fn open(mut registry: Registry, options: Options) -> Result<Session, Error> {
        let (doc, _) = file::read(&options.tree, &registry);
        let rig_path = options
            .rig
            .clone()
            .or(doc.rig.as_ref().map(|(p, _)| p.clone()));
        let rig = rig_path
            .as_deref()
            .map(Rig::load)
            .transpose()
            .map_err(setup)?;
        let world = options
            .world
            .clone()
            .or(doc.world.as_ref().map(|(p, _)| p.clone()));
        // Validate everything before anything moves.
        file::check(
            &options.tree,
            &registry,
            rig.as_ref().map(|r| r as &dyn DeviceCatalog),
        )?;
        let tree_name = doc
            .main
            .as_ref()
            .map(|(m, _)| m.clone())
            .or_else(|| {
                options
                    .tree
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
            })
            .unwrap_or_else(|| "tree".to_string());
        let claim = rig.as_ref().map(PluginClaim::take).transpose()?;
        let link = match &rig {
            Some(r) => {
                let l = Link::start(r, &options, &tree_name)?;
                registry.resources.insert(l.transport.clone());
                Some(l)
            }
            None => None,
        };
        Ok(Session {
            registry,
            options,
            rig,
            rig_path,
            world,
            link,
            world_link: None,
            trials_run: 0,
            _claim: claim,
        })
    }

    /// The tree's transport, when it has a rig (device links, failures, e-stops).
    pub fn transport(&self) -> Option<&TreeTransport> {
        self.link.as_ref().map(|l| &l.transport)
    }

    /// The in-process host of the rig's devices, unless they run elsewhere.
    pub fn host(&self) -> Option<&DriverHost> {
        self.link
            .as_ref()
            .and_then(|l| l.bridge.as_ref())
            .map(|b| b.host().as_ref())
    }

    pub fn registry(&self) -> &Registry {
        &self.registry
    }

    /// Runs one trial on `seed`: builds the tree, resets a simulated world, ticks the tree
    /// to its end (or the time limit, or a stop) and reports. `observer` sees every status
    /// change (after [`Observer::on_start`]).
    pub fn run(&mut self, seed: u64, observer: Option<&mut dyn Observer>) -> Result<Trial, Error> {
        self.run_traced(seed, observer, None)
    }

    /// [`Session::run`], writing the trace (every status transition, JSON lines) to `trace`.
    pub fn run_traced(
        &mut self,
        seed: u64,
        observer: Option<&mut dyn Observer>,
        trace: Option<&Path>,
    ) -> Result<Trial, Error> {
        let o = &self.options;
        let stops_before = watchdog_stops(self.host());
        let catalog = self.rig.as_ref().map(|r| r as &dyn DeviceCatalog);
        let mut task = file::load(&o.tree, &self.registry, catalog)?;
        apply_sets(&mut task, &o.sets, &self.registry).map_err(Error::Setup)?;
        let transport = self.link.as_ref().map(|l| &l.transport);
        // A simulated rig's reset (below) waits for each device's reading of the reset world;
        // a device of any other rig publishes readings at its rate.
        if let Some(t) = transport.filter(|t| !t.is_simulated()) {
            t.wait_for_readings(Duration::from_secs(3))
                .map_err(|e| setup(format!("{e} (within 3 s of the tree being built)")))?;
        }
        let rate = o.rate_hz.or(task.rate_hz).unwrap_or(100.0);
        if !(rate > 0.0 && rate.is_finite()) {
            return Err(setup("the tick rate must be a positive number of Hz"));
        }
        if !(o.time_limit_s >= 0.0) {
            return Err(setup(
                "the time limit must be a number of seconds, 0 or more",
            ));
        }
        let (sim, wall) = (SimClock::new(), WallClock::new());
        // The rig picks the clock: devices that run free in real time need the wall clock
        // (simulated time would stand still for them).
        let real_time = transport.is_some_and(|t| t.has_real_time_devices());
        if real_time && !o.wall_clock && self.trials_run == 0 {
            tracing::info!("the rig's devices run in real time: ticking on the wall clock");
        }
        let clock: &dyn Clock = if o.wall_clock || real_time {
            &wall
        } else {
            &sim
        };
        let mut runner = Runner::new(clock, rate);
        // A limit too large for a Duration is no limit.
        runner.time_limit =
            Some(Duration::try_from_secs_f64(o.time_limit_s).unwrap_or(Duration::MAX));
        runner.stop = o.stop.clone();

        let mut trace = match trace {
            Some(p) => Some(
                std::fs::File::create(p)
                    .and_then(|f| TraceWriter::new(f, &task.main, &task.tree.nodes))
                    .map_err(|e| setup(format!("cannot write the trace {}: {e}", p.display())))?,
            ),
            None => None,
        };
        let mut status_pub = transport
            .map(|t| StatusPublisher::new(t, &task.tree.nodes))
            .transpose()
            .map_err(setup)?;
        let mut timeouts = TimeoutWatch::new(&task.tree.nodes);
        let mut observers: Vec<&mut dyn Observer> = vec![&mut timeouts];
        if let Some(t) = trace.as_mut() {
            observers.push(t);
        }
        if let Some(p) = status_pub.as_mut() {
            observers.push(p);
        }
        if let Some(extra) = observer {
            extra.on_start(&task.tree.nodes, clock.now());
            observers.push(extra);
        }
        let mut tee = Tee(observers);
        // A simulated rig runs in lock-step: reset to this trial's world and seed, then one
        // step of the tick's period before every tick.
        if self.world_link.is_none()
            && let Some(t) = transport.filter(|t| t.is_simulated())
        {
            // A host in this process is stepped by a call, not a query.
            let local = self
                .link
                .as_ref()
                .and_then(|l| l.bridge.as_ref())
                .and_then(|b| b.local_simulation());
            self.world_link = Some(
                SimLink::new(t, Duration::from_secs(10))
                    .map_err(setup)?
                    .stepping_locally(local),
            );
        }
        if let Some(s) = self.world_link.as_mut() {
            let text =
                match &self.world {
                    Some(p) => Some(std::fs::read_to_string(p).map_err(|e| {
                        setup(format!("cannot read the world {}: {e}", p.display()))
                    })?),
                    None => None,
                };
            s.reset(text, seed)
                .map_err(|e| setup(format!("resetting the simulated world: {e}")))?;
        }
        let hook = self.world_link.as_mut().map(|s| s as &mut dyn TickHook);
        let summary = runner.run(&mut task.tree, hook, Some(&mut tee));
        drop(tee);
        self.trials_run += 1;
        if let Some(t) = trace {
            t.finish()
                .map_err(|e| setup(format!("writing the trace: {e}")))?;
        }
        let simulation_error = self.world_link.as_ref().and_then(|s| s.error.clone());
        let truth = self
            .world_link
            .as_mut()
            .and_then(|s| s.truth())
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .unwrap_or(serde_json::Value::Null);
        // The leaves' reasons, then the timeouts' (engine decorators report none of their
        // own).
        let mut failures: Vec<Failure> = transport
            .map(|t| t.take_failures())
            .unwrap_or_default()
            .into_iter()
            .map(|f| Failure {
                node: f.node,
                reason: f.reason,
            })
            .collect();
        failures.extend(timeouts.expired.iter().map(|e| Failure {
            node: task.tree.nodes[e.node.0 as usize].name.clone(),
            reason: TimeoutWatch::reason(&task.tree.nodes, e),
        }));
        let estop = transport.and_then(|t| t.estop());
        if let Some(t) = transport {
            t.publish_blackboard(&task.tree.blackboard);
        }
        Ok(Trial {
            tree: task.path,
            main: task.main,
            rig: self.rig_path.clone(),
            world: self.world.clone(),
            seed,
            status: summary.status,
            ticks: summary.ticks,
            sim_time_s: summary.clock_time_s,
            wall_time_s: summary.wall_time_s,
            deadline_misses: summary.deadline_misses,
            stopped: summary.stopped,
            blackboard: task.tree.blackboard.to_json(),
            devices: device_statuses(self.host()),
            watchdog_stops: stops_since(watchdog_stops(self.host()), &stops_before),
            failures,
            estop,
            simulation_error,
            truth,
        })
    }

    /// Replaces the `key = literal` overrides (`--set`) the next runs apply: a harness that
    /// gives each trial its own target sets them between runs.
    pub fn set_overrides(&mut self, sets: Vec<(String, String)>) {
        self.options.sets = sets;
    }

    /// Stops the rig's devices and closes the transport.
    pub fn close(mut self) {
        self.world_link = None;
        if let Some(l) = self.link.take() {
            l.close(&mut self.registry);
        }
    }
}

impl Link {
    fn start(rig: &Rig, o: &Options, tree_name: &str) -> Result<Link, Error> {
        let max_age = match o.max_age_s {
            Some(s) => match Duration::try_from_secs_f64(s) {
                Ok(d) if s > 0.0 => Some(d),
                _ => {
                    return Err(setup(format!(
                        "the maximum age of a reading must be a positive number of seconds, not {s}"
                    )));
                }
            },
            None => None,
        };
        let split = o.remote
            || matches!(o.network.mode, transport::session::Mode::Network { ref connect, .. } if !connect.is_empty());
        let mut network = o.network.clone();
        if o.stop_socket && !split && network.mode == transport::session::Mode::InProcess {
            match transport::stop_socket::path_for(&rig.name) {
                Ok(path) => {
                    tracing::info!("`tendon stop` reaches this run at {}", path.display());
                    network.mode = transport::session::Mode::Network {
                        listen: vec![transport::stop_socket::endpoint(&path)],
                        connect: Vec::new(),
                    };
                }
                Err(e) => tracing::warn!(
                    "no local socket for `tendon stop` ({e}): stop this run with Ctrl-C"
                ),
            }
        }
        let session = transport::session::open(&network).map_err(setup)?;
        let bridge = if split {
            None
        } else {
            let started = DriverHost::start(rig, &PluginSearch::for_rig(rig, &o.plugin_dirs))
                .map_err(|e| e.to_string())
                .and_then(|host| {
                    let sim = simulation_of(&host)?;
                    HostBridge::start(
                        &session,
                        Arc::new(host),
                        rig,
                        BridgeOptions { max_age: None, sim },
                    )
                    .map_err(|e| e.to_string())
                });
            match started {
                Ok(b) => Some(b),
                Err(e) => {
                    transport::session::close(&session);
                    return Err(Error::Setup(e));
                }
            }
        };
        let options = TreeOptions {
            max_age,
            ..TreeOptions::default()
        };
        match TreeTransport::new(&session, &rig.name, tree_name, o.stop.clone(), options) {
            Ok(transport) => Ok(Link {
                session,
                bridge,
                transport,
            }),
            Err(e) => {
                drop(bridge);
                transport::session::close(&session);
                Err(setup(e))
            }
        }
    }

    fn close(self, registry: &mut Registry) {
        self.transport.finish();
        // The registry's resources hold the tree transport's device links: drop them before
        // the session closes.
        registry.resources = Default::default();
        drop(self.transport);
        if let Some(bridge) = self.bridge {
            // Dropping the last handle stops every device.
            drop(bridge.close());
        }
        transport::session::close(&self.session);
    }
}

/// The lock-step control of a simulated rig, for the bridge to serve; an error for a rig
/// mixing simulated and real devices.
pub fn simulation_of(host: &DriverHost) -> Result<Option<Arc<dyn transport::SimControl>>, String> {
    match host.simulation() {
        Ok(Some(sim)) => Ok(Some(Arc::new(transport::host_side::HostSimulation(sim)))),
        Ok(None) => Ok(None),
        Err(mix) => Err(mix.to_string()),
    }
}

/// Applies `key = literal` overrides to a built task's blackboard.
pub fn apply_sets(
    task: &mut file::Task,
    sets: &[(String, String)],
    registry: &Registry,
) -> Result<(), String> {
    for (key, text) in sets {
        let bb = &mut task.tree.blackboard;
        let slot = bb.find(key).ok_or_else(|| {
            let keys: Vec<&str> = bb.entries().map(|(_, n, _)| n).collect();
            let help = crate::file::source::suggest(key, keys.iter().copied())
                .map(|s| format!(" (did you mean `{s}`?)"))
                .unwrap_or_default();
            format!("--set {key}: the tree has no blackboard key `{key}`{help}")
        })?;
        let ty = bb.ty(slot).clone();
        let value = file::parse_literal(&format!("--set {key}"), text, &ty, registry)?;
        bb.set(slot, value)
            .map_err(|e| format!("--set {key}: {e}"))?;
    }
    Ok(())
}

/// The watchdog's stops of every device since the session began, by device then time.
fn watchdog_stops(host: Option<&DriverHost>) -> Vec<WatchdogStop> {
    let Some(h) = host else {
        return Vec::new();
    };
    h.devices()
        .flat_map(|(device, _)| {
            h.watchdog_stops(device)
                .into_iter()
                .map(move |reason| WatchdogStop {
                    device: device.to_string(),
                    reason,
                })
        })
        .collect()
}

/// The stops in `now` that are not in `before` (each device's list only grows).
fn stops_since(now: Vec<WatchdogStop>, before: &[WatchdogStop]) -> Vec<WatchdogStop> {
    let mut seen: HashMap<&str, usize> = HashMap::new();
    for s in before {
        *seen.entry(s.device.as_str()).or_default() += 1;
    }
    now.into_iter()
        .filter(|s| match seen.get_mut(s.device.as_str()) {
            Some(n) if *n > 0 => {
                *n -= 1;
                false
            }
            _ => true,
        })
        .collect()
}

/// Each device's status at the end of a trial ("Running", or why it stopped or faulted).
fn device_statuses(host: Option<&DriverHost>) -> serde_json::Value {
    let Some(h) = host else {
        return serde_json::json!({});
    };
    let mut out = serde_json::Map::new();
    for (name, _) in h.devices() {
        let status = h.status(name).map(|s| format!("{s:?}")).unwrap_or_default();
        out.insert(name.to_string(), serde_json::json!(status));
    }
    serde_json::Value::Object(out)
}

impl Trial {
    /// The root succeeded and the simulation, if any, ran to the end.
    pub fn succeeded(&self) -> bool {
        self.status == Status::Success && self.simulation_error.is_none()
    }
}
