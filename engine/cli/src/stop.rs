//! `tendon stop`: the e-stop.

use crate::StopArgs;
use crate::devices::live_devices;
use std::process::ExitCode;
use std::time::Duration;
use tendon::transport;

/// `tendon stop`: the e-stop, sent through every target at once (see
/// [`crate::NetArgs::tool_targets`]). It succeeds when every rig it found (or the rig it was
/// given) was acknowledged by some host.
pub(crate) fn estop(args: StopArgs) -> ExitCode {
    let targets = args.net.tool_targets(args.rig.as_deref());
    let results = on_each(&targets, |session| estop_on(session, &args));
    let mut found = std::collections::BTreeSet::new();
    let mut acked = std::collections::BTreeSet::new();
    let mut errors = Vec::new();
    let mut missed = false;
    for (target, result) in targets.iter().zip(results) {
        match result {
            Err(e) if target.required => {
                eprintln!("error: {}: {e}", target.name);
                missed = true;
            }
            Ok(reached) if target.required && reached.found.is_empty() => {
                eprintln!(
                    "error: {}: no live devices there within {:.1} s: nothing stopped",
                    target.name, args.timeout
                );
                missed = true;
            }
            Ok(reached) => {
                found.extend(reached.found);
                for (rig, ack) in reached.acks {
                    println!(
                        "e-stop of rig `{rig}` acknowledged by {}: halted {}; latched until \
                         `tendon reset {rig}` ({})",
                        ack.host,
                        ack.halted.join(", "),
                        ack.latched
                    );
                    acked.insert(rig);
                }
            }
            Err(e) => errors.push(e),
        }
    }
    if found.is_empty() {
        match errors.is_empty() {
            true => eprintln!("error: no rig with live devices found: nothing to stop"),
            false => eprintln!("error: no host reached: {}", errors.join("; ")),
        }
        return ExitCode::FAILURE;
    }
    let unacked: Vec<&String> = found.difference(&acked).collect();
    for rig in &unacked {
        eprintln!(
            "error: rig `{rig}`: no host acknowledged the e-stop within {:.1} s",
            args.timeout
        );
    }
    match unacked.is_empty() && !missed {
        true => ExitCode::SUCCESS,
        false => ExitCode::FAILURE,
    }
}

/// What one target's hosts said: the rigs found there, and the acks.
struct Reached {
    found: Vec<String>,
    acks: Vec<(String, transport::messages::EstopAckMsg)>,
}

/// Runs `work` on a session of each target, all at once; the results in target order.
fn on_each<T: Send>(
    targets: &[crate::Target],
    work: impl Fn(&zenoh::Session) -> Result<T, String> + Sync,
) -> Vec<Result<T, String>> {
    std::thread::scope(|scope| {
        let running: Vec<_> = targets
            .iter()
            .map(|target| {
                let work = &work;
                scope.spawn(move || {
                    let session =
                        transport::session::open(&target.options).map_err(|e| e.to_string())?;
                    let result = work(&session);
                    transport::session::close(&session);
                    result
                })
            })
            .collect();
        running
            .into_iter()
            .map(|thread| {
                thread
                    .join()
                    .unwrap_or_else(|_| Err("its thread panicked".into()))
            })
            .collect()
    })
}

fn estop_on(session: &zenoh::Session, args: &StopArgs) -> Result<Reached, String> {
    let timeout = Duration::from_secs_f64(args.timeout.clamp(0.01, 60.0));
    let mut rigs: Vec<String> = match &args.rig {
        Some(r) => vec![r.clone()],
        None => live_devices(session, None, timeout)?
            .into_iter()
            .map(|(r, _)| r)
            .collect(),
    };
    rigs.dedup();
    let msg = transport::messages::EstopMsg {
        reason: args.reason.clone(),
        origin: format!("`tendon stop` (pid {})", std::process::id()),
    };
    let mut acks = Vec::new();
    for rig in &rigs {
        let keys = transport::RigKeys::new(rig).map_err(|e| e.to_string())?;
        let answers: Vec<transport::messages::EstopAckMsg> =
            ask(session, &keys.estop(), &msg, timeout).map_err(|e| format!("rig `{rig}`: {e}"))?;
        acks.extend(answers.into_iter().map(|ack| (rig.clone(), ack)));
    }
    // A rig named on the command line counts as found: it must be acknowledged somewhere.
    Ok(Reached { found: rigs, acks })
}

/// [`transport::query::ask`], its problems printed as warnings.
fn ask<Q: serde::Serialize, A: serde::de::DeserializeOwned>(
    session: &zenoh::Session,
    key: &str,
    request: &Q,
    timeout: Duration,
) -> Result<Vec<A>, String> {
    let asked = transport::query::ask(session, key, request, timeout)?;
    for problem in asked.problems {
        eprintln!("warning: {problem}");
    }
    Ok(asked.answers)
}

/// `tendon reset RIG`: releases the rig's e-stop latch, through every target (see
/// [`crate::NetArgs::tool_targets`]).
pub(crate) fn reset(args: crate::ResetArgs) -> ExitCode {
    let timeout = Duration::from_secs_f64(args.timeout.clamp(0.01, 60.0));
    let keys = match transport::RigKeys::new(&args.rig) {
        Ok(keys) => keys,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let msg = transport::messages::ResetMsg {
        origin: format!("`tendon reset` (pid {})", std::process::id()),
    };
    let targets = args.net.tool_targets(Some(&args.rig));
    let results: Vec<Result<Vec<transport::messages::ResetAckMsg>, String>> =
        on_each(&targets, |session| {
            ask(session, &keys.reset(), &msg, timeout)
        });
    let mut answered = false;
    let mut missed = false;
    for (target, result) in targets.iter().zip(results) {
        let acks = match result {
            Ok(acks) => acks,
            Err(e) if target.required => {
                eprintln!("error: {}: {e}", target.name);
                missed = true;
                continue;
            }
            Err(_) => continue,
        };
        for ack in acks {
            answered = true;
            match ack.released {
                Some(latch) => println!(
                    "rig `{}` released by {} (it was: {latch})",
                    args.rig, ack.host
                ),
                None => println!("rig `{}` was not e-stopped ({})", args.rig, ack.host),
            }
        }
    }
    if missed {
        return ExitCode::FAILURE;
    }
    if !answered {
        eprintln!(
            "error: rig `{}`: no host answered within {:.1} s (on a secure host: may this user \
             release the e-stop?)",
            args.rig,
            timeout.as_secs_f64()
        );
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}
