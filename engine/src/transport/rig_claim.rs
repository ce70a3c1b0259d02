//! One host per rig. Two hosts serving one rig would both take its commands and both drive
//! its hardware, so a host claims the rig before it opens a driver, and a second host that
//! finds a claim refuses to start, naming the first; the first keeps serving.
//!
//! A claim is a liveliness token `tendon/<rig>/host/<zid>` and a queryable
//! `.../host/<zid>/claim` that answers [`HostClaimMsg`] (who, and since when). The claiming
//! host declares both, waits [`SETTLE`] for the tokens of hosts already reachable to
//! arrive, then looks: an earlier claim than its own (by claim time, then zenoh id, an
//! order every host computes alike) wins, so of two hosts started at the same moment exactly
//! one stays. A token whose host does not say who it is counts as earlier: the rig is not
//! taken on a guess. Hosts that cannot reach each other (no shared router) do not conflict on
//! the network either: a client reaches one of them, and a client that reaches two refuses
//! both ([`super::DeviceLink::connect`]).

use std::time::Duration;

use zenoh::{Session, Wait, liveliness::LivelinessToken, query::Queryable, sample::SampleKind};

use super::{
    host_side::identity,
    keys::RigKeys,
    messages::{HostClaimMsg, decode, encode, unix_ns},
};

/// How long a claiming host waits for the tokens of hosts already serving the rig.
pub const SETTLE: Duration = Duration::from_millis(300);
/// How long an earlier host has to say who it is.
const ANSWER: Duration = Duration::from_secs(2);

/// This host's claim on its rig; dropping it gives the rig up.
pub struct RigClaim {
    _token: LivelinessToken,
    _queryable: Queryable<()>,
    _watch: zenoh::pubsub::Subscriber<()>,
}

/// Claims `keys`'s rig for this session's host, or says which host already serves it.
pub fn claim(session: &Session, keys: &RigKeys) -> Result<RigClaim, String> {
    let zid = session.zid().to_string();
    let own = keys.host(&zid);
    let mine = HostClaimMsg {
        identity: identity(session),
        claimed_unix_ns: unix_ns(),
    };
    let answer = encode(&mine);
    let queryable = session
        .declare_queryable(RigKeys::host_claim(&own))
        .callback(move |query| {
            if let Err(e) = query.reply(query.key_expr().clone(), answer.clone()).wait() {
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
    let others = session
        .liveliness()
        .get(keys.all_hosts())
        .timeout(ANSWER)
        .wait()
        .map_err(|e| e.to_string())?;
    let mut tokens = Vec::new();
    while let Ok(reply) = others.recv() {
        if let Ok(sample) = reply.result() {
            let key = sample.key_expr().to_string();
            if key != own {
                tokens.push(key);
            }
        }
    }
    for token in tokens {
        let theirs = ask_claim(session, &token);
        let earlier = theirs.as_ref().is_none_or(|t| {
            (t.claimed_unix_ns, token.as_str()) < (mine.claimed_unix_ns, own.as_str())
        });
        if earlier {
            let who = theirs
                .map(|c| c.identity)
                .unwrap_or_else(|| format!("a host that does not say who it is ({token})"));
            return Err(format!(
                "rig `{}` is already served by {who}; a rig has one host, so this one opened \
                 no driver (stop the other first)",
                keys.rig()
            ));
        }
    }
    // A host that appears later sees this claim and refuses; say so here too.
    let rig = keys.rig().to_string();
    let watch = session
        .liveliness()
        .declare_subscriber(keys.all_hosts())
        .callback(move |sample| {
            if sample.kind() == SampleKind::Put && sample.key_expr().as_str() != own {
                tracing::warn!(
                    %rig,
                    other = %sample.key_expr(),
                    "another host claims this rig; it should refuse to start"
                );
            }
        })
        .wait()
        .map_err(|e| e.to_string())?;
    Ok(RigClaim {
        _token: token,
        _queryable: queryable,
        _watch: watch,
    })
}

/// What the host with liveliness token `token` says of its claim.
fn ask_claim(session: &Session, token: &str) -> Option<HostClaimMsg> {
    let replies = session
        .get(RigKeys::host_claim(token))
        .timeout(ANSWER)
        .wait()
        .ok()?;
    let reply = replies.recv().ok()?;
    decode(&reply.result().ok()?.payload().to_bytes()).ok()
}
