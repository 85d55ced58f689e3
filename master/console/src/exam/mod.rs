//! The headless exam: an ambulance (the loopback's simulated one) streams its point
//! cloud; the console fits the torso model to it, follows it with the tracker, and for
//! every target of the chosen protocol computes the landing pose on the live surface,
//! plans a clear circular arc to it and runs it through the exam flow: proposed, held by
//! the ambulance, approved by the autopilot (an operator stand-in, recorded as such),
//! followed to contact, held, retracted. The report (`report.rs`) compares each
//! landing with the local ambulance's ground truth when it has one
//! ([`crate::local::GroundTruth`]).

pub mod report;
mod visit;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use anyhow::{Context, bail};
use nalgebra::Point3;
use teleecho_body::BodyMesh;
use teleecho_geometry::stats::quantile;
use teleecho_link::clock;
use teleecho_master_core::fit::{Fit, FitOptions, Tracker};
use teleecho_master_core::flow::{Approver, ExamFlow, FlowConfig};
use teleecho_master_core::plan::ObstacleSet;
use teleecho_master_core::shape::{ModelLandmark, Protocol, TorsoModel};
use teleecho_robot_model::RobotModel;

use crate::Console;
use crate::local::{GroundTruth, LocalSession};
use crate::stream::{CloudSubscriber, ReceivedCloud};
use crate::unattended;
use report::{ExamReport, FitReport, Outcome, StreamSummary};

/// Frames the tracker follows before the first plan, so the fit has settled.
const SETTLE_FRAMES: usize = 15;
/// Tracker updates between two targets (the fit follows the breath meanwhile).
const FRAMES_PER_TARGET: usize = 10;
/// How long to wait for one cloud frame.
const FRAME_TIMEOUT: Duration = Duration::from_secs(5);
/// What the exam runs.
#[derive(Debug, Clone)]
pub struct ExamOptions {
    /// The protocol whose targets to visit.
    pub protocol: Protocol,
    /// The operator recorded in approvals.
    pub operator: String,
    /// How long to hold contact at each target.
    pub hold: Duration,
    /// Where to write the final fitted torso mesh (OBJ, bed frame), if anywhere.
    pub export_model: Option<PathBuf>,
}

/// Runs the exam on a connected console of the ambulance `robot` describes (its
/// `HelloAck`); with `truth`, every landing is held against the patient's truth.
pub async fn run(
    console: &mut Console,
    subscriber: &mut CloudSubscriber,
    robot: &RobotModel,
    model: &TorsoModel,
    prepared: Prepared,
    options: &ExamOptions,
    out: &mut impl std::io::Write,
) -> anyhow::Result<ExamReport> {
    let Prepared { truth, mut tracker } = prepared;
    let shape = Arc::clone(tracker.model());
    // The autopilot stands in for the operator: it approves the registration once the
    // fit has settled and is trustworthy, and every plan the ambulance holds.
    let mut flow = ExamFlow::new(FlowConfig::unattended(options.hold));
    let approver = Approver::Autopilot(options.operator.clone());
    let mut timings_ms = Vec::new();
    let mut acquire_ms = None;
    let mut record = |ms: f64| {
        if acquire_ms.is_none() {
            acquire_ms = Some(ms);
        } else {
            timings_ms.push(ms);
        }
    };

    let mut latest = None;
    let mut fit = None;
    for _ in 0..SETTLE_FRAMES {
        let frame = next_frame(console, &mut flow, subscriber).await?;
        let (next, fitted, ms) = track(console, &mut flow, tracker, &frame).await?;
        tracker = next;
        record(ms);
        flow.fit_updated(&fitted.quality);
        fit = Some(fitted);
        latest = Some(frame);
    }
    let (mut fit, mut frame) = (fit.context("no fit")?, latest.context("no cloud frame")?);
    writeln!(
        out,
        "fit: {} modes, residual {:.2} mm, inliers {:.0} %, {}",
        shape.n_modes(),
        fit.quality.rms_m * 1e3,
        fit.quality.inlier_share * 100.0,
        if fit.quality.trustworthy {
            "trustworthy".to_string()
        } else {
            format!("NOT trustworthy ({:?})", fit.quality.reason)
        }
    )?;

    let targets: Vec<&ModelLandmark> = model
        .landmarks
        .iter()
        .filter(|l| l.protocol == options.protocol)
        .collect();
    if targets.is_empty() {
        bail!("the model has no {} targets", options.protocol.as_str());
    }
    let mut reports = Vec::new();
    for landmark in targets {
        for _ in 0..FRAMES_PER_TARGET {
            let next = next_frame(console, &mut flow, subscriber).await?;
            let (again, fitted, ms) = track(console, &mut flow, tracker, &next).await?;
            tracker = again;
            record(ms);
            flow.fit_updated(&fitted.quality);
            fit = fitted;
            frame = next;
        }
        if !flow.fit_approved()
            && let Err(e) = flow.approve_fit(&approver)
        {
            writeln!(out, "the registration is not approved: {e}")?;
        }
        let scene = visit::Scene {
            robot,
            model,
            fit: &fit,
            frame: &frame,
            truth: truth.as_deref(),
        };
        let report = visit::visit(console, &mut flow, &scene, landmark, options, out).await?;
        reports.push(report);
    }

    let fitted = fit.shape_in_robot_base(&shape)?;
    if let Some(path) = &options.export_model {
        let bed_from_robot_base = robot.bed_from_robot_base;
        let in_bed: Vec<Point3<f64>> = fitted.iter().map(|p| bed_from_robot_base * p).collect();
        std::fs::write(path, obj_text(&in_bed, &shape.triangles))
            .with_context(|| format!("writing {}", path.display()))?;
        writeln!(out, "fitted torso written to {}", path.display())?;
    }
    let stream = subscriber.report();
    Ok(ExamReport {
        protocol: options.protocol.as_str().into(),
        auto_approved: true,
        targets: reports,
        fit: FitReport {
            rms_mm: fit.quality.rms_m * 1e3,
            true_rms_mm: truth.as_ref().map(|t| {
                let skin = t.surface_at(frame.meta.capture_time_s);
                anterior_rms_m(&fitted, &shape.triangles, &skin) * 1e3
            }),
            modes: shape.n_modes(),
            inlier_share: fit.quality.inlier_share,
            trustworthy: fit.quality.trustworthy,
            updates: timings_ms.len() + 1,
            update_ms_p50: quantile(&timings_ms, 0.5).unwrap_or(0.0),
            update_ms_p99: quantile(&timings_ms, 0.99).unwrap_or(0.0),
            acquire_ms: acquire_ms.unwrap_or(0.0),
        },
        stream: StreamSummary {
            frames: stream.frames,
            rate_hz: stream.rate_hz,
            latency_ms_p50: stream.latency_ms_p50,
            latency_ms_p99: stream.latency_ms_p99,
            mbit_per_s: stream.mbit_per_s,
            points_per_frame: stream.points_per_frame,
            received: stream.received,
            superseded: stream.superseded,
            missed: stream.missed,
            decoded_latency_ms_p50: stream.decoded_latency_ms_p50,
        },
        ground_truth: match &truth {
            None => "none: the ambulance knows no truth (or its patient mesh is not of \
                     MakeHuman topology)"
                .into(),
            Some(truth) => truth.describe(),
        },
    })
}

