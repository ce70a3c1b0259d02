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
    let msg = transport::messages::EstopMsg {
        reason: args.reason.clone(),
        origin: format!("`tendon stop` (pid {})", std::process::id()),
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
        let acks: Vec<transport::messages::EstopAckMsg> =
            match ask(session, &keys.estop(), &msg, timeout) {
                Ok(acks) => acks,
                Err(e) => {
                    eprintln!("error: rig `{rig}`: {e}");
                    failed = true;
                    continue;
                }
            };
        if acks.is_empty() {
            eprintln!(
                "error: rig `{rig}`: no host acknowledged the e-stop within {:.1} s",
                timeout.as_secs_f64()
            );
            failed = true;
        }
        for ack in acks {
            println!(
                "e-stop of rig `{rig}` acknowledged by {}: halted {}; latched until `tendon reset {rig}` ({})",
                ack.host,
                ack.halted.join(", "),
                ack.latched
            );
        }
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

/// Sends `request` as a query on `key` until some host answers or `timeout` passes (a
/// host's queryable may not be discovered yet right after connecting); every answer.
pub(crate) fn ask<Q: serde::Serialize, A: serde::de::DeserializeOwned>(
    session: &zenoh::Session,
    key: &str,
    request: &Q,
    timeout: Duration,
) -> Result<Vec<A>, String> {
    use zenoh::Wait;
    let deadline = Instant::now() + timeout;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        // Every host's answer (they all answer on the same key: no consolidation).
        let replies = session
            .get(key)
            .payload(transport::messages::encode(request))
            .consolidation(zenoh::query::ConsolidationMode::None)
            .timeout(left.clamp(Duration::from_millis(50), Duration::from_millis(500)))
            .wait()
            .map_err(|e| e.to_string())?;
        let mut answers = Vec::new();
        while let Ok(reply) = replies.recv() {
            match reply.result() {
                Ok(sample) => match transport::messages::decode(&sample.payload().to_bytes()) {
                    Ok(a) => answers.push(a),
                    Err(e) => eprintln!("warning: an answer on {key} does not decode: {e}"),
                },
                Err(e) => match e.payload().try_to_string() {
                    // The query's time is up: what arrived is all there is.
                    Ok(t) if t.contains("Timeout") => break,
                    Ok(t) => eprintln!("warning: a host answered {key} with an error: {t}"),
                    Err(_) => eprintln!("warning: a host answered {key} with an error"),
                },
            }
        }
        if !answers.is_empty() || Instant::now() >= deadline {
            return Ok(answers);
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// `tendon reset RIG`: releases the rig's e-stop latch.
pub(crate) fn reset(args: crate::ResetArgs) -> ExitCode {
    let session = match transport::session::open(&args.net.or_default_connect()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let timeout = Duration::from_secs_f64(args.timeout.clamp(0.01, 60.0));
    let code = match transport::RigKeys::new(&args.rig) {
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
        Ok(keys) => {
            let msg = transport::messages::ResetMsg {
                origin: format!("`tendon reset` (pid {})", std::process::id()),
            };
            match ask::<_, transport::messages::ResetAckMsg>(&session, &keys.reset(), &msg, timeout)
            {
                Err(e) => {
                    eprintln!("error: rig `{}`: {e}", args.rig);
                    ExitCode::FAILURE
                }
                Ok(acks) if acks.is_empty() => {
                    eprintln!(
                        "error: rig `{}`: no host answered within {:.1} s",
                        args.rig,
                        timeout.as_secs_f64()
                    );
                    ExitCode::FAILURE
                }
                Ok(acks) => {
                    for ack in acks {
                        match ack.released {
                            Some(latch) => println!(
                                "rig `{}` released by {} (it was: {latch})",
                                args.rig, ack.host
                            ),
                            None => println!("rig `{}` was not e-stopped ({})", args.rig, ack.host),
                        }
                    }
                    ExitCode::SUCCESS
                }
            }
        }
    };
    transport::session::close(&session);
    code
}
