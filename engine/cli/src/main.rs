//! `tendon`: run, check and inspect grasping task trees.

mod experiment;

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use clap::{Parser, Subcommand};
use serde_json::json;

use tendon::file::{self, DeviceCatalog};
use tendon::host::{DriverHost, PluginSearch, Rig};
use tendon::runtime::{Clock, RunSummary, Runner, SimClock, TickHook, WallClock};
use tendon::trace::{Tee, TimeoutWatch, TraceWriter};
use tendon::transport::{
    self, BridgeOptions, HostBridge, Mode, SessionOptions, SimLink, StatusPublisher, TreeOptions,
    TreeTransport,
};
use tendon::tree::registry::{Category, Children, NodeKind};
use tendon::tree::{NodeId, NodeInfo, Observer, Registry, Status};

#[derive(Parser)]
#[command(
    name = "tendon",
    version,
    about = "A behaviour-tree task engine for robot grasping"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a task tree until its root succeeds or fails.
    Run(RunArgs),
    /// Validate tree files without running them (exit 1 on errors).
    Check {
        #[arg(required = true)]
        trees: Vec<PathBuf>,
        /// Check devices against this rig instead of each file's own.
        #[arg(long)]
        rig: Option<PathBuf>,
    },
    /// List node kinds with their ports and docs.
    Nodes {
        /// Show one kind only.
        kind: Option<String>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Print the node models as the `<TreeNodesModel>` XML Groot2 imports.
        #[arg(long, conflicts_with = "json")]
        groot: bool,
    },
    /// Convert a tree file between RON and BehaviorTree.CPP v4 XML (to the other format
    /// unless --to says). The file is validated first; it is written to stdout or -o.
    Convert {
        file: PathBuf,
        /// `ron` or `xml`.
        #[arg(long)]
        to: Option<String>,
        /// Write here instead of stdout.
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Serve a rig's devices on zenoh, for trees run elsewhere (`tendon run --connect`), until
    /// Ctrl-C. Listens on tcp/127.0.0.1:7447 unless told otherwise.
    Host(HostArgs),
    /// Print every tendon message on KEY_EXPR, decoded (e.g. `tendon/**`,
    /// `tendon/lab/dev/arm/state`).
    Echo(EchoArgs),
    /// List the live devices with their info.
    Devices(DevicesArgs),
    /// Emergency stop: halt every device of a rig (of every rig found, without --rig).
    Stop(StopArgs),
    /// Rerun a source document's experiment in the simulated world.
    #[command(subcommand)]
    Experiment(experiment::Experiment),
}

/// Where this process's zenoh session goes.
#[derive(clap::Args, Clone, Default)]
struct NetArgs {
    /// Connect to this zenoh endpoint (repeatable), e.g. tcp/127.0.0.1:7447.
    #[arg(long)]
    connect: Vec<String>,
    /// Listen on this zenoh endpoint (repeatable), e.g. tcp/127.0.0.1:7447.
    #[arg(long)]
    listen: Vec<String>,
    /// A zenoh JSON5 config file (a router, TLS, access control); --connect and --listen add
    /// to it.
    #[arg(long = "zenoh-config")]
    zenoh_config: Option<PathBuf>,
}

impl NetArgs {
    fn is_empty(&self) -> bool {
        self.connect.is_empty() && self.listen.is_empty() && self.zenoh_config.is_none()
    }

    fn options(&self) -> SessionOptions {
        SessionOptions {
            mode: if self.is_empty() {
                Mode::InProcess
            } else {
                Mode::Network {
                    listen: self.listen.clone(),
                    connect: self.connect.clone(),
                }
            },
            config_file: self.zenoh_config.clone(),
            router: false,
        }
    }

    /// For the tools (echo, devices, stop): connect to the default host endpoint when nothing
    /// is given.
    fn or_default_connect(&self) -> SessionOptions {
        let mut net = self.clone();
        if net.is_empty() {
            net.connect.push(DEFAULT_ENDPOINT.to_string());
        }
        net.options()
    }
}

/// Where `tendon host` listens, and the tools connect, by default.
const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";

#[derive(clap::Args)]
struct HostArgs {
    rig: PathBuf,
    #[command(flatten)]
    net: NetArgs,
    /// Refuse readings older than this (s) for every device (default: five device periods,
    /// at least 50 ms).
    #[arg(long = "max-age")]
    max_age_s: Option<f64>,
    /// Look for driver plugins here first (repeatable).
    #[arg(long = "plugin-dir")]
    plugin_dirs: Vec<PathBuf>,
}

