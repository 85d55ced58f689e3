//! `teleecho-slave bench`: the robot loop's timing on this machine. Prints plain tables;
//! the machine is shared and noisy, so run each more than once and compare medians.
//!
//! * [`controller`]: what one tick of the sans-IO [`Controller`] costs in each mode, and
//!   what the simulator's physics and inverse kinematics cost, over a landing above the
//!   xiphoid run in virtual time (no threads, no sleeping).
//! * [`robot_loop`]: the real agent's 1 kHz thread in this process, its zenoh telemetry
//!   going to a subscriber, and (unless `--no-load`) a stand-in for the point-cloud
//!   pipeline (see [`CloudSynth`]) loading the same tokio runtime and the same cores. No
//!   console connects, so the arm holds where it stands: the loop's work per tick has the
//!   same shape in every mode (drain the inbox, read, step, command, report, publish), and
//!   what a mode adds to the step is what `bench controller` measures.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::Write;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use teleecho_link::{CertificateAuthority, IdentityRequest, LinkSettings, clock};
use teleecho_protocol::ros2::{self, Header, Time, Wrench, WrenchStamped};
use teleecho_protocol::{PlanHash, RobotMode, Role};
use teleecho_slave_core::robot::kinematics::Arm;
use teleecho_slave_core::robot::{Controller, ControllerConfig, ControllerEvent, RobotDriver};
use teleecho_slave_core::{ApprovedPlan, ExecRequest, SlaveConfig};
use teleecho_slave_sim::demo_plan::landing_plan;
use teleecho_slave_sim::{SimPatient, World, WorldOptions};
use tokio::sync::watch;
use tokio::task::JoinHandle;
use zenoh::Session;
use zenoh::pubsub::Publisher;
use zenoh::qos::{CongestionControl, Priority};

use crate::cli::BenchTarget;
use crate::data_plane::{DataPlane, DataPlaneKeys, DataPlaneOptions, FeedStats, TelemetrySample};
use crate::loop_stats::LoopSummary;
use crate::{Agent, AgentOptions};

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
/// Depth image of the stand-in camera, pixels.
const DEPTH_WIDTH: usize = 256;
/// See [`DEPTH_WIDTH`].
const DEPTH_HEIGHT: usize = 192;
/// Focal length of the stand-in camera, pixels (about 56 by 44 degrees).
const FOCAL_PX: f64 = 240.0;
/// The camera's height above the bed top, looking straight down, metres.
const CAMERA_HEIGHT_M: f64 = 1.0;
/// Voxel size of the downsampling, metres.
const VOXEL_M: f64 = 0.005;
/// Low bits of a voxel sort key that hold the point's index.
const INDEX_BITS: u32 = 18;
/// See [`INDEX_BITS`].
const INDEX_MASK: u64 = (1 << INDEX_BITS) - 1;
const _: () = assert!(DEPTH_WIDTH * DEPTH_HEIGHT <= 1 << INDEX_BITS);
/// The breathing displacement is sampled every this many pixels (each way).
const BREATHING_STEP_PX: usize = 8;
/// Quantum of the compressed points, metres.
const QUANTUM_M: f64 = 0.001;
/// How long the bench waits for zenoh to connect and match, at most.
const READY_TIMEOUT: Duration = Duration::from_secs(15);
/// Settling time after everything is connected, before the measured window opens.
const WARM_UP: Duration = Duration::from_secs(2);
/// Samples handed to a telemetry feed to time `try_publish`.
const FEED_SAMPLES: usize = 3000;
/// `/proc/<pid>/task/<tid>/stat` counts CPU time in these per second (Linux's USER_HZ).
const PROC_TICKS_PER_S: f64 = 100.0;

