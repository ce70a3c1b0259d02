//! Transport benchmarks.
//!
//! 1. Command-to-state round trip between a leaf's client and a driver: the client publishes
//!    a command on `cmd`; a responder on the host side (a driver that answers at once, no
//!    device period) publishes a `StateMsg` carrying the command's sequence; the client's
//!    `state()` returns it. In one process (one session, no sockets) and across two
//!    processes over tcp/127.0.0.1 (this binary re-executed as the host). p50/p99 printed
//!    from 20 000 round trips; criterion measures the mean.
//! 2. Command-to-ack round trip through the real host path (HostBridge → DriverHost::send:
//!    kind, status and safety-envelope checks) with the example rig's plugin, in one process.
//! 2b. End to end through the real host: a command from a leaf's client through HostBridge,
//!    DriverHost, the envelope and the device thread to the driver, and the first reading
//!    that reflects it back to the client (the ack says from which reading on). The example
//!    gripper at 1000 Hz, in one process and across two (this binary re-executed as the
//!    `tendon host` side); p50/p99 from 5000 commands. One device period (1 ms) is part of it.
//! 3. Sustained sensor streams: 1 kHz F/T + 500 Hz arm + 100 Hz tactile (16×16 cells)
//!    published from another process while a 1 kHz tick loop reads all three each tick:
//!    rates received, reads refused as stale, ticks late.
//! 4. Every sample through the real host: the example plugin's 7 kHz streaming F/T
//!    (`trees/rigs/example_ft.ron`, read by its host at 1 kHz) served by this binary
//!    re-executed as the host, and a client's stream reading it every millisecond for 5 s:
//!    samples per second received, samples missed, batch size, age of the newest at read.
//!    Criterion also times the host queue's hot path: a cycle's 7 samples in, a reader's
//!    batch out.
//!
//! Run: `cargo bench -p tendon-engine --bench transport`.

use std::{
    io::{BufRead, BufReader, Write},
    process::{Child, Command, Stdio},
    sync::{
        Arc,
        atomic::{AtomicBool, Ordering},
    },
    time::{Duration, Instant},
};

use criterion::Criterion;
use tendon::transport::{
    self, ArmClient, DeviceError, DeviceLink, HandClient, Mode, RigKeys, SessionOptions,
    TactileClient, WrenchClient,
    api::{
        ArmState, DeviceKind, DeviceState, HandState, JointStates, JointTargets, TactileFrame,
        Wrench,
    },
    messages::{CommandMsg, Health, InfoMsg, StateMsg, decode, encode},
};
use zenoh::{Session, Wait, qos::CongestionControl};

const RIG: &str = "bench";
const RESPONDER_ENV: &str = "TENDON_BENCH_RESPONDER";
const STREAMS_ENV: &str = "TENDON_BENCH_STREAMS";
const HOST_ENV: &str = "TENDON_BENCH_HOST";
const FT_HOST_ENV: &str = "TENDON_BENCH_FT_HOST";

/// The real host of `trees/rigs/example_ft.ron` on `session`.
fn real_ft_host(session: &Session) -> transport::HostBridge {
    let rig = tendon::host::Rig::load(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../trees/rigs/example_ft.ron"),
    )
    .unwrap();
    serve(session, &rig)
}