#[derive(clap::Args)]
struct EchoArgs {
    key_expr: String,
    #[command(flatten)]
    net: NetArgs,
    /// Exit after this many messages.
    #[arg(long)]
    count: Option<u64>,
    /// Exit after this many seconds.
    #[arg(long)]
    timeout: Option<f64>,
}

#[derive(clap::Args)]
struct DevicesArgs {
    /// Only this rig's devices.
    #[arg(long)]
    rig: Option<String>,
    #[command(flatten)]
    net: NetArgs,
    /// How long to wait for answers (s).
    #[arg(long, default_value_t = 2.0)]
    timeout: f64,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct StopArgs {
    /// The rig to stop (default: every rig with live devices).
    #[arg(long)]
    rig: Option<String>,
    /// Why (shown by every device's status).
    #[arg(long, default_value = "tendon stop")]
    reason: String,
    #[command(flatten)]
    net: NetArgs,
    /// How long to look for rigs (s).
    #[arg(long, default_value_t = 2.0)]
    timeout: f64,
}

#[derive(clap::Args)]
struct RunArgs {
    tree: PathBuf,
    /// Rig file (default: the tree file's `rig`).
    #[arg(long)]
    rig: Option<PathBuf>,
    /// World file for simulated rigs (default: the tree file's `world`).
    #[arg(long)]
    world: Option<PathBuf>,
    /// Seed of the first trial.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Tick rate in Hz (default: the tree file's `rate_hz`, else 100).
    #[arg(long)]
    rate: Option<f64>,
    /// Run this many trials with seeds seed..seed+N-1.
    #[arg(long, default_value_t = 1)]
    trials: u64,
    /// Write a JSON report.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Write the trace (every status transition, JSON lines).
    #[arg(long)]
    trace: Option<PathBuf>,
    /// Halt the tree after this many seconds of its clock.
    #[arg(long, default_value_t = 600.0)]
    time_limit: f64,
    /// Tick on the wall clock even without hardware (default: the rig's clock: the wall
    /// clock for devices that run in real time, else simulated time, in lock-step).
    #[arg(long)]
    wall_clock: bool,
    /// Look for driver plugins here first (repeatable; then $TENDON_PLUGIN_PATH, the rig's
    /// plugin_dirs, and the directory of this executable).
    #[arg(long = "plugin-dir")]
    plugin_dirs: Vec<PathBuf>,
    /// zenoh: by default the tree and the rig's devices share one in-process session with no
    /// sockets. --connect EP runs the tree against a `tendon host` there instead; --listen EP
    /// also lets other processes (`tendon echo`) see a one-process run.
    #[command(flatten)]
    net: NetArgs,
    /// With --zenoh-config and no --connect: the devices are served by a `tendon host` the
    /// config reaches (a router), not by this process.
    #[arg(long)]
    remote: bool,
    /// Refuse device readings older than this (s), for every device (default: each device's
    /// own maximum age, from its host: five periods, at least 50 ms; a simulated rig's
    /// readings are fresh by step, not by age).
    #[arg(long = "max-age")]
    max_age_s: Option<f64>,
    /// Set a blackboard key before the first tick, overriding the tree file's value
    /// (repeatable): `--set 'target=Pose(frame: "world", xyz: (0.5, 0.0, 0.9))'`. The value
    /// is written as in a tree file and must have the key's type.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_set)]
    sets: Vec<(String, String)>,
}

fn parse_set(arg: &str) -> Result<(String, String), String> {
    match arg.split_once('=') {
        Some((k, v)) if !k.trim().is_empty() => Ok((k.trim().to_string(), v.to_string())),
        _ => Err(format!("expected KEY=VALUE, not `{arg}`")),
    }
}

/// Applies `--set` overrides to a built task's blackboard.
fn apply_sets(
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

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("TENDON_LOG")
                // zenoh's own warnings (connection retries, scouting) are noise at the
                // command line; its errors are reported by tendon.
                .unwrap_or_else(|_| "warn,zenoh=error".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let registry = tendon_behaviors::registry();
    match cli.command {
        Command::Run(args) => run(registry, args),
        Command::Host(args) => host(args),
        Command::Echo(args) => echo(args),
        Command::Devices(args) => devices(args),
        Command::Stop(args) => estop(args),
        Command::Experiment(e) => experiment::run(e),
        Command::Check { trees, rig } => check(&registry, &trees, rig.as_deref()),
        Command::Nodes { groot: true, .. } => {
            print!("{}", file::xml::node_models(&registry));
            ExitCode::SUCCESS
        }
        Command::Nodes { kind, json, .. } => nodes(&registry, kind.as_deref(), json),
        Command::Convert { file, to, output } => convert(&registry, &file, to.as_deref(), output),
    }
}

/// Loads a rig file, reporting its errors with their location.
fn load_rig(path: &Path) -> Result<Rig, String> {
    Rig::load(path).map_err(|e| format!("error: {e}"))
}

fn check(registry: &Registry, trees: &[PathBuf], rig_override: Option<&Path>) -> ExitCode {
    let override_rig = match rig_override.map(load_rig).transpose() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::FAILURE;
        }
    };
    let mut failed = false;
    for path in trees {
        // Without --rig, each file is checked against the rig it names.
        let (doc, _) = file::read(path, registry);
        let own_rig = match (&override_rig, &doc.rig) {
            (None, Some((rig, _))) => match load_rig(rig) {
                Ok(r) => Some(r),
                Err(e) => {
                    eprintln!("{e}");
                    failed = true;
                    continue;
                }
            },
            _ => None,
        };
        let rig = override_rig
            .as_ref()
            .or(own_rig.as_ref())
            .map(|r| r as &dyn DeviceCatalog);
        match file::check(path, registry, rig) {
            Ok(_) => println!("ok: {}", path.display()),
            Err(e) => {
                eprint!("{}", e.render());
                failed = true;
            }
        }
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

/// `tendon convert`: RON ↔ BT.CPP XML, after validation.
fn convert(
    registry: &Registry,
    path: &Path,
    to: Option<&str>,
    output: Option<PathBuf>,
) -> ExitCode {
    let to_xml = match to {
        Some("xml") => true,
        Some("ron") => false,
        Some(other) => {
            eprintln!("error: --to takes `ron` or `xml`, not `{other}`");
            return ExitCode::FAILURE;
        }
        None => !file::xml::is_xml(path),
    };
    let (mut doc, errors) = file::read(path, registry);
    let errors = match errors.is_empty() {
        true => file::compile::check(&doc, registry, None),
        false => errors,
    };
    if !errors.is_empty() {
        eprint!("{}", file::source::Diagnostics(errors).render(&doc.sources));
        return ExitCode::FAILURE;
    }
    // Paths are written relative to where the output goes (beside the input for stdout).
    let dir = output
        .as_deref()
        .unwrap_or(path)
        .parent()
        .unwrap_or(Path::new(""));
    file::xml::rebase_paths(&mut doc, registry, dir);
    let text = match to_xml {
        true => file::xml::write(&doc, dir, registry),
        false => file::document::write_ron(&doc, dir),
    };
    match output {
        None => {
            print!("{text}");
            ExitCode::SUCCESS
        }
        Some(o) => match std::fs::write(&o, text) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: cannot write {}: {e}", o.display());
                ExitCode::FAILURE
            }
        },
    }
}

