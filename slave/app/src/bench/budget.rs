//! `bench budget`: the uplink budget on the simulated ambulance in virtual time. The real
//! pipeline (two simulated Kinects, deprojection, crop, voxels, Draco) makes every frame,
//! back to back, stamped 1/30 s apart; the agent's [`UplinkGovernor`] chooses each
//! frame's quality and gates it exactly as the perception thread does, with telemetry
//! counted at the robot loop's rates. The budget steps down mid-stream and back up.
//! Reports the time to adapt, the worst 1 s window against the budget, and the steady
//! state (points per frame, voxel, step, rate) at each budget, beside what the fixed
//! settings send (docs/benchmarks.md, "Uplink budget").
//!
//! Virtual time makes the run the same on any machine (only its wall time depends on
//! the CPU): zenoh is left out, the bytes counted are what the agent would put on it
//! (payload and metadata attachment; telemetry's CDR payloads).

use std::io::Write;
use std::path::PathBuf;

use crate::sim_rig::virtual_perception;
use anyhow::{Context, bail};
use teleecho_slave_agent::CloudSettings;
use teleecho_slave_agent::budget::{MBIT, Stream};
use teleecho_slave_sim::drivers::SimCameraOptions;

/// The cameras' frame rate the virtual clock runs at, hertz.
const FRAME_RATE_HZ: f64 = 30.0;
/// Telemetry the robot loop publishes: probe pose (84 bytes of CDR) at 100 Hz and
/// wrench (76 bytes) at 500 Hz, bytes per second.
const TELEMETRY_BYTES_PER_S: f64 = 84.0 * 100.0 + 76.0 * 500.0;
/// The window the budget is measured over, seconds.
const WINDOW_S: f64 = 1.0;
/// Windows are checked at this spacing, seconds.
const WINDOW_GRID_S: f64 = 0.01;
/// A 1 s window within this share over the budget counts as held.
const TOLERANCE: f64 = 1.10;

/// `bench budget` options.
#[derive(Debug, Clone)]
pub struct BudgetBench {
    /// Virtual time to stream, seconds.
    pub seconds: f64,
    /// Budget before the step and after the rise, Mbit/s.
    pub from_mbps: f64,
    /// Budget between the step and the rise, Mbit/s.
    pub to_mbps: f64,
    /// When the budget steps down, seconds.
    pub step_at_s: f64,
    /// When it steps back up, seconds.
    pub rise_at_s: f64,
    /// The patient, as `--body` names it (bench/patient.rs); `None`: the default adult.
    pub body: Option<String>,
    /// Where to write each phase's last cloud.
    pub dump: Option<PathBuf>,
}

impl BudgetBench {
    fn budget_at(&self, t_s: f64) -> f64 {
        if t_s >= self.step_at_s && t_s < self.rise_at_s {
            self.to_mbps * MBIT
        } else {
            self.from_mbps * MBIT
        }
    }
}

/// One frame of the run.
#[derive(Debug, Clone, Copy)]
struct FrameRecord {
    t_s: f64,
    level: usize,
    points: usize,
    bytes: u64,
    voxel_m: f64,
    precision_m: f64,
    published: bool,
}

/// `bench budget`.
pub fn budget(options: &BudgetBench, out: &mut impl Write) -> anyhow::Result<()> {
    let o = options;
    if !(o.seconds.is_finite() && (4.0..=3600.0).contains(&o.seconds)) {
        bail!("--seconds must be in [4, 3600]");
    }
    for mbps in [o.from_mbps, o.to_mbps] {
        if !(mbps.is_finite() && mbps > 0.0) {
            bail!("budgets must be positive, got {mbps} Mbit/s");
        }
    }
    if !(o.step_at_s > 1.0 && o.step_at_s < o.seconds - 2.0 && o.rise_at_s > o.step_at_s + 2.0) {
        bail!("want 1 s < --step-at-s < --seconds - 2 s and --rise-at-s > --step-at-s + 2 s");
    }
    let (world, patient) = super::patient::world_options(o.body.as_deref())?;
    let settings = CloudSettings::default();
    let mut perception = virtual_perception(&world, &settings, &SimCameraOptions::default())?;
    perception
        .register()
        .context("co-registering the simulated cameras")?;
    let (handle, mut governor) = settings
        .governor(None, 0.0)?
        .context("the default cloud settings hold no budget")?;
    handle.set_bit_per_s(o.budget_at(0.0))?;

    // The fixed settings (no budget), first: what the stream sends without adapting.
    let mut fixed_bytes = Vec::new();
    for _ in 0..FRAME_RATE_HZ as usize {
        let frame = perception.next_frame()?;
        perception.mark_published();
        let meta = frame.meta.to_json_bytes()?.len();
        fixed_bytes.push((frame.payload.len() + meta) as f64);
    }
    let fixed_points = perception.last_cloud().len();

    let mut frames = Vec::new();
    let mut telemetry = Vec::new();
    let wall = teleecho_link::clock::now();
    let count = (o.seconds * FRAME_RATE_HZ) as usize;
    for k in 0..count {
        let t_s = k as f64 / FRAME_RATE_HZ;
        handle.set_bit_per_s(o.budget_at(t_s))?;
        let telemetry_bytes = (TELEMETRY_BYTES_PER_S / FRAME_RATE_HZ) as u64;
        governor
            .controller_mut()
            .record(t_s, Stream::Telemetry, telemetry_bytes);
        telemetry.push((t_s, telemetry_bytes));
        let decision = governor.before_frame(t_s, &mut perception);
        let mut frame = perception.next_frame()?;
        let published = match governor.admit(t_s, &mut frame) {
            Some(bytes) => {
                governor.published(t_s, bytes);
                perception.mark_published();
                Some(bytes)
            }
            None => None,
        };
        frames.push(FrameRecord {
            t_s,
            level: decision.level,
            points: perception.last_cloud().len(),
            bytes: published.unwrap_or(0),
            voxel_m: decision.quality.voxel_m,
            precision_m: decision.quality.precision_m,
            published: published.is_some(),
        });
        if let Some(dir) = &o.dump
            && [o.step_at_s, o.rise_at_s, o.seconds]
                .iter()
                .any(|end| (end - 1.0 / FRAME_RATE_HZ - t_s).abs() < 0.5 / FRAME_RATE_HZ)
        {
            std::fs::create_dir_all(dir)?;
            let path = dir.join(format!("budget_{:.1}.xyz", o.budget_at(t_s) / MBIT));
            let text: String = perception
                .last_cloud()
                .points_m
                .iter()
                .map(|p| format!("{} {} {}\n", p[0], p[1], p[2]))
                .collect();
            std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
        }
    }
    let wall_s = (teleecho_link::clock::now() - wall).as_secs_f64();
    let ladder = governor.controller_mut().ladder().clone();
    report(
        o,
        &Report {
            patient,
            frames: &frames,
            telemetry: &telemetry,
            fixed_bytes: &fixed_bytes,
            fixed_points,
            levels: ladder.len(),
            wall_s,
        },
        out,
    )
}