/// Section 4: a stream of the 7 kHz F/T read every millisecond for `secs`.
fn every_sample(session: &Session, secs: f64) {
    let link = DeviceLink::connect(
        session,
        &RigKeys::new("example_ft").unwrap(),
        "ft",
        0,
        Duration::from_secs(5),
        None,
    )
    .unwrap();
    let ft = WrenchClient::new(Arc::new(link)).unwrap();
    let mut stream = ft.stream();
    let (mut received, mut missed, mut refused, mut batches) = (0u64, 0u64, 0u64, 0u64);
    let mut worst_age = Duration::ZERO;
    let mut last_device: Option<u64> = None;
    let mut out_of_order = 0u64;
    let start = Instant::now();
    while start.elapsed().as_secs_f64() < secs {
        std::thread::sleep(Duration::from_millis(1));
        match stream.next_batch() {
            Ok(batch) => {
                missed += batch.missed;
                if let Some(newest) = batch.samples.last() {
                    worst_age = worst_age.max(newest.age);
                    batches += 1;
                }
                for sample in &batch.samples {
                    if last_device.is_some_and(|d| sample.device_sequence != d + 1) {
                        out_of_order += 1;
                    }
                    last_device = Some(sample.device_sequence);
                }
                received += batch.samples.len() as u64;
            }
            Err(_) => refused += 1,
        }
    }
    let t = start.elapsed().as_secs_f64();
    println!(
        "every sample, 7 kHz F/T through the real host, two processes over tcp/127.0.0.1, for \
         {t:.1} s: {:.0} samples/s received, {missed} missed, {out_of_order} device-number \
         jumps, {:.1} samples per non-empty read, {refused} reads refused (stale/no data), \
         worst age of the newest sample at read {:.2} ms",
        received as f64 / t,
        received as f64 / batches.max(1) as f64,
        worst_age.as_secs_f64() * 1e3
    );
}

/// The example rig with its gripper at 1000 Hz (the example driver's maximum).
fn fast_example_rig() -> tendon::host::Rig {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../trees/rigs/example_gripper.ron");
    let text = std::fs::read_to_string(&path).unwrap();
    let fast = text.replacen("rate_hz: 100.0", "rate_hz: 1000.0", 1);
    assert_ne!(fast, text, "the example rig's gripper runs at 100 Hz");
    tendon::host::Rig::parse(&fast, &path).unwrap()
}

/// The real host of [`fast_example_rig`] on `session`: what must be kept alive.
fn real_host(session: &Session) -> transport::HostBridge {
    serve(session, &fast_example_rig())
}

/// `rig`'s devices, served on `session` by a real host.
fn serve(session: &Session, rig: &tendon::host::Rig) -> transport::HostBridge {
    use tendon::host::{DriverHost, PluginSearch};
    let host = DriverHost::start(rig, &PluginSearch::for_rig(rig, &[])).unwrap();
    transport::HostBridge::start(
        session,
        Arc::new(host),
        rig,
        transport::BridgeOptions::default(),
    )
    .unwrap()
}

/// The example rig's gripper, as a tree links it (with an origin its host issued); the
/// tree side must be kept alive with the client.
fn real_gripper(session: &Session) -> (transport::TreeTransport, HandClient) {
    let tree = transport::TreeTransport::new(
        session,
        "example_gripper",
        "Bench",
        Arc::new(AtomicBool::new(false)),
        transport::TreeOptions {
            connect_timeout: Duration::from_secs(5),
            // Latency is measured here, not staleness (see `latency_link`).
            max_age: Some(Duration::from_secs(10)),
        },
    )
    .unwrap();
    let hand = tree.hand("gripper").unwrap();
    (tree, hand)
}

/// One command end to end: send a new aperture, wait for the host's ack (from which reading
/// on the command counts), then for that reading to reach the client.
fn end_to_end(hand: &HandClient, k: usize) -> Duration {
    let aperture = if k % 2 == 0 { 0.050 } else { 0.051 };
    let start = Instant::now();
    let id = hand
        .move_to(JointTargets {
            positions: vec![aperture],
            velocities: vec![0.05],
            efforts: vec![10.0],
        })
        .unwrap();
    let from = loop {
        match hand.link().ack(id) {
            Some(Ok(from)) => break from,
            Some(Err(e)) => panic!("{e}"),
            None => std::thread::yield_now(),
        }
        assert!(start.elapsed() < Duration::from_secs(2), "no ack");
    };
    loop {
        match hand.state() {
            Ok(s) if s.sequence >= from => return start.elapsed(),
            Ok(_) | Err(DeviceError::NoData { .. }) => std::thread::yield_now(),
            Err(e) => panic!("{e}"),
        }
        assert!(start.elapsed() < Duration::from_secs(2), "no reading");
    }
}

