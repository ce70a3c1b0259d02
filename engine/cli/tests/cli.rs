//! The `tendon` binary, run as a real process.

mod common;
use common::{succeed, temp, tendon};

#[test]
fn check_accepts_the_shipped_trees_and_refuses_a_malformed_one_with_its_location() {
    let ok = tendon()
        .args(["check", "trees/demo.ron", "trees/pick_example.ron"])
        .output()
        .unwrap();
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    assert_eq!(String::from_utf8_lossy(&ok.stdout).lines().count(), 2);
    let bad = tendon()
        .args([
            "check",
            "tests/malformed/13_unknown_kind_with_suggestion.ron",
        ])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(1));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("tests/malformed/13_unknown_kind_with_suggestion.ron:1:24"),
        "{err}"
    );
    assert!(err.contains("did you mean `Sequence`?"), "{err}");
}

#[test]
fn run_reports_json_with_the_required_fields() {
    let report = temp("demo.json");
    let trace = temp("demo.jsonl");
    succeed(
        tendon()
            .args(["run", "trees/demo.ron", "--seed", "7", "--report"])
            .arg(&report)
            .arg("--trace")
            .arg(&trace),
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    for field in [
        "tree",
        "rig",
        "world",
        "seed",
        "status",
        "ticks",
        "sim_time_s",
        "wall_time_s",
        "deadline_misses",
        "blackboard",
        "truth",
    ] {
        assert!(r.get(field).is_some(), "no `{field}` in {r}");
    }
    assert_eq!(r["status"], "Success");
    assert_eq!(r["seed"], 7);
    assert_eq!(r["blackboard"]["lifted"], true);
    let trace = std::fs::read_to_string(&trace).unwrap();
    let lines: Vec<serde_json::Value> = trace
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines[0]["tree"], "DemoPick");
    let last_status = lines.iter().rev().find(|l| l.get("to").is_some()).unwrap();
    assert_eq!(
        (last_status["node"].as_str(), last_status["to"].as_str()),
        (Some("TryCatch"), Some("Success"))
    );
    assert!(
        lines
            .iter()
            .any(|l| l["key"] == "lifted" && l["value"] == true),
        "the trace records blackboard writes"
    );
}

#[test]
fn trials_report_each_run_and_the_totals_and_failed_trials_fail_the_exit_code() {
    let report = temp("trials.json");
    let out = tendon()
        .args(["run", "trees/demo.ron", "--trials", "3", "--report"])
        .arg(&report)
        .output()
        .unwrap();
    assert!(out.status.success());
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(r["trials"].as_array().unwrap().len(), 3);
    assert_eq!(r["trials"][2]["seed"], 2);
    assert_eq!(r["totals"]["success_rate"], 1.0);
    // Trials that time out fail, and so does the process; the totals count them.
    let out = tendon()
        .args([
            "run",
            "trees/demo.ron",
            "--time-limit",
            "1.0",
            "--trials",
            "2",
            "--report",
        ])
        .arg(&report)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stdout).contains("time limit"));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(r["trials"].as_array().unwrap().len(), 2);
    assert_eq!(r["totals"]["success_rate"], 0.0, "{}", r["totals"]);
}

#[test]
fn a_timeout_that_runs_out_gives_the_report_a_reason() {
    let tree = temp("timeout.ron");
    std::fs::write(
        &tree,
        r#"Tendon(trees: {"T": Sequence([Timeout(seconds: 0.2, Wait(name: "slow", seconds: 5.0))])})"#,
    )
    .unwrap();
    let report = temp("timeout.json");
    let out = tendon()
        .arg("run")
        .arg(&tree)
        .arg("--report")
        .arg(&report)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let failures = r["failures"].as_array().unwrap();
    assert_eq!(failures.len(), 1, "{failures:?}");
    assert_eq!(failures[0]["node"], "Timeout");
    let reason = failures[0]["reason"].as_str().unwrap();
    assert!(reason.contains("`slow` was still running"), "{reason}");
    assert!(reason.contains("timeout.ron:1:"), "{reason}");
    assert!(String::from_utf8_lossy(&out.stdout).contains("Timeout failed: timed out"));
}

#[test]
fn nodes_lists_every_kind_with_ports_also_as_json() {
    let out = tendon().args(["nodes", "--json"]).output().unwrap();
    assert!(out.status.success());
    let kinds: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let names: Vec<&str> = kinds
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k["name"].as_str().unwrap())
        .collect();
    // Every kind the product registers, built-ins and leaves.
    let registry = tendon_behaviors::registry();
    let expected: Vec<&str> = registry.kinds().map(|k| k.name).collect();
    assert!(expected.len() >= 40, "{expected:?}");
    assert_eq!(names, expected);
    let timeout = kinds
        .as_array()
        .unwrap()
        .iter()
        .find(|k| k["name"] == "Timeout")
        .unwrap();
    assert_eq!(timeout["ports"][0]["name"], "seconds");
    assert_eq!(timeout["ports"][0]["type"], "float");
    let one = tendon().args(["nodes", "Retry"]).output().unwrap();
    assert!(String::from_utf8_lossy(&one.stdout).contains("attempts"));
    let unknown = tendon().args(["nodes", "Retyr"]).output().unwrap();
    assert_eq!(unknown.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&unknown.stderr).contains("did you mean `Retry`?"));
}

