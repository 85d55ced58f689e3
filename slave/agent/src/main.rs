//! `teleecho-slave`: the ambulance agent. See `teleecho-slave --help`.

use std::io::IsTerminal;

use clap::Parser;
use teleecho_slave::Agent;
use teleecho_slave::cli::{SlaveArgs, SlaveTool};
use tracing::{info, warn};

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    let mut args = SlaveArgs::parse();
    if let Some(SlaveTool::Bench { what }) = args.command.take() {
        // The report goes to stdout; logs (warnings only by default) to stderr.
        init_logging("warn");
        return teleecho_slave::bench::run(what, &mut std::io::stdout()).await;
    }
    init_logging("info");
    let resolved = args.resolve()?;
    if resolved.options.data_plane.is_none() {
        warn!("no --zenoh-listen or --zenoh-connect: telemetry stays on the control link only");
    }
    let agent = Agent::spawn(resolved.options).await?;
    info!(addr = %agent.local_addr(), "ambulance agent running; Ctrl-C to stop");
    tokio::signal::ctrl_c().await?;
    info!("shutting down");
    agent.shutdown().await;
    Ok(())
}

/// Logs to stderr, filtered by `RUST_LOG` or else `default_filter`; colour codes only for a
/// person at a terminal, not in a log file or a test's captured output.
fn init_logging(default_filter: &str) {
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| default_filter.into()),
        )
        .init();
}