fn info(device: &str, kind: DeviceKind, rate_hz: f64) -> InfoMsg {
    InfoMsg {
        rig: RIG.into(),
        device: device.into(),
        host: "a test host".into(),
        kind,
        plugin: "bench".into(),
        driver: "bench".into(),
        rate_hz,
        max_age_ns: transport::default_max_age(rate_hz).as_nanos() as u64,
        queue_depth: 1024,
        device_lost: 0,
        mounted_on: None,
        command_timeout_s: 0.5,
        health: Health::Running,
        simulated: false,
        limits: String::new(),
        description: None,
    }
}

/// Declares a device's token and info; returns what must be kept alive.
fn serve_device(
    session: &Session,
    device: &str,
    kind: DeviceKind,
    rate_hz: f64,
) -> (
    zenoh::liveliness::LivelinessToken,
    zenoh::query::Queryable<()>,
) {
    let keys = RigKeys::new(RIG).unwrap();
    let i = info(device, kind, rate_hz);
    let q = session
        .declare_queryable(keys.info(device))
        .callback(move |q| {
            let _ = q.reply(q.key_expr().clone(), encode(&i)).wait();
        })
        .wait()
        .unwrap();
    let t = session
        .liveliness()
        .declare_token(keys.device(device))
        .wait()
        .unwrap();
    (t, q)
}

fn hand_state(sequence: u64) -> StateMsg {
    StateMsg::one(
        Health::Running,
        sequence,
        0,
        DeviceState::Hand(HandState {
            joints: JointStates {
                positions: vec![0.04],
                velocities: vec![0.0],
                efforts: vec![10.0],
            },
            sensors: vec![],
            moving: false,
            ..HandState::default()
        }),
    )
}

/// The responder: on every command, publish a state carrying its sequence.
fn responder(session: &Session) -> Box<dyn std::any::Any> {
    let keys = RigKeys::new(RIG).unwrap();
    let served = serve_device(session, "gripper", DeviceKind::Hand, 1000.0);
    let state = session
        .declare_publisher(keys.state("gripper"))
        .express(true)
        .congestion_control(CongestionControl::Block)
        .wait()
        .unwrap();
    let sub = session
        .declare_subscriber(keys.cmd("gripper"))
        .callback(move |s| {
            if let Ok(cmd) = decode::<CommandMsg>(&s.payload().to_bytes()) {
                let _ = state.put(encode(&hand_state(cmd.sequence))).wait();
            }
        })
        .wait()
        .unwrap();
    Box::new((served, sub))
}

fn targets() -> JointTargets {
    JointTargets {
        positions: vec![0.04],
        velocities: vec![0.05],
        efforts: vec![10.0],
    }
}

/// One round trip: send, then wait (yielding) for the state with the command's sequence.
fn round_trip(hand: &HandClient) -> Duration {
    let start = Instant::now();
    let id = hand.move_to(targets()).unwrap();
    loop {
        match hand.state() {
            Ok(s) if s.sequence == id.0 => return start.elapsed(),
            Ok(_) | Err(DeviceError::NoData { .. }) => std::thread::yield_now(),
            Err(e) => panic!("{e}"),
        }
        if start.elapsed() > Duration::from_secs(2) {
            panic!("no state for command {}", id.0);
        }
    }
}

fn percentiles(name: &str, mut samples: Vec<Duration>) {
    samples.sort();
    let at = |q: f64| samples[((samples.len() as f64 - 1.0) * q) as usize];
    println!(
        "{name}: n={} p50={:.1} µs p99={:.1} µs p99.9={:.1} µs max={:.1} µs",
        samples.len(),
        at(0.5).as_secs_f64() * 1e6,
        at(0.99).as_secs_f64() * 1e6,
        at(0.999).as_secs_f64() * 1e6,
        samples.last().unwrap().as_secs_f64() * 1e6
    );
}

fn in_process() -> Session {
    transport::session::open(&SessionOptions::default()).unwrap()
}

fn client_of(endpoint: &str) -> Session {
    transport::session::open(&SessionOptions {
        mode: Mode::Network {
            listen: vec![],
            connect: vec![endpoint.to_string()],
        },
        config_file: None,
        router: false,
        secure: false,
    })
    .unwrap()
}

/// A link with the device's own maximum age (`None`) or another.
fn link_aged(session: &Session, device: &str, max_age: Option<Duration>) -> Arc<DeviceLink> {
    Arc::new(
        DeviceLink::connect(
            session,
            &RigKeys::new(RIG).unwrap(),
            device,
            1,
            Duration::from_secs(5),
            max_age,
        )
        .unwrap(),
    )
}