/// Runs one bench, printing its report to `out`.
pub async fn run(target: BenchTarget, out: &mut impl Write) -> anyhow::Result<()> {
    match target {
        BenchTarget::Controller { seconds } => controller(seconds, out),
        BenchTarget::RobotLoop { seconds, no_load } => robot_loop(seconds, !no_load, out).await,
        BenchTarget::Cloud {
            seconds,
            voxel_mm,
            precision_mm,
            speed,
            colour,
        } => {
            let mut options = crate::sim_cameras::CloudOptions::default();
            if let Some(mm) = voxel_mm {
                options.voxel_m = mm * 1e-3;
            }
            if let Some(mm) = precision_mm {
                options.codec.precision_m = mm * 1e-3;
            }
            if let Some(speed) = speed {
                options.codec.encode_speed = speed;
                options.codec.decode_speed = speed;
            }
            options.codec.colour = colour;
            crate::bench_cloud::cloud(seconds, &options, out)
        }
        BenchTarget::Draco { frames } => {
            crate::bench_cloud::draco(frames, &crate::sim_cameras::CloudOptions::default(), out)
        }
    }
}

// ---------------------------------------------------------------------------------------
// bench controller

/// Which column of the controller table a tick falls in, by the mode it started in.
fn phase_of(mode: RobotMode) -> usize {
    match mode {
        RobotMode::Idle | RobotMode::Holding => 0,
        RobotMode::Moving => 1,
        RobotMode::Approaching => 2,
        RobotMode::Contact | RobotMode::Scanning => 3,
        RobotMode::Retracting | RobotMode::Fault | RobotMode::EStop => 4,
    }
}

const PHASE_NAMES: [&str; 5] = [
    "idle / holding",
    "free motion",
    "approach",
    "contact",
    "retract / fault",
];

#[derive(Default)]
struct PhaseTimes {
    step_ns: Vec<u64>,
    command_ns: Vec<u64>,
}

/// `bench controller`: a landing above the xiphoid of the default simulated patient, run
/// tick by tick for `virtual_s` seconds of virtual time (1 ms per tick). Times only
/// `Controller::step` and, separately, the simulator's `command` (impedance physics in
/// sub-steps, tissue contact, inverse kinematics), per tick, and reports them per mode.
pub fn controller(virtual_s: f64, out: &mut impl Write) -> anyhow::Result<()> {
    if !(virtual_s.is_finite() && virtual_s > 0.0 && virtual_s <= 3600.0) {
        bail!("--seconds must be in (0, 3600]");
    }
    let World {
        mut robot,
        view,
        patient,
    } = World::build(&WorldOptions::default())?;
    let config = ControllerConfig::default();
    let limits = config.limits.clone();
    let arm = Arm {
        joint_margin_rad: limits.joint_margin_rad,
        ..*robot.arm()
    };
    let view = Arc::new(view);
    let mut controller = Controller::new(config, arm);
    controller.set_surface(Arc::clone(&view));
    let landmarks = patient
        .landmarks()
        .context("the simulated patient has no landmarks")?;
    let target = Point3::new(landmarks.xiphoid_m.x, landmarks.xiphoid_m.y + 0.05, 0.0);
    const FORCE_N: f64 = 5.0;

    let ticks = (virtual_s * 1000.0).round() as u64;
    let mut phases: Vec<PhaseTimes> = PHASE_NAMES.iter().map(|_| PhaseTimes::default()).collect();
    let mut entered: Vec<(f64, RobotMode)> = Vec::new();
    let mut faults: Vec<String> = Vec::new();
    let mut refusals = 0u64;
    let mut planned = false;
    let mut now_s = 0.0;
    let wall = clock::now();
    for _ in 0..ticks {
        controller.link_alive(now_s);
        let reading = robot.read()?;
        let mode = controller.mode();
        let t0 = clock::now();
        let command = controller.step(now_s, &reading);
        let t1 = clock::now();
        if robot.command(&command).is_err() {
            refusals += 1;
        }
        let t2 = clock::now();
        if let Some(times) = phases.get_mut(phase_of(mode)) {
            times.step_ns.push(nanos(t1 - t0));
            times.command_ns.push(nanos(t2 - t1));
        }
        while let Some(event) = controller.poll_event() {
            if let ControllerEvent::Fault { code, detail } = event {
                faults.push(format!("{code:?} at {now_s:.3} s: {detail}"));
            }
        }
        let after = controller.mode();
        if entered.last().is_none_or(|&(_, m)| m != after) {
            entered.push((now_s, after));
        }
        if !planned {
            // The first step holds the arm where it is; plan from there, as a console would.
            let plan = landing_plan(
                1,
                &view,
                &arm,
                &robot.arm_sample(),
                target,
                FORCE_N,
                &limits,
            )?;
            let hash = PlanHash::of(&plan).map_err(|e| anyhow::anyhow!("plan hash: {e}"))?;
            controller.handle(
                now_s,
                ExecRequest::RunPlan(ApprovedPlan {
                    plan,
                    hash,
                    operator: "bench".into(),
                    console: "bench-console".into(),
                }),
            );
            planned = true;
        }
        now_s += 0.001;
    }
    let wall_s = wall.elapsed().as_secs_f64();

    writeln!(
        out,
        "bench controller: {virtual_s} s of virtual time ({ticks} ticks at 1 kHz), \
         default patient, landing above the xiphoid at {FORCE_N} N"
    )?;
    let modes: Vec<String> = entered
        .iter()
        .map(|(t, m)| format!("{m:?} at {t:.3} s"))
        .collect();
    writeln!(out, "  modes: {}", modes.join(", "))?;
    for fault in &faults {
        writeln!(out, "  FAULT {fault}")?;
    }
    if refusals > 0 {
        writeln!(out, "  the simulated arm refused {refusals} commands")?;
    }
    writeln!(
        out,
        "  whole simulation (read + step + command + events): {:.0} ticks/s of wall time \
         ({:.1}x real time, {:.2} s wall)",
        ticks as f64 / wall_s,
        virtual_s / wall_s,
        wall_s
    )?;
    writeln!(
        out,
        "  {:<16} {:>7} | {:>9} {:>9} {:>9} | {:>9} {:>9} {:>9}",
        "phase (µs)", "ticks", "step p50", "step p99", "step max", "sim p50", "sim p99", "sim max"
    )?;
    let mut all = PhaseTimes::default();
    for (name, times) in PHASE_NAMES.iter().zip(phases.iter_mut()) {
        if times.step_ns.is_empty() {
            continue;
        }
        all.step_ns.extend_from_slice(&times.step_ns);
        all.command_ns.extend_from_slice(&times.command_ns);
        phase_row(out, name, times)?;
    }
    phase_row(out, "all", &mut all)?;
    Ok(())
}

