//! The calibration set shipped for the simulated BH8 fingertip sensor,
//! `trees/calibration/sim_bh8_proximity.ron`, is a recording, not a model: `CollectCalibration`
//! made it on the simulated rig (`trees/calibrate_bh8.ron`, the reference card of
//! `calibration-000`), reading the simulated hand's sensors as any rig reads a hand. Nothing
//! that computes the simulated sensor's response is reachable from the code that fits,
//! records or uses a calibration: the leaves learn the sensor from readings alone.
//!
//! Re-record it after changing the simulated sensor or the BH8 fingertip layout:
//!
//! ```text
//! cargo run --release -- run trees/calibrate_bh8.ron --time-limit 3000
//! ```
//!
//! (`engine/cli/tests/pretouch.rs` checks that a fresh recording on the rig agrees with it.)

use std::path::{Path, PathBuf};

use tendon_behaviors::pretouch::calibration::CalibrationSet;

fn shipped_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../trees/calibration/sim_bh8_proximity.ron")
}

/// What computes the simulated sensor's response (plugins/sim/src/sensors/proximity.rs and
/// its callers in the sim): none of it may be named outside the simulator.
const SENSOR_MODEL: [&str; 6] = [
    "proximity_reading",
    "ideal_counts",
    "read_pair",
    "SensorInstance",
    "proximity::Pair",
    "proximity::Surface",
];

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if path.is_dir() {
            if name != "target" && !name.starts_with('.') {
                sources(&path, out);
            }
        } else if name.ends_with(".rs") {
            out.push(path);
        }
    }
}

#[test]
fn no_code_outside_the_simulator_computes_the_simulated_sensor() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut files = Vec::new();
    for dir in ["behaviors", "engine", "plugins/api", "tests"] {
        let d = root.join(dir);
        if d.is_dir() {
            sources(&d, &mut files);
        }
    }
    assert!(files.len() > 50, "only {} files", files.len());
    let mut found = Vec::new();
    for file in &files {
        if file.ends_with("sim_calibration.rs") {
            continue; // this file lists the names
        }
        let text = std::fs::read_to_string(file).unwrap();
        for (n, line) in text.lines().enumerate() {
            for name in SENSOR_MODEL {
                if line.contains(name) {
                    found.push(format!("{}:{}: {name}", file.display(), n + 1));
                }
            }
            // Nor anything else of the sensor's module (its constants, its helpers), but for
            // where a sensor sits behind the pad, which is geometry, not response.
            let module = "sensors::proximity";
            if line.contains(module) && !line.contains("sensors::proximity::INSET")
                || line.contains("tendon_sim::sensors::{") && line.contains("proximity")
            {
                found.push(format!("{}:{}: {module}", file.display(), n + 1));
            }
        }
    }
    assert!(
        found.is_empty(),
        "the simulated sensor's model is used outside the simulator:\n{}",
        found.join("\n")
    );
}

#[test]
fn the_shipped_calibration_is_a_recording_of_the_rig() {
    let text = std::fs::read_to_string(shipped_path()).unwrap();
    assert!(
        text.starts_with("// Calibration set recorded by tendon's CollectCalibration"),
        "{}",
        &text[..200.min(text.len())]
    );
    let set = CalibrationSet::load(&shipped_path()).unwrap();
    assert!(
        set.description.contains("trees/calibrate_bh8.ron"),
        "{}",
        set.description
    );
    // Averages of four 10-bit readings: multiples of 0.25 counts, not a model's values.
    let quarters = set
        .readings
        .iter()
        .flatten()
        .all(|o| (o * 4.0 - (o * 4.0).round()).abs() < 1e-9);
    assert!(quarters, "readings that no average of four ADC reads gives");
}

#[test]
fn the_recorded_response_falls_with_distance_and_tilt_as_in_000_fig_2() {
    let set = CalibrationSet::load(&shipped_path()).unwrap();
    let g = set.grid;
    let node = |a: &tendon_behaviors::pretouch::pose_grid::Axis, v: f64| {
        let i = ((v - a.min) / a.step()).round() as usize;
        assert!((a.value(i) - v).abs() < 1e-9, "{v} is not a node");
        i
    };
    let (j0, k0) = (node(&g.x_rot, 0.0), node(&g.z_rot, 0.0));
    // Parallel: falling over the range (the sensors are inset past the peak), within the
    // noise of four averaged readings.
    for i in 1..g.d.count {
        for s in 0..3 {
            assert!(
                set.at(i, j0, k0)[s] < set.at(i - 1, j0, k0)[s] + 3.0,
                "d #{i} sensor {s}"
            );
        }
    }
    for s in 0..3 {
        assert!(set.at(0, j0, k0)[s] > 20.0 * set.at(g.d.count - 1, j0, k0)[s].max(1.0));
    }
    // The readings carry the tilt: turned 70° at 10 mm from the sensors' centroid, the surface
    // comes much closer to the sensors off the tilt axis, and together they read more.
    let (i, j70) = (node(&g.d, 0.01), node(&g.x_rot, -70f64.to_radians()));
    let sum = |r: &[f64; 3]| r.iter().sum::<f64>();
    assert!(sum(set.at(i, j70, k0)) > 1.3 * sum(set.at(i, j0, k0)));
    assert!(set.peak() > 500.0 && set.peak() < 1023.0, "{}", set.peak());
}
