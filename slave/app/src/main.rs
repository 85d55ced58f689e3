//! `teleecho-slave`: the ambulance agent. See `teleecho-slave --help`.
//!
//! This is the one place the agent's hardware is built: [`hardware`] turns the command
//! line's choice into drivers (today the simulator's, with `--sim`; a real arm, cameras and
//! scanner plug in here behind the same traits), and the agent library runs whatever it
//! is given.

use std::io::IsTerminal;

use clap::Parser;
use teleecho_link::clock;
use teleecho_slave::cli::{HardwareChoice, SlaveArgs, SlaveTool};
use teleecho_slave_agent::Agent;
use teleecho_slave_core::Hardware;
use teleecho_slave_sim::drivers::SimAmbulance;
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
    let hardware = hardware(resolved.hardware)?;
    info!(arm = %hardware.model.arm_model, probe = %hardware.model.probe.model, "hardware ready");
    let agent = Agent::spawn(resolved.options, hardware).await?;
    info!(addr = %agent.local_addr(), "ambulance agent running; Ctrl-C to stop");
    tokio::signal::ctrl_c().await?;
    info!("shutting down");
    agent.shutdown().await;
    Ok(())
}

/// The drivers the agent runs: the only construction site of hardware in the program.
fn hardware(choice: HardwareChoice) -> anyhow::Result<Hardware> {
    match choice {
        HardwareChoice::Simulated { world, cameras } => {
            // Building the bodies takes a moment; the agent's clock starts after it.
            let ambulance =
                SimAmbulance::build(&world, cameras.as_ref(), clock::now, clock::now())?;
            Ok(ambulance.hardware)
        }
    }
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
