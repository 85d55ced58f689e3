//! `teleecho-master`: the sonographer's console. See `teleecho-master --help`.
//!
//! The window and the headless modes are the console's (`teleecho-console`); this program
//! adds loopback, the simulated ambulance in this process ([`SimLoopback`]), which it hands
//! to them as their local ambulance.
#![allow(
    clippy::print_stdout,
    clippy::print_stderr,
    reason = "a CLI reports on stdout/stderr"
)]

use std::io::{IsTerminal, Write};
use std::process::ExitCode;

use clap::Parser;
use std::time::Duration;
use teleecho_link::FleetFiles;

use teleecho_console::local::{LOOPBACK_AMBULANCE, LOOPBACK_FLEET};
use teleecho_console::{Console, exam, headless, stream};
use teleecho_master::cli::{
    BenchTarget, CertsArgs, MasterArgs, RegistrationArgs, StreamArgs, Target, Tool, ZenohArgs,
};
use teleecho_master::loopback::SimLoopback;
use teleecho_master::{bench, loopback};

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        // Colour codes only for a person at a terminal, not in a log file or a test's
        // captured output (which filters the log by level).
        .with_ansi(std::io::stderr().is_terminal())
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| "warn,teleecho=info".into()),
        )
        .init();
    let args = MasterArgs::parse();
    // The window runs on the main thread (the windowing system wants it there); the
    // session runs on the backend's own runtime.
    let mut args = args;
    if args.command.is_none() && !args.run.headless {
        if has_display() {
            return report(gui(args.run));
        }
        if args.run.screenshot.is_some() || args.run.frame_times.is_some() {
            return report(Err(anyhow::anyhow!(
                "--screenshot and --frame-times need the window, and there is no display \
                 (DISPLAY and WAYLAND_DISPLAY are unset): run under `xvfb-run -a`"
            )));
        }
        eprintln!(
            "teleecho-master: no display (DISPLAY and WAYLAND_DISPLAY are unset): running headless{}; \
             `xvfb-run -a teleecho-master ...` gives the window a virtual one",
            if args.run.loopback {
                ", the loopback exam"
            } else {
                ""
            }
        );
        args.run.headless = true;
        if args.run.loopback && !args.run.no_cloud && args.run.protocol.is_none() {
            // The window's main job, the loopback exam, without the window.
            args.run.protocol = Some("fast".into());
        }
        args.run.autopilot = false;
        args.run.screenshot = None;
        args.run.frame_times = None;
    }
    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
    {
        Ok(runtime) => runtime,
        Err(error) => return report(Err(error.into())),
    };
    report(runtime.block_on(tool_or_headless(args)))
}

/// Whether a window can open: an X11 or Wayland display is named.
fn has_display() -> bool {
    ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|name| std::env::var_os(name).is_some_and(|v| !v.is_empty()))
}

/// The exit code of a run, printing its error.
fn report(result: anyhow::Result<ExitCode>) -> ExitCode {
    match result {
        Ok(code) => code,
        Err(error) => {
            eprintln!("teleecho-master: {error:#}");
            ExitCode::from(2)
        }
    }
}

