//! `--secure`: a zenoh config that authenticates and encrypts every link, checked before a
//! session opens, so that a host does not serve a rig over a config that only looks secure.
//!
//! zenoh does the work (see `shared/reference/zenoh.md` §4): TLS links (`tls/host:port`,
//! feature `transport_tls`), user/password authentication on them (`auth_usrpwd`), and access
//! control rules by user name. tendon adds the check below, and `tendon secure init`, which
//! writes a certificate authority, the host's certificate, a user dictionary and configs for a
//! host, an operator (may command) and an observer (may watch, and press the e-stop).
//!
//! A host's config is secure when:
//! - it listens only on `tls/` endpoints, and accepts only TLS links
//!   (`transport/link/protocols: ["tls"]`);
//! - it has its certificate and private key (`transport/link/tls/listen_certificate`,
//!   `listen_private_key`);
//! - it checks users (`transport/auth/usrpwd/dictionary_file`);
//! - access control is on and denies by default (`access_control/enabled: true`,
//!   `default_permission: "deny"`);
//! - multicast scouting stays off.
//!
//! A client's (a run, `echo`, `devices`, `stop`, `reset`) is secure when it is a zenoh client
//! (a peer would also listen, by default on plain TCP), connects only to `tls/` endpoints, verifies the host against a root certificate
//! (`transport/link/tls/root_ca_certificate`, names verified), and presents a user and a
//! password.

use std::path::Path;

use zenoh::Config;

/// Which end of the links a config is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// `tendon host`: a router that listens.
    Host,
    /// A process that connects to a host.
    Client,
}

/// Every reason `config` is not secure for `role`; empty when it is. Files the config names
/// are looked for relative to the working directory, as zenoh opens them.
pub fn problems(config: &Config, role: Role) -> Vec<String> {
    let get = |key: &str| -> serde_json::Value {
        config
            .get_json(key)
            .ok()
            .and_then(|text| serde_json::from_str(&text).ok())
            .unwrap_or(serde_json::Value::Null)
    };
    let text = |key: &str| get(key).as_str().map(str::to_string);
    let mut problems = Vec::new();
    let need_file = |key: &str, what: &str, problems: &mut Vec<String>| match text(key) {
        None => problems.push(format!("it names no {what} (`{key}`)")),
        Some(path) if !Path::new(&path).is_file() => problems.push(format!(
            "its {what} `{path}` (`{key}`) is not a readable file"
        )),
        Some(_) => {}
    };
    if get("scouting/multicast/enabled") == serde_json::Value::Bool(true) {
        problems.push("it turns multicast scouting on".to_string());
    }
    match role {
        Role::Host => {
            tls_only(&get("listen/endpoints"), "listens", &mut problems);
            if get("transport/link/protocols") != serde_json::json!(["tls"]) {
                problems.push(
                    "it accepts links other than TLS (set `transport/link/protocols: [\"tls\"]`)"
                        .to_string(),
                );
            }
            need_file(
                "transport/link/tls/listen_certificate",
                "certificate",
                &mut problems,
            );
            need_file(
                "transport/link/tls/listen_private_key",
                "private key",
                &mut problems,
            );
            need_file(
                "transport/auth/usrpwd/dictionary_file",
                "user dictionary",
                &mut problems,
            );
            if get("access_control/enabled") != serde_json::Value::Bool(true) {
                problems.push("its access control is off (`access_control/enabled`)".to_string());
            }
            if text("access_control/default_permission").as_deref() != Some("deny") {
                problems.push(
                    "its access control does not deny by default \
                     (`access_control/default_permission: \"deny\"`)"
                        .to_string(),
                );
            }
        }
        Role::Client => {
            // A peer would listen too (zenoh's default: plain TCP on every interface).
            if text("mode").as_deref() != Some("client") {
                problems.push(
                    "it is not a zenoh client (`mode: \"client\"`): a peer listens as well"
                        .to_string(),
                );
            }
            tls_only(&get("connect/endpoints"), "connects", &mut problems);
            need_file(
                "transport/link/tls/root_ca_certificate",
                "root certificate",
                &mut problems,
            );
            if get("transport/link/tls/verify_name_on_connect") == serde_json::Value::Bool(false) {
                problems.push(
                    "it does not verify the host's name (`verify_name_on_connect: false`)"
                        .to_string(),
                );
            }
            for field in ["user", "password"] {
                if text(&format!("transport/auth/usrpwd/{field}")).is_none_or(|v| v.is_empty()) {
                    problems.push(format!(
                        "it presents no {field} (`transport/auth/usrpwd/{field}`)"
                    ));
                }
            }
        }
    }
    problems
}