/// What the exam needs before it connects: the ground truth and the tracker, built while
/// no session is open (they take a while in a debug build, and the ambulance would count
/// the console's silence as a lost link).
pub struct Prepared {
    /// The patient's truth, if the ambulance knows it.
    truth: Option<std::sync::Arc<dyn GroundTruth>>,
    /// The tracker over the model.
    tracker: Tracker,
}

impl Prepared {
    /// The patient's truth if known, and a tracker over `model`.
    pub fn new(
        truth: Option<std::sync::Arc<dyn GroundTruth>>,
        model: &TorsoModel,
    ) -> anyhow::Result<Prepared> {
        Ok(Prepared {
            truth,
            tracker: Tracker::new(Arc::new(model.model.clone()), FitOptions::default())?,
        })
    }
}

/// One tracker update on `frame`, off the async task with the session driven meanwhile;
/// the tracker comes back with the fit and the update's time in milliseconds.
async fn track(
    console: &mut Console,
    flow: &mut ExamFlow,
    mut tracker: Tracker,
    frame: &ReceivedCloud,
) -> anyhow::Result<(Tracker, Fit, f64)> {
    let points_m = frame.cloud.points_m.clone();
    let (tracker, fit, ms) = unattended::drive(
        console,
        flow,
        tokio::task::spawn_blocking(move || {
            let t = clock::now();
            let fit = tracker.update(&points_m).cloned();
            let ms = (clock::now() - t).as_secs_f64() * 1e3;
            (tracker, fit, ms)
        }),
    )
    .await??;
    Ok((tracker, fit?, ms))
}

/// The newest cloud frame, or an error after [`FRAME_TIMEOUT`].
async fn next_frame(
    console: &mut Console,
    flow: &mut ExamFlow,
    subscriber: &mut CloudSubscriber,
) -> anyhow::Result<ReceivedCloud> {
    unattended::drive(console, flow, subscriber.next(FRAME_TIMEOUT))
        .await??
        .with_context(|| format!("no point-cloud frame within {FRAME_TIMEOUT:?}"))
}

