//! `tendon run`: run a tree's trials through a [`Session`], print and report them.

use crate::RunArgs;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use tendon::session::{self, Report, Session, Trial};
use tendon::tree::{NodeId, NodeInfo, Observer, Registry, Status};

/// Shows which leaves are running, on one terminal line, a few times a second.
#[derive(Default)]
pub(crate) struct LiveStatus {
    running: Vec<bool>,
    nodes: Vec<NodeInfo>,
    last_draw: Option<Instant>,
    clock_start: Duration,
}

impl Observer for LiveStatus {
    fn on_start(&mut self, nodes: &[NodeInfo], now: Duration) {
        self.running = vec![false; nodes.len()];
        self.nodes = nodes.to_vec();
        self.clock_start = now;
        self.last_draw = Some(Instant::now());
    }

    fn on_status(&mut self, node: NodeId, _from: Status, to: Status, now: Duration) {
        if let Some(r) = self.running.get_mut(node.0 as usize) {
            *r = matches!(to, Status::Running | Status::Halting);
        }
        if self
            .last_draw
            .is_some_and(|t| t.elapsed() > Duration::from_millis(100))
        {
            self.last_draw = Some(Instant::now());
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

pub(crate) fn run(registry: Registry, args: RunArgs) -> ExitCode {
    let stop = Arc::new(AtomicBool::new(false));
    install_ctrlc(stop.clone());
    let options = session::Options {
        tree: args.tree.clone(),
        rig: args.rig.clone(),
        world: args.world.clone(),
        rate_hz: args.rate,
        time_limit_s: args.time_limit,
        wall_clock: args.wall_clock,
        sets: args.sets.clone(),
        plugin_dirs: args.plugin_dirs.clone(),
        network: args.net.options(),
        // A secure config always leads to a host: it may only connect.
        remote: args.remote || args.net.secure.is_some(),
        max_age_s: args.max_age_s,
        stop: stop.clone(),
        stop_socket: args.net.is_empty() && !args.remote,
    };
    let mut session = match Session::open(registry, options) {
        Ok(s) => s,
        Err(e) => return fail(&e),
    };
    let interactive = std::io::stderr().is_terminal();
    let mut trials = Vec::new();
    for trial in 0..args.trials.max(1) {
        let seed = args.seed.wrapping_add(trial);
        let trace = args.trace.as_ref().map(|p| match args.trials > 1 {
            true => trial_path(p, seed),
            false => p.clone(),
        });
        let mut live = interactive.then(LiveStatus::default);
        let result = session.run_traced(
            seed,
            live.as_mut().map(|l| l as &mut dyn Observer),
            trace.as_deref(),
        );
        if interactive {
            eprint!("\r\x1b[2K");
        }
        match result {
            Ok(t) => {
                print_trial(&t);
                trials.push(t);
            }
            Err(e) => {
                session.close();
                return fail(&e);
            }
        }
        if stop.load(Ordering::Acquire) {
            break;
        }
    }
    session.close();
    let report = Report::new(trials);
    let totals = &report.totals;
    if totals.trials > 1 {
        println!(
            "{}/{} trials succeeded ({:.1}%)",
            totals.successes,
            totals.trials,
            100.0 * totals.success_rate
        );
    }
    let all_succeeded = totals.successes == totals.trials;
    if let Some(path) = &args.report {
        let text = match args.trials > 1 {
            true => serde_json::to_string_pretty(&report),
            false => serde_json::to_string_pretty(&report.trials[0]),
        };
        if let Err(e) = std::fs::write(path, text.unwrap_or_default()) {
            eprintln!("error: cannot write the report {}: {e}", path.display());
            return ExitCode::FAILURE;
        }
    }
    match all_succeeded {
        true => ExitCode::SUCCESS,
        false => ExitCode::FAILURE,
    }
}

fn fail(e: &session::Error) -> ExitCode {
    match e {
        session::Error::Tree(e) => eprint!("{}", e.render()),
        e => eprintln!("error: {e}"),
    }
    ExitCode::FAILURE
}

/// The summary line of a trial, and what failed in it.
fn print_trial(t: &Trial) {
    let stopped = t
        .stopped
        .as_ref()
        .map(|r| format!(" ({r})"))
        .unwrap_or_default();
    println!(
        "{} [seed {}]: {}{stopped} after {} ticks, {:.3} s on the tree's clock, {:.3} s wall, {} missed deadlines",
        t.main,
        t.seed,
        t.status.as_str(),
        t.ticks,
        t.sim_time_s,
        t.wall_time_s,
        t.deadline_misses
    );
    if let Some(e) = &t.simulation_error {
        println!("  simulation failed: {e}");
    }
    for f in &t.failures {
        println!("  {} failed: {}", f.node, f.reason);
    }
    if let Some(e) = &t.estop {
        println!("  stopped by {e}");
    }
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
            // Not waiting for the tree's halt, but every driver still runs its stop().
            eprintln!("\nstopping every device, then exiting");
            use tendon::host::emergency::{HaltOutcome, halt_all};
            let mut stopped = Vec::new();
            for (device, outcome) in halt_all("a second Ctrl-C") {
                match outcome {
                    HaltOutcome::Stopped => stopped.push(device),
                    HaltOutcome::NotReached(status) => {
                        eprintln!(
                            "not stopped: `{device}` ({status}: its driver could not be reached)"
                        )
                    }
                    HaltOutcome::Late => {
                        eprintln!("not stopped: `{device}` did not take the stop in time")
                    }
                }
            }
            if !stopped.is_empty() {
                eprintln!("stopped: {}", stopped.join(", "));
            }
            std::process::exit(130);
        }
        eprintln!("\nhalting the tree (Ctrl-C again to exit at once)");
    });
    if let Err(e) = result {
        tracing::warn!("cannot install the Ctrl-C handler: {e}");
    }
}
