//! The key-expression schema: every key tendon uses, built in one place and parsed back in
//! one place (for `tendon echo`, which decodes a payload by the key it arrived on).
//!
//! ```text
//! tendon/<rig>/dev/<device>            liveliness token, one per device, held by the host
//! tendon/<rig>/dev/<device>/state      StateMsg, at the device's rate
//! tendon/<rig>/dev/<device>/cmd        CommandMsg, from the tree
//! tendon/<rig>/dev/<device>/ack        AckMsg: the host's verdict on each command
//! tendon/<rig>/dev/<device>/info       queryable: InfoMsg (kind, driver, limits, geometry)
//! tendon/<rig>/tree/<tree>             liveliness token of a running tree
//! tendon/<rig>/tree/<tree>/status      TreeStatusMsg, one per node status transition
//! tendon/<rig>/tree/<tree>/bb/<key>    BlackboardMsg
//! tendon/<rig>/tree/<tree>/failure     FailureMsg: why a device leaf failed
//! tendon/<rig>/sim/reset               queryable: SimResetMsg -> SimReplyMsg
//! tendon/<rig>/sim/step                queryable: SimStepMsg -> SimReplyMsg
//! tendon/<rig>/sim/truth               SimTruthMsg
//! tendon/<rig>/estop                   EstopMsg (a put, or a query answered EstopAckMsg):
//!                                      halts every device of the rig and latches
//! tendon/<rig>/estop/state             EstopStateMsg: the host's latch, on each change
//! tendon/<rig>/reset                   queryable: ResetMsg -> ResetAckMsg, releases the latch
//! ```
//!
//! Names (rig, device, tree) are one key chunk each: letters, digits, `-` and `_` (rig and
//! device names are validated so by the rig loader). Blackboard keys may hold other
//! characters; [`chunk`] maps them to `_`.

use std::fmt;

/// The first chunk of every tendon key.
pub const ROOT: &str = "tendon";

/// Why a name cannot be used as one key chunk.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{0}` cannot be used in a key expression: use letters, digits, `-` and `_` only")]
pub struct BadName(pub String);

/// Checks that `name` is a single, wildcard-free key chunk.
pub fn check_name(name: &str) -> Result<&str, BadName> {
    if !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        Ok(name)
    } else {
        Err(BadName(name.to_string()))
    }
}

/// `name` made into one key chunk: every character outside `[A-Za-z0-9_-]` becomes `_`
/// (blackboard keys like `grip.force` or `a/b`).
pub fn chunk(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() { "_".to_string() } else { s }
}

/// The keys of one rig.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RigKeys {
    rig: String,
}

impl RigKeys {
    pub fn new(rig: &str) -> Result<RigKeys, BadName> {
        Ok(RigKeys {
            rig: check_name(rig)?.to_string(),
        })
    }

    pub fn rig(&self) -> &str {
        &self.rig
    }

