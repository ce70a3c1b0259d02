//! The calibration set shipped for the simulated BH8 fingertip sensor,
//! `trees/calibration/sim_bh8_proximity.ron`, and the pre-touch pipeline run on the
//! simulator's own proximity model.
//!
//! The file is what a calibration rig would record (000 §III-A) with the simulated sensor:
//! a flat reference surface (reflectivity 1) placed at every pose of the grid in front of a
//! BH8 fingertip's sensors 1–3, read noise-free (the rig averages many readings) through
//! `tendon_sim::hands::proximity_reading`, the same function the simulated hand uses.
//!
//! Regenerate it after changing the simulated sensor or the BH8 fingertip layout:
//!
//! ```text
//! cargo test -p tendon-behaviors --test sim_calibration -- --ignored regenerate
//! ```

use std::path::PathBuf;

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tendon_behaviors::pretouch::belief::{BeliefFilter, BeliefParams};
use tendon_behaviors::pretouch::calibration::{CalibrationSet, PeakEstimator, Readings};
use tendon_behaviors::pretouch::lwlr::ForwardModel;
use tendon_behaviors::pretouch::pose_grid::{Axis, PoseGrid};
use tendon_behaviors::pretouch::surface_pose::SurfacePose;
use tendon_sim::geometry::{Geometry, Primitive};
use tendon_sim::hands::{Obstacle, ObstacleId, bh8, proximity_reading};
use tendon_sim::sensors::noise::gaussian;
use tendon_sim::sensors::proximity::quantise;

fn shipped_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../trees/calibration/sim_bh8_proximity.ron")
}

/// Readings are stored to 0.01 counts (rounded as `round(o · 100) / 100`, which prints short).
const STORED_RESOLUTION: f64 = 0.01;

/// The calibration grid: d 0–40 mm in 2 mm steps, both rotations −80..80° in 10° steps
/// (17 values, including parallel).
fn calibration_grid() -> PoseGrid {
    let a = 80f64.to_radians();
    PoseGrid::new(
        Axis::new(0.0, 0.040, 21).unwrap(),
        Axis::new(-a, a, 17).unwrap(),
        Axis::new(-a, a, 17).unwrap(),
    )
    .unwrap()
}

/// A BH8 fingertip: the pad frame's pose in the outer link's frame, and sensors 1–3
/// (origin, viewing direction) in the link frame.
struct Fingertip {
    pad_in_link: Isometry3<f64>,
    sensors: [(Point3<f64>, Vector3<f64>); 3],
}

fn fingertip() -> Fingertip {
    let model = bh8::model();
    let mounts = &model.fingers[2].proximity;
    let sensors: [(Point3<f64>, Vector3<f64>); 3] = std::array::from_fn(|i| {
        (
            Point3::from(mounts[i].position),
            mounts[i].direction.normalize(),
        )
    });
    // Pad frame (pretouch::surface_pose): origin at the sensors' centroid on the pad
    // surface (the link's x = FINGER_RADIUS face), +y the viewing direction, +z along the
    // link towards the tip, +x = y × z.
    let centroid = sensors.iter().map(|s| s.0.coords).sum::<Vector3<f64>>() / 3.0;
    let y = sensors
        .iter()
        .map(|s| s.1)
        .sum::<Vector3<f64>>()
        .normalize();
    let z = (Vector3::z() - y * y.dot(&Vector3::z())).normalize();
    let x = y.cross(&z);
    let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    let origin = Vector3::new(bh8::FINGER_RADIUS, centroid.y, centroid.z);
    Fingertip {
        pad_in_link: Isometry3::from_parts(
            Translation3::from(origin),
            UnitQuaternion::from_rotation_matrix(&rot),
        ),
        sensors,
    }
}

