//! One simulated grasp trial (approach from 25 cm above, descend, close, lift 15 cm) of the
//! UR5 + Robotiq 3F on the tomato soup can of `ycb-varied-004`, at a 2 ms step. Prints the
//! simulated duration and the speed-up over real time (simulated s / wall s).

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use tendon_sim::trial::{TrialPlan, grasp_trial};
use tendon_sim::world::World;
use tendon_sim::world_file::load_world;

fn bench(c: &mut Criterion) {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../trees/worlds/ycb-varied-004.ron");
    let spec = load_world(&path).expect("world file");
    let run_counted = || {
        let mut w = World::new(spec.clone(), 7).expect("world");
        let plan = TrialPlan::over(&w, "tomato_soup_can", 0.75 + 0.135).expect("can");
        let out = grasp_trial(&mut w, "arm", "hand", "tomato_soup_can", &plan).expect("trial");
        (out, w.grasp_solves())
    };
    let run = || run_counted().0;
    // Real-time factor from the median of five warm runs (criterion's distribution follows).
    let mut walls = Vec::new();
    let mut out = run();
    for _ in 0..5 {
        let t0 = Instant::now();
        out = run();
        walls.push(t0.elapsed().as_secs_f64());
    }
    walls.sort_by(f64::total_cmp);
    let wall = walls[2];
    assert!(out.lifted, "the benchmark trial must succeed: {out:?}");
    println!(
        "grasp model: {} conic programs solved in {} steps",
        run_counted().1,
        out.steps
    );
    println!(
        "grasp trial: {:.2} s simulated in {} steps of 2 ms, median {:.3} s wall: {:.0}x real time",
        out.sim_time,
        out.steps,
        wall,
        out.sim_time / wall
    );
    c.bench_function("grasp_trial_ur5_robotiq_soup_can", |b| {
        b.iter(|| black_box(run()))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