/// The graphical console: in loopback, connected to a remote ambulance, or idle with its
/// menus.
fn gui(args: teleecho_master::cli::RunArgs) -> anyhow::Result<ExitCode> {
    use teleecho_console::gui::{app, backend, command, window};

    let probes = window::Probes {
        screenshot: args.screenshot.clone(),
        frame_times: args.frame_times.map(|n| n as usize),
    };
    // clap's `requires` does not fire beside --connect (which conflicts with
    // --loopback), so say it here too; the backend refuses the autopilot's approvals on
    // any ambulance but the simulated one as well.
    anyhow::ensure!(
        !args.autopilot || args.loopback,
        "--autopilot drives only a loopback exam: add --loopback"
    );
    let autopilot = args.autopilot;
    let remote_zenoh = args.zenoh_connect.clone();
    let fleet = args.fleet.clone().unwrap_or_else(|| "fleet".into());
    // The session settings as every run resolves them (also for the idle window, whose
    // menu connects later), and the certificate directory: the flag, else the file's.
    let settings = args.settings()?;
    let certs = args.certs.clone().or(settings.file.certs.clone());
    let somewhere = args.loopback || args.connect.is_some() || args.config.is_some();
    let resolved = if somewhere {
        Some(args.resolve()?)
    } else {
        None
    };
    let mut options = app::AppOptions {
        autopilot,
        ..Default::default()
    };
    let (session, link, operator) = (settings.session, settings.link, settings.operator);
    if let Some(resolved) = resolved {
        if let Some(exam) = &resolved.exam {
            options.protocol = exam.protocol;
        }
        match resolved.target {
            Target::Loopback(mut request) => {
                // The window can colour the cloud by the cameras' colour.
                request.colour = true;
                anyhow::ensure!(
                    request.zenoh_listen.is_some(),
                    "the window needs the point cloud: leave out --no-cloud"
                );
                options.loopback = Some(request);
            }
            Target::Remote(remote) => {
                let zenoh_connect = if remote_zenoh.is_empty() {
                    vec![format!("tcp/{}:7447", remote.remote.ip())]
                } else {
                    remote_zenoh
                };
                let request = command::RemoteRequest {
                    address: remote.remote,
                    ambulance: remote.ambulance,
                    certs: certs.unwrap_or_default(),
                    identity: match session.role {
                        teleecho_protocol::Role::Observer => "observer".into(),
                        _ => "console".into(),
                    },
                    zenoh_connect,
                    fleet,
                    connect_timeout: remote.connect_timeout,
                };
                options.remote = Some(request);
                options.connect_on_start = true;
            }
        }
    }
    let backend = backend::BackendOptions {
        operator,
        session,
        link,
        model: std::sync::Arc::new(teleecho_master_core::shape::shipped_model()?),
        local: Some(std::sync::Arc::new(SimLoopback)),
    };
    window::run(backend, options, probes)?;
    Ok(ExitCode::SUCCESS)
}

async fn tool_or_headless(args: MasterArgs) -> anyhow::Result<ExitCode> {
    match args.command {
        Some(Tool::Certs(certs_args)) => certs(&certs_args),
        Some(Tool::Ambulances(zenoh)) => ambulances(&zenoh).await,
        Some(Tool::Stream(stream_args)) => stream(&stream_args).await,
        Some(Tool::Registration(registration_args)) => registration(&registration_args).await,
        Some(Tool::Model { what }) => {
            teleecho_console::model_cmd::run(&what, &mut std::io::stdout())
                .map(|()| ExitCode::SUCCESS)
        }
        Some(Tool::Bench {
            what: BenchTarget::Link { iterations },
        }) => bench::link(iterations, &mut std::io::stdout())
            .await
            .map(|()| ExitCode::SUCCESS),
        None => run(args.run).await,
    }
}

fn endpoints(args: &ZenohArgs) -> stream::StreamEndpoints {
    stream::StreamEndpoints {
        connect: args.zenoh_connect.clone(),
        listen: args.zenoh_listen.clone(),
    }
}

fn timeout(seconds: f64) -> anyhow::Result<Duration> {
    anyhow::ensure!(
        seconds.is_finite() && seconds > 0.0 && seconds <= 86_400.0,
        "a duration of {seconds} s is not between 0 and one day"
    );
    Ok(Duration::from_secs_f64(seconds))
}