fn phase_row(out: &mut impl Write, name: &str, times: &mut PhaseTimes) -> std::io::Result<()> {
    times.step_ns.sort_unstable();
    times.command_ns.sort_unstable();
    let us = |sorted: &[u64], q: f64| quantile(sorted, q) as f64 / 1e3;
    writeln!(
        out,
        "  {:<16} {:>7} | {:>9.2} {:>9.2} {:>9.1} | {:>9.2} {:>9.2} {:>9.1}",
        name,
        times.step_ns.len(),
        us(&times.step_ns, 0.5),
        us(&times.step_ns, 0.99),
        us(&times.step_ns, 1.0),
        us(&times.command_ns, 0.5),
        us(&times.command_ns, 0.99),
        us(&times.command_ns, 1.0),
    )
}

// ---------------------------------------------------------------------------------------
// bench robot-loop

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
    let agent_endpoint = format!("tcp/127.0.0.1:{}", free_port()?);
    let mut data_plane = DataPlaneOptions::new(BENCH_FLEET, BENCH_AMBULANCE);
    data_plane.listen.push(agent_endpoint.clone());
    let keys = data_plane.keys()?;
    let agent = Agent::spawn(AgentOptions {
        listen: "127.0.0.1:0".parse()?,
        ca: ca.cert_der(),
        identity: ambulance.identity(),
        core: SlaveConfig {
            ambulance_id: BENCH_AMBULANCE.into(),
            ..SlaveConfig::default()
        },
        link: LinkSettings::default(),
        controller: ControllerConfig::default(),
        world: WorldOptions::default(),
        data_plane: Some(data_plane),
        cloud: None,
    })
    .await?;
    let stats = agent.loop_stats();

    let measured = measure(seconds, synth, &agent_endpoint, &keys, &stats, out).await;
    agent.shutdown().await;
    measured?;
    writeln!(out, "  agent shut down cleanly")?;
    Ok(())
}

