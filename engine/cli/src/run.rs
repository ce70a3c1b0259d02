//! `tendon run`: load a tree, link its rig, run its trials, print and report them.

use crate::RunArgs;
use crate::check::load_rig;
use serde_json::json;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use tendon::file::{self, DeviceCatalog};
use tendon::host::{DriverHost, PluginSearch, Rig};
use tendon::runtime::{Clock, RunSummary, Runner, SimClock, TickHook, WallClock};
use tendon::trace::{Tee, TimeoutWatch, TraceWriter};
use tendon::transport::{
    self, BridgeOptions, HostBridge, SimLink, StatusPublisher, TreeOptions, TreeTransport,
};
use tendon::tree::{NodeId, NodeInfo, Observer, Registry, Status};

/// Applies `--set` overrides to a built task's blackboard.
pub(crate) fn apply_sets(
    task: &mut file::Task,
    sets: &[(String, String)],
    registry: &Registry,
) -> Result<(), String> {
    for (key, text) in sets {
        let bb = &mut task.tree.blackboard;
        let slot = bb.find(key).ok_or_else(|| {
            let keys: Vec<&str> = bb.entries().map(|(_, n, _)| n).collect();
            let help = tendon::file::source::suggest(key, keys.iter().copied())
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

/// Shows which leaves are running, on one terminal line, a few times a second.
pub(crate) struct LiveStatus {
    running: Vec<bool>,
    nodes: Vec<NodeInfo>,
    last_draw: Instant,
    clock_start: Duration,
}

impl Observer for LiveStatus {
    fn on_status(&mut self, node: NodeId, _from: Status, to: Status, now: Duration) {
        if let Some(r) = self.running.get_mut(node.0 as usize) {
            *r = matches!(to, Status::Running | Status::Halting);
        }
        if self.last_draw.elapsed() > Duration::from_millis(100) {
            self.last_draw = Instant::now();
            self.draw(now);
        }
    }
}

impl LiveStatus {
    fn draw(&self, now: Duration) {
        // The deepest running nodes are the ones doing the work.
        let active: Vec<&str> = self
            .nodes
            .iter()
            .filter(|n| self.running[n.id.0 as usize])
            .filter(|n| {
                !self.nodes.iter().any(|c| {
                    self.running[c.id.0 as usize]
                        && c.depth > n.depth
                        && c.path.starts_with(&format!("{}/", n.path))
                })
            })
            .map(|n| n.path.as_str())
            .collect();
        let line = format!(
            "t={:>8.3}s  running: {}",
            (now - self.clock_start).as_secs_f64(),
            active.join(", ")
        );
        let width = 120;
        eprint!("\r\x1b[2K{}", line.chars().take(width).collect::<String>());
    }
}

pub(crate) fn run(mut registry: Registry, args: RunArgs) -> ExitCode {
    let code = run_inner(&mut registry, &args);
    // The registry's resources hold the tree transport's device links: drop them before the
    // session closes.
    drop(registry);
    code
}

/// The zenoh side of a run: the session, the in-process host (unless split) and the tree's
/// transport. Closed in order by [`RunLink::close`].
pub(crate) struct RunLink {
    session: zenoh::Session,
    bridge: Option<HostBridge>,
    transport: TreeTransport,
}

impl RunLink {
    fn close(self, registry: &mut Registry) {
        self.transport.finish();
        registry.resources = Default::default();
        drop(self.transport);
        if let Some(bridge) = self.bridge {
            // Dropping the last handle stops every device.
            drop(bridge.close());
        }
        transport::session::close(&self.session);
    }
}

pub(crate) fn run_inner(registry: &mut Registry, args: &RunArgs) -> ExitCode {
    let (doc, _) = file::read(&args.tree, registry);
    let rig_path = args
        .rig
        .clone()
        .or(doc.rig.as_ref().map(|(p, _)| p.clone()));
    let rig = match rig_path.as_deref().map(load_rig).transpose() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::FAILURE;
        }
    };
    let world = args
        .world
        .clone()
        .or(doc.world.as_ref().map(|(p, _)| p.clone()));
    let catalog = rig.as_ref().map(|r| r as &dyn DeviceCatalog);
    // Validate everything before anything moves.
    if let Err(e) = file::check(&args.tree, registry, catalog) {
        eprint!("{}", e.render());
        return ExitCode::FAILURE;
    }
    let stop = Arc::new(AtomicBool::new(false));
    install_ctrlc(stop.clone());
    // The rig's devices run for the whole run: plugins are loaded (and, under cargo, built)
    // and every driver opened before the first tick. Leaves reach them over zenoh: an
    // in-process session with no sockets, unless the run is split (--connect).
    let tree_name = doc
        .main
        .as_ref()
        .map(|(m, _)| m.clone())
        .or_else(|| {
            args.tree
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
        })
        .unwrap_or_else(|| "tree".to_string());
    let link = match &rig {
        Some(r) => match start_link(r, args, &tree_name, stop.clone()) {
            Ok(l) => {
                registry.resources.insert(l.transport.clone());
                Some(l)
            }
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
        },
        None => None,
    };
    let code = run_trials(
        registry,
        args,
        rig.as_ref(),
        rig_path,
        world,
        link.as_ref(),
        stop,
    );
    if let Some(l) = link {
        l.close(registry);
    }
    code
}

/// The lock-step control of a simulated rig, for the bridge to serve; an error for a rig
/// mixing simulated and real devices.
pub(crate) fn simulation_of(
    host: &DriverHost,
) -> Result<Option<Arc<dyn transport::SimControl>>, String> {
    match host.simulation() {
        Ok(Some(sim)) => Ok(Some(Arc::new(transport::host_side::HostSimulation(sim)))),
        Ok(None) => Ok(None),
        Err(mix) => Err(mix.to_string()),
    }
}

pub(crate) fn start_link(
    rig: &Rig,
    args: &RunArgs,
    tree_name: &str,
    stop: Arc<AtomicBool>,
) -> Result<RunLink, String> {
    let max_age = match args.max_age_s {
        Some(s) => match Duration::try_from_secs_f64(s) {
            Ok(d) if s > 0.0 => Some(d),
            _ => {
                return Err(format!(
                    "--max-age must be a positive number of seconds, not {s}"
                ));
            }
        },
        None => None,
    };
    let split = !args.net.connect.is_empty() || args.remote;
    let session = transport::session::open(&args.net.options()).map_err(|e| e.to_string())?;
    let bridge = if split {
        None
    } else {
        let started = DriverHost::start(rig, &PluginSearch::for_rig(rig, &args.plugin_dirs))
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
                return Err(e);
            }
        }
    };
    let options = TreeOptions {
        max_age,
        ..TreeOptions::default()
    };
    match TreeTransport::new(&session, &rig.name, tree_name, stop, options) {
        Ok(transport) => Ok(RunLink {
            session,
            bridge,
            transport,
        }),
        Err(e) => {
            drop(bridge);
            transport::session::close(&session);
            Err(e.to_string())
        }
    }
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn run_trials(
    registry: &Registry,
    args: &RunArgs,
    rig: Option<&Rig>,
    rig_path: Option<PathBuf>,
    world: Option<PathBuf>,
    link: Option<&RunLink>,
    stop: Arc<AtomicBool>,
) -> ExitCode {
    let catalog = rig.map(|r| r as &dyn DeviceCatalog);
    let host = link
        .and_then(|l| l.bridge.as_ref())
        .map(|b| b.host().as_ref());
    let transport = link.map(|l| &l.transport);
    let mut trial_reports = Vec::new();
    let mut successes = 0u64;
    let interactive = std::io::stderr().is_terminal();
    let mut world_link: Option<SimLink> = None;
    for trial in 0..args.trials.max(1) {
        let seed = args.seed.wrapping_add(trial);
        let mut task = match file::load(&args.tree, registry, catalog) {
            Ok(t) => t,
            Err(e) => {
                eprint!("{}", e.render());
                return ExitCode::FAILURE;
            }
        };
        if let Err(e) = apply_sets(&mut task, &args.sets, registry) {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
        if let Some(t) = transport
            && let Err(e) = t.wait_for_readings(Duration::from_secs(3))
        {
            eprintln!("error: {e} (within 3 s of the tree being built)");
            return ExitCode::FAILURE;
        }
        let rate = args.rate.or(task.rate_hz).unwrap_or(100.0);
        if !(rate > 0.0 && rate.is_finite()) {
            eprintln!("error: --rate must be a positive number of Hz");
            return ExitCode::FAILURE;
        }
        let sim = SimClock::new();
        let wall = WallClock::new();
        // The rig picks the clock: devices that run free in real time need the wall clock
        // (simulated time would stand still for them).
        let real_time = transport.is_some_and(|t| t.has_real_time_devices());
        if real_time && !args.wall_clock && trial == 0 {
            tracing::info!("the rig's devices run in real time: ticking on the wall clock");
        }
        let clock: &dyn Clock = if args.wall_clock || real_time {
            &wall
        } else {
            &sim
        };
        let mut runner = Runner::new(clock, rate);
        if !(args.time_limit >= 0.0) {
            eprintln!("error: --time-limit must be a number of seconds, 0 or more");
            return ExitCode::FAILURE;
        }
        // A limit too large for a Duration is no limit.
        runner.time_limit =
            Some(Duration::try_from_secs_f64(args.time_limit).unwrap_or(Duration::MAX));
        runner.stop = stop.clone();

        let mut trace = match &args.trace {
            Some(p) => {
                let p = if args.trials > 1 {
                    trial_path(p, seed)
                } else {
                    p.clone()
                };
                match std::fs::File::create(&p)
                    .and_then(|f| TraceWriter::new(f, &task.main, &task.tree.nodes))
                {
                    Ok(t) => Some(t),
                    Err(e) => {
                        eprintln!("error: cannot write the trace {}: {e}", p.display());
                        return ExitCode::FAILURE;
                    }
                }
            }
            None => None,
        };
        let mut live = interactive.then(|| LiveStatus {
            running: vec![false; task.tree.nodes.len()],
            nodes: task.tree.nodes.clone(),
            last_draw: Instant::now(),
            clock_start: clock.now(),
        });
        let mut status_pub = match transport.map(|t| StatusPublisher::new(t, &task.tree.nodes)) {
            Some(Ok(p)) => Some(p),
            Some(Err(e)) => {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
            None => None,
        };
        let mut timeouts = TimeoutWatch::new(&task.tree.nodes);
        let mut observers: Vec<&mut dyn Observer> = vec![&mut timeouts];
        if let Some(t) = trace.as_mut() {
            observers.push(t);
        }
        if let Some(p) = status_pub.as_mut() {
            observers.push(p);
        }
        if let Some(l) = live.as_mut() {
            observers.push(l);
        }
        let mut tee = Tee(observers);
        // A simulated rig runs in lock-step: reset to this trial's world and seed, then one
        // step of the tick's period before every tick.
        if world_link.is_none()
            && let Some(t) = transport.filter(|t| t.is_simulated())
        {
            match SimLink::new(t, Duration::from_secs(10)) {
                Ok(s) => world_link = Some(s),
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::FAILURE;
                }
            }
        }
        if let Some(s) = world_link.as_mut() {
            let text = match &world {
                Some(p) => match std::fs::read_to_string(p) {
                    Ok(t) => Some(t),
                    Err(e) => {
                        eprintln!("error: cannot read the world {}: {e}", p.display());
                        return ExitCode::FAILURE;
                    }
                },
                None => None,
            };
            if let Err(e) = s.reset(text, seed) {
                eprintln!("error: resetting the simulated world: {e}");
                return ExitCode::FAILURE;
            }
        }
        let hook = world_link.as_mut().map(|s| s as &mut dyn TickHook);
        let summary = runner.run(&mut task.tree, hook, Some(&mut tee));
        drop(tee);
        if interactive {
            eprint!("\r\x1b[2K");
        }
        if let Some(t) = trace
            && let Err(e) = t.finish()
        {
            eprintln!("error: writing the trace: {e}");
        }
        let sim_error = world_link.as_ref().and_then(|s| s.error.clone());
        if let Some(e) = &sim_error {
            println!("  simulation failed: {e}");
        }
        if summary.status == Status::Success && sim_error.is_none() {
            successes += 1;
        }
        let truth = world_link
            .as_mut()
            .and_then(|s| s.truth())
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .unwrap_or(serde_json::Value::Null);
        print_summary(&task.main, seed, &summary);
        // The leaves' reasons, then the timeouts' (engine decorators report none of their
        // own).
        let mut failures: Vec<(String, String)> = transport
            .map(|t| t.take_failures())
            .unwrap_or_default()
            .into_iter()
            .map(|f| (f.node, f.reason))
            .collect();
        failures.extend(timeouts.expired.iter().map(|e| {
            let name = task.tree.nodes[e.node.0 as usize].name.clone();
            (name, TimeoutWatch::reason(&task.tree.nodes, e))
        }));
        for (node, reason) in &failures {
            println!("  {node} failed: {reason}");
        }
        let estop = transport.and_then(|t| t.estop());
        if let Some(e) = &estop {
            println!("  stopped by {e}");
        }
        if let Some(t) = transport {
            t.publish_blackboard(&task.tree.blackboard);
        }
        trial_reports.push(json!({
            "tree": task.path,
            "main": task.main,
            "rig": rig_path,
            "world": world,
            "seed": seed,
            "status": summary.status,
            "ticks": summary.ticks,
            "sim_time_s": summary.clock_time_s,
            "wall_time_s": summary.wall_time_s,
            "deadline_misses": summary.deadline_misses,
            "stopped": summary.stopped,
            "blackboard": task.tree.blackboard.to_json(),
            "devices": device_statuses(host),
            "failures": failures.iter().map(|(node, reason)| json!({"node": node, "reason": reason})).collect::<Vec<_>>(),
            "estop": estop,
            // Ground truth comes from a simulated world; none is attached to this run.
            "truth": truth,
        }));
        if stop.load(Ordering::Acquire) {
            break;
        }
    }
    let n = trial_reports.len() as u64;
    if n > 1 {
        println!(
            "{successes}/{n} trials succeeded ({:.1}%)",
            100.0 * successes as f64 / n as f64
        );
    }
    if let Some(path) = &args.report {
        let report = if args.trials > 1 {
            json!({
                "trials": trial_reports,
                "totals": {
                    "trials": n,
                    "successes": successes,
                    "failures": n - successes,
                    "success_rate": successes as f64 / n.max(1) as f64,
                },
            })
        } else {
            trial_reports.pop().unwrap_or_default()
        };
        if let Err(e) = std::fs::write(
            path,
            serde_json::to_string_pretty(&report).unwrap_or_default(),
        ) {
            eprintln!("error: cannot write the report {}: {e}", path.display());
            return ExitCode::FAILURE;
        }
    }
    if successes == n {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

/// Each device's status at the end of a trial ("Running", or why it stopped or faulted).
pub(crate) fn device_statuses(host: Option<&DriverHost>) -> serde_json::Value {
    let Some(h) = host else { return json!({}) };
    let mut out = serde_json::Map::new();
    for (name, _) in h.devices() {
        let status = h.status(name).map(|s| format!("{s:?}")).unwrap_or_default();
        out.insert(name.to_string(), json!(status));
    }
    serde_json::Value::Object(out)
}

pub(crate) fn print_summary(main: &str, seed: u64, s: &RunSummary) {
    let stopped = s
        .stopped
        .as_ref()
        .map(|r| format!(" ({r})"))
        .unwrap_or_default();
    println!(
        "{main} [seed {seed}]: {}{stopped} after {} ticks, {:.3} s on the tree's clock, {:.3} s wall, {} missed deadlines",
        s.status.as_str(),
        s.ticks,
        s.clock_time_s,
        s.wall_time_s,
        s.deadline_misses
    );
}

pub(crate) fn trial_path(p: &Path, seed: u64) -> PathBuf {
    let stem = p
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = p
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    p.with_file_name(format!("{stem}.seed{seed}{ext}"))
}

/// Ctrl-C halts the tree to a safe state instead of killing the process mid-motion; a
/// second Ctrl-C exits at once.
pub(crate) fn install_ctrlc(stop: Arc<AtomicBool>) {
    let result = ctrlc::set_handler(move || {
        if stop.swap(true, Ordering::AcqRel) {
            std::process::exit(130);
        }
        eprintln!("\nhalting the tree (Ctrl-C again to exit at once)");
    });
    if let Err(e) = result {
        tracing::warn!("cannot install the Ctrl-C handler: {e}");
    }
}
