//! Opening the one zenoh session a process uses.
//!
//! - [`Mode::InProcess`] (the default of `tendon run`): a peer with multicast scouting off,
//!   no listener and no connection — the process opens no socket at all. The tree side and
//!   the driver host share this one session; zenoh delivers a put to the same session's
//!   subscribers synchronously, on the putting thread.
//! - [`Mode::Network`]: listen on and/or connect to the given endpoints
//!   (`tcp/127.0.0.1:7447`, `unixsock-stream/PATH`, ...), still with multicast scouting off
//!   unless a zenoh config file says otherwise.
//!
//! A zenoh JSON5 config file (`--zenoh-config FILE`: a router to connect to, TLS, access
//! control) is the base; tendon then turns multicast scouting off unless the file sets it,
//! and adds the endpoints given on the command line. With `--secure FILE` the result must
//! also pass [`super::secure`]'s check, or no session opens.

use std::path::Path;

use zenoh::{Config, Session, Wait};

/// Why a session could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    #[error("zenoh config {path}: {message}")]
    ConfigFile { path: String, message: String },
    #[error("zenoh endpoint `{endpoint}`: {message}")]
    Endpoint { endpoint: String, message: String },
    #[error("cannot open the zenoh session: {0}")]
    Open(String),
    #[error("zenoh config {path} is not secure: {}", problems.join("; "))]
    Insecure { path: String, problems: Vec<String> },
}

/// Where a session's links go.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Mode {
    /// No sockets: everything in this process.
    #[default]
    InProcess,
    /// Listen on `listen` and connect to `connect` (either may be empty).
    Network {
        listen: Vec<String>,
        connect: Vec<String>,
    },
}

/// How to open a session.
#[derive(Debug, Clone, Default)]
pub struct SessionOptions {
    pub mode: Mode,
    /// A zenoh JSON5 config file to start from.
    pub config_file: Option<std::path::PathBuf>,
    /// Run as a zenoh router: `tendon host` does, so that every process connected to it
    /// (trees, `echo`, `stop`) reaches every other through it. zenoh peers do not forward
    /// traffic between two other peers.
    pub router: bool,
    /// The config file must be secure for this end (see [`super::secure`]): TLS only, users
    /// authenticated, and on a host, access control that denies by default.
    pub secure: bool,
}

fn endpoints_json(endpoints: &[String]) -> Result<String, SessionError> {
    for e in endpoints {
        let Some((proto, addr)) = e.split_once('/') else {
            return Err(SessionError::Endpoint {
                endpoint: e.clone(),
                message: "expected PROTOCOL/ADDRESS, e.g. tcp/127.0.0.1:7447".to_string(),
            });
        };
        if proto.is_empty() || addr.is_empty() || e.contains('"') {
            return Err(SessionError::Endpoint {
                endpoint: e.clone(),
                message: "expected PROTOCOL/ADDRESS, e.g. tcp/127.0.0.1:7447".to_string(),
            });
        }
    }
    serde_json::to_string(endpoints).map_err(|e| SessionError::Open(e.to_string()))
}