fn link(session: &Session, device: &str) -> Arc<DeviceLink> {
    link_aged(session, device, None)
}

/// For the round trips: a reading is read microseconds after it arrives, unless this
/// shared machine descheduled the thread (seen: 100 ms); latency is measured here, not
/// staleness, so such a reading is not refused.
fn latency_link(session: &Session, device: &str) -> Arc<DeviceLink> {
    link_aged(session, device, Some(Duration::from_secs(10)))
}

/// This binary, re-executed as the host side, listening on a free port.
struct Remote {
    child: Child,
    endpoint: String,
}

impl Remote {
    fn start(role: &str) -> Remote {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let endpoint = format!("tcp/127.0.0.1:{port}");
        let mut child = Command::new(std::env::current_exe().unwrap())
            .env(role, &endpoint)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        assert_eq!(line.trim(), "ready");
        Remote { child, endpoint }
    }
}

impl Drop for Remote {
    fn drop(&mut self) {
        // Closing its stdin tells it to close its session and exit.
        drop(self.child.stdin.take());
        let _ = self.child.wait();
    }
}

/// The host-side process: serve, say ready, run until stdin closes.
fn remote_main(role: &str, endpoint: &str) {
    let session = transport::session::open(&SessionOptions {
        mode: Mode::Network {
            listen: vec![endpoint.to_string()],
            connect: vec![],
        },
        config_file: None,
        router: true,
        secure: false,
    })
    .unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let keep: Box<dyn std::any::Any> = if role == RESPONDER_ENV {
        responder(&session)
    } else if role == HOST_ENV {
        Box::new(real_host(&session))
    } else if role == FT_HOST_ENV {
        Box::new(real_ft_host(&session))
    } else {
        streams(&session, stop.clone())
    };
    println!("ready");
    std::io::stdout().flush().unwrap();
    let mut buf = String::new();
    let _ = std::io::stdin().read_line(&mut buf);
    stop.store(true, Ordering::Release);
    drop(keep);
    transport::session::close(&session);
}

/// Publishers of the three streams, each on its own thread at its rate.
fn streams(session: &Session, stop: Arc<AtomicBool>) -> Box<dyn std::any::Any> {
    let keys = RigKeys::new(RIG).unwrap();
    let mut keep = Vec::new();
    let mut threads = Vec::new();
    for (device, kind, rate) in [
        ("ft", DeviceKind::Wrench, 1000.0),
        ("arm", DeviceKind::Arm, 500.0),
        ("skin", DeviceKind::Tactile, 100.0),
    ] {
        keep.push(serve_device(session, device, kind, rate));
        let publisher = session
            .declare_publisher(keys.state(device))
            .express(true)
            .wait()
            .unwrap();
        let stop = stop.clone();
        threads.push(std::thread::spawn(move || {
            let period = Duration::from_secs_f64(1.0 / rate);
            let mut next = Instant::now();
            let mut sequence = 0;
            while !stop.load(Ordering::Acquire) {
                sequence += 1;
                let state = match kind {
                    DeviceKind::Wrench => DeviceState::Wrench(Wrench {
                        force: [0.1, 0.2, -9.8],
                        torque: [0.01, 0.0, 0.0],
                    }),
                    DeviceKind::Arm => DeviceState::Arm(ArmState {
                        joints: JointStates {
                            positions: vec![0.1; 7],
                            velocities: vec![0.0; 7],
                            efforts: vec![0.5; 7],
                        },
                        tool: None,
                        moving: true,
                    }),
                    _ => DeviceState::Tactile(TactileFrame {
                        sensor: 0,
                        cells: vec![0.25; 256],
                    }),
                };
                let msg = StateMsg::one(Health::Running, sequence, 0, state);
                let _ = publisher.put(encode(&msg)).wait();
                next += period;
                let now = Instant::now();
                if next > now {
                    std::thread::sleep(next - now);
                } else {
                    next = now;
                }
            }
        }));
    }
    struct Keep<A>(A, Vec<std::thread::JoinHandle<()>>);
    // Joins the publishing threads (stopped by the flag) before the session closes.
    impl<A> Drop for Keep<A> {
        fn drop(&mut self) {
            for t in self.1.drain(..) {
                let _ = t.join();
            }
        }
    }
    Box::new(Keep(keep, threads))
}