/// Everything between the agent's start and its shutdown (so an error still shuts it down).
async fn measure(
    seconds: u64,
    synth: Option<CloudSynth>,
    agent_endpoint: &str,
    keys: &DataPlaneKeys,
    stats: &crate::loop_stats::LoopStats,
    out: &mut impl Write,
) -> anyhow::Result<()> {
    let load = synth.is_some();
    // The subscriber listens too, so the load publisher reaches it directly.
    let console_endpoint = format!("tcp/127.0.0.1:{}", free_port()?);
    let mut console_options = DataPlaneOptions::new(BENCH_FLEET, "bench-console");
    console_options.listen.push(console_endpoint.clone());
    console_options.connect.push(agent_endpoint.to_owned());
    let console = zenoh::open(console_options.zenoh_config()?)
        .await
        .map_err(zenoh_error("open the subscriber session"))?;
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
        load_options.connect.push(console_endpoint.clone());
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
    let us = |q: f64| quantile(&feed_ns, q) as f64 / 1e3;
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
        let ms = |sorted: &[u64], q: f64| quantile(sorted, q) as f64 / 1e3;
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
/// [`TelemetryFeed::try_publish`]: crate::data_plane::TelemetryFeed::try_publish
async fn time_try_publish(samples: usize) -> anyhow::Result<(Vec<u64>, FeedStats)> {
    let mut options = DataPlaneOptions::new(BENCH_FLEET, "bench-feed");
    options
        .listen
        .push(format!("tcp/127.0.0.1:{}", free_port()?));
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
                        frame_id: Cow::Borrowed(crate::robot_loop::WRENCH_FRAME_ID),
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

/// One compressed frame.
#[derive(Debug)]
pub struct CloudFrame {
    /// Points after downsampling.
    pub points: usize,
    /// The encoded frame: see [`encode_points`].
    pub bytes: Vec<u8>,
}

/// A stand-in for the ambulance's point-cloud pipeline, which is not built yet: a depth
/// camera 1 m above the bed looking straight down (256 x 192 pixels, 240 px focal length)
/// sees the breathing patient with depth noise (1 mm at 1 m, growing with the square of the
/// depth); each frame is ray-cast against the skin at rest plus the breathing
/// displacement (sampled every 8 pixels), deprojected into the bed frame,
/// downsampled to 5 mm voxels (centroids), quantised to 1 mm and compressed by sorting and
/// delta + varint coding ([`encode_points`]). Its purpose is CPU of the right order on a
/// tokio worker and bytes of the right order on zenoh, not fidelity.
pub struct CloudSynth {
    patient: Arc<SimPatient>,
    bed_from_camera: Isometry3<f64>,
    /// Per pixel, the ray `(x/z, y/z, 1)` in the camera frame.
    rays: Vec<Vector3<f64>>,
    rng: StdRng,
    points: Vec<Point3<f64>>,
    keyed: Vec<u64>,
    quantised: Vec<[i32; 3]>,
    breathing_dz: Vec<f64>,
}

impl CloudSynth {
    /// The camera over the torso of `patient`, noise seeded with `seed`.
    pub fn new(patient: Arc<SimPatient>, seed: u64) -> CloudSynth {
        let (cx, cy) = (DEPTH_WIDTH as f64 / 2.0, DEPTH_HEIGHT as f64 / 2.0);
        let rays = (0..DEPTH_HEIGHT)
            .flat_map(|v| {
                (0..DEPTH_WIDTH).map(move |u| {
                    Vector3::new(
                        (u as f64 + 0.5 - cx) / FOCAL_PX,
                        (v as f64 + 0.5 - cy) / FOCAL_PX,
                        1.0,
                    )
                })
            })
            .collect();
        // Camera z (forward) is the bed's -z: turned half a turn about x.
        let bed_from_camera = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, CAMERA_HEIGHT_M),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        );
        CloudSynth {
            patient,
            bed_from_camera,
            rays,
            rng: StdRng::seed_from_u64(seed),
            points: Vec::with_capacity(DEPTH_WIDTH * DEPTH_HEIGHT),
            keyed: Vec::with_capacity(DEPTH_WIDTH * DEPTH_HEIGHT),
            quantised: Vec::new(),
            breathing_dz: Vec::new(),
        }
    }

    /// Where `ray` meets the skin at rest, roughly: the height under the ray 0.15 m above
    /// the bed, and the ray at that height (one fixed-point step of a ray cast).
    fn ray_cast(&self, ray: &Vector3<f64>) -> Point3<f64> {
        let p = self.bed_from_camera * Point3::from(ray * (CAMERA_HEIGHT_M - 0.15));
        let h = self.patient.heights().height_m(p.x, p.y);
        let depth_m = CAMERA_HEIGHT_M - if h.is_finite() { h.max(0.0) } else { 0.0 };
        self.bed_from_camera * Point3::from(ray * depth_m)
    }

    /// The frame the camera sees at `t_s` (breathing phase), downsampled and encoded.
    pub fn frame(&mut self, t_s: f64) -> CloudFrame {
        self.points.clear();
        // Breathing moves the skin by millimetres over centimetres: sample it on a coarse
        // grid of pixels (the breathing model is far costlier than the height lookup).
        self.breathing_dz.clear();
        for v in (0..DEPTH_HEIGHT).step_by(BREATHING_STEP_PX) {
            for u in (0..DEPTH_WIDTH).step_by(BREATHING_STEP_PX) {
                let dz = match self.rays.get(v * DEPTH_WIDTH + u) {
                    Some(ray) => {
                        let p = self.ray_cast(ray);
                        // The displacement alone, at one spot: ground truth minus rest.
                        let breathing = self.patient.height_m(p.x, p.y, t_s)
                            - self.patient.heights().height_m(p.x, p.y);
                        if breathing.is_finite() {
                            breathing
                        } else {
                            0.0
                        }
                    }
                    None => 0.0,
                };
                self.breathing_dz.push(dz);
            }
        }
        let coarse_width = DEPTH_WIDTH.div_ceil(BREATHING_STEP_PX);
        for (pixel, ray) in self.rays.iter().enumerate() {
            let (u, v) = (pixel % DEPTH_WIDTH, pixel / DEPTH_WIDTH);
            let dz = self
                .breathing_dz
                .get((v / BREATHING_STEP_PX) * coarse_width + u / BREATHING_STEP_PX)
                .copied()
                .unwrap_or(0.0);
            let mut depth_m = CAMERA_HEIGHT_M - self.ray_cast(ray).z - dz;
            depth_m += gaussian(&mut self.rng) * 0.001 * depth_m * depth_m;
            // Deprojection: the pixel's ray at the measured depth, into the bed frame.
            self.points
                .push(self.bed_from_camera * Point3::from(ray * depth_m));
        }
        // Voxel downsample: sort by voxel, one centroid per voxel. Key and point index
        // share one u64 (y, x, z cells of 16, 16, 14 bits above an 18-bit index) so the
        // sort moves plain integers.
        self.keyed.clear();
        for (i, p) in self.points.iter().enumerate() {
            // Offset so truncation is floor for any point within 160 m (40 m in z).
            let cell = |c: f64, bits: u32| {
                let offset = f64::from(1u32 << (bits - 1));
                ((c / VOXEL_M + offset).max(0.0) as u64).min((1 << bits) - 1)
            };
            let key = (cell(p.y, 16) << 30) | (cell(p.x, 16) << 14) | cell(p.z, 14);
            self.keyed
                .push((key << INDEX_BITS) | (i as u64 & INDEX_MASK));
        }
        self.keyed.sort_unstable();
        self.quantised.clear();
        let mut rest = self.keyed.as_slice();
        while let Some(&first) = rest.first() {
            let key = first >> INDEX_BITS;
            let n = rest.iter().take_while(|&&k| k >> INDEX_BITS == key).count();
            let (voxel, tail) = rest.split_at(n);
            let sum = voxel.iter().fold(Vector3::zeros(), |acc, &k| {
                acc + self
                    .points
                    .get((k & INDEX_MASK) as usize)
                    .map_or(Vector3::zeros(), |p| p.coords)
            });
            let centroid = sum / n as f64;
            self.quantised
                .push([centroid.x, centroid.y, centroid.z].map(|c| (c / QUANTUM_M).round() as i32));
            rest = tail;
        }
        CloudFrame {
            points: self.quantised.len(),
            bytes: encode_points(&self.quantised),
        }
    }
}