async fn ambulances(args: &ZenohArgs) -> anyhow::Result<ExitCode> {
    let wait = timeout(args.timeout_s)?;
    let session = stream::open_session(&endpoints(args), wait).await?;
    // Liveliness tokens reach a new session once it has joined the network.
    let names = stream::wait_for_ambulances(&session, &args.fleet, 1, wait).await?;
    let _ = session.close().await;
    for name in &names {
        println!("{name}");
    }
    if names.is_empty() {
        eprintln!(
            "teleecho-master: no ambulance of fleet {} is online",
            args.fleet
        );
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

async fn registration(args: &RegistrationArgs) -> anyhow::Result<ExitCode> {
    let wait = timeout(args.zenoh.timeout_s)?;
    let session = stream::open_session(&endpoints(&args.zenoh), wait).await?;
    // A redo takes the ambulance up to 5 s on top of the round trip.
    let answer_within = if args.redo {
        wait + Duration::from_secs(5)
    } else {
        wait
    };
    let report = stream::query_registration(
        &session,
        &args.zenoh.fleet,
        &args.ambulance,
        args.redo,
        answer_within,
    )
    .await;
    let _ = session.close().await;
    let report = report?;
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(if report.ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

async fn stream(args: &StreamArgs) -> anyhow::Result<ExitCode> {
    let duration = timeout(args.seconds)?;
    let frame_timeout = timeout(args.zenoh.timeout_s)?;
    let session = stream::open_session(&endpoints(&args.zenoh), frame_timeout).await?;
    let mut subscriber =
        stream::CloudSubscriber::declare(&session, &args.zenoh.fleet, &args.ambulance).await?;
    let end = tokio::time::Instant::from_std(teleecho_link::clock::now()) + duration;
    let mut last = None;
    while tokio::time::Instant::from_std(teleecho_link::clock::now()) < end {
        match subscriber.next(frame_timeout).await? {
            Some(frame) => last = Some(frame),
            None => {
                eprintln!(
                    "teleecho-master: no cloud from {} for {:.1} s",
                    args.ambulance, args.zenoh.timeout_s
                );
                break;
            }
        }
    }
    let report = subscriber.report();
    let _ = session.close().await;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!("{}", stream_line(&report));
        if let Some(frame) = last {
            println!(
                "last frame: sequence {}, cameras {:?}, {} points, quantisation {} bits ({:.2} mm)",
                frame.meta.sequence,
                frame.meta.camera_ids,
                frame.cloud.points_m.len(),
                frame.meta.codec.quantisation_bits,
                frame.meta.codec.step_m * 1e3
            );
        }
    }
    Ok(if report.frames > 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// A stream report on one line: the stream as it arrived, then the frames decoded.
fn stream_line(report: &teleecho_master_core::StreamReport) -> String {
    format!(
        "{} frames arrived ({} missed): {:.1} Hz, latency p50 {:.1} ms p99 {:.1} ms \
         (capture to arrival), {:.2} Mbit/s; {} decoded ({} superseded, {} rejected), \
         {:.0} points/frame, {:.1} bits/point, decode p50 {:.2} ms, \
         capture to decoded p50 {:.1} ms",
        report.received,
        report.missed,
        report.rate_hz,
        report.latency_ms_p50,
        report.latency_ms_p99,
        report.mbit_per_s,
        report.frames,
        report.superseded,
        report.rejected,
        report.points_per_frame,
        report.bits_per_point,
        report.decode_ms_p50,
        report.decoded_latency_ms_p50
    )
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
    anyhow::ensure!(
        args.protocol.is_none() || args.loopback,
        "--headless --protocol runs the loopback exam: add --loopback"
    );
    let resolved = args.resolve()?;
    let mut out = std::io::stdout();
    let (options, local, watcher) = match resolved.target {
        Target::Loopback(request) => {
            let setup = loopback::SimSetup::from_request(&request)?;
            let lb = loopback::start(
                teleecho_slave_core::SlaveConfig::default(),
                resolved.session,
                resolved.link,
                setup.clone(),
            )
            .await?;
            let zenoh_listen = setup.zenoh_listen.clone();
            if let (Some(request), Some(endpoint)) = (&resolved.exam, &zenoh_listen) {
                writeln!(
                    out,
                    "loopback: simulated ambulance on {}, point clouds on zenoh at {endpoint}",
                    lb.agent.local_addr()
                )?;
                return exam::run_local(lb.into_local(), request, &resolved.operator, &mut out)
                    .await;
            }
            writeln!(
                out,
                "loopback: simulated ambulance on {}",
                lb.agent.local_addr()
            )?;
            let watcher = match zenoh_listen {
                Some(endpoint) => {
                    writeln!(out, "loopback: point clouds on zenoh at {endpoint}")?;
                    Some(stream::watch(endpoint, LOOPBACK_FLEET, LOOPBACK_AMBULANCE).await?)
                }
                None => None,
            };
            let loopback::Loopback {
                agent,
                console,
                setup,
                ..
            } = lb;
            (console, Some((agent, setup.world)), watcher)
        }
        Target::Remote(options) => (options, None, None),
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
    if let Some((_, world)) = &local {
        loopback::demo::demo_exam(&mut console, world, &resolved.operator, &mut out).await?;
    }
    let health = tokio::select! {
        health = headless::run(&mut console, resolved.seconds, &mut out) => Some(health),
        _ = tokio::signal::ctrl_c() => None,
    };
    // Close cleanly either way, so the ambulance sees a session end, not a lost link.
    console.close().await;
    if let Some(watcher) = watcher {
        let (report, _) = watcher.finish().await;
        writeln!(out, "point-cloud stream: {}", stream_line(&report))?;
    }
    if let Some((agent, _)) = local {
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
