//! The real agent's robot loop publishes on zenoh: probe pose and wrench as ROS 2 CDR on
//! the documented keys, at their rates' worth of samples, and a liveliness token.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use std::time::Duration;
use teleecho_testkit::free_port;

use teleecho_dataplane::DataPlaneOptions;
use teleecho_dataplane::ros2::{CdrMessage, PoseStamped, WrenchStamped};
use teleecho_link::{CertificateAuthority, IdentityRequest, LinkSettings};
use teleecho_protocol::Role;
use teleecho_slave_agent::{Agent, AgentOptions};
use teleecho_slave_core::SlaveConfig;
use tokio::time::timeout;

const DEADLINE: Duration = Duration::from_secs(20);

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_agent_streams_probe_pose_and_wrench_as_cdr_and_is_listed_by_liveliness() {
    let ca = CertificateAuthority::generate("telemetry", 1).unwrap();
    let ambulance = ca
        .issue(&IdentityRequest::valid_for_days(
            Role::Ambulance,
            "amb-7",
            1,
        ))
        .unwrap();
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let mut data_plane = DataPlaneOptions::new("test-fleet", "amb-7");
    data_plane.listen = vec![endpoint.clone()];
    let agent = timeout(
        DEADLINE,
        Agent::spawn(
            AgentOptions {
                listen: "127.0.0.1:0".parse().unwrap(),
                ca: ca.cert_der(),
                identity: ambulance.identity(),
                core: SlaveConfig {
                    ambulance_id: "amb-7".into(),
                    ..SlaveConfig::default()
                },
                link: LinkSettings::default(),
                controller: Default::default(),
                data_plane: Some(data_plane),
                cloud: None,
            },
            teleecho_tests::sim_hardware(),
        ),
    )
    .await
    .expect("in time")
    .expect("agent starts");

    let mut config = zenoh::Config::default();
    config.insert_json5("mode", r#""peer""#).unwrap();
    config
        .insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    config.insert_json5("listen/endpoints", "[]").unwrap();
    config
        .insert_json5("connect/endpoints", &format!(r#"["{endpoint}"]"#))
        .unwrap();
    let console = timeout(DEADLINE, zenoh::open(config))
        .await
        .expect("in time")
        .expect("console session");
    let wrench = timeout(
        DEADLINE,
        console.declare_subscriber("teleecho/test-fleet/amb-7/wrench"),
    )
    .await
    .expect("in time")
    .expect("subscriber");
    let pose = timeout(
        DEADLINE,
        console.declare_subscriber("teleecho/test-fleet/amb-7/probe_pose"),
    )
    .await
    .expect("in time")
    .expect("subscriber");

    // The loop publishes continuously: the first samples arrive once the subscription has
    // propagated, then they keep coming with increasing stamps.
    let mut stamps = Vec::new();
    while stamps.len() < 50 {
        let sample = timeout(DEADLINE, wrench.recv_async())
            .await
            .expect("a wrench in time")
            .expect("wrench stream open");
        let decoded = WrenchStamped::decode_cdr(&sample.payload().to_bytes()).expect("CDR");
        assert_eq!(decoded.header.frame_id, "probe_tip");
        assert!(
            decoded.wrench.force.z.abs() < 1.0,
            "the arm at home presses nothing"
        );
        stamps.push(decoded.header.stamp.to_micros().expect("valid stamp"));
    }
    assert!(stamps.windows(2).all(|w| w[1] > w[0]), "{stamps:?}");
    let sample = timeout(DEADLINE, pose.recv_async())
        .await
        .expect("a pose in time")
        .expect("pose stream open");
    let decoded = PoseStamped::decode_cdr(&sample.payload().to_bytes()).expect("CDR");
    assert_eq!(decoded.header.frame_id, "robot_base");
    // Home: the simulated arm's home pose (0.35 m above the bed centre).
    let home = teleecho_slave_sim::SimRobot::new(teleecho_slave_sim::SimRobotConfig::default())
        .robot_base_from_probe_tip()
        .translation
        .vector;
    let reported = nalgebra::Vector3::new(
        decoded.pose.position.x,
        decoded.pose.position.y,
        decoded.pose.position.z,
    );
    assert!((reported - home).norm() < 0.01, "{decoded:?}");

    let alive = timeout(DEADLINE, console.liveliness().get("teleecho/test-fleet/*"))
        .await
        .expect("in time")
        .expect("liveliness query");
    let mut listed = Vec::new();
    while let Ok(reply) = timeout(DEADLINE, alive.recv_async())
        .await
        .expect("in time")
    {
        if let Ok(sample) = reply.result() {
            listed.push(sample.key_expr().to_string());
        }
    }
    assert_eq!(listed, vec!["teleecho/test-fleet/amb-7".to_owned()]);
    timeout(DEADLINE, console.close())
        .await
        .expect("in time")
        .expect("close");
    timeout(DEADLINE, agent.shutdown()).await.expect("in time");
}