    /// The liveliness token of a device.
    pub fn device(&self, device: &str) -> String {
        format!("{ROOT}/{}/dev/{device}", self.rig)
    }
    pub fn state(&self, device: &str) -> String {
        format!("{ROOT}/{}/dev/{device}/state", self.rig)
    }
    pub fn cmd(&self, device: &str) -> String {
        format!("{ROOT}/{}/dev/{device}/cmd", self.rig)
    }
    pub fn ack(&self, device: &str) -> String {
        format!("{ROOT}/{}/dev/{device}/ack", self.rig)
    }
    pub fn info(&self, device: &str) -> String {
        format!("{ROOT}/{}/dev/{device}/info", self.rig)
    }
    /// Every device token of the rig (a liveliness subscription).
    pub fn all_devices(&self) -> String {
        format!("{ROOT}/{}/dev/*", self.rig)
    }
    /// The liveliness token of a running tree.
    pub fn tree(&self, tree: &str) -> String {
        format!("{ROOT}/{}/tree/{}", self.rig, chunk(tree))
    }
    pub fn all_trees(&self) -> String {
        format!("{ROOT}/{}/tree/*", self.rig)
    }
    pub fn tree_status(&self, tree: &str) -> String {
        format!("{ROOT}/{}/tree/{}/status", self.rig, chunk(tree))
    }
    pub fn tree_failure(&self, tree: &str) -> String {
        format!("{ROOT}/{}/tree/{}/failure", self.rig, chunk(tree))
    }
    pub fn blackboard(&self, tree: &str, key: &str) -> String {
        format!("{ROOT}/{}/tree/{}/bb/{}", self.rig, chunk(tree), chunk(key))
    }
    pub fn sim_reset(&self) -> String {
        format!("{ROOT}/{}/sim/reset", self.rig)
    }
    pub fn sim_step(&self) -> String {
        format!("{ROOT}/{}/sim/step", self.rig)
    }
    pub fn sim_truth(&self) -> String {
        format!("{ROOT}/{}/sim/truth", self.rig)
    }
    pub fn estop(&self) -> String {
        format!("{ROOT}/{}/estop", self.rig)
    }
    pub fn estop_state(&self) -> String {
        format!("{ROOT}/{}/estop/state", self.rig)
    }
    pub fn reset(&self) -> String {
        format!("{ROOT}/{}/reset", self.rig)
    }
    /// The queryable that issues a run the origin its commands carry.
    pub fn session(&self) -> String {
        format!("{ROOT}/{}/session", self.rig)
    }
    /// The liveliness token of the host serving the rig, by its zenoh id.
    pub fn host(&self, zid: &str) -> String {
        format!("{ROOT}/{}/host/{}", self.rig, chunk(zid))
    }
    /// Every host token of the rig.
    pub fn all_hosts(&self) -> String {
        format!("{ROOT}/{}/host/*", self.rig)
    }
    /// The queryable where the host with token `token` says who it is.
    pub fn host_claim(token: &str) -> String {
        format!("{token}/claim")
    }
}

/// What a concrete key names, and so which message type its payload holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Topic {
    DeviceToken {
        rig: String,
        device: String,
    },
    State {
        rig: String,
        device: String,
    },
    Command {
        rig: String,
        device: String,
    },
    Ack {
        rig: String,
        device: String,
    },
    Info {
        rig: String,
        device: String,
    },
    TreeToken {
        rig: String,
        tree: String,
    },
    TreeStatus {
        rig: String,
        tree: String,
    },
    TreeFailure {
        rig: String,
        tree: String,
    },
    Blackboard {
        rig: String,
        tree: String,
        key: String,
    },
    SimReset {
        rig: String,
    },
    SimStep {
        rig: String,
    },
    SimTruth {
        rig: String,
    },
    Estop {
        rig: String,
    },
    EstopState {
        rig: String,
    },
    HostToken {
        rig: String,
        zid: String,
    },
    HostClaim {
        rig: String,
        zid: String,
    },
}

impl Topic {
    /// Parses a concrete tendon key; `None` for anything outside the schema.
    pub fn parse(key: &str) -> Option<Topic> {
        let parts: Vec<&str> = key.split('/').collect();
        let s = |i: usize| parts[i].to_string();
        match parts.as_slice() {
            [ROOT, _, "dev", _] => Some(Topic::DeviceToken {
                rig: s(1),
                device: s(3),
            }),
            [ROOT, _, "dev", _, leaf] => {
                let (rig, device) = (s(1), s(3));
                match *leaf {
                    "state" => Some(Topic::State { rig, device }),
                    "cmd" => Some(Topic::Command { rig, device }),
                    "ack" => Some(Topic::Ack { rig, device }),
                    "info" => Some(Topic::Info { rig, device }),
                    _ => None,
                }
            }
            [ROOT, _, "tree", _] => Some(Topic::TreeToken {
                rig: s(1),
                tree: s(3),
            }),
            [ROOT, _, "tree", _, "status"] => Some(Topic::TreeStatus {
                rig: s(1),
                tree: s(3),
            }),
            [ROOT, _, "tree", _, "failure"] => Some(Topic::TreeFailure {
                rig: s(1),
                tree: s(3),
            }),
            [ROOT, _, "tree", _, "bb", _] => Some(Topic::Blackboard {
                rig: s(1),
                tree: s(3),
                key: s(5),
            }),
            [ROOT, _, "sim", "reset"] => Some(Topic::SimReset { rig: s(1) }),
            [ROOT, _, "sim", "step"] => Some(Topic::SimStep { rig: s(1) }),
            [ROOT, _, "sim", "truth"] => Some(Topic::SimTruth { rig: s(1) }),
            [ROOT, _, "estop"] => Some(Topic::Estop { rig: s(1) }),
            [ROOT, _, "estop", "state"] => Some(Topic::EstopState { rig: s(1) }),
            [ROOT, _, "host", _] => Some(Topic::HostToken {
                rig: s(1),
                zid: s(3),
            }),
            [ROOT, _, "host", _, "claim"] => Some(Topic::HostClaim {
                rig: s(1),
                zid: s(3),
            }),
            _ => None,
        }
    }
}

