//! The graphical console driven headless by its accessibility labels (egui_kittest): the
//! operator's whole flow against a loopback ambulance in this process, and the stops
//! that must be reachable from every state. Waits block on the backend's change signal
//! with a deadline; nothing sleeps.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use std::net::TcpListener;
use std::sync::Arc;
use std::time::Duration;
use teleecho_testkit::free_port;

use teleecho_link::clock;

use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use nalgebra::{Isometry3, Translation3};
use teleecho_console::gui::app::{AppOptions, ConsoleApp};
use teleecho_console::gui::backend::{Backend, BackendOptions};
use teleecho_console::gui::command::{Command, Issued, LoopbackRequest, Source};
use teleecho_console::gui::input::DeviceKind;
use teleecho_console::gui::snapshot::{Phase, Snapshot, TargetStatus};
use teleecho_haptic::{Buttons, DeviceSample, ScriptedDevice};
use teleecho_protocol::RobotMode;

const ESTOP: &str = "E-STOP (F12)";
const ABORT: &str = "Abort (Esc)";
/// The first target the exam reaches from the robot at the patient's right.
const TARGET: &str = "fast_subxiphoid";

fn app(loopback: Option<LoopbackRequest>) -> ConsoleApp {
    let backend = Backend::spawn(BackendOptions {
        operator: "test-operator".into(),
        session: teleecho_master_core::MasterConfig::default(),
        link: teleecho_link::LinkSettings::default(),
        model: Arc::new(teleecho_master_core::shape::shipped_model().expect("model")),
        local: Some(Arc::new(teleecho_master::loopback::SimLoopback)),
    })
    .expect("backend");
    ConsoleApp::new(
        backend,
        None,
        AppOptions {
            loopback_menu: loopback,
            ..Default::default()
        },
    )
}

fn harness(app: ConsoleApp) -> Harness<'static, ConsoleApp> {
    Harness::builder()
        .with_size(egui::vec2(1400.0, 1000.0))
        .build_ui_state(|ui, app: &mut ConsoleApp| app.ui(ui), app)
}

/// Steps the UI until `done` holds for the snapshot it drew, waiting on the backend's
/// change signal in between; panics with the log's tail after `deadline`.
fn wait_until(
    h: &mut Harness<'static, ConsoleApp>,
    what: &str,
    deadline: Duration,
    done: impl Fn(&Snapshot) -> bool,
) {
    let until = clock::now() + deadline;
    loop {
        h.step();
        // The emergency stop is one click away in every state the UI passes through.
        assert!(
            h.query_by_label(ESTOP).is_some(),
            "no E-stop while waiting for {what}"
        );
        if done(h.state().view()) {
            return;
        }
        let remaining = until.saturating_duration_since(clock::now());
        if remaining.is_zero() {
            let log: Vec<String> = h
                .state()
                .view()
                .log
                .iter()
                .rev()
                .take(25)
                .map(|l| l.text.clone())
                .collect();
            panic!("timed out after {deadline:?} waiting for {what}; log, newest first: {log:#?}");
        }
        let seen = h.state().view().version;
        h.state()
            .backend()
            .shared()
            .wait_newer(seen, remaining.min(Duration::from_millis(500)));
    }
}

/// Frames drawn after an input, enough for egui to handle the event and lay out what it
/// opened (a window takes a sizing pass). A fixed count, not `Harness::run`: the backend
/// publishes snapshots while the test runs, so the UI never settles and `run` would fail
/// whenever a snapshot lands mid-way.
const FRAMES_PER_INPUT: usize = 4;

/// Draws [`FRAMES_PER_INPUT`] frames.
fn frames(h: &mut Harness<'static, ConsoleApp>) {
    h.run_steps(FRAMES_PER_INPUT);
}

fn click(h: &mut Harness<'static, ConsoleApp>, label: &str) {
    h.get_by_label(label).click();
    frames(h);
}

/// Sends a command past the UI, as any sender could.
fn send(h: &Harness<'static, ConsoleApp>, command: Command) {
    h.state().backend().send(Issued {
        source: Source::Operator,
        command,
    });
}