/// Builds the zenoh config for `options`.
pub fn config(options: &SessionOptions) -> Result<Config, SessionError> {
    let mut from_file = false;
    let mut c = match &options.config_file {
        Some(path) => {
            from_file = true;
            load_file(path)?
        }
        None => Config::default(),
    };
    let set = |c: &mut Config, key: &str, value: &str| {
        c.insert_json5(key, value)
            .map_err(|e| SessionError::Open(format!("setting {key}: {e}")))
    };
    // Multicast scouting sends UDP to 224.0.0.224: off unless the user's file asks for it.
    let file_sets_scouting = from_file
        && c.get_json("scouting/multicast/enabled")
            .map(|v| v != "null")
            .unwrap_or(false);
    if !file_sets_scouting {
        set(&mut c, "scouting/multicast/enabled", "false")?;
    }
    if options.router {
        set(&mut c, "mode", "\"router\"")?;
    }
    match &options.mode {
        Mode::InProcess => {
            if !from_file && !options.router {
                set(&mut c, "mode", "\"peer\"")?;
            }
            set(&mut c, "listen/endpoints", "[]")?;
            set(&mut c, "connect/endpoints", "[]")?;
        }
        Mode::Network { listen, connect } => {
            // A process that only connects (a tree, `echo`, `stop`) is a zenoh client of the
            // host's router: everything reaches it through the router, and it opens without
            // the peer's scouting wait.
            if !from_file && !options.router && listen.is_empty() && !connect.is_empty() {
                set(&mut c, "mode", "\"client\"")?;
            }
            // The default peer listener is tcp/[::]:0, on every interface: never wanted.
            if !listen.is_empty() || !from_file {
                set(&mut c, "listen/endpoints", &endpoints_json(listen)?)?;
            }
            if !connect.is_empty() {
                set(&mut c, "connect/endpoints", &endpoints_json(connect)?)?;
            }
        }
    }
    if options.secure {
        let path = options
            .config_file
            .as_ref()
            .map_or_else(|| "(none)".to_string(), |p| p.display().to_string());
        let role = match options.router {
            true => super::secure::Role::Host,
            false => super::secure::Role::Client,
        };
        let mut problems = super::secure::problems(&c, role);
        if options.mode == Mode::InProcess && !options.router {
            problems = vec!["a secure session connects to a host; this one goes nowhere".into()];
        }
        if !problems.is_empty() {
            return Err(SessionError::Insecure { path, problems });
        }
    }
    Ok(c)
}

fn load_file(path: &Path) -> Result<Config, SessionError> {
    Config::from_file(path).map_err(|e| SessionError::ConfigFile {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}

/// Opens a session for `options`. Call only from a plain thread (never inside a
/// current-thread tokio runtime), and close it with [`close`] before the process exits.
pub fn open(options: &SessionOptions) -> Result<Session, SessionError> {
    let c = config(options)?;
    zenoh::open(c).wait().map_err(|e| {
        let mut message = without_source_location(&e.to_string());
        if let Mode::Network { listen, connect } = &options.mode
            && listen.is_empty()
            && !connect.is_empty()
        {
            message = format!(
                "{message} (nothing answers at {}: is `tendon host` running there?)",
                connect.join(", ")
            );
        }
        SessionError::Open(message)
    })
}

/// zenoh's error texts end in ` at <source file>:<line>` (several times when nested): what
/// a user needs is the part before.
pub fn without_source_location(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(i) = rest.find(" at /") {
        out.push_str(&rest[..i]);
        // Skip to the end of the location: the next `.`-terminated path:line, or `]`.
        let after = &rest[i + 4..];
        let end = after
            .find(|c: char| c == ']' || c.is_whitespace())
            .unwrap_or(after.len());
        rest = &after[end..];
    }
    out.push_str(rest);
    out.trim_end_matches(['.', ' ']).trim().to_string()
}

/// Closes a session (zenoh's own close timeout bounds the wait).
pub fn close(session: &Session) {
    if let Err(e) = session.close().wait() {
        tracing::warn!("closing the zenoh session: {e}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn source_locations_are_cut_from_zenoh_errors() {
        let e = "Unable to connect to any of [Single(tcp/127.0.0.1:1)]!  at /root/.cargo/registry/src/zenoh-1.10.2/src/net/runtime/orchestrator.rs:447.";
        assert_eq!(
            without_source_location(e),
            "Unable to connect to any of [Single(tcp/127.0.0.1:1)]!"
        );
        assert_eq!(without_source_location("plain"), "plain");
    }

    #[test]
    fn the_default_config_has_no_listener_no_connection_and_no_scouting() {
        let c = config(&SessionOptions::default()).unwrap();
        assert_eq!(c.get_json("listen/endpoints").unwrap(), "[]");
        assert_eq!(c.get_json("connect/endpoints").unwrap(), "[]");
        assert_eq!(c.get_json("scouting/multicast/enabled").unwrap(), "false");
        let bad = config(&SessionOptions {
            mode: Mode::Network {
                listen: vec!["nonsense".into()],
                connect: vec![],
            },
            ..SessionOptions::default()
        });
        assert!(bad.unwrap_err().to_string().contains("PROTOCOL/ADDRESS"));
    }
}