fn nodes(registry: &Registry, kind: Option<&str>, as_json: bool) -> ExitCode {
    let kinds: Vec<&NodeKind> = match kind {
        Some(k) => match registry.get(k) {
            Some(n) => vec![n],
            None => {
                let hint =
                    file::source::suggest(k, registry.kinds().map(|n| n.name)).unwrap_or_default();
                eprintln!("error: unknown node kind `{k}` {hint}");
                return ExitCode::FAILURE;
            }
        },
        None => registry.kinds().collect(),
    };
    if as_json {
        let list: Vec<_> = kinds.iter().map(|k| kind_json(k)).collect();
        println!(
            "{}",
            serde_json::to_string_pretty(&list).unwrap_or_default()
        );
        return ExitCode::SUCCESS;
    }
    for cat in [
        Category::Control,
        Category::Decorator,
        Category::Action,
        Category::Condition,
    ] {
        let of_cat: Vec<_> = kinds.iter().filter(|k| k.category == cat).collect();
        if of_cat.is_empty() {
            continue;
        }
        println!("{cat:?}:");
        for k in of_cat {
            let also: Vec<&str> = registry.aliases_of(k.name).collect();
            match also.is_empty() {
                true => println!("  {} — {}", k.name, k.doc),
                false => println!("  {} (also {}) — {}", k.name, also.join(", "), k.doc),
            }
            if !matches!(k.children, Children::None) {
                println!("      children: {}", k.children.describe());
            }
            for p in &k.ports {
                let default = p
                    .default
                    .as_ref()
                    .map(|d| format!(" = {d}"))
                    .unwrap_or_default();
                println!(
                    "      {:<14} {:?} {}{default} — {}",
                    p.name, p.direction, p.ty, p.doc
                );
            }
        }
    }
    ExitCode::SUCCESS
}