/// Adds a problem unless `endpoints` (a list, or lists by mode) is non-empty and all `tls/`.
fn tls_only(endpoints: &serde_json::Value, verb: &str, problems: &mut Vec<String>) {
    let mut all = Vec::new();
    collect_strings(endpoints, &mut all);
    if all.is_empty() {
        problems.push(format!("it {verb} on no endpoint"));
    }
    for endpoint in all {
        if !endpoint.starts_with("tls/") {
            problems.push(format!(
                "it {verb} on `{endpoint}`, which is not TLS (`tls/…`)"
            ));
        }
    }
}

fn collect_strings(value: &serde_json::Value, out: &mut Vec<String>) {
    match value {
        serde_json::Value::String(s) => out.push(s.clone()),
        serde_json::Value::Array(items) => items.iter().for_each(|v| collect_strings(v, out)),
        serde_json::Value::Object(map) => map.values().for_each(|v| collect_strings(v, out)),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(json5: &str) -> Config {
        Config::from_json5(json5).unwrap()
    }

    #[test]
    fn a_plain_config_is_not_secure_for_either_end_and_says_why() {
        let plain = config(r#"{ listen: { endpoints: ["tcp/127.0.0.1:7447"] } }"#);
        let host = problems(&plain, Role::Host);
        for expected in [
            "listens on `tcp/127.0.0.1:7447`, which is not TLS",
            "accepts links other than TLS",
            "names no certificate",
            "names no private key",
            "names no user dictionary",
            "access control is off",
        ] {
            assert!(
                host.iter().any(|p| p.contains(expected)),
                "{expected}: {host:?}"
            );
        }
        // zenoh denies by default unless told otherwise; a config that allows is refused.
        let allowing =
            config(r#"{ access_control: { enabled: true, default_permission: "allow" } }"#);
        let host = problems(&allowing, Role::Host);
        assert!(
            host.iter().any(|p| p.contains("does not deny by default")),
            "{host:?}"
        );
        let client = problems(&plain, Role::Client);
        for expected in [
            "is not a zenoh client",
            "connects on no endpoint",
            "names no root certificate",
            "presents no user",
            "presents no password",
        ] {
            assert!(
                client.iter().any(|p| p.contains(expected)),
                "{expected}: {client:?}"
            );
        }
    }

    #[test]
    fn a_config_with_every_part_is_secure() {
        let dir = std::env::temp_dir().join(format!("tendon-secure-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = |name: &str| {
            let path = dir.join(name);
            std::fs::write(&path, "x").unwrap();
            path.display().to_string()
        };
        let (cert, key, users, ca) = (file("c.pem"), file("k.pem"), file("u.txt"), file("ca.pem"));
        let host = config(&format!(
            r#"{{
                mode: "router",
                listen: {{ endpoints: ["tls/127.0.0.1:7447"] }},
                transport: {{
                    link: {{ protocols: ["tls"],
                             tls: {{ listen_certificate: "{cert}", listen_private_key: "{key}" }} }},
                    auth: {{ usrpwd: {{ dictionary_file: "{users}" }} }},
                }},
                access_control: {{ enabled: true, default_permission: "deny" }},
            }}"#
        ));
        assert_eq!(problems(&host, Role::Host), Vec::<String>::new());
        let client = config(&format!(
            r#"{{
                mode: "client",
                connect: {{ endpoints: ["tls/127.0.0.1:7447"] }},
                transport: {{
                    link: {{ tls: {{ root_ca_certificate: "{ca}" }} }},
                    auth: {{ usrpwd: {{ user: "operator", password: "p" }} }},
                }},
            }}"#
        ));
        assert_eq!(problems(&client, Role::Client), Vec::<String>::new());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