#[test]
fn a_missing_tree_file_is_a_clear_error() {
    let out = tendon()
        .args(["run", "trees/no_such.ron"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cannot read trees/no_such.ron"), "{err}");
}

/// The summary line of a run ("... Success after 141 ticks, 2.800 s on the tree's clock").
fn outcome(out: &std::process::Output) -> String {
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .find(|l| l.contains(" after "))
        .unwrap_or_else(|| panic!("no summary in {text}"));
    // Drop the wall-clock part, which varies.
    line.split(", ").take(2).collect::<Vec<_>>().join(", ")
}

#[test]
fn every_shipped_tree_converts_to_behaviortree_cpp_xml_and_back_unchanged() {
    let mut converted = 0;
    for entry in std::fs::read_dir(common::repo().join("trees")).unwrap() {
        let ron = entry.unwrap().path();
        if ron.extension().is_none_or(|e| e != "ron") {
            continue;
        }
        let name = ron.file_stem().unwrap().to_string_lossy().into_owned();
        let (xml, back, again) = (
            temp(&format!("{name}.xml")),
            temp(&format!("{name}.ron")),
            temp(&format!("{name}.2.xml")),
        );
        succeed(tendon().arg("convert").arg(&ron).arg("-o").arg(&xml));
        succeed(tendon().args(["check"]).arg(&xml));
        succeed(tendon().arg("convert").arg(&xml).arg("-o").arg(&back));
        succeed(
            tendon()
                .arg("convert")
                .arg(&back)
                .args(["--to", "xml", "-o"])
                .arg(&again),
        );
        assert_eq!(
            std::fs::read_to_string(&xml).unwrap(),
            std::fs::read_to_string(&again).unwrap(),
            "{name}: XML → RON → XML changed the tree"
        );
        converted += 1;
    }
    assert!(converted >= 7, "converted {converted} trees");
    // A path a leaf names (relative to its tree file) still names the same file from the
    // converted file's directory.
    let xml = std::fs::read_to_string(temp("pretouch_grasp.xml")).unwrap();
    let calibration = xml
        .split("calibration=\"")
        .nth(1)
        .and_then(|rest| rest.split('"').next())
        .expect("the pre-touch leaves name their calibration");
    let resolved = temp("pretouch_grasp.xml")
        .parent()
        .unwrap()
        .join(calibration);
    assert!(resolved.exists(), "{} does not exist", resolved.display());
    // The demo runs the same from its XML as from its RON.
    let xml = temp("demo.xml");
    succeed(tendon().args(["convert", "trees/demo.ron", "-o"]).arg(&xml));
    let from_ron = succeed(tendon().args(["run", "trees/demo.ron"]));
    let from_xml = succeed(tendon().arg("run").arg(&xml));
    assert_eq!(outcome(&from_ron), outcome(&from_xml));
}

#[test]
fn an_xml_tree_with_errors_is_refused_with_xml_locations() {
    let xml = temp("bad.xml");
    std::fs::write(
        &xml,
        "<root BTCPP_format=\"4\">\n  <BehaviorTree ID=\"Main\">\n    <Sequence>\n      \
         <RetryUntilSuccessful num_attempts=\"many\"><AlwaysSuccess/></RetryUntilSuccessful>\n      \
         <Sequense/>\n    </Sequence>\n  </BehaviorTree>\n</root>\n",
    )
    .unwrap();
    let out = tendon().arg("check").arg(&xml).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.xml:4:43"), "the count is located: {err}");
    assert!(
        err.contains("bad.xml:5:8"),
        "the unknown kind is located: {err}"
    );
    assert!(err.contains("did you mean `Sequence`?"), "{err}");
    std::fs::write(
        &xml,
        "<root><BehaviorTree ID=\"Main\"><Sequence></BehaviorTree></root>",
    )
    .unwrap();
    let out = tendon().arg("check").arg(&xml).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("XML syntax error"), "{err}");
    assert!(err.contains("bad.xml:1:"), "{err}");
}

#[test]
fn nodes_groot_exports_the_models_of_tendon_s_own_kinds() {
    let out = succeed(tendon().args(["nodes", "--groot"]));
    let xml = String::from_utf8_lossy(&out.stdout);
    assert!(xml.contains("<TreeNodesModel>"), "{xml}");
    assert!(xml.contains("<Action ID=\"PreTouchClose\">"), "{xml}");
    assert!(xml.contains("<input_port name=\"hand\""), "{xml}");
    assert!(xml.contains("<Control ID=\"TryCatch\">"), "{xml}");
    assert!(
        !xml.contains("ID=\"Sequence\""),
        "BT.CPP's own kinds are left out"
    );
}

#[test]
fn a_rig_whose_devices_run_in_real_time_is_ticked_on_the_wall_clock_without_being_told() {
    // The example rig's drivers run free in real time; on simulated time the tree would
    // tick through its time limit with the devices standing still.
    let report = temp("real_time.json");
    succeed(
        tendon()
            .args([
                "run",
                "engine/cli/tests/transport/move.ron",
                "--time-limit",
                "20",
                "--report",
            ])
            .arg(&report),
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(r["status"], "Success", "{r}");
    assert!(r["wall_time_s"].as_f64().unwrap() > 0.0, "{r}");
}

#[test]
fn a_second_ctrl_c_still_stops_every_device_before_the_process_exits() {
    // A tree whose halt takes 5 s (its cleanup waits), on the example rig's two real-time
    // devices: the second Ctrl-C comes while the first is still halting the tree.
    let tree = temp("slow_halt.ron");
    std::fs::write(
        &tree,
        format!(
            "Tendon(rig: {:?}, trees: {{\"Main\": TryCatch(catch_on_halt: true, \
             [Wait(seconds: 30.0), Wait(seconds: 5.0)])}})",
            common::repo().join("trees/rigs/example_gripper.ron")
        ),
    )
    .unwrap();
    let run = tendon()
        .args(["run", "--wall-clock"])
        .arg(&tree)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let interrupt = || {
        let sent = std::process::Command::new("kill")
            .args(["-INT", &run.id().to_string()])
            .status()
            .unwrap();
        assert!(sent.success());
    };
    // Up once its device threads run (the handler is installed before the rig starts).
    let threads = || {
        std::fs::read_dir(format!("/proc/{}/task", run.id()))
            .map(|d| d.count())
            .unwrap_or(0)
    };
    let up = std::time::Instant::now();
    while threads() < 6 && up.elapsed() < std::time::Duration::from_secs(60) {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    interrupt();
    std::thread::sleep(std::time::Duration::from_millis(500));
    interrupt();
    let out = run.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("halting the tree"), "{stderr}");
    let stopped = stderr
        .lines()
        .find_map(|l| l.strip_prefix("stopped: "))
        .unwrap_or_else(|| panic!("no device was stopped:\n{stderr}"));
    let mut names: Vec<&str> = stopped.split(", ").collect();
    names.sort();
    assert_eq!(names, ["arm", "gripper"], "{stderr}");
    assert!(!stderr.contains("not stopped"), "{stderr}");
}

#[test]
fn run_refuses_a_file_that_is_not_a_plugin_naming_it_and_the_rig_line() {
    let dir = temp("not-a-plugin");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("libacme_gripper.so"), "not code\n").unwrap();
    let rig = dir.join("rig.ron");
    std::fs::write(
        &rig,
        "(\n    name: \"acme\",\n    devices: [\n        (\n            name: \"gripper\",\n            \
         kind: wrench,\n            plugin: \"acme-gripper\",\n            driver: \"parallel\",\n            \
         rate_hz: 100.0,\n            config: (),\n        ),\n    ],\n)\n",
    )
    .unwrap();
    let out = tendon()
        .args(["run", "trees/demo.ron", "--rig"])
        .arg(&rig)
        .arg("--plugin-dir")
        .arg(&dir)
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{said}");
    assert!(
        said.contains("libacme_gripper.so is not a shared library (no ELF, Mach-O or PE header)")
            && said.contains("rig.ron:5:19: device `gripper`"),
        "{said}"
    );
}

#[test]
fn approach_checks_the_hand_its_driver_describes_and_asks_for_the_reach_of_one_that_does_not() {
    // The example gripper describes no open shape: without `hand_reach`, Approach cannot
    // check its clearance, and says so at build time, before anything moves.
    let tree = temp("approach_gripper.ron");
    std::fs::write(
        &tree,
        format!(
            "Tendon(rig: {:?}, blackboard: {{ \"target\": Pose(frame: \"world\", xyz: (0.3, 0.0, 0.3)) }},\n  \
             trees: {{ \"Main\": Approach(arm: \"arm\", hand: \"gripper\", target: \"{{target}}\", support_height: 0.0) }})\n",
            common::repo().join("trees/rigs/example_gripper.ron").display().to_string()
        ),
    )
    .unwrap();
    let out = tendon().arg("run").arg(&tree).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("hand `gripper` (sim-gripper) does not describe its open shape; give the fingers' reach out of the palm as `hand_reach`"),
        "{err}"
    );
}