/// A roughly standard normal sample, cheaply: the sum of four uniforms (Irwin-Hall),
/// centred and scaled to unit variance.
fn gaussian(rng: &mut StdRng) -> f64 {
    let bits: u64 = rng.random();
    let sum: f64 = (0..4)
        .map(|i| f64::from((bits >> (16 * i)) as u16) / 65_535.0)
        .sum();
    (sum - 2.0) * 3.0_f64.sqrt()
}

/// Encodes integer points (already sorted so neighbours are close): a little-endian `u32`
/// count, then per point the difference to the previous point (the first to zero) per
/// axis, zigzag-mapped and LEB128-coded.
pub fn encode_points(points: &[[i32; 3]]) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(4 + points.len() * 4);
    bytes.extend_from_slice(&(points.len() as u32).to_le_bytes());
    let mut previous = [0i32; 3];
    for point in points {
        for (c, p) in point.iter().zip(previous.iter()) {
            let delta = i64::from(*c) - i64::from(*p);
            let mut zigzag = ((delta << 1) ^ (delta >> 63)) as u64;
            loop {
                let byte = (zigzag & 0x7f) as u8;
                zigzag >>= 7;
                if zigzag == 0 {
                    bytes.push(byte);
                    break;
                }
                bytes.push(byte | 0x80);
            }
        }
        previous = *point;
    }
    bytes
}