/// A 2 cm thick, 40 cm wide plate whose near face is the plane of `s` in the pad frame
/// `pad` (world pose), as an obstacle pose.
fn plate_pose(pad: &Isometry3<f64>, s: &SurfacePose) -> Isometry3<f64> {
    let m = pad.rotation * s.normal();
    let p = pad * s.point();
    let rot = UnitQuaternion::rotation_between(&Vector3::z(), &m).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    });
    Isometry3::from_parts(Translation3::from(p.coords + m * 0.01), rot)
}

fn plate() -> Geometry {
    Geometry::single(Primitive::Cuboid {
        half: Vector3::new(0.2, 0.2, 0.01),
    })
}

/// Noise-free readings of sensors 1–3 on the fingertip whose link frame is `link` (world),
/// facing a plate at `plate_pose` with `reflectivity`.
fn read(
    tip: &Fingertip,
    link: &Isometry3<f64>,
    geometry: &Geometry,
    plate_pose: Isometry3<f64>,
    reflectivity: f64,
) -> Readings {
    let obstacles = [Obstacle {
        id: ObstacleId::Object(0),
        geometry,
        pose: plate_pose,
        stiffness: 1e5,
        reflectivity,
    }];
    tip.sensors.map(|(p, dir)| {
        let origin = link * p;
        let axis = link.rotation * dir;
        proximity_reading(&origin, &axis, &obstacles)
    })
}

/// The calibration set, recorded from the simulated sensor.
fn record() -> CalibrationSet {
    let tip = fingertip();
    let geometry = plate();
    let link = Isometry3::identity();
    let pad = link * tip.pad_in_link;
    CalibrationSet::record(
        "Simulated BH8 fingertip (tendon-sim proximity model, sensors 1-3 of finger F3), \
         reference plate of reflectivity 1, noise-free; readings in counts, poses in the pad \
         frame of tendon_behaviors::pretouch::surface_pose (metres, radians)",
        calibration_grid(),
        |s| {
            read(&tip, &link, &geometry, plate_pose(&pad, s), 1.0)
                .map(|o| (o / STORED_RESOLUTION).round() / (1.0 / STORED_RESOLUTION))
        },
    )
    .expect("the simulated sensor sees the reference plate")
}

#[test]
#[ignore = "writes trees/calibration/sim_bh8_proximity.ron; run to regenerate it"]
fn regenerate() {
    let set = record();
    set.save(
        &shipped_path(),
        "Calibration set of the simulated BH8 fingertip proximity sensor (seed 000 §III-A).\n\
         Generated by behaviors/tests/sim_calibration.rs; regenerate with\n\
         cargo test -p tendon-behaviors --test sim_calibration -- --ignored regenerate",
    )
    .unwrap();
}

#[test]
fn shipped_calibration_matches_the_simulated_sensor() {
    let shipped = CalibrationSet::load(&shipped_path()).unwrap_or_else(|e| panic!("{e}"));
    let fresh = record();
    assert_eq!(
        shipped.grid, fresh.grid,
        "grid changed: regenerate the file"
    );
    let worst = shipped
        .readings
        .iter()
        .zip(&fresh.readings)
        .flat_map(|(a, b)| (0..3).map(move |s| (a[s] - b[s]).abs()))
        .fold(0.0, f64::max);
    assert!(
        worst <= STORED_RESOLUTION,
        "the shipped file differs from the simulated sensor by up to {worst} counts: \
         regenerate it (see this file's docs)"
    );
}

#[test]
fn the_simulated_response_falls_with_distance_and_tilt_as_in_000_fig_2() {
    let set = CalibrationSet::load(&shipped_path()).unwrap();
    let g = set.grid;
    let (j0, k0) = (8, 8); // parallel
    assert!(g.x_rot.value(j0).abs() < 1e-12 && g.z_rot.value(k0).abs() < 1e-12);
    // Parallel: monotone falling over the range (the sensors are inset past the peak).
    for i in 1..g.d.count {
        for s in 0..3 {
            assert!(
                set.at(i, j0, k0)[s] < set.at(i - 1, j0, k0)[s],
                "d #{i} sensor {s}"
            );
        }
    }
    // 30° off parallel reads less than parallel at 10 mm.
    let i = 5;
    assert!(set.at(i, 11, k0)[0] < set.at(i, j0, k0)[0]);
    assert!(set.peak() > 500.0 && set.peak() < 1023.0, "{}", set.peak());
}

