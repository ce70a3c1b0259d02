//! `tendon secure init DIR`: everything a lab needs to serve a rig over authenticated,
//! encrypted zenoh links (see `tendon::transport::secure` for what "secure" is checked to
//! mean):
//!
//! - `ca.pem`, `ca-key.pem`: a certificate authority of the lab's own (keep the key offline);
//! - `host.pem`, `host-key.pem`: the host's certificate, for the address clients connect to;
//! - `users.txt`: the host's user dictionary, `operator` and `observer` with random passwords;
//! - `host.json5`: `tendon host RIG --secure DIR/host.json5` — TLS only, users checked, and
//!   access control that denies by default: an operator may do everything, an observer may
//!   watch (state, info, tree status) and press the e-stop, but neither command a device,
//!   run a tree, step a simulation nor release the e-stop;
//! - `operator.json5`, `observer.json5`: the clients' configs (`tendon run TREE --secure
//!   DIR/operator.json5`, `tendon echo 'tendon/**' --secure DIR/observer.json5`).
//!
//! Keys and passwords are written readable by their owner only. Nothing is overwritten.

use std::{
    io::Read,
    path::{Path, PathBuf},
    process::ExitCode,
};

use rcgen::{
    BasicConstraints, CertificateParams, CertifiedIssuer, DnType, IsCa, KeyPair, KeyUsagePurpose,
};

/// `tendon secure ...`.
#[derive(clap::Subcommand)]
pub enum Secure {
    /// Write a certificate authority, the host's certificate, users and the configs of a
    /// host, an operator and an observer into DIR.
    Init {
        /// Where to write them (created if missing; files already there are never replaced).
        dir: PathBuf,
        /// The address clients connect to; the host's certificate is issued for it.
        #[arg(long, default_value = "127.0.0.1")]
        address: String,
        /// The port the host listens on.
        #[arg(long, default_value_t = 7447)]
        port: u16,
    },
}

pub fn run(command: Secure) -> ExitCode {
    match command {
        Secure::Init { dir, address, port } => match init(&dir, &address, port) {
            Ok(written) => {
                println!("wrote {}", written.join(", "));
                let d = dir.display();
                println!("serve a rig:   tendon host RIG --secure {d}/host.json5");
                println!("run a tree:    tendon run TREE --secure {d}/operator.json5");
                println!("watch it:      tendon echo 'tendon/**' --secure {d}/observer.json5");
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        },
    }
}

/// The files of [`init`], in the order written.
const FILES: [&str; 8] = [
    "ca.pem",
    "ca-key.pem",
    "host.pem",
    "host-key.pem",
    "users.txt",
    "host.json5",
    "operator.json5",
    "observer.json5",
];

/// Writes the secure set into `dir` for a host at `address:port`; returns the files written.
pub fn init(dir: &Path, address: &str, port: u16) -> Result<Vec<String>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let dir = dir
        .canonicalize()
        .map_err(|e| format!("{}: {e}", dir.display()))?;
    if let Some(existing) = FILES.iter().find(|f| dir.join(f).exists()) {
        return Err(format!(
            "{} exists: nothing is replaced (choose an empty directory)",
            dir.join(existing).display()
        ));
    }
    let err = |e: rcgen::Error| format!("cannot make the certificates: {e}");
    let mut ca_params = CertificateParams::new(Vec::<String>::new()).map_err(err)?;
    ca_params.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    ca_params
        .distinguished_name
        .push(DnType::CommonName, "tendon rig CA");
    ca_params.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
    let ca_key = KeyPair::generate().map_err(err)?;
    let ca_key_pem = ca_key.serialize_pem();
    let ca = CertifiedIssuer::self_signed(ca_params, ca_key).map_err(err)?;
    let mut host_params = CertificateParams::new(vec![address.to_string()]).map_err(err)?;
    host_params
        .distinguished_name
        .push(DnType::CommonName, "tendon host");
    let host_key = KeyPair::generate().map_err(err)?;
    let host_cert = host_params.signed_by(&host_key, &ca).map_err(err)?;
    let (operator, observer) = (password()?, password()?);
    let path = |name: &str| dir.join(name).display().to_string();
    let endpoint = format!("tls/{address}:{port}");
    let contents = [
        ca.pem(),
        ca_key_pem,
        host_cert.pem(),
        host_key.serialize_pem(),
        format!("operator:{operator}\nobserver:{observer}\n"),
        host_config(&endpoint, &path),
        client_config(&endpoint, &path("ca.pem"), "operator", &operator),
        client_config(&endpoint, &path("ca.pem"), "observer", &observer),
    ];
    let mut written = Vec::new();
    for (name, text) in FILES.iter().zip(contents) {
        let private = !name.ends_with(".pem") || name.ends_with("-key.pem");
        write_new(&dir.join(name), &text, private && *name != "host.json5")?;
        written.push(path(name));
    }
    Ok(written)
}

