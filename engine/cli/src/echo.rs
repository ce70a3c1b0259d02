//! `tendon echo`: print tendon messages, decoded.

use crate::EchoArgs;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use tendon::transport::{self};

/// `tendon echo KEY_EXPR`: prints every message on the key expression, decoded.
pub(crate) fn echo(args: EchoArgs) -> ExitCode {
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

pub(crate) fn echo_on(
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
