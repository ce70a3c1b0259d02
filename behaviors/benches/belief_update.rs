//! One belief update (000 §IV-E) of one finger — three sensors, a 20 × 31 × 31 grid — with
//! the forward model of the shipped simulated-BH8 calibration precomputed as a table; also
//! the estimate (expectation and spread; of a concentrated and of a broad belief), the
//! precomputation itself, and a whole hand (three fingers). Prints the memory of the
//! precomputed model.
//!
//! `cargo bench -p tendon-behaviors --bench belief_update`

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use tendon_behaviors::pretouch::belief::{BeliefFilter, BeliefParams};
use tendon_behaviors::pretouch::calibration::CalibrationSet;
use tendon_behaviors::pretouch::lwlr::ForwardModel;
use tendon_behaviors::pretouch::pose_grid::PoseGrid;

fn calibration() -> CalibrationSet {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../trees/calibration/sim_bh8_proximity.ron");
    CalibrationSet::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// A pad pose along a closing motion (translation and rotation both change each step, so
/// every update does the full motion mapping).
fn pose(n: usize) -> Isometry3<f64> {
    let f = (n % 64) as f64 / 64.0;
    Isometry3::from_parts(
        Translation3::new(0.001 * f, 0.015 * f, 0.004 * f),
        UnitQuaternion::from_euler_angles(0.4 * f - 0.2, 0.05 * f, 0.1 * f),
    )
}

fn bench(c: &mut Criterion) {
    let set = calibration();
    let model = ForwardModel::new(&set);
    let grid = PoseGrid::default_belief();
    let table = model.tabulate(model.table_grid_for(&grid));
    let filter = BeliefFilter::new(grid, BeliefParams::default(), &table).unwrap();
    let tg = table.grid();
    println!(
        "belief grid {} x {} x {} = {} states; table {} x {} x {} = {} nodes x 3 sensors (f32)",
        grid.d.count,
        grid.x_rot.count,
        grid.z_rot.count,
        grid.len(),
        tg.d.count,
        tg.x_rot.count,
        tg.z_rot.count,
        tg.len()
    );
    println!(
        "memory: precomputed forward model (table) {} bytes ({:.1} KiB); belief filter {} bytes \
         ({:.1} KiB) per finger; calibration set {} readings",
        table.memory_bytes(),
        table.memory_bytes() as f64 / 1024.0,
        filter.memory_bytes(),
        filter.memory_bytes() as f64 / 1024.0,
        set.readings.len()
    );

    let observation = [42.0, 37.0, 55.0];
    let mut one = filter.clone();
    one.update(&table, &observation, &pose(0)).unwrap();
    let mut n = 1;
    c.bench_function("belief_update/one_finger_20x31x31_3_sensors", |b| {
        b.iter(|| {
            n += 1;
            one.update(&table, black_box(&observation), &pose(n))
                .unwrap();
        })
    });

    let mut hand = [filter.clone(), filter.clone(), filter.clone()];
    for f in &mut hand {
        f.update(&table, &observation, &pose(0)).unwrap();
    }
    let mut m = 1;
    c.bench_function("belief_update/three_fingers", |b| {
        b.iter(|| {
            m += 1;
            for f in &mut hand {
                f.update(&table, black_box(&observation), &pose(m)).unwrap();
            }
        })
    });

    // After many updates (the belief is concentrated: most orientations are more than
    // NEGLIGIBLE_LOG below the mode and skipped) and after one (broad: nearly all count).
    c.bench_function("belief_estimate/one_finger_20x31x31", |b| {
        b.iter(|| black_box(one.estimate()))
    });
    let mut broad = filter.clone();
    broad.update(&table, &observation, &pose(0)).unwrap();
    c.bench_function(
        "belief_estimate/one_finger_20x31x31_after_one_update",
        |b| b.iter(|| black_box(broad.estimate())),
    );

    let mut slow = c.benchmark_group("precompute");
    slow.sample_size(10);
    slow.bench_function("forward_table_from_calibration", |b| {
        b.iter(|| black_box(model.tabulate(model.table_grid_for(&grid))))
    });
    slow.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