/// The pad frame of BH8 finger F3 at `joints`, in the palm frame.
fn pad_pose(tip: &Fingertip, joints: [f64; 2]) -> (Isometry3<f64>, Isometry3<f64>) {
    let link = bh8::model().fingers[2].link_frames(0.0, &joints)[1];
    (link, link * tip.pad_in_link)
}

#[test]
fn the_belief_converges_on_simulated_readings_of_a_tilted_plate() {
    let set = CalibrationSet::load(&shipped_path()).unwrap();
    let model = ForwardModel::new(&set);
    let grid = PoseGrid::default_belief();
    let table = model.tabulate(model.table_grid_for(&grid));
    let mut filter = BeliefFilter::new(grid, BeliefParams::default(), &table).unwrap();

    let tip = fingertip();
    let geometry = plate();
    // The plate, a darker object (reflectivity 0.6), 22 mm from the pad at the start of the
    // closing motion, pitched 15° and rolled −10° relative to it.
    let reflectivity = 0.6;
    let q0 = [0.6, 0.2];
    let (_, pad0) = pad_pose(&tip, q0);
    let truth = SurfacePose::new(0.022, 15f64.to_radians(), -10f64.to_radians());
    let plate_at = plate_pose(&pad0, &truth);

    // First a closing sweep to estimate reflectivity from the peak (000 §III-A, fn. 3),
    // then the same sweep again feeding the filter. The finger curls, its outer link
    // turning with the inner one (coupling 1/3), until it nearly touches.
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut noisy = |r: Readings| r.map(|o| quantise(o + gaussian(&mut rng, 2.0)) as f64);
    let sweep: Vec<[f64; 2]> = (0..60)
        .map(|n| {
            let q1 = q0[0] + 0.004 * n as f64;
            [q1, q0[1] + 0.004 * n as f64 / 3.0]
        })
        .collect();
    let mut peak = PeakEstimator::new(5.0);
    let mut closest = f64::INFINITY;
    for q in &sweep {
        let (link, pad) = pad_pose(&tip, *q);
        let r = noisy(read(&tip, &link, &geometry, plate_at, reflectivity));
        peak.observe(&r);
        closest = closest.min(truth.seen_from(&(pad.inverse() * pad0)).unwrap().d);
    }
    let object = peak.estimate().unwrap();
    assert!(
        closest > 0.0 && closest < 0.01,
        "the sweep nearly touches: {closest}"
    );
    for q in &sweep {
        let (link, pad) = pad_pose(&tip, *q);
        let r = noisy(read(&tip, &link, &geometry, plate_at, reflectivity));
        filter.update(&table, &object.normalise(&r), &pad).unwrap();
    }
    let e = filter.estimate();
    eprintln!(
        "estimate {:?} (truth {truth:?}), spread {:?}; reflectivity {:.1} vs reference {:.1}",
        e.mean,
        e.spread,
        object.peak,
        model.reference().peak
    );
    // 000 Table I reports mean errors of 0.40 cm, 5.3° and 17.7° on real objects; on its
    // own simulated sensor the filter should do at least as well.
    assert!(
        (e.mean.d - truth.d).abs() < 0.004,
        "d {} vs {}",
        e.mean.d,
        truth.d
    );
    let dx = (e.mean.x_rot - truth.x_rot).to_degrees().abs();
    let dz = (e.mean.z_rot - truth.z_rot).to_degrees().abs();
    assert!(dx < 5.3, "x_rot off by {dx}°");
    assert!(dz < 17.7, "z_rot off by {dz}°");
}
