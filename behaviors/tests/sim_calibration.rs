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

mod common;

use std::path::PathBuf;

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

#[test]
fn no_code_outside_the_simulator_computes_the_simulated_sensor() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let files: Vec<PathBuf> = ["behaviors", "engine", "plugins/api", "tests"]
        .iter()
        .map(|d| root.join(d))
        .filter(|d| d.is_dir())
        .flat_map(|d| common::rust_sources(&d))
        // This file lists the names.
        .filter(|f| !f.ends_with("sim_calibration.rs"))
        .collect();
    assert!(files.len() > 50, "only {} files", files.len());
    let found = common::lines_naming(&files, |line| {
        let mut named: Vec<&'static str> = SENSOR_MODEL
            .into_iter()
            .filter(|n| line.contains(n))
            .collect();
        // Nor anything else of the sensor's module (its constants, its helpers), but for
        // where a sensor sits behind the pad, which is geometry, not response.
        let module = "sensors::proximity";
        if line.contains(module) && !line.contains("sensors::proximity::INSET")
            || line.contains("tendon_sim::sensors::{") && line.contains("proximity")
        {
            named.push(module);
        }
        named
    });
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
