//! The point-cloud stream over real zenoh sessions: an embedded router with three
//! simulated ambulances that a console process discovers by liveliness and subscribes to,
//! latest-value delivery to a subscriber that stalls, and hostile payloads on the key.
//! Every wait has a deadline.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;
use teleecho_testkit::free_port;

use teleecho_console::stream::{
    CloudSubscriber, StreamEndpoints, open_session, query_registration,
};
use teleecho_dataplane::DataPlaneOptions;
use teleecho_slave::sim_rig::virtual_perception;
use teleecho_slave_agent::CloudSettings;
use teleecho_slave_agent::cloud_stream::ZenohCloudSink;
use teleecho_slave_agent::data_plane::DataPlane;
use teleecho_slave_agent::perception::{CloudSink, EncodedFrame};
use teleecho_slave_sim::WorldOptions;
use teleecho_slave_sim::drivers::SimCameraOptions;
use tokio::time::timeout;
use zenoh::Wait;

use teleecho_testkit::python;

const DEADLINE: Duration = Duration::from_secs(20);
const FLEET: &str = "cloudtest";

/// One real frame of the default simulated ambulance, rendered in virtual time.
fn real_frame() -> EncodedFrame {
    let mut perception = virtual_perception(
        &WorldOptions::default(),
        &CloudSettings::default(),
        &SimCameraOptions::default(),
    )
    .expect("cameras");
    perception.register().expect("co-registration");
    perception.next_frame().expect("frame")
}

/// A simulated ambulance on the data plane: its liveliness token and a thread putting
/// `frame` on its cloud key at 30 Hz with increasing sequence numbers.
struct Ambulance {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    plane: Option<DataPlane>,
}

impl Ambulance {
    async fn start(name: &str, options: DataPlaneOptions, frame: EncodedFrame) -> Ambulance {
        let _ = name;
        let plane = timeout(DEADLINE, DataPlane::open(options))
            .await
            .expect("open in time")
            .expect("data plane");
        let mut sink =
            ZenohCloudSink::declare(plane.session(), plane.keys().cloud.clone()).expect("sink");
        let stop = Arc::new(AtomicBool::new(false));
        let published = Arc::new(AtomicU64::new(0));
        let (t_stop, t_published) = (Arc::clone(&stop), Arc::clone(&published));
        let thread = std::thread::Builder::new()
            .name(format!("amb-{name}"))
            .spawn(move || {
                let mut frame = frame;
                let mut tick = teleecho_link::clock::now();
                while !t_stop.load(Ordering::Relaxed) {
                    frame.meta.sequence = t_published.load(Ordering::Relaxed);
                    frame.meta.capture_time_unix_ns = teleecho_link::clock::unix_now_ns();
                    sink.publish(&frame).expect("put");
                    t_published.fetch_add(1, Ordering::Relaxed);
                    // A camera's pace (this is the publisher's clock, not synchronisation).
                    tick += Duration::from_micros(33_333);
                    std::thread::sleep(tick.saturating_duration_since(teleecho_link::clock::now()));
                }
            })
            .expect("thread");
        Ambulance {
            stop,
            thread: Some(thread),
            plane: Some(plane),
        }
    }

    async fn stop(mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            t.join().expect("publisher thread");
        }
        if let Some(plane) = self.plane.take() {
            let _ = timeout(DEADLINE, plane.close()).await;
        }
    }
}

