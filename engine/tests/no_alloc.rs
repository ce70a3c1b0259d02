//! A steady-state tick allocates nothing: measured with a counting global allocator that
//! counts only the ticking thread's allocations (the harness's own threads allocate at any
//! time: a process-wide flag once counted 4 of theirs on a loaded machine).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use tendon::tree::{Registry, Status};

struct Counting;

thread_local! {
    // Const-initialised and without a destructor: reading it never allocates.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

fn counting() -> bool {
    COUNTING.try_with(Cell::get).unwrap_or(false)
}

fn set_counting(on: bool) {
    COUNTING.with(|c| c.set(on));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if counting() {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if counting() {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Ticks `text`'s tree `warmup` times, then counts allocations over `n` more ticks.
fn allocations_per_run(text: &str, warmup: usize, n: usize) -> (usize, Vec<Status>) {
    let mut tree =
        tendon::file::load_str(Path::new("t.ron"), text, &Registry::with_builtins(), None)
            .expect("builds")
            .tree;
    let mut now = Duration::ZERO;
    let dt = Duration::from_millis(10);
    for _ in 0..warmup {
        now += dt;
        tree.tick(now, None);
    }
    let mut statuses = Vec::with_capacity(n);
    ALLOCATIONS.store(0, Ordering::SeqCst);
    set_counting(true);
    for _ in 0..n {
        now += dt;
        statuses.push(tree.tick(now, None));
    }
    set_counting(false);
    (ALLOCATIONS.load(Ordering::SeqCst), statuses)
}

// One test function: the counter is global, and tests in one binary run in parallel.
#[test]
fn steady_state_ticks_allocate_nothing() {
    // The counter sees allocations at all.
    ALLOCATIONS.store(0, Ordering::SeqCst);
    set_counting(true);
    std::hint::black_box(vec![1u8; 16]);
    set_counting(false);
    assert!(
        ALLOCATIONS.load(Ordering::SeqCst) > 0,
        "the counting allocator counts"
    );

    let leaves = vec!["AlwaysSuccess"; 100].join(", ");
    let cases = [
        format!("Tendon(trees: {{\"T\": Sequence([{leaves}])}})"),
        format!("Tendon(trees: {{\"T\": ReactiveSequence([{leaves}])}})"),
        format!("Tendon(trees: {{\"T\": Parallel([{leaves}])}})"),
        format!("Tendon(trees: {{\"T\": Fallback([{}])}})", vec!["AlwaysFailure"; 100].join(", ")),
        // Timed nodes, retries, conditions, blackboard writes of poses and subtrees.
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../trees/demo.ron")).expect("demo tree"),
        r#"Tendon(
            blackboard: {"x": 1.5, "p": Pose(xyz: (1, 2, 3)), "mode": "b"},
            main: "T",
            trees: {"T": Repeat(cycles: -1, Sequence([
                Timeout(seconds: 1.0, Wait(seconds: 0.05)),
                Retry(attempts: 2, Condition(if: "{x} > 1 && {mode} == 'b'")),
                SetBlackboard(key: "{q}", value: "{p}"),
                Switch(variable: "{mode}", cases: ["a", "b"], [AlwaysFailure, Inverter(AlwaysFailure), AlwaysFailure]),
                WhileDoElse([Condition(if: "{x} < 0"), AlwaysFailure, Delay(seconds: 0.02, AlwaysSuccess)]),
                Sub(v: "{x}"),
            ])), "Sub": Precondition(if: "{v} >= 1.0", IfThenElse([AlwaysSuccess, Scripted(results: [Running, Success])]))},
        )"#
        .to_string(),
    ];
    for text in &cases {
        let (allocs, statuses) = allocations_per_run(text, 50, 1000);
        assert!(statuses.iter().any(|s| *s != Status::Idle));
        assert_eq!(allocs, 0, "{allocs} allocations in 1000 ticks of\n{text}");
    }
}
