//! `bench robot-loop`: the real agent's 1 kHz thread in this process, its zenoh telemetry
//! going to a subscriber, and (unless `--no-load`) a synthetic point-cloud stream
//! ([`CloudSynth`]) loading the same tokio runtime and the same cores. No console
//! connects, so the arm holds where it stands: the loop's work per tick has the same shape
//! in every mode (drain the inbox, read, step, command, report, publish), and what a mode
//! adds to the step is what `bench controller` measures.

use std::borrow::Cow;
use std::io::Write;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use teleecho_dataplane::ros2::{self, Header, Time, Wrench, WrenchStamped};
use teleecho_dataplane::{DataPlaneKeys, DataPlaneOptions};
use teleecho_geometry::stats::quantile_of_sorted;
use teleecho_link::{CertificateAuthority, IdentityRequest, LinkSettings, clock};
use teleecho_protocol::Role;
use teleecho_slave_agent::data_plane::{DataPlane, FeedStats, TelemetrySample};
use teleecho_slave_agent::loop_stats::{LoopStats, LoopSummary};
use teleecho_slave_agent::{Agent, AgentOptions};
use teleecho_slave_core::SlaveConfig;
use teleecho_slave_core::robot::ControllerConfig;
use teleecho_slave_sim::drivers::SimAmbulance;
use teleecho_slave_sim::{World, WorldOptions};
use tokio::sync::watch;
use tokio::task::JoinHandle;
use zenoh::Session;
use zenoh::pubsub::Publisher;
use zenoh::qos::{CongestionControl, Priority};

use super::load::CloudSynth;
use super::{
    READY_TIMEOUT, cpu_usage, local_endpoint, machine_cpu, micros, nanos, open_listening,
    thread_cpu, zenoh_error,
};

/// Fleet name of the throwaway fleet the robot-loop bench runs in.
pub const BENCH_FLEET: &str = "bench";
/// The bench ambulance's name (its certificate and its zenoh key chunk).
pub const BENCH_AMBULANCE: &str = "bench-ambulance";
/// Last key chunk of the load stream: `teleecho/bench/bench-ambulance/bench_load`.
pub const LOAD_CHUNK: &str = "bench_load";
/// The loop's goal: at most this share of periods missed...
pub const MAX_MISSED_PER_TICK: f64 = 1e-4;
/// ...and never this many missed in a row.
pub const MISSED_RUN_LIMIT: u64 = 3;

/// Point-cloud frames per second of the load (the cameras' rate).
const LOAD_FPS: f64 = 30.0;
/// Settling time after everything is connected, before the measured window opens.
const WARM_UP: Duration = Duration::from_secs(2);
/// Samples handed to a telemetry feed to time `try_publish`.
const FEED_SAMPLES: usize = 3000;

/// What a subscriber session (standing in for a console) received.
#[derive(Debug, Default)]
struct Received {
    pose: AtomicU64,
    wrench: AtomicU64,
    load_frames: AtomicU64,
    load_bytes: AtomicU64,
}

/// What the load task did, counted as it goes.
#[derive(Debug, Default)]
struct LoadCounters {
    published: AtomicU64,
    failed: AtomicU64,
    bytes: AtomicU64,
    points: AtomicU64,
}

/// Per-frame CPU times of the load task, microseconds.
#[derive(Debug, Default)]
struct LoadTimes {
    build_us: Vec<u64>,
    put_us: Vec<u64>,
}

/// A snapshot of the counters at one edge of the measured window.
#[derive(Debug, Clone, Copy)]
struct Counts {
    at: Instant,
    loop_summary: LoopSummary,
    pose: u64,
    wrench: u64,
    load_published: u64,
    load_bytes: u64,
    load_points: u64,
    load_received: u64,
    load_received_bytes: u64,
}