/// RMS distance from the fitted model's front (upward-facing) vertices to the true skin
/// `mesh` (robot base frame; the one the fitted frame saw), metres, each distance capped
/// at 0.1 m.
fn anterior_rms_m(fitted: &[Point3<f64>], triangles: &[[u32; 3]], mesh: &BodyMesh) -> f64 {
    let normals = teleecho_master_core::fit::vertex_normals(fitted, triangles);
    let obstacles = ObstacleSet::from_mesh(&mesh.vertices_m, &mesh.triangles);
    let mut sum = 0.0;
    let mut n = 0usize;
    for (p, normal) in fitted.iter().zip(&normals) {
        if normal.z > 0.3 {
            let d = obstacles.distance_m(p, 0.1);
            sum += d * d;
            n += 1;
        }
    }
    if n == 0 {
        f64::NAN
    } else {
        (sum / n as f64).sqrt()
    }
}

/// A triangle mesh as Wavefront OBJ text (1-based indices).
fn obj_text(vertices_m: &[Point3<f64>], triangles: &[[u32; 3]]) -> String {
    use std::fmt::Write;
    let mut text = String::from("# TeleEcho fitted torso, bed frame, metres\n");
    for v in vertices_m {
        let _ = writeln!(text, "v {:.6} {:.6} {:.6}", v.x, v.y, v.z);
    }
    for t in triangles {
        let _ = writeln!(text, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    text
}

/// The headless exam asked for on the command line.
#[derive(Debug, Clone)]
pub struct ExamRequest {
    /// The protocol.
    pub protocol: Protocol,
    /// Where the JSON report goes.
    pub report: Option<PathBuf>,
    /// Where the fitted torso goes.
    pub export_model: Option<PathBuf>,
}

/// The whole headless exam on a local ambulance: subscribe to its cloud, connect, run
/// [`run`] with the ambulance's own description and truth, write the report, shut it
/// down. Exit code 0 when every target was reached or refused before anything moved, 1
/// when a plan that was sent did not end in contact.
pub async fn run_local(
    local: LocalSession,
    request: &ExamRequest,
    operator: &str,
    out: &mut impl std::io::Write,
) -> anyhow::Result<std::process::ExitCode> {
    let LocalSession {
        console,
        zenoh,
        fleet,
        ambulance,
        truth,
        stop,
    } = local;
    let result = exam_on(
        console,
        zenoh,
        (&fleet, &ambulance),
        truth,
        request,
        operator,
        out,
    )
    .await;
    stop.shutdown().await;
    let report = result?;
    let json = serde_json::to_string_pretty(&report)?;
    match &request.report {
        Some(path) => std::fs::write(path, json + "\n")
            .with_context(|| format!("writing the report {}", path.display()))?,
        None => writeln!(out, "{json}")?,
    }
    let count = |o: Outcome| report.targets.iter().filter(|t| t.outcome == o).count();
    let failed = count(Outcome::Failed);
    writeln!(
        out,
        "exam {}: {} of {} targets reached, {} refused by the planner, {failed} failed \
         (auto-approved: headless loopback)",
        report.protocol,
        count(Outcome::Reached),
        report.targets.len(),
        count(Outcome::Refused),
    )?;
    // Done is 0: every target reached or refused with a reason before anything moved.
    // A plan that was sent and did not end in contact is a failure of the exam.
    Ok(if failed == 0 {
        std::process::ExitCode::SUCCESS
    } else {
        std::process::ExitCode::from(1)
    })
}

/// Everything of [`run_local`] while the ambulance runs.
async fn exam_on(
    console_options: crate::ConsoleOptions,
    zenoh: Option<String>,
    (fleet, ambulance): (&str, &str),
    truth: Option<Arc<dyn GroundTruth>>,
    request: &ExamRequest,
    operator: &str,
    out: &mut impl std::io::Write,
) -> anyhow::Result<ExamReport> {
    let endpoint = zenoh
        .context("the headless exam needs the point cloud: the ambulance has no data plane")?;
    let model = teleecho_master_core::shape::shipped_model()?;
    let session = crate::stream::open_session(
        &crate::stream::StreamEndpoints {
            connect: vec![endpoint],
            listen: Vec::new(),
        },
        Duration::from_secs(10),
    )
    .await?;
    let result = async {
        let mut subscriber = CloudSubscriber::declare(&session, fleet, ambulance).await?;
        let prepared = Prepared::new(truth, &model)?;
        let mut console = Console::connect(console_options).await?;
        let robot = console
            .hello_ack()
            .map(|ack| RobotModel::from_description(&ack.ambulance))
            .transpose()?
            .context("no HelloAck")?;
        let options = ExamOptions {
            protocol: request.protocol,
            operator: operator.to_string(),
            hold: Duration::from_secs(3),
            export_model: request.export_model.clone(),
        };
        let report = run(
            &mut console,
            &mut subscriber,
            &robot,
            &model,
            prepared,
            &options,
            out,
        )
        .await;
        console.close().await;
        report
    }
    .await;
    let _ = session.close().await;
    result
}
