//! `tendon host`: serve a rig's devices for trees run elsewhere.

use crate::check::load_rig;
use crate::{DEFAULT_ENDPOINT, HostArgs};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use tendon::host::{DriverHost, PluginSearch};
use tendon::session::simulation_of;
use tendon::transport::{self, BridgeOptions, HostBridge, RigKeys, SessionOptions, rig_claim};

/// `tendon host RIG`: serves the rig's devices until Ctrl-C (or SIGTERM).
pub(crate) fn host(args: HostArgs) -> ExitCode {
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
    // Claimed before any driver opens: a second host of the rig must not touch its hardware.
    let claim = match RigKeys::new(&rig.name)
        .map_err(|e| e.to_string())
        .and_then(|keys| rig_claim::claim(&session, &keys))
    {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            transport::session::close(&session);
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
            drop(claim);
            transport::session::close(&session);
            return ExitCode::FAILURE;
        }
    };
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    if let Err(e) = ctrlc::set_handler(move || s.store(true, Ordering::Release)) {
        tracing::warn!("cannot install the Ctrl-C handler: {e}");
    }
    // What it listens on, as its config says (a --secure or --zenoh-config file may name it).
    let endpoints = transport::session::config(&options)
        .ok()
        .and_then(|c| c.get_json("listen/endpoints").ok())
        .unwrap_or_else(|| net.listen.join(", "));
    println!(
        "serving rig `{}` ({}) on {endpoints}; Ctrl-C to stop",
        rig.name,
        rig.devices()
            .iter()
            .map(|d| format!("{} ({})", d.name, d.kind))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let mut outcome = ExitCode::SUCCESS;
    while !stop.load(Ordering::Acquire) {
        if let Some(why) = claim.conflict() {
            eprintln!("error: {why}");
            outcome = ExitCode::FAILURE;
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    eprintln!("stopping every device");
    drop(bridge.close());
    drop(claim);
    transport::session::close(&session);
    outcome
}