/// `bench robot-loop`: a real [`Agent`] in this process (throwaway fleet, control link on
/// 127.0.0.1:0, zenoh data plane on a free local TCP port), a subscriber session taking its
/// telemetry, and with `load` a 30 Hz point-cloud stand-in published from another session.
/// After `seconds` reads the loop's statistics, prints them and shuts everything down.
pub async fn robot_loop(seconds: u64, load: bool, out: &mut impl Write) -> anyhow::Result<()> {
    if seconds == 0 || seconds > 24 * 3600 {
        bail!("--seconds must be in 1..=86400");
    }
    // Everything slow happens before the agent starts: the load's patient and camera.
    let synth = if load {
        Some(CloudSynth::new(
            World::build(&WorldOptions::default())?.patient,
            1,
        ))
    } else {
        None
    };

    let ca = CertificateAuthority::generate(BENCH_FLEET, 1)?;
    let ambulance = ca.issue(&IdentityRequest::valid_for_days(
        Role::Ambulance,
        BENCH_AMBULANCE,
        1,
    ))?;
    // The console's session listens on a port the OS picks; the agent dials it.
    let (console, console_endpoint) =
        open_listening(DataPlaneOptions::new(BENCH_FLEET, "bench-console")).await?;
    let mut data_plane = DataPlaneOptions::new(BENCH_FLEET, BENCH_AMBULANCE);
    data_plane.connect.push(console_endpoint.clone());
    let keys = data_plane.keys()?;
    let hardware =
        SimAmbulance::build(&WorldOptions::default(), None, clock::now, clock::now())?.hardware;
    let agent = Agent::spawn(
        AgentOptions {
            listen: "127.0.0.1:0".parse()?,
            ca: ca.cert_der(),
            identity: ambulance.identity(),
            core: SlaveConfig {
                ambulance_id: BENCH_AMBULANCE.into(),
                ..SlaveConfig::default()
            },
            link: LinkSettings::default(),
            controller: ControllerConfig::default(),
            data_plane: Some(data_plane),
            cloud: None,
        },
        hardware,
    )
    .await?;
    let stats = agent.loop_stats();

    let measured = measure(
        seconds,
        synth,
        console,
        &console_endpoint,
        &keys,
        &stats,
        out,
    )
    .await;
    agent.shutdown().await;
    measured?;
    writeln!(out, "  agent shut down cleanly")?;
    Ok(())
}

