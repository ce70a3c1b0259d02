//! `tendon`: run, check and inspect grasping task trees.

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
use tendon::runtime::{Clock, RunSummary, Runner, SimClock, WallClock};
use tendon::trace::{Tee, TraceWriter};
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
    },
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
    /// Tick on the wall clock even without hardware (default: simulated time, lock-step).
    #[arg(long)]
    wall_clock: bool,
    /// Look for driver plugins here first (repeatable; then $TENDON_PLUGIN_PATH, the rig's
    /// plugin_dirs, and the directory of this executable).
    #[arg(long = "plugin-dir")]
    plugin_dirs: Vec<PathBuf>,
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("TENDON_LOG")
                .unwrap_or_else(|_| "warn".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let registry = tendon_behaviors::registry();
    match cli.command {
        Command::Run(args) => run(&registry, args),
        Command::Check { trees, rig } => check(&registry, &trees, rig.as_deref()),
        Command::Nodes { kind, json } => nodes(&registry, kind.as_deref(), json),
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
        let (doc, _) = file::document::load(path);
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
            println!("  {} — {}", k.name, k.doc);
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

fn run(registry: &Registry, args: RunArgs) -> ExitCode {
    let (doc, _) = file::document::load(&args.tree);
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
    // The rig's devices run for the whole run: plugins are loaded (and, under cargo, built)
    // and every driver opened before the first tick.
    let mut host = match &rig {
        Some(r) => match DriverHost::start(r, &PluginSearch::for_rig(r, &args.plugin_dirs)) {
            Ok(h) => Some(h),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
        },
        None => None,
    };
    let mut trial_reports = Vec::new();
    let mut successes = 0u64;
    let interactive = std::io::stderr().is_terminal();
    let stop = Arc::new(AtomicBool::new(false));
    install_ctrlc(stop.clone());
    for trial in 0..args.trials.max(1) {
        let seed = args.seed + trial;
        let mut task = match file::load(&args.tree, registry, catalog) {
            Ok(t) => t,
            Err(e) => {
                eprint!("{}", e.render());
                return ExitCode::FAILURE;
            }
        };
        let rate = args.rate.or(task.rate_hz).unwrap_or(100.0);
        if !(rate > 0.0 && rate.is_finite()) {
            eprintln!("error: --rate must be a positive number of Hz");
            return ExitCode::FAILURE;
        }
        let sim = SimClock::new();
        let wall = WallClock::new();
        let clock: &dyn Clock = if args.wall_clock { &wall } else { &sim };
        let mut runner = Runner::new(clock, rate);
        runner.time_limit = Some(Duration::from_secs_f64(args.time_limit.max(0.0)));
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
        let mut observers: Vec<&mut dyn Observer> = Vec::new();
        if let Some(t) = trace.as_mut() {
            observers.push(t);
        }
        if let Some(l) = live.as_mut() {
            observers.push(l);
        }
        let mut tee = Tee(observers);
        let summary = runner.run(&mut task.tree, None, Some(&mut tee));
        drop(tee);
        if interactive {
            eprint!("\r\x1b[2K");
        }
        if let Some(t) = trace {
            if let Err(e) = t.finish() {
                eprintln!("error: writing the trace: {e}");
            }
        }
        if summary.status == Status::Success {
            successes += 1;
        }
        print_summary(&task.main, seed, &summary);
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
            "devices": device_statuses(host.as_ref()),
            // Ground truth comes from a simulated world; none is attached to this run.
            "truth": serde_json::Value::Null,
        }));
        if stop.load(Ordering::Acquire) {
            break;
        }
    }
    if let Some(h) = host.as_mut() {
        h.stop_all();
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
        let status = h
            .status(&name)
            .map(|s| format!("{s:?}"))
            .unwrap_or_default();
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
