//! Headless mode: run a session, print a status line each second, judge its health.

use std::io::Write;
use std::time::Duration;

use teleecho_link::clock;
use teleecho_master_core::MasterEvent;
use tracing::{info, warn};

use crate::console::{Console, ConsoleError};

/// How a headless run ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Health {
    /// Status lines printed.
    pub seconds: u64,
    /// Times the ambulance was lost during the run.
    pub peer_losses: u32,
}

impl Health {
    /// Healthy means the ambulance was never lost.
    pub fn healthy(&self) -> bool {
        self.peer_losses == 0
    }
}

/// Runs the session for `seconds` (forever if `None`), writing one status line per second
/// to `out`: RTT, heartbeat age, peer role, robot mode.
pub async fn run(
    console: &mut Console,
    seconds: Option<u64>,
    out: &mut impl Write,
) -> Result<Health, ConsoleError> {
    let start = clock::now();
    let mut health = Health {
        seconds: 0,
        peer_losses: 0,
    };
    let mut mode = None;
    let mut ticker = tokio::time::interval_at(
        tokio::time::Instant::from_std(start + Duration::from_secs(1)),
        Duration::from_secs(1),
    );
    loop {
        tokio::select! {
            event = console.next_event() => match event? {
                MasterEvent::PeerLost { silent_for } => {
                    health.peer_losses += 1;
                    warn!(silent_ms = silent_for.as_millis(), "ambulance lost");
                }
                MasterEvent::PeerRecovered => info!("ambulance heard again"),
                MasterEvent::Status(status) => mode = Some(status.mode),
                MasterEvent::Fault(fault) => warn!(code = ?fault.code, detail = %fault.detail, "fault"),
                MasterEvent::Nacked { seq, command, reason } => warn!(seq, command, %reason, "refused"),
                _ => {}
            },
            _ = ticker.tick() => {
                health.seconds += 1;
                let line = status_line(console, health.seconds, mode);
                let _ = writeln!(out, "{line}");
                let _ = out.flush();
                if seconds.is_some_and(|n| health.seconds >= n) {
                    return Ok(health);
                }
            }
        }
    }
}

fn status_line(
    console: &Console,
    second: u64,
    mode: Option<teleecho_protocol::RobotMode>,
) -> String {
    let Some(link) = console.link() else {
        return format!("t={second}s not connected");
    };
    let rtt = link.rtt.map_or_else(
        || "-".to_owned(),
        |rtt| format!("{:.2}ms", rtt.as_secs_f64() * 1e3),
    );
    format!(
        "t={second}s ambulance={} peer_role=ambulance our_role={} rtt={rtt} heartbeat_age={}ms link={} mode={}",
        link.ambulance_id,
        link.granted_role,
        link.heartbeat_age.as_millis(),
        if link.peer_lost { "LOST" } else { "ok" },
        mode.map_or_else(|| "-".to_owned(), |m| format!("{m:?}")),
    )
}
