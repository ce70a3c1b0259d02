//! The transport across processes: `tendon host` and `tendon run --connect` as two real
//! processes talking over TCP on 127.0.0.1 (a free port per test; multicast scouting off).
//!
//! - the same scripted tree gives the same result in one process and split, run after run;
//! - killing the host mid-run fails the tree on liveliness loss, within 100 ms of it;
//! - killing the tree mid-motion makes the host stop the motion;
//! - `tendon stop` halts every device and the tree; `echo` and `devices` show the rig.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{Proc, free_endpoint, host_of, report, temp, tendon};

const RIG: &str = "trees/rigs/example_gripper.ron";
const MOVE: &str = "engine/cli/tests/transport/move.ron";
const SLOW: &str = "engine/cli/tests/transport/slow_move.ron";
const OUT_OF_BOX: &str = "engine/cli/tests/transport/out_of_box.ron";

/// The tests of this file run one at a time: each starts a host and a tree at device rates,
/// and on a 2-core machine several at once starve the device loops into stale readings
/// (which the clients then rightly refuse).
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Under `cargo nextest` each test is its own process, so the mutex alone does not keep them
/// apart: `.config/nextest.toml` puts this file's tests in a test group of one thread.
fn serial() -> std::sync::MutexGuard<'static, ()> {
    let guard = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    build_plugins_once();
    guard
}

/// Builds the plugins the test rigs load before any `tendon` process starts: on a fresh
/// checkout the first `tendon run` would otherwise build them itself, and a test waiting for
/// the run to come up would time out on the build.
fn build_plugins_once() {
    static BUILT: std::sync::OnceLock<()> = std::sync::OnceLock::new();
    BUILT.get_or_init(|| {
        let build = tendon::host::WorkspaceBuild::detect().expect("tests run under cargo");
        build
            .build_plugins(&["tendon-plugin-example", "tendon-sim-plugin"])
            .unwrap_or_else(|e| panic!("{e}"));
    });
}

/// `tendon host` of the example rig on `endpoint` (see [`common::host_of`]).
fn host(endpoint: &str) -> Proc {
    host_of(Path::new(RIG), endpoint)
}

/// `tendon run TREE` against the host at `ep`, to its end (`--max-age 0.2`: see [`common::host_of`]).
fn run_against(tree: &str, ep: &str) -> std::process::Output {
    tendon()
        .args([
            "run",
            tree,
            "--wall-clock",
            "--connect",
            ep,
            "--max-age",
            "0.2",
        ])
        .output()
        .unwrap()
}

/// What must be identical between runs: status, blackboard (rounded to 1 µm / 1 µrad), and
/// the failures.
fn outcome(r: &serde_json::Value) -> String {
    let bb: Vec<String> = r["blackboard"]
        .as_object()
        .unwrap()
        .iter()
        .map(|(k, v)| {
            let vals: Vec<String> = v
                .as_array()
                .unwrap()
                .iter()
                .map(|x| format!("{:.6}", x.as_f64().unwrap()))
                .collect();
            format!("{k}={}", vals.join(","))
        })
        .collect();
    format!("{} | {} | {}", r["status"], bb.join(" "), r["failures"])
}

#[test]
fn the_same_tree_gives_the_same_result_in_one_process_and_split_run_after_run() {
    let _serial = serial();
    let one = temp("one.json");
    let out = tendon()
        // --max-age 0.2 as the split runs get from their host (see `host`).
        .args(["run", MOVE, "--wall-clock", "--max-age", "0.2", "--report"])
        .arg(&one)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let expected = outcome(&report(&one));
    assert!(expected.contains("closed=0.040000"), "{expected}");

    let ep = free_endpoint();
    let _host = host(&ep);
    for run in 0..2 {
        let split = temp(&format!("split{run}.json"));
        let out = tendon()
            .args(["run", MOVE, "--wall-clock", "--connect", &ep, "--report"])
            .arg(&split)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "split run {run}: {}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(outcome(&report(&split)), expected, "split run {run}");
    }
}

