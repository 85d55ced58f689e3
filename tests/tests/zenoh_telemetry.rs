//! The ambulance's zenoh data plane on loopback: telemetry reaches a subscriber as CDR on
//! exactly the documented keys, and the liveliness token lists the ambulance until close.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use std::borrow::Cow;
use std::time::Duration;
use teleecho_testkit::free_port;

use teleecho_dataplane::ros2::{
    CdrMessage, Header, Point, Pose, PoseStamped, Quaternion, Time, Vector3, Wrench, WrenchStamped,
};
use teleecho_dataplane::{DataPlaneKeys, DataPlaneOptions};
use teleecho_slave_agent::data_plane::{DataPlane, TelemetryFeed, TelemetrySample};
use tokio::time::timeout;
use zenoh::Session;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::sample::{Sample, SampleKind};

/// Generous: loopback needs milliseconds, but CI machines are slow and shared.
const DEADLINE: Duration = Duration::from_secs(20);
/// How often the readiness loop republishes while waiting for the first sample.
const REPUBLISH_EVERY: Duration = Duration::from_millis(10);

async fn open_data_plane(fleet: &str, ambulance: &str) -> (DataPlane, String) {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let mut options = DataPlaneOptions::new(fleet, ambulance);
    options.listen = vec![endpoint.clone()];
    let plane = timeout(DEADLINE, DataPlane::open(options))
        .await
        .expect("open timed out")
        .expect("open");
    (plane, endpoint)
}

