//! What the `tendon` process tests share: the binary, run from the repository root, and a
//! scratch directory per test binary and process.

#![allow(dead_code)] // each test binary uses part of it

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The `tendon` binary under test, run from the repository root.
pub fn tendon() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tendon"));
    c.current_dir(repo());
    c
}

/// The repository root.
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A path named `name` in this test binary's scratch directory (created).
pub fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "tendon-{}-{}",
        env!("CARGO_CRATE_NAME"),
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Runs `cmd` and asserts that it exited successfully, showing its stderr if not.
/// The example rig with a 30 s watchdog on the arm, written to the scratch file `name`: only
/// what a test provokes stops the arm.
#[allow(dead_code)]
pub fn patient_example_rig(name: &str) -> PathBuf {
    let path = temp(name);
    let text = std::fs::read_to_string(repo().join("trees/rigs/example_gripper.ron")).unwrap();
    let arm_limits_end = "                max_tool_acceleration_m_s2: 1.0,\n            ),\n";
    assert!(text.contains(arm_limits_end), "the example rig changed");
    let patient = text.replace(
        arm_limits_end,
        &format!("{arm_limits_end}            watchdog: (command_timeout_s: 30.0),\n"),
    );
    std::fs::write(&path, patient).unwrap();
    path
}

pub fn succeed(cmd: &mut Command) -> Output {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Polls `condition` every `poll` until it holds or `limit` passes; whether it held.
pub fn eventually(limit: Duration, poll: Duration, mut condition: impl FnMut() -> bool) -> bool {
    let deadline = Instant::now() + limit;
    while Instant::now() < deadline {
        if condition() {
            return true;
        }
        std::thread::sleep(poll);
    }
    condition()
}

/// A child process killed when the test ends, however it ends.
pub struct Proc(pub Child);

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// A free TCP port on 127.0.0.1 (bound, read, released).
pub fn free_endpoint() -> String {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    format!("tcp/127.0.0.1:{}", l.local_addr().unwrap().port())
}

/// Starts `tendon host RIG --listen EP --max-age 0.2` and waits for it to serve.
///
/// With `--max-age 0.2`: on this shared 2-core test machine, with other builds running, the
/// device threads of a host at 100–125 Hz are sometimes not scheduled for more than the
/// default 50 ms, and clients then (rightly) refuse the stale reading and fail the run. The
/// process tests are about the transport across processes; the staleness rule itself is
/// tested in `engine/tests/transport.rs`.
pub fn host_of(rig: &Path, endpoint: &str) -> Proc {
    host_with(rig, &["--listen", endpoint, "--max-age", "0.2"])
}

/// `tendon host RIG ARGS...`, once it says it serves.
#[allow(dead_code)]
pub fn host_with(rig: &Path, args: &[&str]) -> Proc {
    let mut child = tendon()
        .arg("host")
        .arg(rig)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let mut line = String::new();
    BufReader::new(stdout).read_line(&mut line).unwrap();
    assert!(line.starts_with("serving rig"), "host said: {line:?}");
    Proc(child)
}

/// A run's JSON report.
pub fn report(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// `tendon secure init` into the fresh scratch directory `name`, for a host on a free port:
/// the directory and the host's TLS endpoint.
pub fn secure_init(name: &str) -> (PathBuf, String) {
    let dir = temp(name);
    let _ = std::fs::remove_dir_all(&dir);
    let port = free_endpoint().rsplit(':').next().unwrap().to_string();
    let out = tendon()
        .args(["secure", "init"])
        .arg(&dir)
        .args(["--port", &port])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (dir, format!("tls/127.0.0.1:{port}"))
}

/// A stranger's config in `dir` (from `secure_init`): the observer's, with a wrong password.
pub fn stranger_config(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(dir.join("observer.json5")).unwrap();
    let password = text
        .split("password: \"")
        .nth(1)
        .and_then(|rest| rest.split('"').next())
        .expect("the observer's config has a password");
    let stranger = dir.join("stranger.json5");
    std::fs::write(&stranger, text.replace(password, "not-the-password")).unwrap();
    stranger
}

/// `trees/calibrate_bh8.ron` on a coarse part of its grid (d every 4 mm, both rotations
/// −30..30° in 10° steps: 539 of the 4095 poses, on the same nodes), saving to `file`,
/// written to the scratch file `name` with its rig and world paths made absolute: the
/// recording the shipped calibration came from, in a test's time, without overwriting it.
pub fn coarse_calibration_tree(name: &str, file: &Path) -> PathBuf {
    let trees = repo().join("trees");
    let mut text = std::fs::read_to_string(trees.join("calibrate_bh8.ron")).unwrap();
    for (from, to) in [
        (
            "\"rigs/".to_string(),
            format!("\"{}/rigs/", trees.display()),
        ),
        (
            "\"worlds/".to_string(),
            format!("\"{}/worlds/", trees.display()),
        ),
        ("distances: 21,".to_string(), "distances: 11,".to_string()),
        (
            "x_rot: [-70.0, 50.0], z_rot: [-70.0, 70.0]".to_string(),
            "x_rot: [-30.0, 30.0], z_rot: [-30.0, 30.0]".to_string(),
        ),
        (
            "file: \"calibration/sim_bh8_proximity.ron\"".to_string(),
            format!("file: \"{}\"", file.display()),
        ),
    ] {
        assert!(
            text.contains(&from),
            "trees/calibrate_bh8.ron has no `{from}`"
        );
        text = text.replace(&from, &to);
    }
    let path = temp(name);
    std::fs::write(&path, text).unwrap();
    path
}