/// Decodes what [`encode_points`] wrote; `None` if it is malformed.
pub fn decode_points(bytes: &[u8]) -> Option<Vec<[i32; 3]>> {
    let (count, mut rest) = bytes.split_first_chunk::<4>()?;
    let count = u32::from_le_bytes(*count) as usize;
    let mut points = Vec::with_capacity(count.min(rest.len()));
    let mut previous = [0i64; 3];
    for _ in 0..count {
        let mut point = [0i32; 3];
        for (c, p) in point.iter_mut().zip(previous.iter_mut()) {
            let mut zigzag = 0u64;
            let mut shift = 0;
            loop {
                let (&byte, tail) = rest.split_first()?;
                rest = tail;
                if shift > 63 {
                    return None;
                }
                zigzag |= u64::from(byte & 0x7f) << shift;
                shift += 7;
                if byte & 0x80 == 0 {
                    break;
                }
            }
            let delta = (zigzag >> 1) as i64 ^ -((zigzag & 1) as i64);
            *p += delta;
            *c = i32::try_from(*p).ok()?;
        }
        points.push(point);
    }
    rest.is_empty().then_some(points)
}

// ---------------------------------------------------------------------------------------
// helpers

/// A loopback TCP port that was free a moment ago (bind port 0, read it, release it).
pub(crate) fn free_port() -> std::io::Result<u16> {
    Ok(std::net::TcpListener::bind("127.0.0.1:0")?
        .local_addr()?
        .port())
}

pub(crate) fn zenoh_error(what: &'static str) -> impl FnOnce(zenoh::Error) -> anyhow::Error {
    move |e| anyhow::anyhow!("zenoh: {what}: {e}")
}

/// Per thread of this process: `(name, CPU ticks)` by thread id. Empty off Linux.
fn thread_cpu() -> BTreeMap<String, (String, u64)> {
    let mut threads = BTreeMap::new();
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else {
        return threads;
    };
    for entry in dir.flatten() {
        let Ok(stat) = std::fs::read_to_string(entry.path().join("stat")) else {
            continue;
        };
        // `tid (comm) state ppid ...`: comm may hold spaces and parentheses.
        let (Some(open), Some(close)) = (stat.find('('), stat.rfind(')')) else {
            continue;
        };
        let name = stat.get(open + 1..close).unwrap_or("?").to_owned();
        let fields: Vec<&str> = stat
            .get(close + 1..)
            .unwrap_or("")
            .split_whitespace()
            .collect();
        // After the comm: state is field 3, utime 14 and stime 15 (1-based, proc(5)).
        let tick = |i: usize| {
            fields
                .get(i)
                .and_then(|f| f.parse::<u64>().ok())
                .unwrap_or(0)
        };
        threads.insert(
            entry.file_name().to_string_lossy().into_owned(),
            (name, tick(11) + tick(12)),
        );
    }
    threads
}