/// A console-like peer that connects to `endpoint` only (no listening, no multicast).
async fn open_console(endpoint: &str) -> Session {
    let mut config = zenoh::Config::default();
    config.insert_json5("mode", r#""peer""#).unwrap();
    config
        .insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    config.insert_json5("listen/endpoints", "[]").unwrap();
    config
        .insert_json5("connect/endpoints", &format!(r#"["{endpoint}"]"#))
        .unwrap();
    timeout(DEADLINE, zenoh::open(config))
        .await
        .expect("console open timed out")
        .expect("console open")
}

async fn subscribe(session: &Session, key: &str) -> Subscriber<FifoChannelHandler<Sample>> {
    timeout(DEADLINE, session.declare_subscriber(key.to_owned()))
        .await
        .expect("declare subscriber timed out")
        .expect("declare subscriber")
}

fn pose_sample() -> PoseStamped {
    PoseStamped {
        header: Header {
            stamp: Time::from_micros(12_345_678),
            frame_id: Cow::Borrowed("robot_base"),
        },
        pose: Pose {
            position: Point {
                x: 0.4,
                y: -0.1,
                z: 0.25,
            },
            orientation: Quaternion {
                x: 0.0,
                y: 1.0,
                z: 0.0,
                w: 0.0,
            },
        },
    }
}

fn wrench_sample() -> WrenchStamped {
    WrenchStamped {
        header: Header {
            stamp: Time::from_micros(12_346_000),
            frame_id: Cow::Borrowed("probe_tip"),
        },
        wrench: Wrench {
            force: Vector3 {
                x: 0.1,
                y: -0.2,
                z: 6.5,
            },
            torque: Vector3 {
                x: 0.01,
                y: 0.0,
                z: -0.02,
            },
        },
    }
}

/// Readiness wait, not a retry: zenoh gives no signal here for "the ambulance has learnt
/// of this subscriber", and a sample put before that is (correctly) not delivered. So the
/// feed republishes `sample` every few milliseconds, all under one overall deadline, until
/// `done` accepts a received sample, which is returned. Every copy that arrives must be
/// exactly right, so this hides no flakiness.
async fn republish_until(
    feed: &TelemetryFeed,
    sample: &TelemetrySample,
    subscriber: &Subscriber<FifoChannelHandler<Sample>>,
    mut done: impl FnMut(&Sample) -> bool,
) -> Sample {
    let mut tick = tokio::time::interval(REPUBLISH_EVERY);
    timeout(DEADLINE, async {
        loop {
            tokio::select! {
                received = subscriber.recv_async() => {
                    let received = received.expect("subscriber closed");
                    if done(&received) {
                        break received;
                    }
                }
                _ = tick.tick() => {
                    feed.try_publish(sample.clone());
                }
            }
        }
    })
    .await
    .expect("the awaited telemetry sample did not arrive before the deadline")
}

fn force_z(sample: &Sample) -> f64 {
    WrenchStamped::decode_cdr(&sample.payload().to_bytes())
        .expect("decode wrench")
        .wrench
        .force
        .z
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn telemetry_arrives_as_cdr_on_the_documented_keys() {
    let (plane, endpoint) = open_data_plane("testfleet", "amb-1").await;
    assert_eq!(plane.keys().wrench, "teleecho/testfleet/amb-1/wrench");
    assert_eq!(
        plane.keys().probe_pose,
        "teleecho/testfleet/amb-1/probe_pose"
    );

    let console = open_console(&endpoint).await;
    // The subscribers use the literal keys, not DataPlaneKeys: they are the interface.
    let wrench_sub = subscribe(&console, "teleecho/testfleet/amb-1/wrench").await;
    let pose_sub = subscribe(&console, "teleecho/testfleet/amb-1/probe_pose").await;

    let (feed, task) = plane.spawn_publisher(128);

    let wrench = wrench_sample();
    let received = republish_until(
        &feed,
        &TelemetrySample::Wrench(wrench.clone()),
        &wrench_sub,
        |_| true,
    )
    .await;
    assert_eq!(
        received.key_expr().as_str(),
        "teleecho/testfleet/amb-1/wrench"
    );
    assert_eq!(received.kind(), SampleKind::Put);
    let bytes = received.payload().to_bytes();
    assert_eq!(
        &bytes[..4],
        &[0x00, 0x01, 0x00, 0x00],
        "CDR_LE encapsulation"
    );
    let decoded = WrenchStamped::decode_cdr(&bytes).expect("decode wrench");
    assert_eq!(decoded, wrench);
    assert_eq!(decoded.header.frame_id, "probe_tip");
    assert_eq!(decoded.header.stamp.to_micros(), Some(12_346_000));

    let pose = pose_sample();
    let received = republish_until(
        &feed,
        &TelemetrySample::ProbePose(pose.clone()),
        &pose_sub,
        |_| true,
    )
    .await;
    assert_eq!(
        received.key_expr().as_str(),
        "teleecho/testfleet/amb-1/probe_pose"
    );
    let decoded = PoseStamped::decode_cdr(&received.payload().to_bytes()).expect("decode pose");
    assert_eq!(decoded, pose);
    assert_eq!(decoded.header.frame_id, "robot_base");

    // Now that the route exists, a burst goes through in order. Congestion control Drop
    // allows zenoh to drop some on a loaded machine, so the test checks order, not count;
    // a sentinel republished behind the burst marks its end.
    for i in 0..50 {
        let mut w = wrench_sample();
        w.wrench.force.z = f64::from(i);
        // 50 samples (plus a few readiness copies) fit the 128-slot queue: none is dropped.
        assert!(feed.try_publish(TelemetrySample::Wrench(w)));
    }
    let mut sentinel = wrench_sample();
    sentinel.wrench.force.z = 1000.0;
    let mut burst = Vec::new();
    republish_until(
        &feed,
        &TelemetrySample::Wrench(sentinel),
        &wrench_sub,
        |sample| {
            let z = force_z(sample);
            // Readiness-loop copies of the first wrench (6.5) may still be in flight.
            if z != 1000.0 && z != 6.5 {
                burst.push(z);
            }
            z == 1000.0
        },
    )
    .await;
    assert!(!burst.is_empty());
    assert!(
        burst.windows(2).all(|w| w[0] < w[1]),
        "out of order: {burst:?}"
    );
    assert!(burst.iter().all(|z| (0.0..50.0).contains(z)), "{burst:?}");

    let stats = feed.stats();
    assert_eq!((stats.rejected, stats.failed), (0, 0), "{stats:?}");
    timeout(DEADLINE, task.close())
        .await
        .expect("close timed out")
        .expect("close");
    assert!(feed.is_closed());
    assert!(!feed.try_publish(TelemetrySample::Wrench(wrench_sample())));
    timeout(DEADLINE, console.close())
        .await
        .expect("console close timed out")
        .expect("console close");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn liveliness_lists_the_ambulance_until_close() {
    let (plane, endpoint) = open_data_plane("livefleet", "amb-7").await;
    let console = open_console(&endpoint).await;
    let fleet = DataPlaneKeys::fleet_ambulances("livefleet").unwrap();
    assert_eq!(fleet, "teleecho/livefleet/*");

    // history(true): tokens already declared are delivered as Put, so there is no race with
    // the connection coming up; the Put is the readiness signal.
    let watcher = timeout(
        DEADLINE,
        console
            .liveliness()
            .declare_subscriber(fleet.clone())
            .history(true),
    )
    .await
    .expect("liveliness subscriber timed out")
    .expect("liveliness subscriber");
    let appeared = timeout(DEADLINE, watcher.recv_async())
        .await
        .expect("token never appeared")
        .expect("watcher closed");
    assert_eq!(appeared.kind(), SampleKind::Put);
    assert_eq!(appeared.key_expr().as_str(), "teleecho/livefleet/amb-7");

    // What a console does to list the fleet: a liveliness get on teleecho/<fleet>/*.
    let replies = timeout(DEADLINE, console.liveliness().get(fleet.clone()))
        .await
        .expect("liveliness get timed out")
        .expect("liveliness get");
    let mut listed = Vec::new();
    while let Ok(reply) = timeout(DEADLINE, replies.recv_async())
        .await
        .expect("liveliness replies timed out")
    {
        listed.push(
            reply
                .into_result()
                .expect("ok reply")
                .key_expr()
                .to_string(),
        );
    }
    assert_eq!(listed, ["teleecho/livefleet/amb-7"]);

    // Closing the ambulance's data plane (here through the publisher task, as the agent
    // does) undeclares the token: the watcher sees a Delete.
    let (_feed, task) = plane.spawn_publisher(8);
    timeout(DEADLINE, task.close())
        .await
        .expect("close timed out")
        .expect("close");
    let gone = timeout(DEADLINE, watcher.recv_async())
        .await
        .expect("token never disappeared")
        .expect("watcher closed");
    assert_eq!(gone.kind(), SampleKind::Delete);
    assert_eq!(gone.key_expr().as_str(), "teleecho/livefleet/amb-7");

    timeout(DEADLINE, console.close())
        .await
        .expect("console close timed out")
        .expect("console close");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn data_plane_refuses_bad_names_and_endpoints() {
    let mut options = DataPlaneOptions::new("fleet/with/slashes", "amb");
    options.listen = vec![format!("tcp/127.0.0.1:{}", free_port())];
    assert!(DataPlane::open(options).await.is_err());
    let mut options = DataPlaneOptions::new("fleet", "amb");
    options.connect = vec!["not an endpoint".to_owned()];
    assert!(DataPlane::open(options).await.is_err());
}
