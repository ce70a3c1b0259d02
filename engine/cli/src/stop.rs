//! `tendon stop`: the e-stop.

use crate::StopArgs;
use crate::devices::live_devices;
use std::process::ExitCode;
use std::time::{Duration, Instant};
use tendon::transport::{self};

/// `tendon stop`: the e-stop.
pub(crate) fn estop(args: StopArgs) -> ExitCode {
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

pub(crate) fn estop_on(session: &zenoh::Session, args: &StopArgs) -> ExitCode {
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