struct Report<'a> {
    patient: String,
    frames: &'a [FrameRecord],
    telemetry: &'a [(f64, u64)],
    fixed_bytes: &'a [f64],
    fixed_points: usize,
    levels: usize,
    wall_s: f64,
}

impl Report<'_> {
    /// Bytes of every stream sent in `(start, start + WINDOW_S]`.
    fn window_bytes(&self, start_s: f64) -> u64 {
        let end_s = start_s + WINDOW_S;
        let inside = |t: f64| t > start_s && t <= end_s;
        let cloud: u64 = self
            .frames
            .iter()
            .filter(|f| inside(f.t_s))
            .map(|f| f.bytes)
            .sum();
        let telemetry: u64 = self
            .telemetry
            .iter()
            .filter(|(t, _)| inside(*t))
            .map(|(_, b)| b)
            .sum();
        cloud + telemetry
    }

    /// Window starts on the grid with the whole window in `[from_s, to_s]`.
    fn starts(from_s: f64, to_s: f64) -> impl Iterator<Item = f64> {
        let n = ((to_s - from_s - WINDOW_S) / WINDOW_GRID_S)
            .floor()
            .max(-1.0) as i64;
        (0..=n).map(move |i| from_s + i as f64 * WINDOW_GRID_S)
    }

    /// The largest window-bytes-to-allowance ratio for windows in `[from_s, to_s]`,
    /// and where it starts.
    fn worst(&self, o: &BudgetBench, from_s: f64, to_s: f64) -> (f64, f64) {
        Self::starts(from_s, to_s)
            .map(|start| {
                let allowed_bits: f64 = (0..100)
                    .map(|i| o.budget_at(start + (i as f64 + 0.5) * WINDOW_S / 100.0))
                    .sum::<f64>()
                    * WINDOW_S
                    / 100.0;
                (self.window_bytes(start) as f64 * 8.0 / allowed_bits, start)
            })
            .fold((0.0, from_s), |a, b| if b.0 > a.0 { b } else { a })
    }

    /// Seconds after `at_s` until every trailing window ending before `until_s` holds
    /// at most `TOLERANCE` times `bit_per_s`.
    fn rate_held_after(&self, at_s: f64, until_s: f64, bit_per_s: f64) -> f64 {
        let mut last_over = at_s;
        for start in Self::starts(at_s - WINDOW_S, until_s) {
            if self.window_bytes(start) as f64 * 8.0 / WINDOW_S > TOLERANCE * bit_per_s {
                last_over = start + WINDOW_S;
            }
        }
        last_over - at_s
    }

    /// Seconds after `at_s` of the last level change before `until_s`.
    fn settled_after(&self, at_s: f64, until_s: f64) -> f64 {
        let mut last = at_s;
        for w in self.frames.windows(2) {
            if w[1].t_s >= at_s && w[1].t_s < until_s && w[1].level != w[0].level {
                last = w[1].t_s;
            }
        }
        last - at_s
    }

    fn changes(&self, from_s: f64, to_s: f64) -> usize {
        self.frames
            .windows(2)
            .filter(|w| w[1].t_s >= from_s && w[1].t_s < to_s && w[1].level != w[0].level)
            .count()
    }
}