/// Everything between the agent's start and its shutdown (so an error still shuts it down).
async fn measure(
    seconds: u64,
    synth: Option<CloudSynth>,
    console: Session,
    console_endpoint: &str,
    keys: &DataPlaneKeys,
    stats: &LoopStats,
    out: &mut impl Write,
) -> anyhow::Result<()> {
    let load = synth.is_some();
    let received = Arc::new(Received::default());
    let load_key = format!("{}/{LOAD_CHUNK}", keys.liveliness);
    let subscribers = {
        let r = Arc::clone(&received);
        let pose = console
            .declare_subscriber(keys.probe_pose.clone())
            .callback(move |_| {
                r.pose.fetch_add(1, Ordering::Relaxed);
            })
            .await
            .map_err(zenoh_error("subscribe to the probe pose"))?;
        let r = Arc::clone(&received);
        let wrench = console
            .declare_subscriber(keys.wrench.clone())
            .callback(move |_| {
                r.wrench.fetch_add(1, Ordering::Relaxed);
            })
            .await
            .map_err(zenoh_error("subscribe to the wrench"))?;
        let r = Arc::clone(&received);
        let cloud = console
            .declare_subscriber(load_key.clone())
            .callback(move |sample| {
                r.load_frames.fetch_add(1, Ordering::Relaxed);
                r.load_bytes
                    .fetch_add(sample.payload().len() as u64, Ordering::Relaxed);
            })
            .await
            .map_err(zenoh_error("subscribe to the load"))?;
        (pose, wrench, cloud)
    };
    wait_until("telemetry to reach the subscriber", || {
        received.wrench.load(Ordering::Relaxed) > 0 && received.pose.load(Ordering::Relaxed) > 0
    })
    .await?;

    let counters = Arc::new(LoadCounters::default());
    let (stop_tx, stop_rx) = watch::channel(false);
    let mut load_task: Option<(Session, JoinHandle<LoadTimes>)> = None;
    if let Some(synth) = synth {
        let mut load_options = DataPlaneOptions::new(BENCH_FLEET, "bench-load");
        load_options.connect.push(console_endpoint.to_owned());
        let session = zenoh::open(load_options.zenoh_config()?)
            .await
            .map_err(zenoh_error("open the load session"))?;
        let publisher = session
            .declare_publisher(load_key.clone())
            .priority(Priority::Data)
            .congestion_control(CongestionControl::Drop)
            .await
            .map_err(zenoh_error("declare the load publisher"))?;
        let deadline = clock::now() + READY_TIMEOUT;
        while !publisher
            .matching_status()
            .await
            .map_err(zenoh_error("load publisher matching status"))?
            .matching()
        {
            if clock::now() > deadline {
                bail!("the load subscriber never matched the load publisher");
            }
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        let task = tokio::spawn(run_load(
            publisher,
            synth,
            Arc::clone(&counters),
            stop_rx.clone(),
        ));
        load_task = Some((session, task));
        wait_until("the first load frame to arrive", || {
            received.load_frames.load(Ordering::Relaxed) > 0
        })
        .await?;
    }
    tokio::time::sleep(WARM_UP).await;

    let snapshot = || Counts {
        at: clock::now(),
        loop_summary: stats.summary(),
        pose: received.pose.load(Ordering::Relaxed),
        wrench: received.wrench.load(Ordering::Relaxed),
        load_published: counters.published.load(Ordering::Relaxed),
        load_bytes: counters.bytes.load(Ordering::Relaxed),
        load_points: counters.points.load(Ordering::Relaxed),
        load_received: received.load_frames.load(Ordering::Relaxed),
        load_received_bytes: received.load_bytes.load(Ordering::Relaxed),
    };
    let cpu_start = thread_cpu();
    let machine_start = machine_cpu();
    let start = snapshot();
    tokio::time::sleep(Duration::from_secs(seconds)).await;
    let end = snapshot();
    let machine_end = machine_cpu();
    let cpu_end = thread_cpu();
    // With the load (if any) still running: what the loop's telemetry hand-off costs.
    let feed = time_try_publish(FEED_SAMPLES).await?;

    let _ = stop_tx.send(true);
    let mut times = LoadTimes::default();
    if let Some((session, task)) = load_task {
        times = task.await.context("the load task failed")?;
        session
            .close()
            .await
            .map_err(zenoh_error("close the load session"))?;
    }
    drop(subscribers);
    console
        .close()
        .await
        .map_err(zenoh_error("close the subscriber session"))?;

    report(
        out,
        seconds,
        load,
        &start,
        &end,
        &times,
        counters.failed.load(Ordering::Relaxed),
        cpu_usage(&cpu_start, &cpu_end, (end.at - start.at).as_secs_f64()),
    )?;
    let mut feed_ns = feed.0;
    feed_ns.sort_unstable();
    let us = |q: f64| quantile_of_sorted(&feed_ns, q).unwrap_or(0) as f64 / 1e3;
    writeln!(
        out,
        "  TelemetryFeed::try_publish from a plain thread, one wrench a millisecond ({} samples, \
         {} dropped): p50 {:.2} µs, p99 {:.2} µs, p99.9 {:.2} µs, max {:.1} µs",
        feed_ns.len(),
        feed.1.dropped,
        us(0.5),
        us(0.99),
        us(0.999),
        us(1.0)
    )?;
    if let (Some(a), Some(b)) = (machine_start, machine_end) {
        let total = (b.total - a.total).max(1) as f64;
        writeln!(
            out,
            "  machine in the window: all CPUs {:.0}% busy, {:.0}% stolen by the hypervisor; \
             load average {}",
            (b.busy - a.busy) as f64 / total * 100.0,
            (b.steal - a.steal) as f64 / total * 100.0,
            std::fs::read_to_string("/proc/loadavg")
                .ok()
                .and_then(|l| l.split_whitespace().next().map(str::to_owned))
                .unwrap_or_else(|| "?".into()),
        )?;
    }
    Ok(())
}

#[allow(clippy::too_many_arguments, reason = "one report, printed once")]
fn report(
    out: &mut impl Write,
    seconds: u64,
    load: bool,
    start: &Counts,
    end: &Counts,
    times: &LoadTimes,
    load_failed: u64,
    cpu: Vec<(String, usize, f64)>,
) -> anyhow::Result<()> {
    let window_s = (end.at - start.at).as_secs_f64();
    let s = &end.loop_summary;
    let ticks = end.loop_summary.ticks - start.loop_summary.ticks;
    let missed = end.loop_summary.missed - start.loop_summary.missed;
    writeln!(
        out,
        "bench robot-loop: {seconds} s measured ({window_s:.2} s), {}, period {:.3} ms",
        if load {
            "with the 30 Hz point-cloud stand-in"
        } else {
            "no load (telemetry only)"
        },
        s.period_s * 1e3
    )?;
    writeln!(
        out,
        "  loop statistics since the agent started ({} ticks + {} missed periods = {:.1} s; \
         the percentiles cover it all):",
        s.ticks,
        s.missed,
        (s.ticks + s.missed) as f64 * s.period_s
    )?;
    writeln!(
        out,
        "  {:<26} {:>7} {:>7} {:>7} {:>7}",
        "µs", "p50", "p99", "p99.9", "max"
    )?;
    for (name, v) in [
        ("start lateness", s.lateness_us),
        ("work per tick", s.work_us),
    ] {
        writeln!(
            out,
            "  {:<26} {:>7} {:>7} {:>7} {:>7}",
            name, v[0], v[1], v[2], v[3]
        )?;
    }
    let ratio = |missed: u64, ticks: u64| missed as f64 / (ticks + missed).max(1) as f64;
    writeln!(
        out,
        "  missed periods: {} since start ({:.2e} per period), {missed} in the window \
         ({:.2e}); longest run {}; dropped reports {}",
        s.missed,
        ratio(s.missed, s.ticks),
        ratio(missed, ticks),
        s.longest_missed_run,
        s.dropped_reports
    )?;
    let met =
        ratio(s.missed, s.ticks) <= MAX_MISSED_PER_TICK && s.longest_missed_run < MISSED_RUN_LIMIT;
    writeln!(
        out,
        "  goal (<= {MAX_MISSED_PER_TICK:.0e} missed per period, never {MISSED_RUN_LIMIT} in a row): {}",
        if met { "met" } else { "NOT met" }
    )?;
    let rate = |a: u64, b: u64| (b - a) as f64 / window_s;
    writeln!(
        out,
        "  telemetry at the subscriber: pose {:.1} Hz (loop publishes {:.1}), wrench {:.1} Hz \
         (loop publishes {:.1})",
        rate(start.pose, end.pose),
        ticks as f64 / window_s / 10.0,
        rate(start.wrench, end.wrench),
        ticks as f64 / window_s / 2.0,
    )?;
    if load {
        let frames = end.load_published - start.load_published;
        let bytes = end.load_bytes - start.load_bytes;
        let points = end.load_points - start.load_points;
        let mut build = times.build_us.clone();
        let mut put = times.put_us.clone();
        build.sort_unstable();
        put.sort_unstable();
        writeln!(
            out,
            "  load published: {:.1} frames/s, {:.0} points and {:.0} KB per frame, {:.2} MB/s{}",
            frames as f64 / window_s,
            points as f64 / frames.max(1) as f64,
            bytes as f64 / frames.max(1) as f64 / 1e3,
            bytes as f64 / window_s / 1e6,
            if load_failed > 0 {
                format!(", {load_failed} puts failed")
            } else {
                String::new()
            }
        )?;
        writeln!(
            out,
            "  load received:  {:.1} frames/s, {:.2} MB/s",
            rate(start.load_received, end.load_received),
            rate(start.load_received_bytes, end.load_received_bytes) / 1e6
        )?;
        let ms = |sorted: &[u64], q: f64| quantile_of_sorted(sorted, q).unwrap_or(0) as f64 / 1e3;
        writeln!(
            out,
            "  load CPU per frame on a tokio worker: build (deproject + voxel + compress) \
             p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms; zenoh put p50 {:.2} ms, p99 {:.2} ms",
            ms(&build, 0.5),
            ms(&build, 0.99),
            ms(&build, 1.0),
            ms(&put, 0.5),
            ms(&put, 0.99),
        )?;
    }
    if !cpu.is_empty() {
        let total: f64 = cpu.iter().map(|(_, _, share)| share).sum();
        let top: Vec<String> = cpu
            .iter()
            .take(8)
            .map(|(name, n, share)| {
                let count = if *n > 1 {
                    format!(" x{n}")
                } else {
                    String::new()
                };
                format!("{name}{count} {:.0}%", share * 100.0)
            })
            .collect();
        writeln!(
            out,
            "  process CPU in the window: {:.0}% of one core; by thread: {}",
            total * 100.0,
            top.join(", ")
        )?;
    }
    Ok(())
}

/// Times [`TelemetryFeed::try_publish`] as the robot loop calls it: from a plain named
/// thread (not a tokio worker), one wrench sample a millisecond, into the publisher task of
/// a data plane of its own (so the agent's counters stay untouched). Each call finds the
/// task parked and wakes it, as in the loop.
///
/// [`TelemetryFeed::try_publish`]: teleecho_slave_agent::data_plane::TelemetryFeed::try_publish
async fn time_try_publish(samples: usize) -> anyhow::Result<(Vec<u64>, FeedStats)> {
    let mut options = DataPlaneOptions::new(BENCH_FLEET, "bench-feed");
    options.listen.push(local_endpoint());
    let plane = DataPlane::open(options).await?;
    let (feed, task) = plane.spawn_publisher(512);
    let (done_tx, done_rx) = tokio::sync::oneshot::channel();
    std::thread::Builder::new()
        .name("bench-feed".into())
        .spawn(move || {
            let mut times = Vec::with_capacity(samples);
            for i in 0..samples {
                let sample = TelemetrySample::Wrench(WrenchStamped {
                    header: Header {
                        stamp: Time::from_micros(i as u64 * 1000),
                        frame_id: Cow::Borrowed(teleecho_slave_agent::robot_loop::WRENCH_FRAME_ID),
                    },
                    wrench: Wrench {
                        force: ros2::Vector3 {
                            x: 0.1,
                            y: -0.2,
                            z: 5.0,
                        },
                        torque: ros2::Vector3::default(),
                    },
                });
                let t0 = clock::now();
                feed.try_publish(sample);
                times.push(nanos(clock::now() - t0));
                std::thread::sleep(Duration::from_millis(1));
            }
            let _ = done_tx.send((times, feed.stats()));
        })?;
    let result = done_rx.await.context("the try_publish thread failed")?;
    task.close().await?;
    Ok(result)
}

/// Polls `ready` every 10 ms until it holds, or fails after [`READY_TIMEOUT`].
async fn wait_until(what: &str, mut ready: impl FnMut() -> bool) -> anyhow::Result<()> {
    let deadline = clock::now() + READY_TIMEOUT;
    while !ready() {
        if clock::now() > deadline {
            bail!("timed out waiting for {what}");
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    Ok(())
}

/// The load: a frame every 1/30 s built on this tokio worker and put on zenoh, until `stop`.
async fn run_load(
    publisher: Publisher<'static>,
    mut synth: CloudSynth,
    counters: Arc<LoadCounters>,
    mut stop: watch::Receiver<bool>,
) -> LoadTimes {
    let mut times = LoadTimes::default();
    let mut interval = tokio::time::interval(Duration::from_secs_f64(1.0 / LOAD_FPS));
    interval.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let epoch = clock::now();
    loop {
        tokio::select! {
            _ = stop.changed() => break,
            _ = interval.tick() => {}
        }
        let t0 = clock::now();
        let frame = synth.frame((t0 - epoch).as_secs_f64());
        let t1 = clock::now();
        let (points, bytes) = (frame.points, frame.bytes.len());
        let put = publisher.put(frame.bytes).await;
        let t2 = clock::now();
        times.build_us.push(micros(t1 - t0));
        times.put_us.push(micros(t2 - t1));
        if put.is_ok() {
            counters.published.fetch_add(1, Ordering::Relaxed);
            counters.bytes.fetch_add(bytes as u64, Ordering::Relaxed);
            counters.points.fetch_add(points as u64, Ordering::Relaxed);
        } else {
            counters.failed.fetch_add(1, Ordering::Relaxed);
        }
    }
    if let Err(e) = publisher.undeclare().await {
        tracing::warn!(error = %e, "undeclaring the load publisher");
    }
    times
}