/// Lets the backend catch up with every command the UI has sent: a marker command goes
/// through the same queue, and once its log line is there, every earlier command has
/// been carried out.
fn settle(h: &mut Harness<'static, ConsoleApp>) {
    h.step();
    let protocol = h.state().view().protocol;
    let marker = format!("operator: select the {} protocol", protocol.as_str());
    let before = h
        .state()
        .view()
        .log
        .iter()
        .filter(|l| l.text == marker)
        .count();
    send(h, Command::SelectProtocol(protocol));
    wait_until(h, "the backend to settle", Duration::from_secs(10), |v| {
        v.log.iter().filter(|l| l.text == marker).count() > before
    });
}

/// Clicks a listing button and waits until `ambulance` is listed online (liveliness).
fn list_and_find(h: &mut Harness<'static, ConsoleApp>, button: &str, ambulance: &str) {
    click(h, button);
    wait_until(h, "the ambulance online", Duration::from_secs(30), |v| {
        v.connection.ambulances_seen.iter().any(|a| a == ambulance)
    });
}

fn disconnect(h: &mut Harness<'static, ConsoleApp>) {
    click(h, "Session");
    click(h, "Disconnect");
    wait_until(h, "the session closed", Duration::from_secs(20), |v| {
        v.connection.phase == Phase::Disconnected
    });
}

fn logged(view: &Snapshot, text: &str) -> bool {
    view.log.iter().any(|l| l.text.contains(text))
}

fn target_status(view: &Snapshot, name: &str) -> Option<TargetStatus> {
    view.targets
        .iter()
        .find(|t| t.name == name)
        .map(|t| t.status.clone())
}

#[test]
fn without_a_session_the_stops_are_there_and_the_keys_issue_them() {
    let mut h = harness(app(None));
    frames(&mut h);
    h.get_by_label(ESTOP);
    h.get_by_label(ABORT);
    click(&mut h, ESTOP);
    h.key_press(egui::Key::F12);
    frames(&mut h);
    h.key_press(egui::Key::Escape);
    frames(&mut h);
    wait_until(
        &mut h,
        "the stops in the log",
        Duration::from_secs(10),
        |v| {
            v.log
                .iter()
                .filter(|l| l.text == "operator: EMERGENCY STOP")
                .count()
                == 2
                && logged(v, "operator: ABORT")
                && logged(v, "cannot e-stop: not connected")
        },
    );
    // Nothing to approve without a session: no plan, no approval button.
    assert!(h.query_by_label("Approve plan…").is_none());
    assert!(h.query_by_label("Approve registration").is_none());
}

#[test]
fn a_bad_address_in_the_connect_form_is_refused_in_the_form() {
    let mut h = harness(app(None));
    frames(&mut h);
    click(&mut h, "Session");
    click(&mut h, "Connect to an ambulance…");
    let address = h.get_by_label("Address");
    address.focus();
    frames(&mut h);
    h.get_by_label("Address").type_text(" not-an-address");
    frames(&mut h);
    click(&mut h, "Connect");
    assert!(h.query_by_label_contains("is not an address").is_some());
    assert_eq!(h.state().view().connection.phase, Phase::Disconnected);
    h.get_by_label(ESTOP);
}

