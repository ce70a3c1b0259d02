//! Tick cost of trees of 10, 100 and 1000 trivial leaves under each control node.
//!
//! Every tick traverses every leaf: Sequence, ReactiveSequence, Parallel and TryCatch over
//! AlwaysSuccess leaves, Fallback and ReactiveFallback over AlwaysFailure leaves; each tick
//! ends the root (and resets its children), so the figure includes the reset.
//! (SequenceWithMemory, like BT.CPP's, starts one child per tick, so it has no per-tick
//! traversal to measure.) Per-node overhead is the tick
//! time divided by the number of nodes (leaves + root). Run with `cargo bench -p tendon-engine`.

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use tendon::tree::{Registry, Tree};

pub fn tree(control: &str, leaf: &str, n: usize) -> Tree {
    let leaves = vec![leaf; n].join(", ");
    let text = format!("Tendon(trees: {{\"Bench\": {control}([{leaves}])}})");
    tendon::file::load_str(
        Path::new("bench.ron"),
        &text,
        &Registry::with_builtins(),
        None,
    )
    .expect("bench tree builds")
    .tree
}

fn ticks(c: &mut Criterion) {
    let mut group = c.benchmark_group("tick");
    for (control, leaf) in [
        ("Sequence", "AlwaysSuccess"),
        ("ReactiveSequence", "AlwaysSuccess"),
        ("Fallback", "AlwaysFailure"),
        ("ReactiveFallback", "AlwaysFailure"),
        ("Parallel", "AlwaysSuccess"),
        ("TryCatch", "AlwaysSuccess"),
    ] {
        for n in [10, 100, 1000] {
            let mut t = tree(control, leaf, n);
            let mut now = Duration::ZERO;
            group.throughput(Throughput::Elements(n as u64 + 1));
            group.bench_with_input(BenchmarkId::new(control, n), &n, |b, _| {
                b.iter(|| {
                    now += Duration::from_millis(1);
                    black_box(t.tick(now, None))
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, ticks);
criterion_main!(benches);