impl fmt::Display for Topic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = match self {
            Topic::DeviceToken { .. } => "device token",
            Topic::State { .. } => "device state",
            Topic::Command { .. } => "device command",
            Topic::Ack { .. } => "command ack",
            Topic::Info { .. } => "device info",
            Topic::TreeToken { .. } => "tree token",
            Topic::TreeStatus { .. } => "tree status",
            Topic::TreeFailure { .. } => "tree failure",
            Topic::Blackboard { .. } => "blackboard value",
            Topic::SimReset { .. } => "sim reset",
            Topic::SimStep { .. } => "sim step",
            Topic::SimTruth { .. } => "sim truth",
            Topic::Estop { .. } => "e-stop",
            Topic::EstopState { .. } => "e-stop latch",
            Topic::HostToken { .. } => "host token",
            Topic::HostClaim { .. } => "host claim",
        };
        f.write_str(name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_built_key_parses_back_to_its_topic() {
        let k = RigKeys::new("lab").unwrap();
        let dev = |device: &str| ("lab".to_string(), device.to_string());
        assert_eq!(
            Topic::parse(&k.state("arm")),
            Some(Topic::State {
                rig: dev("arm").0,
                device: dev("arm").1
            })
        );
        assert!(matches!(
            Topic::parse(&k.cmd("hand")),
            Some(Topic::Command { .. })
        ));
        assert!(matches!(
            Topic::parse(&k.ack("hand")),
            Some(Topic::Ack { .. })
        ));
        assert!(matches!(
            Topic::parse(&k.info("hand")),
            Some(Topic::Info { .. })
        ));
        assert!(matches!(
            Topic::parse(&k.device("hand")),
            Some(Topic::DeviceToken { .. })
        ));
        assert!(matches!(
            Topic::parse(&k.tree_status("Pick")),
            Some(Topic::TreeStatus { .. })
        ));
        assert_eq!(
            Topic::parse(&k.blackboard("Pick", "grip.force")),
            Some(Topic::Blackboard {
                rig: "lab".into(),
                tree: "Pick".into(),
                key: "grip_force".into()
            })
        );
        assert!(matches!(
            Topic::parse(&k.estop()),
            Some(Topic::Estop { .. })
        ));
        assert!(matches!(
            Topic::parse(&k.estop_state()),
            Some(Topic::EstopState { .. })
        ));
        assert!(matches!(
            Topic::parse(&k.sim_step()),
            Some(Topic::SimStep { .. })
        ));
        assert_eq!(Topic::parse("tendon/lab/dev/arm/bogus"), None);
        assert_eq!(Topic::parse("other/thing"), None);
    }

    #[test]
    fn names_with_wildcards_or_slashes_are_refused() {
        assert!(RigKeys::new("lab-1_a").is_ok());
        for bad in ["", "a/b", "*", "a$", "x?y", "**"] {
            assert!(RigKeys::new(bad).is_err(), "{bad}");
        }
        assert_eq!(chunk("a/b.c"), "a_b_c");
    }
}
