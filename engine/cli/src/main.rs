//! `tendon`: run, check and inspect grasping task trees.

mod check;
mod convert;
mod devices;
mod echo;
mod experiment;
mod host;
mod nodes;
mod run;
mod secure;
mod stop;

use check::check;
use convert::convert;
use devices::devices;
use echo::echo;
use host::host;
use nodes::nodes;
use run::run;
use stop::estop;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use tendon::file;
use tendon::transport::{Mode, SessionOptions};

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
    /// Emergency stop: halt every device of a rig (of every rig found, without --rig), and
    /// latch: every command is refused until `tendon reset`.
    Stop(StopArgs),
    /// Release a rig's e-stop latch, so that runs may command it again.
    Reset(ResetArgs),
    /// Rerun a source document's experiment in the simulated world.
    #[command(subcommand)]
    Experiment(experiment::Experiment),
    /// Certificates, users and configs for serving a rig over TLS with authentication and
    /// access control (`--secure`).
    #[command(subcommand)]
    Secure(secure::Secure),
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
    #[arg(long = "zenoh-config", conflicts_with = "secure")]
    zenoh_config: Option<PathBuf>,
    /// A secure zenoh config, as `tendon secure init` writes them: TLS links only, users
    /// authenticated by password, and on a host access control that denies by default.
    /// Refused, naming what is missing, unless it is all of that.
    #[arg(long)]
    secure: Option<PathBuf>,
}

impl NetArgs {
    fn is_empty(&self) -> bool {
        self.connect.is_empty()
            && self.listen.is_empty()
            && self.zenoh_config.is_none()
            && self.secure.is_none()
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
            config_file: self.secure.clone().or_else(|| self.zenoh_config.clone()),
            router: false,
            secure: self.secure.is_some(),
        }
    }

    /// For `stop` and `reset`: the sessions to send through, each with whether it must be
    /// reached. What the flags say (required), or by default the host endpoint (reached if a
    /// host listens there) and the local socket of each live one-process run, of `rig` only
    /// if given (required: the run is there; see `tendon::transport::stop_socket`), each as
    /// a client.
    fn tool_targets(&self, rig: Option<&str>) -> Vec<Target> {
        if !self.is_empty() {
            return vec![Target {
                options: self.options(),
                name: "the given endpoints".to_string(),
                required: true,
            }];
        }
        let client = |endpoint: String| {
            NetArgs {
                connect: vec![endpoint],
                ..NetArgs::default()
            }
            .options()
        };
        let mut targets = vec![Target {
            options: client(DEFAULT_ENDPOINT.to_string()),
            name: DEFAULT_ENDPOINT.to_string(),
            required: false,
        }];
        for path in tendon::transport::stop_socket::live(rig) {
            let endpoint = tendon::transport::stop_socket::endpoint(&path);
            targets.push(Target {
                options: client(endpoint.clone()),
                name: endpoint,
                required: true,
            });
        }
        targets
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

/// One session `stop` or `reset` sends through.
struct Target {
    options: SessionOptions,
    /// For messages.
    name: String,
    /// A one-process run is known to listen there (or the user named it): not reaching it
    /// is a failure.
    required: bool,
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
struct ResetArgs {
    /// The rig to release.
    rig: String,
    #[command(flatten)]
    net: NetArgs,
    /// How long to wait for the rig's host (s).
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
        Command::Reset(args) => stop::reset(args),
        Command::Experiment(e) => experiment::run(&registry, e),
        Command::Secure(command) => secure::run(command),
        Command::Check { trees, rig } => check(&registry, &trees, rig.as_deref()),
        Command::Nodes { groot: true, .. } => {
            print!("{}", file::xml::node_models(&registry));
            ExitCode::SUCCESS
        }
        Command::Nodes { kind, json, .. } => nodes(&registry, kind.as_deref(), json),
        Command::Convert { file, to, output } => convert(&registry, &file, to.as_deref(), output),
    }
}
