//! README's "Write your first task": the three picks on the simulated rigs lift what they
//! aim at, by the world's ground truth, and README shows the UR5 pick as it is shipped.

mod common;

use common::{repo, succeed, temp, tendon};

/// Each pick, the object it aims at, and the seeds it is run on (placement noise differs).
const PICKS: [(&str, &str); 3] = [
    ("trees/pick_ur5_robotiq.ron", "tomato_soup_can"),
    ("trees/pick_baxter_reflex.ron", "mouse"),
    ("trees/pick_wam_bh8.ron", "black_plastic_box"),
];

#[test]
fn each_first_task_pick_lifts_its_object_and_only_it() {
    for (tree, object) in PICKS {
        for seed in [0, 3] {
            let report = temp(&format!("{object}-{seed}.json"));
            succeed(
                tendon()
                    .args(["run", tree, "--seed", &seed.to_string(), "--report"])
                    .arg(&report),
            );
            let report: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
            assert_eq!(report["status"], "Success", "{tree} seed {seed}");
            let stops = report["watchdog_stops"].as_array().expect("watchdog_stops");
            assert!(stops.is_empty(), "{tree} seed {seed}: {stops:?}");
            let objects = report["truth"]["objects"]
                .as_array()
                .expect("the world's truth");
            for o in objects {
                let name = o["name"].as_str().unwrap();
                let lifted = o["lifted"].as_bool().unwrap();
                if name == object {
                    assert!(lifted, "{tree} seed {seed}: {object} not lifted: {o}");
                    assert!(o["motion"].get("Held").is_some(), "{tree} seed {seed}: {o}");
                    let height = o["height_above_rest"].as_f64().unwrap();
                    assert!(
                        (height - 0.10).abs() < 0.01,
                        "{tree} seed {seed}: lifted {height} m"
                    );
                } else {
                    assert!(
                        !lifted && o["motion"] == "Resting",
                        "{tree} seed {seed}: {name} moved: {o}"
                    );
                }
            }
        }
    }
}

#[test]
fn readme_shows_the_ur5_pick_as_shipped() {
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let file = std::fs::read_to_string(repo().join(PICKS[0].0)).unwrap();
    let tree = &file[file.find("Tendon(").unwrap()..];
    let section = readme
        .split("## Write your first task")
        .nth(1)
        .expect("the section");
    let shown = section
        .split("```ron\n")
        .nth(1)
        .and_then(|s| s.split("```").next())
        .unwrap();
    assert_eq!(shown, tree, "README.md and {} differ", PICKS[0].0);
}

#[test]
fn a_pick_runs_from_any_working_directory() {
    // The tree names its rig relative to itself and the rig its world relative to itself
    // (a `Path` field of the sim driver's config), so no path depends on where tendon runs.
    let elsewhere = temp("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let tree = repo().join(PICKS[2].0).canonicalize().unwrap();
    let out = succeed(tendon().current_dir(&elsewhere).arg("run").arg(&tree));
    let summary = String::from_utf8_lossy(&out.stdout);
    assert!(summary.contains("Pick [seed 0]: Success"), "{summary}");
}