/// The whole machine's CPU time so far, in `/proc` ticks, from the first line of
/// `/proc/stat`: everything, what was not idle, and what the hypervisor stole.
#[derive(Debug, Clone, Copy)]
struct MachineCpu {
    total: u64,
    busy: u64,
    steal: u64,
}

fn machine_cpu() -> Option<MachineCpu> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    let line = stat.lines().next()?;
    // cpu user nice system idle iowait irq softirq steal (guest time is inside user).
    let fields: Vec<u64> = line
        .split_whitespace()
        .skip(1)
        .take(8)
        .map(|f| f.parse().ok())
        .collect::<Option<_>>()?;
    let [user, nice, system, idle, iowait, irq, softirq, steal] = fields.as_slice() else {
        return None;
    };
    let total = user + nice + system + idle + iowait + irq + softirq + steal;
    Some(MachineCpu {
        total,
        busy: total - idle - iowait - steal,
        steal: *steal,
    })
}

/// CPU used between two [`thread_cpu`] snapshots `window_s` apart, grouped by thread
/// name: `(name, threads, share of one core)`, busiest first. A thread that ended in
/// between is missing.
fn cpu_usage(
    start: &BTreeMap<String, (String, u64)>,
    end: &BTreeMap<String, (String, u64)>,
    window_s: f64,
) -> Vec<(String, usize, f64)> {
    let mut by_name: BTreeMap<&str, (usize, u64)> = BTreeMap::new();
    for (tid, (name, ticks)) in end {
        let before = start.get(tid).map_or(0, |(_, t)| *t);
        let entry = by_name.entry(name.as_str()).or_default();
        entry.0 += 1;
        entry.1 += ticks.saturating_sub(before);
    }
    let window_ticks = (window_s * PROC_TICKS_PER_S).max(1.0);
    let mut usage: Vec<(String, usize, f64)> = by_name
        .into_iter()
        .map(|(name, (n, ticks))| (name.to_owned(), n, ticks as f64 / window_ticks))
        .collect();
    usage.sort_by(|a, b| b.2.total_cmp(&a.2));
    usage
}

fn quantile(sorted: &[u64], q: f64) -> u64 {
    let index = ((sorted.len().saturating_sub(1)) as f64 * q).round() as usize;
    sorted.get(index).copied().unwrap_or_default()
}

fn nanos(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

fn micros(d: Duration) -> u64 {
    u64::try_from(d.as_micros()).unwrap_or(u64::MAX)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "tests")]
mod tests {
    use super::*;

    #[test]
    fn point_codec_round_trips() {
        let points = vec![
            [0, 0, 0],
            [5, -3, 120],
            [-70_000, 1_000_000, -1],
            [i32::MAX, i32::MIN, 0],
        ];
        let bytes = encode_points(&points);
        assert_eq!(decode_points(&bytes).unwrap(), points);
        assert!(decode_points(&bytes[..bytes.len() - 1]).is_none());
        assert_eq!(
            decode_points(&encode_points(&[])).unwrap(),
            Vec::<[i32; 3]>::new()
        );
    }

    #[test]
    fn load_frames_are_clouds_of_the_intended_size() {
        let patient = World::build(&WorldOptions::default()).unwrap().patient;
        let mut synth = CloudSynth::new(patient, 1);
        let frame = synth.frame(0.5);
        assert!((20_000..50_000).contains(&frame.points), "{}", frame.points);
        let len = frame.bytes.len();
        assert!((60_000..200_000).contains(&len), "{len}");
        let points = decode_points(&frame.bytes).unwrap();
        assert_eq!(points.len(), frame.points);
        // Millimetres in the bed frame: under the camera, on or above the bed.
        for p in &points {
            assert!(p[0].abs() < 700 && p[1].abs() < 600, "{p:?}");
            assert!((-10..500).contains(&p[2]), "{p:?}");
        }
    }
}
