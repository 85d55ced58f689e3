//! `teleecho-slave bench`: the agent's figures on this machine, over the simulated
//! ambulance. Prints plain tables; the machine is shared and noisy, so run each more than
//! once and compare medians (docs/benchmarks.md).
//!
//! * [`controller`]: one tick of the sans-IO controller per mode, and the simulator's.
//! * [`robot_loop`]: the real agent's 1 kHz thread with telemetry and a cloud-sized load.
//! * [`cloud`]: the point-cloud stream end to end in real time.
//! * [`camera`]: the simulated camera's CPU per frame, current and earlier path.
//! * [`draco`]: Draco settings on real frames.
//! * [`budget`]: the uplink budget stepping down and up on virtual time.

pub mod budget;
pub mod camera;
pub mod cloud;
pub mod controller;
pub mod draco;
mod load;
mod patient;
pub mod robot_loop;

use std::collections::BTreeMap;
use std::io::Write;
use std::time::Duration;

use teleecho_dataplane::DataPlaneOptions;
use teleecho_geometry::stats::quantile;
use teleecho_slave_agent::CloudSettings;
use zenoh::{Session, Wait};

use crate::cli::BenchTarget;

/// How long the bench waits for zenoh to connect and match, at most.
pub(super) const READY_TIMEOUT: Duration = Duration::from_secs(15);
/// `/proc/<pid>/task/<tid>/stat` counts CPU time in these per second (Linux's USER_HZ).
const PROC_TICKS_PER_S: f64 = 100.0;

/// Runs one bench, printing its report to `out`.
pub async fn run(target: BenchTarget, out: &mut impl Write) -> anyhow::Result<()> {
    match target {
        BenchTarget::Controller { seconds } => controller::controller(seconds, out),
        BenchTarget::RobotLoop { seconds, no_load } => {
            robot_loop::robot_loop(seconds, !no_load, out).await
        }
        BenchTarget::Cloud {
            seconds,
            voxel_mm,
            precision_mm,
            speed,
            colour,
            body,
        } => {
            let mut options = CloudSettings::default();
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
            cloud::cloud(
                seconds,
                &options,
                &patient::world_options(body.as_deref())?.0,
                out,
            )
        }
        BenchTarget::Camera { frames, body } => {
            camera::camera(frames, &patient::world_options(body.as_deref())?.0, out)
        }
        BenchTarget::Budget {
            seconds,
            from_mbps,
            to_mbps,
            step_at_s,
            rise_at_s,
            body,
            dump,
        } => budget::budget(
            &budget::BudgetBench {
                seconds,
                from_mbps,
                to_mbps,
                step_at_s,
                rise_at_s,
                body,
                dump,
            },
            out,
        ),
        BenchTarget::Draco { frames } => draco::draco(frames, &CloudSettings::default(), out),
    }
}

/// Opens a zenoh session of `options` that also listens on a free loopback port, and
/// returns it with that endpoint (for the other sessions to connect to).
pub(super) async fn open_listening(
    mut options: DataPlaneOptions,
) -> anyhow::Result<(Session, String)> {
    let endpoint = local_endpoint();
    options.listen.push(endpoint.clone());
    let session = zenoh::open(options.zenoh_config()?)
        .await
        .map_err(zenoh_error("open a session"))?;
    Ok((session, endpoint))
}

/// [`open_listening`] from a plain thread.
pub(super) fn open_listening_wait(
    mut options: DataPlaneOptions,
) -> anyhow::Result<(Session, String)> {
    let endpoint = local_endpoint();
    options.listen.push(endpoint.clone());
    let session = zenoh::open(options.zenoh_config()?)
        .wait()
        .map_err(zenoh_error("open a session"))?;
    Ok((session, endpoint))
}

/// A zenoh endpoint on a loopback port that was free a moment ago.
pub(super) fn local_endpoint() -> String {
    format!("tcp/127.0.0.1:{}", teleecho_testkit::free_port())
}

/// The `q` quantile of seconds, in milliseconds; 0 for none.
pub(super) fn quantile_ms(values_s: &[f64], q: f64) -> f64 {
    quantile(values_s, q).unwrap_or(0.0) * 1e3
}

pub(super) fn zenoh_error(what: &'static str) -> impl FnOnce(zenoh::Error) -> anyhow::Error {
    move |e| anyhow::anyhow!("zenoh: {what}: {e}")
}

/// Per thread of this process: `(name, CPU ticks)` by thread id. Empty off Linux.
pub(super) fn thread_cpu() -> BTreeMap<String, (String, u64)> {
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
pub(super) struct MachineCpu {
    pub(super) total: u64,
    pub(super) busy: u64,
    pub(super) steal: u64,
}

pub(super) fn machine_cpu() -> Option<MachineCpu> {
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
pub(super) fn cpu_usage(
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

pub(super) fn nanos(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

pub(super) fn micros(d: Duration) -> u64 {
    u64::try_from(d.as_micros()).unwrap_or(u64::MAX)
}