/// The ms figure in "lost its liveliness 3.2 ms ago".
fn lost_ms(reason: &str) -> Option<f64> {
    let rest = reason.split("lost its liveliness ").nth(1)?;
    rest.split(" ms ago").next()?.trim().parse().ok()
}

#[test]
fn killing_the_host_mid_run_fails_the_tree_on_liveliness_loss_within_100_ms() {
    let _serial = serial();
    let ep = free_endpoint();
    let mut host = host(&ep);
    let path = temp("killed_host.json");
    let mut tree = Proc(
        tendon()
            .args(["run", SLOW, "--wall-clock", "--connect", &ep, "--report"])
            .arg(&path)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    std::thread::sleep(Duration::from_millis(1500));
    if let Some(status) = tree.0.try_wait().unwrap() {
        let mut out = String::new();
        use std::io::Read;
        tree.0
            .stdout
            .take()
            .unwrap()
            .read_to_string(&mut out)
            .unwrap();
        panic!("the slow move ended early ({status}): {out}");
    }
    let killed = Instant::now();
    host.0.kill().unwrap(); // SIGKILL: no goodbye, the socket just closes
    let status = tree.0.wait().unwrap();
    let exit_after = killed.elapsed();
    assert!(!status.success());
    let r = report(&path);
    assert_eq!(r["status"], "Failure");
    let reason = r["failures"][0]["reason"].as_str().unwrap().to_string();
    assert!(
        reason.contains("device `arm` lost its liveliness") && reason.contains("host is gone"),
        "{reason}"
    );
    let ms = lost_ms(&reason).unwrap_or_else(|| panic!("no figure in {reason:?}"));
    eprintln!(
        "liveliness loss -> leaf failure: {ms} ms; SIGKILL of the host -> tree process exit: \
         {:.1} ms",
        exit_after.as_secs_f64() * 1e3
    );
    assert!(
        ms < 100.0,
        "the tree failed {ms} ms after the liveliness loss"
    );
}

/// `tendon devices --connect EP` output.
fn devices(ep: &str) -> String {
    let out = tendon()
        .args(["devices", "--connect", ep, "--timeout", "1"])
        .output()
        .unwrap();
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn arm_line(listing: &str) -> String {
    listing
        .lines()
        .find(|l| l.starts_with("example_gripper/arm:"))
        .unwrap_or_default()
        .to_string()
}

/// Polls until `f` holds, for at most `limit`.
fn eventually(limit: Duration, f: impl FnMut() -> bool) -> bool {
    common::eventually(limit, Duration::from_millis(50), f)
}

/// One `state` message of the arm, as `tendon echo` prints it.
fn arm_state(ep: &str) -> String {
    let out = tendon()
        .args([
            "echo",
            "tendon/example_gripper/dev/arm/state",
            "--connect",
            ep,
            "--count",
            "1",
            "--timeout",
            "3",
        ])
        .output()
        .unwrap();
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn killing_the_tree_mid_motion_makes_the_host_stop_the_motion() {
    let _serial = serial();
    let ep = free_endpoint();
    // The example rig with a 30 s watchdog: only the tree's lost liveliness can stop the arm
    // within this test's 3 s.
    let rig = common::patient_example_rig("patient_rig.ron");
    let _host = host_of(&rig, &ep);
    let mut tree = Proc(
        tendon()
            .args(["run", SLOW, "--wall-clock", "--connect", &ep])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    assert!(
        eventually(Duration::from_secs(5), || arm_state(&ep)
            .contains("\"moving\":true")),
        "the arm should be moving: {}",
        arm_state(&ep)
    );
    tree.0.kill().unwrap();
    let _ = tree.0.wait();
    let mut listing = String::new();
    assert!(
        eventually(Duration::from_secs(3), || {
            listing = devices(&ep);
            arm_line(&listing).contains("safe-stopped")
        }),
        "the arm should be safe-stopped: {listing}"
    );
    let line = arm_line(&listing);
    assert!(line.contains("tree `SlowMove` is gone"), "{line}");
    assert!(
        eventually(Duration::from_secs(2), || arm_state(&ep)
            .contains("\"moving\":false")),
        "the arm should be at rest: {}",
        arm_state(&ep)
    );
}

#[test]
fn stop_halts_every_device_and_the_tree_and_echo_and_devices_show_the_rig() {
    let _serial = serial();
    let ep = free_endpoint();
    let _host = host(&ep);
    let listing = devices(&ep);
    assert!(
        listing.contains("example_gripper/gripper: hand sim-gripper")
            && listing.contains("example_gripper/arm: arm"),
        "{listing}"
    );
    // echo decodes live traffic.
    let out = tendon()
        .args([
            "echo",
            "tendon/**",
            "--connect",
            &ep,
            "--count",
            "5",
            "--timeout",
            "5",
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("/state {\"health\":"), "{text}");
    assert!(!text.contains("cannot decode"), "{text}");

    let path = temp("estop.json");
    let mut tree = Proc(
        tendon()
            .args(["run", SLOW, "--wall-clock", "--connect", &ep, "--report"])
            .arg(&path)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    assert!(
        eventually(Duration::from_secs(5), || arm_state(&ep)
            .contains("\"moving\":true")),
        "the arm should be moving"
    );
    let out = tendon()
        .args(["stop", "--connect", &ep, "--reason", "operator test"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        said.contains("e-stop of rig `example_gripper` acknowledged by tendon (pid ")
            && said.contains("halted gripper, arm")
            && said.contains("latched until `tendon reset example_gripper`"),
        "{said}"
    );
    let status = tree.0.wait().unwrap();
    assert!(!status.success(), "an e-stopped run does not succeed");
    let r = report(&path);
    assert!(
        r["estop"]
            .as_str()
            .unwrap_or_default()
            .contains("operator test"),
        "{r}"
    );
    let mut listing = String::new();
    assert!(
        eventually(Duration::from_secs(3), || {
            listing = devices(&ep);
            arm_line(&listing).contains("safe-stopped")
        }),
        "{listing}"
    );
    // Latched: a new run may not command the rig either, until `tendon reset`.
    let refused = run_against(MOVE, &ep);
    let why = String::from_utf8_lossy(&refused.stdout);
    assert!(!refused.status.success(), "{why}");
    assert!(
        why.contains("e-stopped until `tendon reset example_gripper`"),
        "{why}"
    );
    let reset = tendon()
        .args(["reset", "example_gripper", "--connect", &ep])
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&reset.stdout);
    assert!(reset.status.success(), "{said}");
    assert!(
        said.contains("rig `example_gripper` released by tendon (pid ")
            && said.contains("operator test"),
        "{said}"
    );
    let again = run_against(MOVE, &ep);
    assert!(
        again.status.success(),
        "a run after the reset: {}",
        String::from_utf8_lossy(&again.stdout)
    );
}

/// Runs `tendon echo KEY --connect EP` in the background while `run` runs, then returns
/// what it printed.
fn echo_during(ep: &str, key: &str, run: impl FnOnce()) -> String {
    let child = tendon()
        .args(["echo", key, "--connect", ep, "--timeout", "20"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut echo = Proc(child);
    // No readiness signal from echo's subscription: give it time to be declared.
    std::thread::sleep(Duration::from_millis(700));
    run();
    std::thread::sleep(Duration::from_millis(300));
    let _ = echo.0.kill();
    let mut out = String::new();
    use std::io::Read;
    echo.0
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut out)
        .unwrap();
    out
}

#[test]
fn a_running_tree_publishes_its_status_and_blackboard_in_one_process_and_split() {
    let _serial = serial();
    // One process, with a listener so that echo can watch it: the slow move runs, echo
    // attaches, Ctrl-C halts the tree, whose transitions and blackboard echo then shows.
    let ep = free_endpoint();
    let mut run = Proc(
        tendon()
            // --max-age 0.2: see `host` (this machine's scheduling stalls).
            .args([
                "run",
                SLOW,
                "--wall-clock",
                "--listen",
                &ep,
                "--max-age",
                "0.2",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    assert!(
        eventually(Duration::from_secs(10), || devices(&ep)
            .contains("example_gripper/arm")),
        "the one-process run should serve its devices on {ep}"
    );
    let seen = echo_during(&ep, "tendon/example_gripper/tree/**", || {
        let pid = run.0.id().to_string();
        let killed = Command::new("kill").args(["-INT", &pid]).status().unwrap();
        assert!(killed.success());
        let _ = run.0.wait();
    });
    assert!(
        seen.contains("tendon/example_gripper/tree/SlowMove/status {\"tree\":\"SlowMove\"")
            && seen.contains("\"path\":\"slow\",\"from\":\"Running\",\"to\":\"Idle\"")
            && seen.contains("<liveliness: gone>"),
        "{seen}"
    );
    // Split: the tree's messages reach echo through the host's router.
    let ep = free_endpoint();
    let _host = host(&ep);
    let seen = echo_during(&ep, "tendon/example_gripper/tree/**", || {
        let out = tendon()
            .args(["run", MOVE, "--wall-clock", "--connect", &ep])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stdout)
        );
    });
    assert!(
        seen.contains("tree/Move/status {")
            && seen.contains("\"path\":\"Sequence/close\"")
            && seen.contains("tree/Move/bb/closed {"),
        "{seen}"
    );
    assert!(!seen.contains("cannot decode"), "{seen}");
}

/// The process's open sockets and its thread count, from /proc.
#[cfg(target_os = "linux")]
fn sockets_and_threads(pid: u32) -> (usize, usize) {
    let sockets = std::fs::read_dir(format!("/proc/{pid}/fd"))
        .map(|d| {
            d.filter_map(|e| e.ok())
                .filter(|e| {
                    std::fs::read_link(e.path())
                        .map(|t| t.to_string_lossy().starts_with("socket:"))
                        .unwrap_or(false)
                })
                .count()
        })
        .unwrap_or(0);
    let threads = std::fs::read_dir(format!("/proc/{pid}/task"))
        .map(|d| d.count())
        .unwrap_or(0);
    (sockets, threads)
}

/// The inodes of the sockets in /proc's table `table` (`net/unix`, `net/tcp`, ...) as seen by
/// process `pid`.
#[cfg(target_os = "linux")]
fn socket_inodes(pid: u32, table: &str, column: usize) -> Vec<String> {
    std::fs::read_to_string(format!("/proc/{pid}/{table}"))
        .unwrap_or_default()
        .lines()
        .skip(1)
        .filter_map(|line| line.split_whitespace().nth(column).map(str::to_string))
        .collect()
}

/// The inodes of the process's open sockets.
#[cfg(target_os = "linux")]
fn open_socket_inodes(pid: u32) -> Vec<String> {
    std::fs::read_dir(format!("/proc/{pid}/fd"))
        .map(|d| {
            d.filter_map(|e| e.ok())
                .filter_map(|e| {
                    let target = std::fs::read_link(e.path()).ok()?;
                    let target = target.to_string_lossy();
                    Some(
                        target
                            .strip_prefix("socket:[")?
                            .strip_suffix(']')?
                            .to_string(),
                    )
                })
                .collect()
        })
        .unwrap_or_default()
}

/// A default one-process run opens no network socket at all: only a Unix-domain socket, in a
/// directory only its user may enter, and `tendon stop` from another process stops it
/// through that socket.
#[cfg(target_os = "linux")]
#[test]
fn a_default_run_listens_only_on_a_private_local_socket_and_tendon_stop_reaches_it() {
    use std::os::unix::fs::PermissionsExt;
    let _serial = serial();
    // A runtime directory of this test's own: a stop without --rig must not reach the runs of
    // other tests.
    let runtime = std::env::temp_dir().join(format!("tendon-xdg-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&runtime);
    std::fs::create_dir_all(&runtime).unwrap();
    let path = temp("local-stop.json");
    let mut run = Proc(
        tendon()
            .args(["run", SLOW, "--wall-clock", "--max-age", "0.2", "--report"])
            .arg(&path)
            .env("XDG_RUNTIME_DIR", &runtime)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let pid = run.0.id();
    let dir = runtime.join("tendon");
    let socket = dir.join(format!("example_gripper.{pid}.0.sock"));
    assert!(
        eventually(Duration::from_secs(10), || socket.exists()
            && sockets_and_threads(pid).1 >= 6),
        "the run should be up and listening at {}",
        socket.display()
    );
    let mode = std::fs::metadata(&dir).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o700, "the socket directory is private");
    std::thread::sleep(Duration::from_millis(300));
    assert!(run.0.try_wait().unwrap().is_none(), "still running");
    let open = open_socket_inodes(pid);
    let unix = socket_inodes(pid, "net/unix", 6);
    let network: Vec<String> = ["net/tcp", "net/tcp6", "net/udp", "net/udp6"]
        .iter()
        .flat_map(|t| socket_inodes(pid, t, 9))
        .collect();
    eprintln!("one-process run: {} sockets, all Unix-domain", open.len());
    assert!(!open.is_empty(), "the run listens on its local socket");
    for inode in &open {
        assert!(
            unix.contains(inode) && !network.contains(inode),
            "socket {inode} of a one-process run is not a Unix-domain socket"
        );
    }
    let out = tendon()
        .args(["stop", "--reason", "from another shell", "--timeout", "5"])
        .env("XDG_RUNTIME_DIR", &runtime)
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{said}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        said.contains(&format!(
            "e-stop of rig `example_gripper` acknowledged by tendon (pid {pid}"
        )) && said.contains("halted gripper, arm"),
        "{said}"
    );
    let status = run.0.wait().unwrap();
    assert!(!status.success(), "an e-stopped run does not succeed");
    let r = report(&path);
    assert!(
        r["estop"]
            .as_str()
            .unwrap_or_default()
            .contains("from another shell"),
        "{r}"
    );
    assert!(!socket.exists(), "the socket is removed when the run ends");
    let _ = std::fs::remove_dir_all(&runtime);
}

const SIM_MOVE: &str = "engine/cli/tests/transport/sim_move.ron";

/// What must be identical between lock-step runs of a simulated rig: everything but the wall
/// time — status, ticks, clock time, blackboard, failures and the world's ground truth.
fn sim_outcome(r: &serde_json::Value) -> String {
    format!(
        "{} | {} ticks | {} s | {} | {} | truth {}",
        r["status"], r["ticks"], r["sim_time_s"], r["blackboard"], r["failures"], r["truth"]
    )
}

#[test]
fn a_simulated_rig_runs_the_same_in_lock_step_in_one_process_and_split_run_after_run() {
    let _serial = serial();
    let one = temp("sim_one.json");
    let out = tendon()
        .args(["run", SIM_MOVE, "--seed", "3", "--report"])
        .arg(&one)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let expected = sim_outcome(&report(&one));
    assert!(
        expected.contains("\"objects\"") && expected.contains("arm_at"),
        "the report has the world's truth and the leaf's output: {expected}"
    );
    let ep = free_endpoint();
    let mut child = tendon()
        .args(["host", "trees/rigs/sim_barrett_wam.ron", "--listen", &ep])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    assert!(line.starts_with("serving rig"), "host said: {line:?}");
    let _host = Proc(child);
    // The tree side resets the world (seed 3) over the transport before each run, so the
    // host serves run after run and each is the same as the one-process run.
    for run in 0..2 {
        let split = temp(&format!("sim_split{run}.json"));
        let out = tendon()
            .args(["run", SIM_MOVE, "--seed", "3", "--connect", &ep, "--report"])
            .arg(&split)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "split run {run}: {}",
            String::from_utf8_lossy(&out.stdout)
        );
        assert_eq!(sim_outcome(&report(&split)), expected, "split run {run}");
    }
}

#[test]
fn the_host_refuses_a_command_outside_the_envelope_across_processes_and_the_arm_stays_put() {
    let _serial = serial();
    let ep = free_endpoint();
    let _host = host(&ep);
    let before = arm_state(&ep);
    let out = run_against(OUT_OF_BOX, &ep);
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(!out.status.success(), "{said}");
    assert!(
        said.contains("command outside the safety envelope: tool target [0.4, 0.0, 1.3] is outside the workspace box"),
        "{said}"
    );
    // Refused before the driver saw it: the arm never moved.
    let position = |state: &str| {
        state
            .split("\"positions\":")
            .nth(1)
            .map(|p| p.split(']').next().unwrap_or("").to_string())
    };
    assert!(position(&before).is_some(), "no arm state: {before}");
    assert_eq!(position(&arm_state(&ep)), position(&before), "{before}");
}

#[test]
fn two_hosts_of_one_rig_that_meet_after_starting_leave_one_serving() {
    let _serial = serial();
    let rig = common::repo().join(RIG);
    let (ep_late, ep_early) = (free_endpoint(), free_endpoint());
    // The early host connects to an endpoint nobody listens on yet: it sees no other host,
    // claims the rig and serves (its router keeps trying the connection).
    let early = common::host_with(&rig, &["--listen", &ep_early, "--connect", &ep_late]);
    // The late host listens there: the two meet, and the late one's claim is the later.
    let started = Instant::now();
    let mut late = Proc(
        tendon()
            .arg("host")
            .arg(&rig)
            .args(["--listen", &ep_late])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let status = loop {
        if let Some(status) = late.0.try_wait().unwrap() {
            break status;
        }
        assert!(
            started.elapsed() < Duration::from_secs(20),
            "both hosts still serve the rig"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(!status.success());
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut late.0.stderr.take().unwrap(), &mut stderr).unwrap();
    assert!(
        stderr.contains(&format!("served by tendon (pid {},", early.0.id())),
        "{stderr}"
    );
    // The early host serves on.
    assert!(arm_state(&ep_early).contains("Arm"), "the early host's arm");
}

#[test]
fn every_sample_of_a_7_khz_sensor_reaches_a_client_in_another_process() {
    use std::sync::Arc;
    use tendon::transport::{
        self, DeviceError, DeviceLink, RigKeys, WrenchClient,
        session::{SessionOptions, open},
    };
    let _serial = serial();
    let ep = free_endpoint();
    let _host = host_of(Path::new("trees/rigs/example_ft.ron"), &ep);
    let session = open(&SessionOptions {
        mode: transport::Mode::Network {
            listen: Vec::new(),
            connect: vec![ep.clone()],
        },
        ..SessionOptions::default()
    })
    .unwrap();
    let keys = RigKeys::new("example_ft").unwrap();
    let link = DeviceLink::connect(&session, &keys, "ft", 0, Duration::from_secs(5), None).unwrap();
    assert_eq!(
        link.queue_depth(),
        14000,
        "the rig's queue_depth, stated by the host"
    );
    let ft = WrenchClient::new(Arc::new(link)).unwrap();
    let mut stream = ft.stream();
    let (mut got, mut missed, mut refused) = (Vec::new(), 0, 0);
    let deadline = Instant::now() + Duration::from_secs(20);
    // Two seconds of the stream: 14 000 samples.
    while got.len() < 14_000 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
        match stream.next_batch() {
            Ok(batch) => {
                missed += batch.missed;
                got.extend(batch.samples);
            }
            // A stalled machine (the host's --max-age is 0.2 s): nothing is lost meanwhile.
            Err(DeviceError::Stale { .. } | DeviceError::NoData { .. }) => refused += 1,
            Err(e) => panic!("{e}"),
        }
    }
    assert_eq!(missed, 0, "{refused} reads were refused as stale");
    assert!(got.len() >= 14_000, "only {} samples", got.len());
    let start = got[0].device_sequence;
    for (i, sample) in got.iter().enumerate() {
        assert_eq!(
            sample.device_sequence,
            start + i as u64,
            "every sample, in order"
        );
        assert_eq!(sample.value.force[0], sample.device_sequence as f64 * 1e-3);
    }
    drop(ft);
    transport::session::close(&session);
}
