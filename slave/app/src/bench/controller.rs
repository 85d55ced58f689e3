//! `bench controller`: what one tick of the sans-IO [`Controller`] costs in each mode, and
//! what the simulator's physics and inverse kinematics cost, over a landing above the
//! xiphoid run in virtual time (no threads, no sleeping).

use std::io::Write;
use std::sync::Arc;

use anyhow::{Context, bail};
use nalgebra::Point3;
use teleecho_geometry::stats::quantile_of_sorted;
use teleecho_link::clock;
use teleecho_protocol::{PlanHash, RobotMode};
use teleecho_slave_core::robot::{Controller, ControllerConfig, ControllerEvent, RobotDriver};
use teleecho_slave_core::{ApprovedPlan, ExecRequest};
use teleecho_slave_sim::demo_plan::landing_plan;
use teleecho_slave_sim::{World, WorldOptions};

use super::nanos;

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
    let arm = robot.arm().with_joint_margin(limits.joint_margin_rad);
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
    let us = |sorted: &[u64], q: f64| quantile_of_sorted(sorted, q).unwrap_or(0) as f64 / 1e3;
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