/// 24 random characters from the kernel's generator.
fn password() -> Result<String, String> {
    let mut bytes = [0u8; 24];
    std::fs::File::open("/dev/urandom")
        .and_then(|mut f| f.read_exact(&mut bytes))
        .map_err(|e| format!("cannot read /dev/urandom for a password: {e}"))?;
    const ALPHABET: &[u8] = b"abcdefghijkmnopqrstuvwxyzABCDEFGHJKLMNPQRSTUVWXYZ23456789";
    Ok(bytes
        .iter()
        .map(|b| ALPHABET[*b as usize % ALPHABET.len()] as char)
        .collect())
}

/// Writes a new file; `private` ones readable by their owner only.
fn write_new(path: &Path, text: &str, private: bool) -> Result<(), String> {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(if private { 0o600 } else { 0o644 })
        .open(path)
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    file.write_all(text.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// What an observer may do: everything but commanding. Rules name zenoh message types; a
/// client's declarations and queries come in (ingress), the host's data goes out (egress).
const OBSERVER_RULES: &str = r#"
      // Declarations both ways, so that each side knows who listens; the host's queryables
      // go out, but nobody else's come in (a queryable of an observer's could capture the
      // e-stop, session and sim queries meant for the host).
      { id: "declare", permission: "allow", flows: ["ingress", "egress"],
        messages: ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query"],
        key_exprs: ["tendon/**"] },
      { id: "answers", permission: "allow", flows: ["egress"],
        messages: ["declare_queryable"],
        key_exprs: ["tendon/**"] },
      // What the host sends: states, acks, statuses, liveliness, query answers.
      { id: "receive", permission: "allow", flows: ["egress"],
        messages: ["put", "delete", "reply", "liveliness_token"],
        key_exprs: ["tendon/**"] },
      // What anyone may ask: devices' info, who serves the rig; and the e-stop, which only
      // ever brings devices to their safe state.
      { id: "ask", permission: "allow", flows: ["ingress"],
        messages: ["query"],
        key_exprs: ["tendon/*/dev/*/info", "tendon/*/host/**", "tendon/*/estop"] },
      { id: "estop", permission: "allow", flows: ["ingress"],
        messages: ["put"],
        key_exprs: ["tendon/*/estop"] },"#;

/// What only an operator may do besides: command devices, run trees (session origins, tree
/// tokens and statuses), step and reset simulations, release the e-stop.
const OPERATOR_RULES: &str = r#"
      { id: "command", permission: "allow", flows: ["ingress"],
        messages: ["put", "delete", "query", "reply", "liveliness_token"],
        key_exprs: ["tendon/**"] },"#;

fn host_config(endpoint: &str, path: &dyn Fn(&str) -> String) -> String {
    format!(
        r#"// tendon host RIG --secure {host}
// TLS links only, users checked against {users}, and access control that denies by
// default. Written by `tendon secure init`.
{{
  mode: "router",
  listen: {{ endpoints: ["{endpoint}"] }},
  scouting: {{ multicast: {{ enabled: false }} }},
  transport: {{
    link: {{
      protocols: ["tls"],
      tls: {{
        listen_certificate: "{cert}",
        listen_private_key: "{key}",
      }},
    }},
    auth: {{ usrpwd: {{ dictionary_file: "{users}" }} }},
  }},
  access_control: {{
    enabled: true,
    default_permission: "deny",
    rules: [{OBSERVER_RULES}{OPERATOR_RULES}
    ],
    subjects: [
      {{ id: "operators", usernames: ["operator"] }},
      {{ id: "observers", usernames: ["observer"] }},
    ],
    policies: [
      {{ rules: ["declare", "answers", "receive", "ask", "estop", "command"], subjects: ["operators"] }},
      {{ rules: ["declare", "answers", "receive", "ask", "estop"], subjects: ["observers"] }},
    ],
  }},
}}
"#,
        host = path("host.json5"),
        cert = path("host.pem"),
        key = path("host-key.pem"),
        users = path("users.txt"),
    )
}

fn client_config(endpoint: &str, ca: &str, user: &str, password: &str) -> String {
    format!(
        r#"// A client of the secure host at {endpoint}, as `{user}`: tendon run/echo/devices/stop
// --secure THIS_FILE. Written by `tendon secure init`; keep it private (it holds a password).
{{
  mode: "client",
  connect: {{ endpoints: ["{endpoint}"] }},
  scouting: {{ multicast: {{ enabled: false }} }},
  transport: {{
    link: {{ tls: {{ root_ca_certificate: "{ca}" }} }},
    auth: {{ usrpwd: {{ user: "{user}", password: "{password}" }} }},
  }},
}}
"#
    )
}
