//! `--secure` across processes, on loopback: a `tendon host` serving the example rig over TLS
//! with user/password authentication and access control, as `tendon secure init` sets it up.
//!
//! - an operator runs a tree that moves the gripper;
//! - an observer sees the devices and their state, presses the e-stop, but cannot move a
//!   device (its command never reaches the host, so it is known to be lost), run a tree or
//!   release the e-stop;
//! - a peer with a wrong password, or without TLS, does not get in;
//! - a config that is not secure is refused before any session opens.

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

mod common;
use common::{host_with, report, temp, tendon};
use tendon::transport::{
    self, DeviceError, DeviceLink, HandClient, RigKeys, SessionOptions,
    api::JointTargets,
    session::{Mode, open},
};

const RIG: &str = "trees/rigs/example_gripper.ron";
const MOVE: &str = "engine/cli/tests/transport/move.ron";

fn file(dir: &Path, name: &str) -> String {
    dir.join(name).display().to_string()
}

/// A client session opened with `config` (checked as secure).
fn client(config: &str) -> Result<zenoh::Session, transport::SessionError> {
    open(&SessionOptions {
        mode: Mode::Network {
            listen: Vec::new(),
            connect: Vec::new(),
        },
        config_file: Some(config.into()),
        router: false,
        secure: true,
    })
}

fn aperture(hand: &HandClient) -> f64 {
    hand.state().unwrap().value.joints.positions[0]
}

#[test]
fn a_secure_host_serves_an_operator_lets_an_observer_watch_but_not_move_and_keeps_strangers_out() {
    let (dir, endpoint) = common::secure_init("lab");
    // Its files: private keys and passwords readable by their owner only.
    use std::os::unix::fs::PermissionsExt;
    for (name, mode) in [
        ("ca-key.pem", 0o600),
        ("users.txt", 0o600),
        ("operator.json5", 0o600),
        ("host.pem", 0o644),
    ] {
        let m = std::fs::metadata(dir.join(name))
            .unwrap()
            .permissions()
            .mode()
            & 0o777;
        assert_eq!(m, mode, "{name}");
    }
    let _host = host_with(
        Path::new(RIG),
        &["--secure", &file(&dir, "host.json5"), "--max-age", "0.2"],
    );

    // The operator runs a tree that closes the gripper on its 4 cm object.
    let path = temp("operator.json");
    let out = tendon()
        .args(["run", MOVE, "--wall-clock", "--max-age", "0.2", "--secure"])
        .arg(file(&dir, "operator.json5"))
        .arg("--report")
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(report(&path)["status"], "Success");

    // The observer sees the devices and reads the gripper's state...
    let listing = tendon()
        .args(["devices", "--secure", &file(&dir, "observer.json5")])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&listing.stdout);
    assert!(text.contains("example_gripper/gripper: hand"), "{text}");
    let session = client(&file(&dir, "observer.json5")).unwrap();
    let keys = RigKeys::new("example_gripper").unwrap();
    let link = DeviceLink::connect(
        &session,
        &keys,
        "gripper",
        0,
        Duration::from_secs(5),
        Some(Duration::from_millis(200)),
    )
    .unwrap()
    .with_ack_patience(Duration::from_secs(1));
    let hand = HandClient::new(Arc::new(link)).unwrap();
    assert!(
        common::eventually(Duration::from_secs(5), Duration::from_millis(10), || {
            hand.state().is_ok()
        }),
        "the observer reads the gripper's state: {:?}",
        hand.state()
    );
    let before = aperture(&hand);
    // ...but its command to open never reaches the host: no ack, so it is known to be lost.
    let id = hand
        .move_to(JointTargets {
            positions: vec![0.08],
            velocities: vec![0.1],
            efforts: vec![10.0],
        })
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    assert!(
        matches!(
            hand.link().ack(id),
            Some(Err(DeviceError::Unacknowledged { .. }))
        ),
        "{:?}",
        hand.link().ack(id)
    );
    assert_eq!(aperture(&hand), before, "the gripper did not move");
    // It cannot run a tree either: the host issues it no origin.
    let out = tendon()
        .args([
            "run",
            MOVE,
            "--wall-clock",
            "--secure",
            &file(&dir, "observer.json5"),
        ])
        .output()
        .unwrap();
    assert!(!out.status.success(), "an observer ran a tree");
    // It may press the e-stop, but not release it; the operator may.
    let stop = tendon()
        .args([
            "stop",
            "--reason",
            "observer",
            "--secure",
            &file(&dir, "observer.json5"),
        ])
        .output()
        .unwrap();
    assert!(
        stop.status.success(),
        "{}",
        String::from_utf8_lossy(&stop.stderr)
    );
    let reset = |who: &str| {
        tendon()
            .args(["reset", "example_gripper", "--secure", &file(&dir, who)])
            .output()
            .unwrap()
    };
    assert!(
        !reset("observer.json5").status.success(),
        "an observer released the e-stop"
    );
    let released = reset("operator.json5");
    assert!(
        released.status.success(),
        "{}",
        String::from_utf8_lossy(&released.stderr)
    );
    drop(hand);
    transport::session::close(&session);

    // A wrong password does not get in, nor does a plain TCP client.
    let stranger_path = common::stranger_config(&dir);
    let out = tendon()
        .args(["devices", "--secure"])
        .arg(&stranger_path)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(!text.contains("gripper"), "a wrong password got in: {text}");
    let plain = endpoint.replace("tls/", "tcp/");
    let out = tendon()
        .args(["devices", "--connect", &plain])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        !text.contains("gripper"),
        "a plain TCP client got in: {text}"
    );
}

#[test]
fn a_config_that_is_not_secure_is_refused_naming_what_it_lacks() {
    let (dir, _) = common::secure_init("refused");
    // A client's config is no host's: it listens nowhere, checks no user, controls no access.
    let out = tendon()
        .args(["host", RIG, "--secure", &file(&dir, "operator.json5")])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    for expected in [
        "is not secure",
        "listens on `tcp/",
        "names no user dictionary",
        "access control is off",
    ] {
        assert!(err.contains(expected), "{expected}: {err}");
    }
    // A client that would connect over plain TCP.
    let out = tendon()
        .args([
            "devices",
            "--secure",
            &file(&dir, "observer.json5"),
            "--connect",
            "tcp/127.0.0.1:7447",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("connects on `tcp/127.0.0.1:7447`, which is not TLS"),
        "{err}"
    );
    // And `secure init` never replaces what is there.
    let again = tendon()
        .args(["secure", "init"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("exists: nothing is replaced"));
}
