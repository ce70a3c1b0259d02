//! One host per rig. Two hosts serving one rig would both take its commands and both drive
//! its hardware, so a host claims the rig before it opens a driver, and a second host that
//! finds a claim refuses to start, naming the first; the first keeps serving.
//!
//! A claim is a liveliness token `tendon/<rig>/host/<zid>` and a queryable
//! `.../host/<zid>/claim` that answers [`HostClaimMsg`]: who, since when, and whether it
//! serves yet. The claiming host declares both, waits [`SETTLE`] for the tokens of hosts
//! already reachable, then looks at each:
//! - one that serves wins, whatever the clocks say (a newcomer's clock may be behind);
//! - of two still checking, the earlier claim wins, then the lower token key (it holds the
//!   zenoh id): an order both compute alike, so of two started together exactly one stays;
//! - one that does not answer, and whose token is still there, wins: the rig is not taken on
//!   a guess (a host that died keeps its token for zenoh's lease, about 10 s: retry then).
//!
//! Two hosts that could not reach each other when they started (a `--connect` whose peer
//! was not listening yet) meet later: each watches the rig's host tokens, and when both
//! serve, the later claim by the same order gives up ([`RigClaim::conflict`]); `tendon host`
//! then stops its devices and exits non-zero. A client that two hosts answer for at connect
//! refuses the device ([`super::DeviceLink::connect`]).

use std::{
    sync::{
        Arc, Mutex,
        atomic::{AtomicBool, Ordering},
    },
    time::Duration,
};

use zenoh::{Session, Wait, liveliness::LivelinessToken, query::Queryable, sample::SampleKind};

use super::{
    host_side::identity,
    keys::RigKeys,
    messages::{HostClaimMsg, encode, unix_ns},
};

/// How long a claiming host waits for the tokens of hosts already serving the rig.
pub const SETTLE: Duration = Duration::from_millis(300);
/// How long another host has to say who it is.
const ANSWER: Duration = Duration::from_secs(2);

/// This host's claim on its rig; dropping it gives the rig up.
pub struct RigClaim {
    _token: LivelinessToken,
    _queryable: Queryable<()>,
    _watch: zenoh::pubsub::Subscriber<()>,
    conflict: Arc<Mutex<Option<String>>>,
}

impl RigClaim {
    /// Why this host must give the rig up, if a host that serves it with an earlier claim
    /// has appeared since it started.
    pub fn conflict(&self) -> Option<String> {
        self.conflict
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone()
    }
}

/// Claims `keys`'s rig for this session's host, or says which host already serves it.
pub fn claim(session: &Session, keys: &RigKeys) -> Result<RigClaim, String> {
    let own = keys.host(&session.zid().to_string());
    let identity = identity(session);
    let claimed_unix_ns = unix_ns();
    let serving = Arc::new(AtomicBool::new(false));
    let answer = {
        let (identity, serving) = (identity.clone(), serving.clone());
        move || HostClaimMsg {
            identity: identity.clone(),
            claimed_unix_ns,
            serving: serving.load(Ordering::Acquire),
        }
    };
    let queryable = session
        .declare_queryable(RigKeys::host_claim(&own))
        .callback(move |query| {
            if let Err(e) = query
                .reply(query.key_expr().clone(), encode(&answer()))
                .wait()
            {
                tracing::warn!("cannot answer a host claim query: {e}");
            }
        })
        .wait()
        .map_err(|e| e.to_string())?;
    let token = session
        .liveliness()
        .declare_token(own.clone())
        .wait()
        .map_err(|e| e.to_string())?;
    std::thread::sleep(SETTLE);
    let refuse = |who: String| {
        Err(format!(
            "rig `{}` is already served by {who}; a rig has one host, so this one opened no \
             driver (stop the other first)",
            keys.rig()
        ))
    };
    for token in host_tokens(session, keys)?
        .into_iter()
        .filter(|t| *t != own)
    {
        match ask_claim(session, &token) {
            Some(theirs) if theirs.serving => return refuse(theirs.identity),
            Some(theirs) if (theirs.claimed_unix_ns, token.as_str()) < (claimed_unix_ns, &own) => {
                return refuse(format!(
                    "{} (starting too, with the earlier claim)",
                    theirs.identity
                ));
            }
            Some(_) => {}
            // Gone while asked (a host that lost the same race and left): not a claim.
            None if !host_tokens(session, keys)?.contains(&token) => {}
            None => {
                return refuse(format!(
                    "a host that does not answer ({token}); a host of this rig that died in the \
                     last seconds keeps its token for zenoh's lease (about 10 s): retry then"
                ));
            }
        }
    }
    serving.store(true, Ordering::Release);
    let conflict = Arc::new(Mutex::new(None));
    let watch = {
        let (session, conflict, own) = (session.clone(), conflict.clone(), own.clone());
        let rig = keys.rig().to_string();
        session
            .clone()
            .liveliness()
            .declare_subscriber(keys.all_hosts())
            .callback(move |sample| {
                let other = sample.key_expr().to_string();
                if sample.kind() != SampleKind::Put || other == own {
                    return;
                }
                // Asked off the callback thread: a query from inside a callback would wait on
                // the thread that delivers its answer.
                let (session, conflict, own, rig) =
                    (session.clone(), conflict.clone(), own.clone(), rig.clone());
                std::thread::spawn(move || {
                    let Some(theirs) = ask_claim(&session, &other) else {
                        return;
                    };
                    let earlier =
                        (theirs.claimed_unix_ns, other.as_str()) < (claimed_unix_ns, own.as_str());
                    if theirs.serving && earlier {
                        let why = format!(
                            "rig `{rig}` is also served by {}, whose claim is earlier: a rig has \
                             one host, so this one gives it up",
                            theirs.identity
                        );
                        tracing::error!("{why}");
                        *conflict.lock().unwrap_or_else(|p| p.into_inner()) = Some(why);
                    } else {
                        tracing::warn!(%rig, %other, "another host claims this rig; it should give it up");
                    }
                });
            })
            .wait()
            .map_err(|e| e.to_string())?
    };
    Ok(RigClaim {
        _token: token,
        _queryable: queryable,
        _watch: watch,
        conflict,
    })
}

/// The liveliness tokens of the rig's hosts now.
fn host_tokens(session: &Session, keys: &RigKeys) -> Result<Vec<String>, String> {
    let replies = session
        .liveliness()
        .get(keys.all_hosts())
        .timeout(ANSWER)
        .wait()
        .map_err(|e| e.to_string())?;
    let mut tokens = Vec::new();
    while let Ok(reply) = replies.recv() {
        if let Ok(sample) = reply.result() {
            tokens.push(sample.key_expr().to_string());
        }
    }
    Ok(tokens)
}

/// What the host with liveliness token `token` says of its claim.
fn ask_claim(session: &Session, token: &str) -> Option<HostClaimMsg> {
    super::query::ask::<(), HostClaimMsg>(session, &RigKeys::host_claim(token), &(), ANSWER)
        .ok()?
        .answers
        .into_iter()
        .next()
}
