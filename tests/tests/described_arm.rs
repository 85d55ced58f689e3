//! The console plans with the arm the ambulance describes in its `HelloAck`, not with one
//! of its own: two simulated ambulances over real QUIC, one as built and one whose upper
//! arm and forearm are 20 cm shorter each, receive the same landing request from the
//! console's planning job. The first plan is made; the second is refused for reach, as the
//! short arm's own kinematics say. Every await has a deadline.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use nalgebra::{Point3, Vector3};
use teleecho_body::{BodyParams, Landmarks, synthesize};
use teleecho_console::Console;
use teleecho_console::planning::PlanRequest;
use teleecho_master_core::plan::{BodyFrame, PlanRefusal, ProbeOrientation, TargetGoal};
use teleecho_master_core::{MasterConfig, MasterEvent};
use teleecho_protocol::{PlanId, RobotState, Role};
use teleecho_robot_model::RobotModel;
use teleecho_robot_model::iiwa::{D_EW_M, D_SE_M};
use teleecho_slave_core::SlaveConfig;
use teleecho_tests::quic::{DEADLINE, TestFleet};

/// How much shorter the short arm's upper arm and forearm are, metres.
const SHORTER_M: f64 = 0.2;

/// Connects to an agent over `hardware` and returns what the console received: the
/// ambulance's model (from its `HelloAck`) and the arm's state (from its telemetry).
async fn described(hardware: teleecho_slave_core::Hardware) -> (RobotModel, RobotState) {
    let fleet = TestFleet::start_with(SlaveConfig::default(), hardware).await;
    let identity = fleet.identity(Role::Console, "console-test");
    let mut console = tokio::time::timeout(
        DEADLINE,
        Console::connect(fleet.console(Some(identity), MasterConfig::default())),
    )
    .await
    .expect("connected in time")
    .expect("connected");
    let ack = console.hello_ack().expect("HelloAck").clone();
    let model = RobotModel::from_description(&ack.ambulance).expect("a valid description");
    let state = console
        .wait_for("the arm's state", DEADLINE, |event| match event {
            MasterEvent::RobotState(state) => Some(state),
            _ => None,
        })
        .await
        .expect("robot state");
    console.close().await;
    fleet.agent.shutdown().await;
    (model, state)
}

/// The console's landing request at the default patient's xiphoid, planned with `arm`:
/// the true body stands in for both the cloud and the fit.
fn landing_at_xiphoid(model: &RobotModel, state: &RobotState) -> PlanRequest {
    let body = synthesize(&BodyParams::default()).unwrap();
    let landmarks = Landmarks::from_mesh(&body).unwrap();
    let robot_base_from_bed = model.bed_from_robot_base.inverse();
    let in_robot_base: Vec<Point3<f64>> = body
        .vertices_m
        .iter()
        .map(|v| robot_base_from_bed * v)
        .collect();
    PlanRequest {
        goal: TargetGoal {
            name: "xiphoid".into(),
            point_m: robot_base_from_bed * landmarks.xiphoid_m,
            outward_guess: robot_base_from_bed * Vector3::z(),
            body: BodyFrame::from_bed(&robot_base_from_bed),
            orientation: ProbeOrientation::Across { in_plane_rad: 0.0 },
        },
        plan_id: PlanId(1),
        label: "xiphoid".into(),
        state: state.clone(),
        cloud_m: in_robot_base
            .iter()
            .map(|p| [p.x as f32, p.y as f32, p.z as f32])
            .collect(),
        fitted_m: in_robot_base,
        triangles: body.triangles.clone(),
        arm: model.arm,
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_console_plans_with_the_arm_the_ambulance_describes() {
    let as_built = teleecho_tests::sim_hardware();
    let mut short = teleecho_tests::sim_hardware();
    short.model.arm.kinematics.joints[2].d_m -= SHORTER_M;
    short.model.arm.kinematics.joints[4].d_m -= SHORTER_M;

    let (built_model, built_state) = described(as_built).await;
    let (short_model, short_state) = described(short).await;
    // The console holds the ambulance's own numbers, the mount and the probe included.
    let built_joints = built_model.arm.kinematics.joints;
    let short_joints = short_model.arm.kinematics.joints;
    assert!((built_joints[2].d_m - D_SE_M).abs() < 1e-12);
    assert!((short_joints[2].d_m - (D_SE_M - SHORTER_M)).abs() < 1e-12);
    assert!((short_joints[4].d_m - (D_EW_M - SHORTER_M)).abs() < 1e-12);
    assert_eq!(short_model.probe, built_model.probe);
    assert!(
        built_model.arm.flange_from_probe_tip.rotation.angle() > 3.0,
        "the simulated ambulance mounts its probe half a turn round (not the default tool)"
    );

    let planned = tokio::task::spawn_blocking(move || {
        (
            landing_at_xiphoid(&built_model, &built_state).run(),
            landing_at_xiphoid(&short_model, &short_state).run(),
        )
    });
    let (built, short) = tokio::time::timeout(std::time::Duration::from_secs(120), planned)
        .await
        .expect("planned in time")
        .unwrap();
    let built = built.expect("the arm as built reaches the xiphoid");
    assert!(built.landing.plan.waypoints.len() > 2);
    match short {
        Err(PlanRefusal::Unreachable { .. }) => {}
        Err(other) => panic!("the short arm's plan was refused, but not for reach: {other}"),
        Ok(_) => panic!("the console planned the short arm as if it were the default one"),
    }
}
