//! The belief update allocates nothing (its buffers are made with the filter), nor does the
//! estimate: counted by a global allocator wrapper in this test binary.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use tendon_behaviors::pretouch::belief::{BeliefFilter, BeliefParams};
use tendon_behaviors::pretouch::calibration::CalibrationSet;
use tendon_behaviors::pretouch::lwlr::ForwardModel;
use tendon_behaviors::pretouch::pose_grid::{Axis, PoseGrid};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn belief_updates_allocate_nothing() {
    let grid = PoseGrid::new(
        Axis::new(0.0, 0.04, 11).unwrap(),
        Axis::new(-1.2, 1.2, 9).unwrap(),
        Axis::new(-1.2, 1.2, 9).unwrap(),
    )
    .unwrap();
    let set = CalibrationSet::record("alloc test", grid, |s| {
        let o = 800.0 * s.x_rot.cos() * s.z_rot.cos() / (1.0 + 100.0 * s.d);
        [o, 0.9 * o, 1.1 * o]
    })
    .unwrap();
    let model = ForwardModel::new(&set);
    let belief_grid = PoseGrid::default_belief();
    let table = model.tabulate(model.table_grid_for(&belief_grid));
    let mut filter = BeliefFilter::new(belief_grid, BeliefParams::default(), &table).unwrap();
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for n in 0..50 {
        let f = n as f64 / 50.0;
        let pose = Isometry3::from_parts(
            Translation3::new(0.0, 0.01 * f, 0.002 * f),
            UnitQuaternion::from_euler_angles(0.3 * f, 0.0, 0.1 * f),
        );
        filter.update(&table, &[40.0, 30.0, 50.0], &pose).unwrap();
    }
    let during = ALLOCATIONS.load(Ordering::SeqCst) - before;
    assert_eq!(during, 0, "{during} allocations in 50 updates");
    // The counter does count: a Vec with capacity is one allocation.
    let v: Vec<u8> = std::hint::black_box(Vec::with_capacity(16));
    assert!(ALLOCATIONS.load(Ordering::SeqCst) > before + during);
    drop(v);
    // The estimate allocates nothing either (its sums live on the stack).
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let e = filter.estimate();
    assert_eq!(
        ALLOCATIONS.load(Ordering::SeqCst),
        before,
        "the estimate allocated"
    );
    assert_eq!(e.updates, 50);
}
