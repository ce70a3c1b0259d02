//! Wall time of one lock-step tick of the simulated WAM + BH8 + F/T rig
//! (`trees/rigs/sim_barrett_wam.ron`), through everything a run goes through: the tree side
//! asks `sim/step`, the host delivers the last tick's commands to the device loops, the
//! plugin steps the world, every device loop reads it, the host publishes the readings and the
//! tree side waits for the hand's (the one device its tree reads: `HandHolds`, once, beside a
//! `Wait`). No leaf computes anything, so the figure is the rig's and the transport's cost per
//! tick, not a leaf's (the runner's wall time over its ticks; each run's world reset comes
//! before it).
//! Goal: ≤ 100 µs.
//!
//! Run with `cargo bench -p tendon-behaviors --bench lock_step` (under cargo, the session builds
//! the sim plugin in the bench's profile first).

use std::path::Path;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use tendon::session::{Options, Session};

/// Ticks per run: 2 s of the tree's clock at 100 Hz.
const TICKS: u64 = 200;

fn idle_tree(dir: &Path) -> std::path::PathBuf {
    let rig = Path::new(env!("CARGO_MANIFEST_DIR")).join("../trees/rigs/sim_barrett_wam.ron");
    let text = format!(
        "Tendon(main: \"Idle\", rate_hz: 100.0, rig: {rig:?}, \
         trees: {{\"Idle\": Parallel(success_count: 1, failure_count: 2, \
         [Wait(seconds: {}), HandHolds(hand: \"hand\")])}})",
        TICKS as f64 / 100.0
    );
    let path = dir.join("idle_on_sim_wam.ron");
    std::fs::write(&path, text).expect("write the bench tree");
    path
}

fn lock_step_tick(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("tendon-bench-lock-step-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary directory");
    let mut session = Session::open(tendon_behaviors::registry(), Options::new(idle_tree(&dir)))
        .unwrap_or_else(|e| panic!("{e}"));
    let mut group = c.benchmark_group("lock_step");
    group.sample_size(20);
    group.bench_function("sim_wam_bh8_ft_tick", |b| {
        b.iter_custom(|runs| {
            let mut per_tick = Duration::ZERO;
            for seed in 0..runs {
                let trial = session.run(seed, None).unwrap_or_else(|e| panic!("{e}"));
                assert!(trial.succeeded(), "the idle tree ends in success");
                // The runner's own wall time: the ticks, not the world's reset before them.
                per_tick += Duration::from_secs_f64(trial.wall_time_s / trial.ticks as f64);
            }
            per_tick
        })
    });
    group.finish();
    session.close();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, lock_step_tick);
criterion_main!(benches);
