//! Asking the rig's hosts over a queryable, as the tools and the tree side do: every host
//! answers on the same key, and right after a session connects a host's queryable may not be
//! known yet, so the question is asked again until some host answers or the time is up.

use std::time::{Duration, Instant};

use serde::{Serialize, de::DeserializeOwned};
use zenoh::{Session, Wait};

use super::messages::{decode, encode};

/// What the hosts said: the answers that decode, and a line for each that did not (or that
/// was a host's error).
#[derive(Debug)]
pub struct Answers<A> {
    pub answers: Vec<A>,
    pub problems: Vec<String>,
}

/// How long to wait between two attempts while no host has answered.
const RETRY: Duration = Duration::from_millis(20);

/// Sends `request` as a query on `key` until some host answers or `timeout` passes; every
/// answer of the attempt that got one (no consolidation: one per host).
pub fn ask<Q: Serialize, A: DeserializeOwned>(
    session: &Session,
    key: &str,
    request: &Q,
    timeout: Duration,
) -> Result<Answers<A>, String> {
    let deadline = Instant::now() + timeout;
    let payload = encode(request);
    let mut problems = Vec::new();
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        let replies = session
            .get(key)
            .payload(payload.clone())
            .consolidation(zenoh::query::ConsolidationMode::None)
            .timeout(left.clamp(Duration::from_millis(50), Duration::from_millis(500)))
            .wait()
            .map_err(|e| e.to_string())?;
        let mut answers = Vec::new();
        while let Ok(reply) = replies.recv() {
            match reply.result() {
                Ok(sample) => match decode(&sample.payload().to_bytes()) {
                    Ok(a) => answers.push(a),
                    Err(e) => problems.push(format!("an answer on {key} does not decode: {e}")),
                },
                Err(e) => match e.payload().try_to_string() {
                    // The query's time is up: what arrived is all there is.
                    Ok(t) if t.contains("Timeout") => break,
                    Ok(t) => problems.push(format!("a host answered {key} with an error: {t}")),
                    Err(_) => problems.push(format!("a host answered {key} with an error")),
                },
            }
        }
        if !answers.is_empty() || Instant::now() >= deadline {
            return Ok(Answers { answers, problems });
        }
        std::thread::sleep(RETRY);
    }
}