/// Runs `teleecho-master` with `args`, killed at the deadline.
fn run_master(args: &[&str]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_teleecho-master"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("teleecho-master starts");
    let start = teleecho_link::clock::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return child.wait_with_output().expect("output");
        }
        if start.elapsed() > DEADLINE {
            let _ = child.kill();
            let output = child.wait_with_output().expect("output");
            panic!(
                "teleecho-master {args:?} did not finish within {DEADLINE:?}: {}",
                String::from_utf8_lossy(&output.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn router_config(endpoint: &str) -> zenoh::Config {
    let mut config = zenoh::Config::default();
    config.insert_json5("mode", "\"router\"").unwrap();
    config
        .insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    config
        .insert_json5("listen/endpoints", &format!("[\"{endpoint}\"]"))
        .unwrap();
    config
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_console_process_finds_three_ambulances_through_a_router_and_streams_one() {
    let router_endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let router = timeout(DEADLINE, zenoh::open(router_config(&router_endpoint)))
        .await
        .expect("router in time")
        .expect("router");
    let frame = real_frame();
    let mut ambulances = Vec::new();
    for name in ["amb-1", "amb-2", "amb-3"] {
        let mut options = DataPlaneOptions::new(FLEET, name);
        options.connect.push(router_endpoint.clone());
        ambulances.push(Ambulance::start(name, options, frame.clone()).await);
    }
    // The console is to find what the router knows: wait until the router has all three
    // tokens (declarations reach it asynchronously), by watching them arrive.
    let watcher = router
        .liveliness()
        .declare_subscriber(format!("teleecho/{FLEET}/*"))
        .history(true)
        .await
        .expect("router-side liveliness subscriber");
    let mut online = std::collections::BTreeSet::new();
    while online.len() < 3 {
        let token = timeout(DEADLINE, watcher.recv_async())
            .await
            .expect("all three ambulances reach the router in time")
            .expect("token");
        online.insert(token.key_expr().to_string());
    }

    let listed = run_master(&[
        "ambulances",
        "--zenoh-connect",
        &router_endpoint,
        "--fleet",
        FLEET,
        "--timeout-s",
        "10",
    ]);
    let stdout = String::from_utf8_lossy(&listed.stdout);
    assert!(
        listed.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&listed.stderr)
    );
    assert_eq!(
        stdout.lines().collect::<Vec<_>>(),
        ["amb-1", "amb-2", "amb-3"]
    );

    let streamed = run_master(&[
        "stream",
        "--zenoh-connect",
        &router_endpoint,
        "--fleet",
        FLEET,
        "--ambulance",
        "amb-2",
        "--seconds",
        "2",
        "--timeout-s",
        "10",
        "--json",
    ]);
    let stdout = String::from_utf8_lossy(&streamed.stdout);
    assert!(
        streamed.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&streamed.stderr)
    );
    let report: serde_json::Value = serde_json::from_str(stdout.trim()).expect("json report");
    eprintln!("console's report: {report}");
    assert!(report["frames"].as_u64().unwrap() >= 20, "{report}");
    assert!(report["rate_hz"].as_f64().unwrap() > 15.0, "{report}");
    assert_eq!(
        report["points_per_frame"].as_f64().unwrap().round() as u64,
        frame.meta.codec.point_count
    );

    for ambulance in ambulances {
        ambulance.stop().await;
    }
    let _ = timeout(DEADLINE, router.close()).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_console_that_reads_few_frames_reports_the_rate_the_stream_arrives_at() {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let mut options = DataPlaneOptions::new(FLEET, "amb-rate");
    options.listen.push(endpoint.clone());
    let ambulance = Ambulance::start("amb-rate", options, real_frame()).await;
    let session = open_session(
        &StreamEndpoints {
            connect: vec![endpoint],
            listen: Vec::new(),
        },
        DEADLINE,
    )
    .await
    .expect("console session");
    let mut subscriber = CloudSubscriber::declare(&session, FLEET, "amb-rate")
        .await
        .expect("subscriber");
    // As in the exam: the console reads a frame only when it needs one and is busy in
    // between (fitting, planning), so its ring replaces most frames before they are read.
    let (first, last, read) = timeout(DEADLINE, async {
        let first = subscriber.next(DEADLINE).await.unwrap().expect("a frame");
        let mut last = first.clone();
        let mut read = 1u64;
        while last.meta.sequence < first.meta.sequence + 30 {
            tokio::time::sleep(Duration::from_millis(300)).await;
            last = subscriber.next(DEADLINE).await.unwrap().expect("a frame");
            read += 1;
        }
        (first, last, read)
    })
    .await
    .expect("thirty frames published in time");
    let report = subscriber.report();
    let _ = session.close().await;
    ambulance.stop().await;
    eprintln!(
        "read {read} frames, sequence {} to {}: {report:?}",
        first.meta.sequence, last.meta.sequence
    );
    assert_eq!(report.frames, read);
    assert_eq!(report.rejected, 0);
    // Every frame between the first and the last read arrived, or is counted as missed;
    // those that arrived but were not read were replaced in the ring.
    let span = last.meta.sequence - first.meta.sequence;
    assert!(report.received + report.missed > span, "{report:?}");
    assert!(
        report.superseded + read + report.missed > span,
        "{report:?}"
    );
    // The rate and bandwidth are the stream's: the publisher's sequence over its capture
    // times (about 30 Hz), not the console's reading rate (about 3 Hz here).
    let capture_span_s =
        (last.meta.capture_time_unix_ns - first.meta.capture_time_unix_ns) as f64 * 1e-9;
    let published_hz = span as f64 / capture_span_s;
    assert!(
        report.rate_hz > 0.5 * published_hz && report.rate_hz < 2.0 * published_hz,
        "{} Hz arriving, {published_hz:.1} Hz published: {report:?}",
        report.rate_hz
    );
    let published_mbit_per_s = published_hz * first.payload_bytes as f64 * 8e-6;
    assert!(
        report.mbit_per_s > 0.5 * published_mbit_per_s
            && report.mbit_per_s < 2.0 * published_mbit_per_s,
        "{} Mbit/s arriving, {published_mbit_per_s:.2} published: {report:?}",
        report.mbit_per_s
    );
    assert!(report.latency_ms_p50 > 0.0 && report.decoded_latency_ms_p50 > 0.0);
}

/// Resident memory of process `pid`, bytes (Linux).
fn rss_bytes(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).expect("proc status");
    let kb: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmRSS");
    kb * 1024
}

/// Frames the agent publishes while the console stalls.
const STALL_FRAMES: u64 = 40;

struct KillOnDrop(Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_console_that_stalls_resumes_on_the_newest_frame_and_the_agent_does_not_grow() {
    let certs = tempfile::tempdir().expect("tempdir");
    let made = run_master(&["certs", "--out", certs.path().to_str().expect("utf-8 path")]);
    assert!(made.status.success());
    let zenoh_endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let control = format!("127.0.0.1:{}", free_port());
    // The real agent process, its cloud made large (1 mm voxels, 0.1 mm quantisation,
    // colour: about 350 kB a frame, with an uplink budget far above it so the agent keeps
    // them that large) so that frames piling up anywhere in it would show above the
    // allocator's noise (about 2 MB either way over 2 s, measured).
    let slave = Path::new(env!("CARGO_BIN_EXE_teleecho-master")).with_file_name("teleecho-slave");
    let agent = KillOnDrop(
        Command::new(slave)
            .args(["--sim", "--listen", &control, "--certs"])
            .arg(certs.path())
            .args(["--zenoh-listen", &zenoh_endpoint, "--fleet", FLEET])
            .args([
                "--cloud-voxel-mm",
                "1",
                "--cloud-precision-mm",
                "0.1",
                "--cloud-colour",
                "--uplink-budget-mbps",
                "10000",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("teleecho-slave starts"),
    );
    let pid = agent.0.id();
    let session = open_session(
        &StreamEndpoints {
            connect: vec![zenoh_endpoint],
            listen: Vec::new(),
        },
        DEADLINE,
    )
    .await
    .expect("console session");
    let mut subscriber = CloudSubscriber::declare(&session, FLEET, "ambulance-1")
        .await
        .expect("subscriber");
    // Warm up: a few frames through, so the agent's buffers have their steady-state size.
    let mut first = None;
    for _ in 0..10 {
        first = subscriber.next(DEADLINE).await.expect("subscriber");
        assert!(
            first.is_some(),
            "no frame from the agent within {DEADLINE:?}"
        );
    }
    let first = first.expect("frames");
    let rss_before = rss_bytes(pid);
    // The stall under test: the console does not read for at least 2 s and until the
    // agent has published 40 frames meanwhile (counted where they arrive, before the
    // ring), so the frames a queue would hold are well above the allocator's noise
    // however slowly a loaded machine renders them.
    let received_before = subscriber.report().received;
    let stall_deadline = teleecho_link::clock::now() + DEADLINE;
    tokio::time::sleep(Duration::from_secs(2)).await;
    while subscriber.report().received < received_before + STALL_FRAMES {
        assert!(
            teleecho_link::clock::now() < stall_deadline,
            "fewer than {STALL_FRAMES} frames published within {DEADLINE:?} of stalling"
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    let rss_after = rss_bytes(pid);
    let resumed = subscriber
        .next(DEADLINE)
        .await
        .expect("subscriber")
        .expect("a frame was kept");
    let age_s = teleecho_link::clock::unix_now_ns()
        .saturating_sub(resumed.meta.capture_time_unix_ns) as f64
        * 1e-9;
    let fresh = subscriber
        .next(DEADLINE)
        .await
        .unwrap()
        .expect("a fresh frame");
    eprintln!(
        "frames of {} bytes; before the stall {}, resumed on {} (captured {age_s:.3} s before), \
         then {}; agent RSS {:.1} -> {:.1} MB",
        first.payload_bytes,
        first.meta.sequence,
        resumed.meta.sequence,
        fresh.meta.sequence,
        rss_before as f64 / 1e6,
        rss_after as f64 / 1e6
    );
    assert!(
        first.payload_bytes > 100_000,
        "{} bytes",
        first.payload_bytes
    );
    // Frames went on during the stall, and the console was handed the newest one: the
    // frame after it is the next the agent publishes, not a stale backlog.
    assert!(resumed.meta.sequence >= first.meta.sequence + 3);
    assert!(fresh.meta.sequence > resumed.meta.sequence);
    assert!(
        fresh.meta.sequence <= resumed.meta.sequence + 2,
        "{} frames were queued behind the newest",
        fresh.meta.sequence - resumed.meta.sequence - 1
    );
    // Had the stall's frames queued anywhere in the agent, its memory would have grown by
    // at least their size; the allocator's own noise is under 2 MB either way (measured).
    let frames_in_stall = resumed.meta.sequence - first.meta.sequence;
    let queued_bytes = frames_in_stall * first.payload_bytes as u64;
    assert!(
        rss_after < rss_before + queued_bytes,
        "agent memory grew by {} bytes over a stall of {frames_in_stall} frames ({queued_bytes} bytes)",
        rss_after.saturating_sub(rss_before)
    );
    assert_eq!(subscriber.rejected(), 0);

    // The co-registration, as the ambulance reports it and after a fresh one on request.
    let report = query_registration(&session, FLEET, "ambulance-1", false, DEADLINE)
        .await
        .expect("registration report");
    assert!(report.ok, "{report:?}");
    assert_eq!(report.cameras.len(), 2);
    assert!(
        report.cameras.iter().all(|c| c.residual_max_m < 0.005),
        "{report:?}"
    );
    let redone = query_registration(&session, FLEET, "ambulance-1", true, DEADLINE)
        .await
        .expect("redone registration report");
    assert!(redone.ok && redone.attempt > report.attempt, "{redone:?}");
    eprintln!(
        "co-registration attempt {} -> {}: residuals {:?} mm",
        report.attempt,
        redone.attempt,
        redone
            .cameras
            .iter()
            .map(|c| (c.residual_rms_m * 1e3 * 100.0).round() / 100.0)
            .collect::<Vec<_>>()
    );
    let _ = session.close().await;
    drop(agent);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn hostile_payloads_on_the_cloud_key_are_rejected_and_the_stream_goes_on() {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let mut options = DataPlaneOptions::new(FLEET, "amb-hostile");
    options.listen.push(endpoint.clone());
    let plane = DataPlane::open(options).await.expect("plane");
    let key = plane.keys().cloud.clone();
    let session = open_session(
        &StreamEndpoints {
            connect: vec![endpoint],
            listen: Vec::new(),
        },
        DEADLINE,
    )
    .await
    .expect("console session");
    let mut subscriber = CloudSubscriber::declare(&session, FLEET, "amb-hostile")
        .await
        .expect("subscriber");
    let frame = real_frame();
    let good_meta = frame.meta.to_json_bytes().unwrap();
    let publisher = plane.session().declare_publisher(key).wait().unwrap();
    // Wait until the console's subscriber is matched, then send garbage before a good frame.
    let matched_by = tokio::time::Instant::from_std(teleecho_link::clock::now()) + DEADLINE;
    while !publisher.matching_status().await.unwrap().matching() {
        assert!(
            tokio::time::Instant::from_std(teleecho_link::clock::now()) < matched_by,
            "never matched"
        );
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let mut truncated = frame.payload.clone();
    truncated.truncate(truncated.len() / 2);
    let hostile: Vec<(Vec<u8>, Option<Vec<u8>>)> = vec![
        (
            b"DRACO\x02\x02\x00\x00\x00garbage".to_vec(),
            Some(good_meta.clone()),
        ),
        (truncated, Some(good_meta.clone())),
        (frame.payload.clone(), None),
        (frame.payload.clone(), Some(b"{\"version\":1}".to_vec())),
        (frame.payload.clone(), Some(vec![0xff; 40])),
    ];
    for (payload, attachment) in hostile {
        let put = publisher.put(payload);
        match attachment {
            Some(a) => put.attachment(a).await.unwrap(),
            None => put.await.unwrap(),
        }
        // One at a time: the console's ring keeps only the newest sample.
        let got = subscriber
            .next_attempt(DEADLINE)
            .await
            .expect("subscriber")
            .expect("the sample arrived");
        let error = got.expect_err("a hostile sample decoded");
        eprintln!("refused: {error:#}");
    }
    publisher
        .put(frame.payload.clone())
        .attachment(good_meta)
        .await
        .unwrap();
    let good = subscriber
        .next(DEADLINE)
        .await
        .unwrap()
        .expect("the good frame");
    assert_eq!(
        good.cloud.points_m.len() as u64,
        frame.meta.codec.point_count
    );
    let _ = session.close().await;
    let _ = plane.close().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_eclipse_zenoh_python_client_receives_and_dracopy_decodes_a_frame() {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/zenoh_cloud.py");
    if !python::available(
        "the_eclipse_zenoh_python_client_receives_and_dracopy_decodes_a_frame",
        &script,
        "eclipse-zenoh and DracoPy",
    ) {
        return;
    }
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let mut options = DataPlaneOptions::new(FLEET, "amb-py");
    options.listen.push(endpoint.clone());
    let frame = real_frame();
    let key = options.keys().unwrap().cloud;
    let ambulance = Ambulance::start("py", options, frame.clone()).await;
    let out = tokio::task::spawn_blocking(move || {
        python::run(&script, &["receive", &endpoint, &key, "20"])
    })
    .await
    .unwrap()
    .expect("the script ran");
    python::check(&out, "Python console");
    ambulance.stop().await;
    let report: serde_json::Value = serde_json::from_str(out.stdout.trim()).unwrap();
    assert_eq!(report["frame"], "robot_base");
    assert_eq!(report["cameras"], serde_json::json!(["cam0", "cam1"]));
    assert_eq!(
        report["points"].as_u64().unwrap(),
        frame.meta.codec.point_count
    );
    // Every frame carries the same points: DracoPy's decode matches ours within the step.
    let ours = teleecho_cloud::decode(&frame.payload).unwrap().points_m;
    let step = frame.meta.codec.step_m;
    for axis in 0..3 {
        let min = ours
            .iter()
            .map(|p| f64::from(p[axis]))
            .fold(f64::INFINITY, f64::min);
        let max = ours
            .iter()
            .map(|p| f64::from(p[axis]))
            .fold(f64::NEG_INFINITY, f64::max);
        let mean = ours.iter().map(|p| f64::from(p[axis])).sum::<f64>() / ours.len() as f64;
        assert!((report["min"][axis].as_f64().unwrap() - min).abs() <= step);
        assert!((report["max"][axis].as_f64().unwrap() - max).abs() <= step);
        assert!((report["mean"][axis].as_f64().unwrap() - mean).abs() <= step);
    }
}