/// A 1 kHz tick loop reading the three streams for `secs`.
fn sustained(session: &Session, secs: f64) {
    let ft = WrenchClient::new(link(session, "ft")).unwrap();
    let arm = ArmClient::new(link(session, "arm")).unwrap();
    let skin = TactileClient::new(link(session, "skin")).unwrap();
    let (mut new_ft, mut new_arm, mut new_skin) = (0u64, 0u64, 0u64);
    let mut refused = 0u64;
    let mut late = 0u64;
    let mut worst_age = Duration::ZERO;
    // Wait for the first readings.
    let warm = Instant::now() + Duration::from_secs(3);
    while (ft.reading().is_err() || arm.state().is_err() || skin.reading().is_err())
        && Instant::now() < warm
    {
        std::thread::sleep(Duration::from_millis(1));
    }
    let mut seen_ft = ft.reading().map_or(0, |s| s.sequence);
    let mut seen_arm = arm.state().map_or(0, |s| s.sequence);
    let mut seen_skin = skin.reading().map_or(0, |s| s.sequence);
    let period = Duration::from_millis(1);
    let start = Instant::now();
    let mut next = start;
    let mut ticks = 0u64;
    while start.elapsed().as_secs_f64() < secs {
        ticks += 1;
        match ft.reading() {
            Ok(s) => {
                worst_age = worst_age.max(s.age);
                if s.sequence != seen_ft {
                    new_ft += s.sequence.saturating_sub(seen_ft).min(1_000_000);
                    seen_ft = s.sequence;
                }
            }
            Err(_) => refused += 1,
        }
        match arm.state() {
            Ok(s) => {
                worst_age = worst_age.max(s.age);
                if s.sequence != seen_arm {
                    new_arm += s.sequence.saturating_sub(seen_arm).min(1_000_000);
                    seen_arm = s.sequence;
                }
            }
            Err(_) => refused += 1,
        }
        match skin.reading() {
            Ok(s) => {
                if s.sequence != seen_skin {
                    new_skin += s.sequence.saturating_sub(seen_skin).min(1_000_000);
                    seen_skin = s.sequence;
                }
            }
            Err(_) => refused += 1,
        }
        next += period;
        let now = Instant::now();
        if now > next {
            late += 1;
            next = now;
        } else {
            std::thread::sleep(next - now);
        }
    }
    let t = start.elapsed().as_secs_f64();
    println!(
        "sustained streams for {t:.1} s: tick rate {:.0} Hz (target 1000; {late} ticks late), \
         readings delivered per second (sequence advance): F/T {:.0}, arm {:.0}, tactile {:.0}; \
         {refused} reads refused (stale/no data); worst F/T or arm age at read {:.2} ms",
        ticks as f64 / t,
        new_ft as f64 / t,
        new_arm as f64 / t,
        new_skin as f64 / t,
        worst_age.as_secs_f64() * 1e3
    );
}

