//! The headless loopback exam as scripts run it: `--loopback --headless --protocol ...
//! --report FILE --export-model FILE`. One real run of the whole job: stream, fit, plan,
//! auto-approve, land and hold, with the report checked against what README.md documents.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use std::process::{Command, Stdio};
use std::time::Duration;
use teleecho_testkit::free_port;

/// The whole exam must finish within this (a debug build on two cores takes about a minute).
const DEADLINE: Duration = Duration::from_secs(600);

/// Faults that say the machine stalled, not that the exam went wrong: the robot loop
/// missed its 1 ms deadlines (`ControllerOverrun`) or the console's heartbeats went
/// unheard (`LinkLost`). On a loaded 2-core CI machine the whole process can stand still
/// for a few hundred milliseconds; the robot loop then stops the landing and retracts, as
/// it must. Such a target is reported as not reached, with the fault, and the exam goes on.
const STALL_FAULTS: [&str; 2] = ["ControllerOverrun:", "LinkLost:"];

#[test]
fn the_fast_exam_fits_plans_clear_lands_and_reports() {
    let dir = tempfile::tempdir().expect("tempdir");
    let report_path = dir.path().join("report.json");
    let model_path = dir.path().join("fitted.obj");
    let child = Command::new(env!("CARGO_BIN_EXE_teleecho-master"))
        .args([
            "--loopback",
            "--headless",
            "--protocol",
            "fast",
            "--no-breathing",
        ])
        .args(["--zenoh-listen", &format!("tcp/127.0.0.1:{}", free_port())])
        .arg("--report")
        .arg(&report_path)
        .arg("--export-model")
        .arg(&model_path)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("runs");
    let pid = child.id();
    let (done, finished) = std::sync::mpsc::sync_channel(1);
    std::thread::Builder::new()
        .name("exam-wait".into())
        .spawn(move || {
            let _ = done.send(child.wait_with_output());
        })
        .unwrap();
    let Ok(output) = finished.recv_timeout(DEADLINE) else {
        let _ = Command::new("kill").arg(pid.to_string()).status();
        panic!("the exam did not finish within {DEADLINE:?}");
    };
    let output = output.expect("waited");
    let stderr = String::from_utf8_lossy(&output.stderr);
    // The log's warnings and errors, for a failure's message.
    let log: Vec<&str> = stderr.lines().filter(|l| !l.contains(" INFO ")).collect();
    let stdout = format!(
        "{}\n--- stderr (warnings and errors) ---\n{}",
        String::from_utf8_lossy(&output.stdout),
        log.join("\n")
    );
    let status = output.status;
    // Exit 0 only when every target was reached; the report says which were not and why.
    let code = status.code().expect("exited");
    assert!(code == 0 || code == 1, "exit {code}\n{stdout}");

    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&report_path).expect("report written")).unwrap();
    assert_eq!(report["auto_approved"], true, "{report:#}");
    assert_eq!(report["protocol"], "fast");
    let targets = report["targets"].as_array().expect("targets");
    let names: Vec<&str> = targets
        .iter()
        .map(|t| t["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        ["fast_ruq", "fast_luq", "fast_subxiphoid", "fast_suprapubic"],
        "{report:#}"
    );
    let mut stalled = Vec::new();
    for target in targets {
        for field in [
            "reached",
            "position_error_mm",
            "axis_error_deg",
            "max_force_n",
        ] {
            assert!(target.get(field).is_some(), "{field} missing: {target:#}");
        }
        if target["plan_hash"].is_string() {
            // Every plan clears the true surface by the planner's margin (15 mm).
            let clearance = target["true_clearance_mm"].as_f64().expect("measured");
            assert!(clearance >= 15.0, "{target:#}");
        } else {
            assert!(target["problem"].is_string(), "{target:#}");
        }
        if let (Some(p), Some(a), Some(d)) = (
            target["position_error_mm"].as_f64(),
            target["across_error_mm"].as_f64(),
            target["depth_error_mm"].as_f64(),
        ) {
            // The two parts make up the whole error.
            assert!((a.hypot(d) - p).abs() < 1e-6, "{target:#}");
        }
        if target["reached"] == true {
            let force = target["max_force_n"].as_f64().expect("force");
            assert!(force > 3.0 && force < 8.0, "{target:#}");
        } else if let Some(problem) = target["problem"].as_str()
            && STALL_FAULTS.iter().any(|code| problem.starts_with(code))
        {
            stalled.push(target["name"].as_str().unwrap());
        }
    }
    // Exit 0 exactly when no target failed: each was reached or refused before moving.
    let failed = targets.iter().filter(|t| t["outcome"] == "failed").count();
    assert_eq!(code == 0, failed == 0, "{stdout}");
    for target in targets {
        let outcome = target["outcome"].as_str().expect("outcome");
        assert_eq!(
            outcome == "reached",
            target["reached"] == true,
            "{target:#}"
        );
        assert_eq!(
            outcome == "refused",
            !target["plan_hash"].is_string(),
            "{target:#}"
        );
    }
    if !stalled.is_empty() {
        eprintln!("the machine stalled during the landing at {stalled:?}:\n{stdout}");
    }
    // The midline targets are reachable on the default patient: each was reached, or its
    // landing was stopped by a stall of the machine (and said so).
    for midline in ["fast_subxiphoid", "fast_suprapubic"] {
        let target = targets.iter().find(|t| t["name"] == midline).unwrap();
        assert!(
            target["reached"] == true || stalled.contains(&midline),
            "{target:#}\n{report:#}\n{stdout}"
        );
    }
    let fit = &report["fit"];
    assert_eq!(
        fit["modes"].as_u64(),
        Some(
            teleecho_master_core::shape::shipped_model()
                .unwrap()
                .model
                .n_modes() as u64
        ),
        "{fit:#}"
    );
    assert!(fit["true_rms_mm"].as_f64().unwrap() < 5.0, "{fit:#}");
    assert!(fit["update_ms_p50"].as_f64().unwrap() > 0.0, "{fit:#}");
    for field in ["rate_hz", "latency_ms_p50", "latency_ms_p99", "mbit_per_s"] {
        assert!(report["stream"][field].as_f64().unwrap() > 0.0, "{field}");
    }
    let mesh = teleecho_body::load_obj(&model_path).expect("the fitted torso is an OBJ");
    assert!(mesh.vertices_m.len() > 1000, "{}", mesh.vertices_m.len());
    // Bed frame: the torso lies on the bed, over its centre.
    let (lo, hi) = mesh.bounding_box_m().unwrap();
    assert!(
        lo.z > -0.05 && hi.z < 0.5 && lo.y < 0.0 && hi.y > 0.2,
        "{lo} {hi}"
    );
}