#[test]
fn the_operator_connects_approves_the_fit_plans_approves_watches_and_aborts() {
    let zenoh_listen = format!("tcp/127.0.0.1:{}", free_port());
    let mut loopback = LoopbackRequest::new(zenoh_listen.clone());
    loopback.breathing = false;
    loopback.seed = Some(3);
    let mut h = harness(app(Some(loopback)));
    frames(&mut h);

    // Connect in loopback from the menu.
    click(&mut h, "Session");
    click(&mut h, "Start loopback ambulance");
    wait_until(
        &mut h,
        "the loopback session",
        Duration::from_secs(120),
        |v| v.connection.phase == Phase::Connected,
    );
    h.get_by_label(ESTOP);
    wait_until(&mut h, "a trustworthy fit", Duration::from_secs(120), |v| {
        v.fit
            .as_ref()
            .is_some_and(|f| f.trustworthy && f.updates >= 5)
            && v.robot.mode.is_some()
    });
    assert!(h.state().view().connection.stream.is_some());
    list_and_find(&mut h, "List ambulances", "loopback-ambulance");

    // Nothing is planned on a fit the operator has not approved: the buttons are off.
    let plan_button = format!("Plan {TARGET}");
    assert!(h.get_by_label(&plan_button).accesskit_node().is_disabled());
    click(&mut h, &plan_button);
    settle(&mut h);
    assert!(!logged(h.state().view(), "plan to"));
    // And the backend refuses the command itself, whatever sends it.
    send(&h, Command::PlanTarget(TARGET.into()));
    wait_until(&mut h, "the refusal", Duration::from_secs(10), |v| {
        logged(v, "cannot plan: approve the registration")
    });
    assert!(h.state().view().plan.is_none());

    click(&mut h, "Approve registration");
    wait_until(&mut h, "the approval", Duration::from_secs(10), |v| {
        v.fit_approved
    });
    h.get_by_label("Registration approved");

    // Choose a target: the plan appears, held by the ambulance after its checks.
    click(&mut h, &plan_button);
    wait_until(&mut h, "the plan, held", Duration::from_secs(120), |v| {
        v.plan.as_ref().is_some_and(|p| p.held)
    });
    h.get_by_label(ESTOP);
    let plan = h.state().view().plan.clone().expect("plan");
    assert_eq!(plan.target, TARGET);
    assert!(plan.path_m.len() >= 2 && plan.clearance_m.len() == plan.path_m.len());
    assert!(!plan.approved);
    // An approval naming another hash than the plan on show is refused.
    send(
        &h,
        Command::ApprovePlan {
            plan_id: plan.plan_id,
            hash: teleecho_protocol::PlanHash([0; 32]),
        },
    );
    wait_until(
        &mut h,
        "the wrong approval refused",
        Duration::from_secs(10),
        |v| logged(v, "ignored: it is not the plan on show"),
    );

    // The button alone approves nothing: it asks for confirmation.
    click(&mut h, "Approve plan…");
    h.get_by_label("Confirm approval");
    settle(&mut h);
    let view = h.state().view();
    assert!(!view.plan.as_ref().expect("plan").approved);
    assert!(view.execution.is_none());
    assert!(!logged(view, "approved by"));
    assert!(matches!(
        view.robot.mode,
        Some(RobotMode::Idle | RobotMode::Holding)
    ));
    // E-stop stays one click away while the confirmation is open.
    h.get_by_label(ESTOP);
    click(&mut h, "Confirm approval");
    wait_until(&mut h, "the plan running", Duration::from_secs(30), |v| {
        v.execution.as_ref().is_some_and(|e| e.progress > 0.0)
    });
    assert!(logged(h.state().view(), "approved by test-operator"));
    h.get_by_label_contains("Progress:");
    assert_eq!(
        target_status(h.state().view(), TARGET),
        Some(TargetStatus::Executing)
    );

    // Abort: the arm stops on the ambulance and the plan is over.
    click(&mut h, ABORT);
    wait_until(&mut h, "the arm at rest", Duration::from_secs(30), |v| {
        v.execution.is_none()
            && matches!(
                v.robot.mode,
                Some(RobotMode::Holding | RobotMode::Retracting)
            )
    });
    assert!(logged(h.state().view(), "operator: ABORT"));
    assert_eq!(
        target_status(h.state().view(), TARGET),
        Some(TargetStatus::Failed("aborted by the operator".into()))
    );
    h.get_by_label(ESTOP);

    // A plan still being made when the operator aborts is never proposed.
    send(&h, Command::PlanTarget(TARGET.into()));
    send(&h, Command::Abort);
    wait_until(&mut h, "the plan dropped", Duration::from_secs(30), |v| {
        logged(v, "to fast_subxiphoid: aborted: aborted by the operator")
            && target_status(v, TARGET) == Some(TargetStatus::Open)
    });
    settle(&mut h);
    assert!(h.state().view().plan.is_none());
    assert_eq!(
        h.state()
            .view()
            .log
            .iter()
            .filter(|l| l.text.contains("proposed:"))
            .count(),
        1,
        "only the first plan was proposed"
    );

    // A surface point picked with a (scripted) haptic device: snap, then pick.
    let rest = |snap: bool, pick: bool| DeviceSample {
        device_from_handle: Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.0),
            nalgebra::UnitQuaternion::identity(),
        ),
        buttons: Buttons {
            snap,
            pick,
            ..Buttons::default()
        },
    };
    let now = h.state().view().now_s;
    let device = ScriptedDevice::new(vec![
        (now, rest(false, false)),
        (now + 0.2, rest(true, false)),
        (now + 0.4, rest(false, true)),
        (now + 1e6, rest(false, false)),
    ]);
    h.state_mut()
        .input_mut()
        .use_device(Box::new(device), DeviceKind::Scripted);
    wait_until(
        &mut h,
        "the picked point's plan, held",
        Duration::from_secs(120),
        |v| {
            logged(v, "device: plan to the picked point")
                && v.plan
                    .as_ref()
                    .is_some_and(|p| p.target == "picked point" && p.held)
        },
    );

    // The emergency stop latches on the ambulance and voids the plan held: the plan leaves
    // the screen, so nobody can approve it.
    click(&mut h, ESTOP);
    wait_until(&mut h, "the latched e-stop", Duration::from_secs(10), |v| {
        v.robot.estop_latched
            && v.plan.is_none()
            && logged(v, "to picked point: aborted: emergency stop")
    });
    click(&mut h, "Clear e-stop");
    wait_until(&mut h, "the e-stop cleared", Duration::from_secs(10), |v| {
        !v.robot.estop_latched
    });
    disconnect(&mut h);
    // The simulated ambulance is gone with the session: its zenoh port is free again.
    TcpListener::bind(zenoh_listen.trim_start_matches("tcp/")).expect("the zenoh port is free");
}