fn main() {
    for role in [RESPONDER_ENV, STREAMS_ENV, HOST_ENV, FT_HOST_ENV] {
        if let Ok(endpoint) = std::env::var(role) {
            remote_main(role, &endpoint);
            return;
        }
    }
    let mut c = Criterion::default().configure_from_args();

    // 1a. in process
    {
        let session = in_process();
        let keep = responder(&session);
        let hand = HandClient::new(latency_link(&session, "gripper")).unwrap();
        for _ in 0..1000 {
            round_trip(&hand);
        }
        percentiles(
            "command->state round trip, one process",
            (0..20_000).map(|_| round_trip(&hand)).collect(),
        );
        c.bench_function("transport/cmd_to_state/in_process", |b| {
            b.iter(|| round_trip(&hand))
        });
        drop(hand);
        drop(keep);
        transport::session::close(&session);
    }
    // 1b. across processes
    {
        let remote = Remote::start(RESPONDER_ENV);
        let session = client_of(&remote.endpoint);
        let hand = HandClient::new(latency_link(&session, "gripper")).unwrap();
        for _ in 0..1000 {
            round_trip(&hand);
        }
        percentiles(
            "command->state round trip, two processes over tcp/127.0.0.1",
            (0..20_000).map(|_| round_trip(&hand)).collect(),
        );
        c.bench_function("transport/cmd_to_state/two_processes_tcp", |b| {
            b.iter(|| round_trip(&hand))
        });
        drop(hand);
        transport::session::close(&session);
        drop(remote);
    }
    // 2. through the real host path, in process
    {
        use tendon::host::{DriverHost, PluginSearch, Rig};
        let rig = Rig::load(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../trees/rigs/example_gripper.ron"),
        )
        .unwrap();
        let host = DriverHost::start(&rig, &PluginSearch::for_rig(&rig, &[])).unwrap();
        let session = in_process();
        let bridge = transport::HostBridge::start(
            &session,
            Arc::new(host),
            &rig,
            transport::BridgeOptions::default(),
        )
        .unwrap();
        let (_tree, hand) = real_gripper(&session);
        let ack = |hand: &HandClient| {
            let start = Instant::now();
            let id = hand.move_to(targets()).unwrap();
            let verdict = hand.link().ack(id);
            assert!(matches!(verdict, Some(Ok(_))), "{verdict:?}");
            start.elapsed()
        };
        percentiles(
            "command->ack through HostBridge + DriverHost (envelope), one process",
            (0..20_000).map(|_| ack(&hand)).collect(),
        );
        c.bench_function("transport/cmd_to_ack_real_host/in_process", |b| {
            b.iter(|| ack(&hand))
        });
        drop(hand);
        drop(bridge.close());
        transport::session::close(&session);
    }
    // 2b. end to end through the real host, in one process and across two
    {
        let session = in_process();
        let bridge = real_host(&session);
        let (_tree, hand) = real_gripper(&session);
        for k in 0..500 {
            end_to_end(&hand, k);
        }
        percentiles(
            "command->driver->first reading end to end, real host, 1000 Hz gripper, one process",
            (0..5000).map(|k| end_to_end(&hand, k)).collect(),
        );
        drop(hand);
        drop(bridge.close());
        transport::session::close(&session);
    }
    {
        let remote = Remote::start(HOST_ENV);
        let session = client_of(&remote.endpoint);
        let (_tree, hand) = real_gripper(&session);
        for k in 0..500 {
            end_to_end(&hand, k);
        }
        percentiles(
            "command->driver->first reading end to end, real host, 1000 Hz gripper, two processes over tcp/127.0.0.1",
            (0..5000).map(|k| end_to_end(&hand, k)).collect(),
        );
        drop(hand);
        transport::session::close(&session);
        drop(remote);
    }
    // 3. sustained streams, across processes
    {
        let remote = Remote::start(STREAMS_ENV);
        let session = client_of(&remote.endpoint);
        sustained(&session, 5.0);
        transport::session::close(&session);
        drop(remote);
    }
    // 4. every sample of a 7 kHz stream through the real host, across processes
    {
        let remote = Remote::start(FT_HOST_ENV);
        let session = client_of(&remote.endpoint);
        every_sample(&session, 5.0);
        transport::session::close(&session);
        drop(remote);
    }
    {
        use tendon::host::{StateSample, sample_queue::SampleQueue};
        let mut queue = SampleQueue::new(7000);
        let mut sequence = 0u64;
        let received = Instant::now();
        c.bench_function("host/sample_queue/7_samples_in_one_batch_out", |b| {
            b.iter(|| {
                let after = sequence;
                for _ in 0..7 {
                    sequence += 1;
                    queue.push(StateSample {
                        received,
                        sequence,
                        device_time_ns: sequence * 142_857,
                        device_sequence: sequence,
                        status: 0,
                        state: DeviceState::Wrench(Wrench {
                            force: [0.1, 0.2, -9.8],
                            torque: [0.0; 3],
                        }),
                    });
                }
                queue.since(after)
            })
        });
    }
    c.final_summary();
}