fn kind_json(k: &NodeKind) -> serde_json::Value {
    json!({
        "name": k.name,
        "category": k.category,
        "children": k.children.describe(),
        "doc": k.doc,
        "ports": k.ports.iter().map(|p| json!({
            "name": p.name,
            "direction": p.direction,
            "type": p.ty.to_string(),
            "default": p.default.as_ref().map(|d| d.to_json()),
            "doc": p.doc,
            "commands_device": p.commands_device,
        })).collect::<Vec<_>>(),
    })
}

/// Shows which leaves are running, on one terminal line, a few times a second.
struct LiveStatus {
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

fn run(mut registry: Registry, args: RunArgs) -> ExitCode {
    let code = run_inner(&mut registry, &args);
    // The registry's resources hold the tree transport's device links: drop them before the
    // session closes.
    drop(registry);
    code
}

/// The zenoh side of a run: the session, the in-process host (unless split) and the tree's
/// transport. Closed in order by [`RunLink::close`].
struct RunLink {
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

fn run_inner(registry: &mut Registry, args: &RunArgs) -> ExitCode {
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
fn simulation_of(host: &DriverHost) -> Result<Option<Arc<dyn transport::SimControl>>, String> {
    match host.simulation() {
        Ok(Some(sim)) => Ok(Some(Arc::new(transport::host_side::HostSimulation(sim)))),
        Ok(None) => Ok(None),
        Err(mix) => Err(mix.to_string()),
    }
}

fn start_link(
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
fn run_trials(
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
        if real_time && !args.wall_clock && seed == args.seed {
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
fn device_statuses(host: Option<&DriverHost>) -> serde_json::Value {
    let Some(h) = host else { return json!({}) };
    let mut out = serde_json::Map::new();
    for (name, _) in h.devices() {
        let status = h.status(name).map(|s| format!("{s:?}")).unwrap_or_default();
        out.insert(name.to_string(), json!(status));
    }
    serde_json::Value::Object(out)
}

fn print_summary(main: &str, seed: u64, s: &RunSummary) {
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

fn trial_path(p: &Path, seed: u64) -> PathBuf {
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
fn install_ctrlc(stop: Arc<AtomicBool>) {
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

/// `tendon host RIG`: serves the rig's devices until Ctrl-C (or SIGTERM).
fn host(args: HostArgs) -> ExitCode {
    let rig = match load_rig(&args.rig) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::FAILURE;
        }
    };
    let max_age = match args.max_age_s {
        Some(s) => match Duration::try_from_secs_f64(s) {
            Ok(d) if s > 0.0 => Some(d),
            _ => {
                eprintln!("error: --max-age must be a positive number of seconds, not {s}");
                return ExitCode::FAILURE;
            }
        },
        None => None,
    };
    let mut net = args.net.clone();
    if net.is_empty() {
        net.listen.push(DEFAULT_ENDPOINT.to_string());
    }
    // A router, so that trees, `echo` and `stop` connected to this host reach one another.
    let options = SessionOptions {
        router: true,
        ..net.options()
    };
    let session = match transport::session::open(&options) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let started = DriverHost::start(&rig, &PluginSearch::for_rig(&rig, &args.plugin_dirs))
        .map_err(|e| e.to_string())
        .and_then(|h| {
            let sim = simulation_of(&h)?;
            HostBridge::start(&session, Arc::new(h), &rig, BridgeOptions { max_age, sim })
                .map_err(|e| e.to_string())
        });
    let bridge = match started {
        Ok(b) => b,
        Err(e) => {
            eprintln!("error: {e}");
            transport::session::close(&session);
            return ExitCode::FAILURE;
        }
    };
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    if let Err(e) = ctrlc::set_handler(move || s.store(true, Ordering::Release)) {
        tracing::warn!("cannot install the Ctrl-C handler: {e}");
    }
    let endpoints = if net.listen.is_empty() {
        net.connect.join(", ")
    } else {
        net.listen.join(", ")
    };
    println!(
        "serving rig `{}` ({}) on {endpoints}; Ctrl-C to stop",
        rig.name,
        rig.devices()
            .iter()
            .map(|d| format!("{} ({})", d.name, d.kind))
            .collect::<Vec<_>>()
            .join(", ")
    );
    while !stop.load(Ordering::Acquire) {
        std::thread::sleep(Duration::from_millis(50));
    }
    eprintln!("stopping every device");
    drop(bridge.close());
    transport::session::close(&session);
    ExitCode::SUCCESS
}

/// `tendon echo KEY_EXPR`: prints every message on the key expression, decoded.
fn echo(args: EchoArgs) -> ExitCode {
    let key = match zenoh::key_expr::KeyExpr::try_from(args.key_expr.clone()) {
        Ok(k) => k,
        Err(e) => {
            eprintln!(
                "error: `{}` is not a key expression: {}",
                args.key_expr,
                transport::session::without_source_location(&e.to_string())
            );
            return ExitCode::FAILURE;
        }
    };
    let session = match transport::session::open(&args.net.or_default_connect()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let code = echo_on(&session, key, &args);
    transport::session::close(&session);
    code
}

fn echo_on(
    session: &zenoh::Session,
    key: zenoh::key_expr::KeyExpr<'static>,
    args: &EchoArgs,
) -> ExitCode {
    use zenoh::Wait;
    let (tx, rx) = crossbeam_channel::bounded::<String>(4096);
    let t = tx.clone();
    let sub = session
        .declare_subscriber(key.clone())
        .callback(move |sample| {
            let k = sample.key_expr().as_str();
            let bytes = sample.payload().to_bytes();
            let line = match transport::describe(k, &bytes) {
                Ok(text) => format!("{k} {text}"),
                Err(e) => format!("{k} <{e}; {} bytes>", bytes.len()),
            };
            // A full queue drops lines rather than stall zenoh's receiving thread.
            let _ = t.try_send(line);
        })
        .wait();
    let tokens = session
        .liveliness()
        .declare_subscriber(key)
        .history(true)
        .callback(move |sample| {
            let what = match sample.kind() {
                zenoh::sample::SampleKind::Put => "alive",
                zenoh::sample::SampleKind::Delete => "gone",
            };
            let _ = tx.try_send(format!("{} <liveliness: {what}>", sample.key_expr()));
        })
        .wait();
    let (_sub, _tokens) = match (sub, tokens) {
        (Ok(s), Ok(t)) => (s, t),
        (Err(e), _) | (_, Err(e)) => {
            eprintln!("error: cannot subscribe: {e}");
            return ExitCode::FAILURE;
        }
    };
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let _ = ctrlc::set_handler(move || s.store(true, Ordering::Release));
    let deadline = args
        .timeout
        .and_then(|t| Duration::try_from_secs_f64(t).ok())
        .map(|d| Instant::now() + d);
    let mut seen = 0u64;
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    while !stop.load(Ordering::Acquire) {
        if args.count.is_some_and(|c| seen >= c) || deadline.is_some_and(|d| Instant::now() >= d) {
            break;
        }
        if let Ok(line) = rx.recv_timeout(Duration::from_millis(50)) {
            seen += 1;
            if writeln!(out, "{line}").and_then(|_| out.flush()).is_err() {
                break; // stdout closed (e.g. `| head`)
            }
        }
    }
    ExitCode::SUCCESS
}

/// Every live device token on the session: (rig, device).
fn live_devices(
    session: &zenoh::Session,
    rig: Option<&str>,
    timeout: Duration,
) -> Result<Vec<(String, String)>, String> {
    use zenoh::Wait;
    let pattern = match rig {
        Some(r) => transport::RigKeys::new(r)
            .map_err(|e| e.to_string())?
            .all_devices(),
        None => "tendon/*/dev/*".to_string(),
    };
    let replies = session
        .liveliness()
        .get(pattern)
        .timeout(timeout)
        .wait()
        .map_err(|e| e.to_string())?;
    let mut found = Vec::new();
    while let Ok(reply) = replies.recv() {
        if let Ok(sample) = reply.result()
            && let Some(transport::Topic::DeviceToken { rig, device }) =
                transport::Topic::parse(sample.key_expr().as_str())
        {
            found.push((rig, device));
        }
    }
    found.sort();
    found.dedup();
    Ok(found)
}

/// `tendon devices`: the live devices and their info.
fn devices(args: DevicesArgs) -> ExitCode {
    let session = match transport::session::open(&args.net.or_default_connect()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let code = devices_on(&session, &args);
    transport::session::close(&session);
    code
}

fn devices_on(session: &zenoh::Session, args: &DevicesArgs) -> ExitCode {
    use zenoh::Wait;
    let timeout = Duration::from_secs_f64(args.timeout.clamp(0.01, 60.0));
    let found = match live_devices(session, args.rig.as_deref(), timeout) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    if found.is_empty() {
        eprintln!("no live devices found");
        return ExitCode::FAILURE;
    }
    let mut list = Vec::new();
    for (rig, device) in found {
        let keys = match transport::RigKeys::new(&rig) {
            Ok(k) => k,
            Err(_) => continue,
        };
        let info = session
            .get(keys.info(&device))
            .timeout(timeout)
            .wait()
            .ok()
            .and_then(|replies| replies.recv().ok())
            .and_then(|reply| {
                reply
                    .result()
                    .ok()
                    .map(|s| s.payload().to_bytes().into_owned())
            })
            .and_then(|bytes| {
                transport::messages::decode::<transport::messages::InfoMsg>(&bytes).ok()
            });
        list.push((rig, device, info));
    }
    if args.json {
        let v: Vec<_> = list
            .iter()
            .map(|(rig, device, info)| json!({"rig": rig, "device": device, "info": info}))
            .collect();
        println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
        return ExitCode::SUCCESS;
    }
    for (rig, device, info) in &list {
        match info {
            Some(i) => println!(
                "{rig}/{device}: {} {} (plugin {}, driver {}), {} Hz, max age {:.0} ms, {}",
                i.kind,
                i.description
                    .as_ref()
                    .map(|d| d.model.as_str())
                    .unwrap_or("?"),
                i.plugin,
                i.driver,
                i.rate_hz,
                i.max_age_ns as f64 / 1e6,
                i.health
            ),
            None => println!("{rig}/{device}: live, but its info did not answer"),
        }
    }
    ExitCode::SUCCESS
}

/// `tendon stop`: the e-stop.
fn estop(args: StopArgs) -> ExitCode {
    let session = match transport::session::open(&args.net.or_default_connect()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let code = estop_on(&session, &args);
    transport::session::close(&session);
    code
}

fn estop_on(session: &zenoh::Session, args: &StopArgs) -> ExitCode {
    use zenoh::Wait;
    let timeout = Duration::from_secs_f64(args.timeout.clamp(0.01, 60.0));
    let rigs: Vec<String> = match &args.rig {
        Some(r) => vec![r.clone()],
        None => match live_devices(session, None, timeout) {
            Ok(found) => {
                let mut rigs: Vec<String> = found.into_iter().map(|(r, _)| r).collect();
                rigs.dedup();
                rigs
            }
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
        },
    };
    if rigs.is_empty() {
        eprintln!("error: no rig with live devices found: nothing to stop");
        return ExitCode::FAILURE;
    }
    let origin = format!("`tendon stop` (pid {})", std::process::id());
    let msg = transport::messages::EstopMsg {
        reason: args.reason.clone(),
        origin,
    };
    let mut failed = false;
    for rig in rigs {
        let keys = match transport::RigKeys::new(&rig) {
            Ok(k) => k,
            Err(e) => {
                eprintln!("error: {e}");
                failed = true;
                continue;
            }
        };
        let publisher = match session
            .declare_publisher(keys.estop())
            .priority(zenoh::qos::Priority::RealTime)
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .express(true)
            .wait()
        {
            Ok(p) => p,
            Err(e) => {
                eprintln!("error: rig `{rig}`: {e}");
                failed = true;
                continue;
            }
        };
        // Discovery is asynchronous: wait until the host's e-stop subscriber is known.
        let deadline = Instant::now() + timeout;
        let mut matched = false;
        while Instant::now() < deadline {
            if publisher
                .matching_status()
                .wait()
                .map(|m| m.matching())
                .unwrap_or(false)
            {
                matched = true;
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        if !matched {
            eprintln!("error: rig `{rig}`: no host listens for its e-stop");
            failed = true;
            continue;
        }
        match publisher.put(transport::messages::encode(&msg)).wait() {
            Ok(()) => println!("e-stop sent to rig `{rig}`"),
            Err(e) => {
                eprintln!("error: rig `{rig}`: {e}");
                failed = true;
            }
        }
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