fn report(o: &BudgetBench, r: &Report<'_>, out: &mut impl Write) -> anyhow::Result<()> {
    let end_s = o.seconds;
    let rise_s = o.rise_at_s.min(end_s);
    writeln!(
        out,
        "uplink budget, {end_s:.0} s of virtual time at {FRAME_RATE_HZ:.0} Hz on {}: \
         {:.1} Mbit/s, {:.1} from {:.1} s{}; {} quality levels; telemetry {:.2} Mbit/s; \
         {:.1} s of wall time",
        r.patient,
        o.from_mbps,
        o.to_mbps,
        o.step_at_s,
        if o.rise_at_s < end_s {
            format!(", {:.1} again from {:.1} s", o.from_mbps, o.rise_at_s)
        } else {
            String::new()
        },
        r.levels,
        TELEMETRY_BYTES_PER_S * 8.0 / MBIT,
        r.wall_s
    )?;
    let fixed_bytes = r.fixed_bytes.iter().sum::<f64>() / r.fixed_bytes.len().max(1) as f64;
    let fixed_rate = (fixed_bytes * FRAME_RATE_HZ + TELEMETRY_BYTES_PER_S) * 8.0;
    writeln!(
        out,
        "fixed settings (no budget, as before): {} points per frame, {:.2} Mbit/s with \
         telemetry = {:.2} x the {:.1} Mbit/s budget, {:.2} x the {:.1}",
        r.fixed_points,
        fixed_rate / MBIT,
        fixed_rate / (o.from_mbps * MBIT),
        o.from_mbps,
        fixed_rate / (o.to_mbps * MBIT),
        o.to_mbps
    )?;
    let to_bit = o.to_mbps * MBIT;
    writeln!(
        out,
        "step down to {:.1} Mbit/s at {:.1} s: settings settled after {:.2} s, every 1 s \
         window within {:.0} % of the new budget from {:.2} s after the step",
        o.to_mbps,
        o.step_at_s,
        r.settled_after(o.step_at_s, rise_s),
        (TOLERANCE - 1.0) * 100.0,
        r.rate_held_after(o.step_at_s, rise_s, to_bit)
    )?;
    let (worst, worst_at) = r.worst(o, 0.0, end_s);
    let (after, after_at) = r.worst(o, o.step_at_s, rise_s);
    writeln!(
        out,
        "worst 1 s window: {worst:.3} x the budget over it (window from {worst_at:.2} s; \
         a window across a step is held to the time-weighted budget); wholly after the \
         step: {after:.3} x {:.1} Mbit/s (from {after_at:.2} s)",
        o.to_mbps
    )?;
    if o.rise_at_s < end_s {
        writeln!(
            out,
            "step back up to {:.1} Mbit/s at {:.1} s: settings settled after {:.2} s",
            o.from_mbps,
            o.rise_at_s,
            r.settled_after(o.rise_at_s, end_s)
        )?;
    }
    let held = r.frames.iter().filter(|f| !f.published).count();
    writeln!(
        out,
        "frames held back by the gate: {held} of {}; level changes: {}",
        r.frames.len(),
        r.changes(0.0, end_s)
    )?;
    writeln!(
        out,
        "{:<22} {:>8} {:>7} {:>9} {:>9} {:>7} {:>9} {:>8} {:>8}",
        "steady state (2nd half)",
        "budget",
        "points",
        "voxel mm",
        "step mm",
        "level",
        "Mbit/s",
        "x budget",
        "changes"
    )?;
    let mut phases = vec![(0.0, o.step_at_s), (o.step_at_s, rise_s)];
    if o.rise_at_s < end_s {
        phases.push((o.rise_at_s, end_s));
    }
    for (from_s, to_s) in phases {
        let half_s = (from_s + to_s) / 2.0;
        let steady: Vec<&FrameRecord> = r
            .frames
            .iter()
            .filter(|f| f.t_s >= half_s && f.t_s < to_s)
            .collect();
        let n = steady.len().max(1) as f64;
        let mean =
            |value: &dyn Fn(&FrameRecord) -> f64| steady.iter().map(|f| value(f)).sum::<f64>() / n;
        let span_s = to_s - half_s;
        let sent: u64 = steady.iter().map(|f| f.bytes).sum::<u64>()
            + r.telemetry
                .iter()
                .filter(|(t, _)| *t >= half_s && *t < to_s)
                .map(|(_, b)| b)
                .sum::<u64>();
        let rate = sent as f64 * 8.0 / span_s;
        let budget = o.budget_at(half_s);
        writeln!(
            out,
            "{:<22} {:>8.1} {:>7.0} {:>9.1} {:>9.2} {:>7.1} {:>9.2} {:>8.2} {:>8}",
            format!("{from_s:.0}-{to_s:.0} s"),
            budget / MBIT,
            mean(&|f| f.points as f64),
            mean(&|f| f.voxel_m * 1e3),
            mean(&|f| f.precision_m * 1e3),
            mean(&|f| f.level as f64),
            rate / MBIT,
            rate / budget,
            r.changes(half_s, to_s)
        )?;
    }
    Ok(())
}