struct KillOnDrop(std::process::Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn the_operator_connects_to_a_remote_ambulance_by_address_and_certificates_and_lists_it() {
    let bin = std::path::Path::new(env!("CARGO_BIN_EXE_teleecho-master"));
    let certs = tempfile::tempdir().expect("tempdir");
    let made = std::process::Command::new(bin)
        .args(["certs", "--out"])
        .arg(certs.path())
        .output()
        .expect("certs");
    assert!(
        made.status.success(),
        "{}",
        String::from_utf8_lossy(&made.stderr)
    );
    let slave = bin.with_file_name("teleecho-slave");
    assert!(slave.exists(), "build with `cargo test --workspace`");
    let listen = format!("127.0.0.1:{}", free_port());
    let zenoh = format!("tcp/127.0.0.1:{}", free_port());
    let _ambulance = KillOnDrop(
        std::process::Command::new(slave)
            .args([
                "--sim",
                "--listen",
                &listen,
                "--zenoh-listen",
                &zenoh,
                "--certs",
            ])
            .arg(certs.path())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("slave starts"),
    );

    let mut h = harness(app(None));
    frames(&mut h);
    click(&mut h, "Session");
    click(&mut h, "Connect to an ambulance…");
    for (field, value) in [
        ("Address", listen.as_str()),
        ("Certificate directory", &certs.path().display().to_string()),
        ("Zenoh endpoints", zenoh.as_str()),
    ] {
        h.get_by_label(field).focus();
        frames(&mut h);
        h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
        h.key_press(egui::Key::Backspace);
        h.get_by_label(field).type_text(value);
        frames(&mut h);
    }
    list_and_find(&mut h, "Find ambulances", "ambulance-1");
    click(&mut h, "Connect");
    wait_until(
        &mut h,
        "the remote session and its cloud",
        Duration::from_secs(60),
        |v| v.connection.phase == Phase::Connected && v.cloud.is_some() && v.robot.mode.is_some(),
    );
    let view = h.state().view();
    assert_eq!(view.connection.ambulance.as_deref(), Some("ambulance-1"));
    assert!(!view.connection.loopback);
    disconnect(&mut h);
}

#[test]
fn a_connection_cancelled_while_it_is_made_is_closed_when_it_answers() {
    let mut h = harness(app(None));
    frames(&mut h);
    let start = |port: u16| {
        let mut request = LoopbackRequest::new(format!("tcp/127.0.0.1:{port}"));
        request.breathing = false;
        Command::StartLoopback(request)
    };
    send(&h, start(free_port()));
    send(&h, Command::Disconnect);
    send(&h, start(free_port()));
    wait_until(
        &mut h,
        "the second session",
        Duration::from_secs(120),
        |v| {
            v.connection.phase == Phase::Connected
                && logged(v, "a connection made after it was cancelled is closed")
        },
    );
    let connected = h
        .state()
        .view()
        .log
        .iter()
        .filter(|l| l.text.starts_with("connected to"))
        .count();
    assert_eq!(connected, 1, "only the latest attempt becomes the session");
    disconnect(&mut h);
}
