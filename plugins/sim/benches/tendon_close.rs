//! One open-loop close of the T42's tendon-driven fingers (002: 270° over 3.25 s, held
//! 250 ms) on a rigid 70 mm cylinder between them, at 100 Hz: the step the classification
//! experiments spend their time in. Prints the simulated duration over the wall time.
//!
//! `cargo bench -p tendon-sim --bench tendon_close`

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tendon_sim::geometry::{Geometry, Primitive};
use tendon_sim::hands::{Hand, Obstacle, ObstacleId, t42};

const STEPS: usize = 350;
const DT: f64 = 0.01;

fn close(g: &Geometry) -> Hand {
    let pose = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 0.036),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
    );
    let obstacles = [Obstacle::matte(ObstacleId::Object(0), g, pose, 97_286.0)];
    let mut hand = Hand::new(t42::model());
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let rate = t42::STROKE / t42::CLOSE_TIME;
    for k in 1..=STEPS {
        let target = (rate * k as f64 * DT).min(t42::STROKE);
        hand.command_actuators(&[target, target]);
        hand.step(DT, &Isometry3::identity(), &obstacles, &mut rng);
    }
    hand
}

fn bench(c: &mut Criterion) {
    let g = Geometry::single(Primitive::Cylinder {
        radius: 0.035,
        half_height: 0.05,
    });
    let mut walls = Vec::new();
    for _ in 0..5 {
        let t0 = Instant::now();
        black_box(close(&g));
        walls.push(t0.elapsed().as_secs_f64());
    }
    walls.sort_by(f64::total_cmp);
    let sim = STEPS as f64 * DT;
    println!(
        "T42 open-loop close: {sim:.2} s simulated in {:.1} ms (median of 5), {:.0}× real time",
        walls[2] * 1e3,
        sim / walls[2]
    );
    c.bench_function("T42 open-loop close on a 70 mm cylinder", |b| {
        b.iter(|| close(black_box(&g)))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
