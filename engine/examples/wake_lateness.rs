//! How late a 1 ms periodic loop wakes, as the device loop waits (a crossbeam `select!` with a
//! timeout), with Linux's default timer slack and with [`wake_on_time`]'s.
//!
//! Run: `cargo run --release -p tendon-engine --example wake_lateness`.

use std::time::{Duration, Instant};

use tendon::runtime::clock::wake_on_time;

/// The lateness (µs) of `cycles` wakes of a 1 ms loop, sorted.
fn lateness(cycles: usize) -> Vec<u64> {
    let (_keep, wake) = crossbeam_channel::bounded::<()>(1);
    let period = Duration::from_millis(1);
    let mut next = Instant::now() + period;
    let mut late = Vec::with_capacity(cycles);
    for _ in 0..cycles {
        let now = Instant::now();
        crossbeam_channel::select! {
            recv(wake) -> _ => {}
            default(next.saturating_duration_since(now)) => {}
        }
        late.push(Instant::now().saturating_duration_since(next).as_micros() as u64);
        next += period;
        next = next.max(Instant::now());
    }
    late.sort_unstable();
    late
}

fn report(what: &str, late: &[u64]) {
    let at = |q: f64| late[((late.len() - 1) as f64 * q) as usize];
    println!(
        "{what}: wake lateness over {} cycles: p50 {} µs, p99 {} µs, p99.9 {} µs, max {} µs",
        late.len(),
        at(0.5),
        at(0.99),
        at(0.999),
        late[late.len() - 1]
    );
}

fn main() {
    // Each on its own thread: the slack is a thread's, and the first must keep the default.
    let default = std::thread::spawn(|| lateness(5000)).join().unwrap();
    report("default timer slack", &default);
    let tight = std::thread::spawn(|| {
        wake_on_time();
        lateness(5000)
    })
    .join()
    .unwrap();
    report("wake_on_time (1 µs slack)", &tight);
}
