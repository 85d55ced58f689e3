//! `teleecho-master`: the sonographer's console. See `teleecho-master --help`.
#![allow(
    clippy::print_stdout,
    clippy::print_stderr,
    reason = "a CLI reports on stdout/stderr"
)]

use std::io::Write;
use std::process::ExitCode;

use clap::Parser;
use teleecho_link::FleetFiles;
use teleecho_master::cli::{BenchTarget, CertsArgs, MasterArgs, Target, Tool};
use teleecho_master::{Console, bench, headless, loopback};
use teleecho_slave_core::SlaveConfig;

#[tokio::main]
async fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| "warn,teleecho=info".into()),
        )
        .init();
    let args = MasterArgs::parse();
    let result = match args.command {
        Some(Tool::Certs(certs_args)) => certs(&certs_args),
        Some(Tool::Bench {
            what: BenchTarget::Link { iterations },
        }) => bench::link(iterations, &mut std::io::stdout())
            .await
            .map(|()| ExitCode::SUCCESS),
        None => run(args.run).await,
    };
    match result {
        Ok(code) => code,
        Err(error) => {
            eprintln!("teleecho-master: {error:#}");
            ExitCode::from(2)
        }
    }
}

fn certs(args: &CertsArgs) -> anyhow::Result<ExitCode> {
    if args.out.join("ca.key").exists() && !args.force {
        anyhow::bail!(
            "{} already holds a fleet CA; pass --force to replace it (every issued certificate then stops working)",
            args.out.display()
        );
    }
    FleetFiles::new(&args.out).create(
        &args.fleet,
        &args.ambulance,
        &args.console,
        &args.observer,
        args.days,
    )?;
    println!(
        "wrote fleet CA and ambulance ({}), console ({}), observer ({}) certificates to {}\n\
         ambulance machine: copy ca.crt ambulance.crt ambulance.key; console machine: ca.crt console.crt console.key",
        args.ambulance,
        args.console,
        args.observer,
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

async fn run(args: teleecho_master::cli::RunArgs) -> anyhow::Result<ExitCode> {
    if !args.headless {
        eprintln!("teleecho-master: the graphical console is not built yet; running headless");
    }
    let resolved = args.resolve()?;
    let mut out = std::io::stdout();
    let (options, agent) = match resolved.target {
        Target::Loopback => {
            let lb =
                loopback::start(SlaveConfig::default(), resolved.session, resolved.link).await?;
            writeln!(
                out,
                "loopback: simulated ambulance on {}",
                lb.agent.local_addr()
            )?;
            (lb.console, Some((lb.agent, lb.world)))
        }
        Target::Remote(options) => (options, None),
    };
    let mut console = match Console::connect(options).await {
        Ok(console) => console,
        Err(error) => {
            eprintln!("teleecho-master: {error}");
            return Ok(ExitCode::from(2));
        }
    };
    if let Some(ack) = console.hello_ack() {
        writeln!(
            out,
            "connected to {} ({}) as {}",
            ack.ambulance_id, ack.software_version, ack.granted_role
        )?;
    }
    if let Some((_, world)) = &agent {
        loopback::demo_exam(&mut console, world, &resolved.operator, &mut out).await?;
    }
    let health = tokio::select! {
        health = headless::run(&mut console, resolved.seconds, &mut out) => Some(health),
        _ = tokio::signal::ctrl_c() => None,
    };
    // Close cleanly either way, so the ambulance sees a session end, not a lost link.
    console.close().await;
    if let Some((agent, _)) = agent {
        agent.shutdown().await;
    }
    let Some(health) = health else {
        writeln!(out, "interrupted; session closed")?;
        return Ok(ExitCode::from(130));
    };
    let health = health?;
    if health.healthy() {
        writeln!(out, "session healthy for {} s", health.seconds)?;
        Ok(ExitCode::SUCCESS)
    } else {
        writeln!(
            out,
            "session unhealthy: the ambulance was lost {} time(s)",
            health.peer_losses
        )?;
        Ok(ExitCode::from(1))
    }
}
