//! The `teleecho-master` command line and its optional TOML config file. Flags win over the
//! file, the file over the defaults.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Context, bail};
use clap::{Args, Parser, Subcommand};
use serde::Deserialize;
use teleecho_link::{FleetFiles, LinkSettings};
use teleecho_master_core::MasterConfig;
use teleecho_protocol::Role;
use teleecho_protocol::link::HeartbeatConfig;

use teleecho_console::ConsoleOptions;
use teleecho_console::exam::ExamRequest;
use teleecho_console::local::{LOOPBACK_ZENOH_LISTEN, LoopbackRequest};

/// The TeleEcho sonographer's console. Connects to an ambulance over QUIC with mutual TLS,
/// shows its state, and sends motion plans only after the operator approves them.
#[derive(Debug, Parser)]
#[command(name = "teleecho-master", version)]
pub struct MasterArgs {
    /// A tool instead of a session.
    #[command(subcommand)]
    pub command: Option<Tool>,
    /// How to run the session.
    #[command(flatten)]
    pub run: RunArgs,
}

/// Session options.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Connect to the ambulance agent at this UDP address.
    #[arg(long, value_name = "ADDR:PORT", conflicts_with = "loopback")]
    pub connect: Option<SocketAddr>,
    /// Start a simulated ambulance in this process on 127.0.0.1, with throwaway
    /// certificates, and connect to it.
    #[arg(long)]
    pub loopback: bool,
    /// Certificate directory: ca.crt plus console.crt/.key (or observer.crt/.key).
    #[arg(long, value_name = "DIR")]
    pub certs: Option<PathBuf>,
    /// Which identity in the certificate directory to use.
    #[arg(long, value_name = "ROLE", value_parser = ["console", "observer"])]
    pub identity: Option<String>,
    /// The ambulance's name, which its certificate must carry [default: ambulance-1].
    #[arg(long, value_name = "NAME")]
    pub ambulance: Option<String>,
    /// No window: print a status line each second, or with `--protocol` run the whole
    /// exam by itself and write its report. Without it the graphical console opens.
    #[arg(long)]
    pub headless: bool,
    /// Window, loopback only: drive the exam of the protocol shown by itself (demos, the
    /// screenshot, the frame-time benchmark), every step logged as the autopilot's. The
    /// console refuses its approvals on any ambulance but the simulated one.
    #[arg(long, conflicts_with = "headless", requires = "loopback")]
    pub autopilot: bool,
    /// Window: save a PNG of the window once the first approved plan is halfway (or
    /// after 3 minutes), then close.
    #[arg(long, value_name = "FILE", conflicts_with = "headless")]
    pub screenshot: Option<PathBuf>,
    /// Window: print the median and p99 frame time over N frames with the full scene,
    /// then close.
    #[arg(long, value_name = "N", conflicts_with = "headless",
          value_parser = clap::value_parser!(u32).range(1..))]
    pub frame_times: Option<u32>,
    /// Window with `--connect`: the ambulance's zenoh data plane, for its point cloud
    /// (repeatable) [default: tcp/<the --connect host>:7447].
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh_connect: Vec<String>,
    /// Window with `--connect`: the ambulance's fleet on zenoh [default: fleet].
    #[arg(long, value_name = "NAME")]
    pub fleet: Option<String>,
    /// Exit after this many seconds: 0 if the session stayed healthy, 1 if not
    /// [default: run until Ctrl-C; 5 in loopback].
    #[arg(long, value_name = "N")]
    pub seconds: Option<u64>,
    /// Operator name recorded in approvals [default: $USER].
    #[arg(long, value_name = "NAME")]
    pub operator: Option<String>,
    /// TOML file with any of these settings (see docs/config.md).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Heartbeat interval, milliseconds [default: 50].
    #[arg(long, value_name = "MS")]
    pub heartbeat_ms: Option<u64>,
    /// Silence after which the ambulance counts as lost, milliseconds [default: 200].
    #[arg(long, value_name = "MS")]
    pub peer_timeout_ms: Option<u64>,
    /// How long to wait for the ambulance to answer, seconds [default: 5].
    #[arg(long, value_name = "S")]
    pub connect_timeout_s: Option<u64>,
    /// Loopback: where the simulated ambulance's zenoh data plane (telemetry and the point
    /// cloud) listens; the console subscribes to its cloud there [default:
    /// tcp/127.0.0.1:7447].
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh_listen: Option<String>,
    /// Loopback: no zenoh data plane and no point-cloud stream.
    #[arg(long, conflicts_with = "zenoh_listen")]
    pub no_cloud: bool,
    /// With `--headless`: run a whole loopback exam of this protocol (fit the torso model
    /// to the stream, plan, auto-approve, land and hold at each target) and write
    /// `--report`. In the window: the protocol shown first.
    #[arg(long, value_name = "PROTOCOL", value_parser = ["fast", "lung", "cardiac"],
          conflicts_with = "no_cloud")]
    pub protocol: Option<String>,
    /// Loopback: the simulated patient, an OBJ mesh in metres in the supine bed frame
    /// [default: an average adult synthesised from MakeHuman].
    #[arg(long, value_name = "FILE", requires = "loopback")]
    pub patient: Option<PathBuf>,
    /// Loopback: the simulated patient does not breathe.
    #[arg(long, requires = "loopback")]
    pub no_breathing: bool,
    /// Loopback: seed of the simulated cameras' noise [default: 7].
    #[arg(long, value_name = "N", requires = "loopback")]
    pub seed: Option<u64>,
    /// Loopback: the simulated cameras' downsampling voxel edge, millimetres (5 gives
    /// about 30,000 points a frame) [default: 10].
    #[arg(long, value_name = "MM", requires = "loopback")]
    pub voxel_mm: Option<f64>,
    /// The exam's JSON report (with `--protocol`).
    #[arg(long, value_name = "FILE", requires = "protocol")]
    pub report: Option<PathBuf>,
    /// Write the final fitted torso mesh here (OBJ, bed frame, metres; with `--protocol`).
    #[arg(long, value_name = "FILE", requires = "protocol")]
    pub export_model: Option<PathBuf>,
}

/// Tools.
#[derive(Debug, Subcommand)]
pub enum Tool {
    /// Create a fleet CA and ambulance, console and observer certificates.
    Certs(CertsArgs),
    /// List the ambulances of a fleet that are online (their zenoh liveliness tokens).
    Ambulances(ZenohArgs),
    /// Subscribe to one ambulance's point-cloud stream, decode every frame and report
    /// rate, latency and bandwidth.
    Stream(StreamArgs),
    /// Show an ambulance's camera co-registration (poses, marker residuals), or redo it.
    Registration(RegistrationArgs),
    /// Build, inspect or draw the torso shape model (docs/shape-model.md).
    Model {
        /// What to do.
        #[command(subcommand)]
        what: teleecho_console::model_cmd::ModelCommand,
    },
    /// Measure the system on this machine.
    Bench {
        /// What to measure.
        #[command(subcommand)]
        what: BenchTarget,
    },
}

/// `certs` options.
#[derive(Debug, Args)]
pub struct CertsArgs {
    /// Directory to write ca.crt, ca.key, ambulance.*, console.*, observer.* into.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Fleet name, in the CA's subject.
    #[arg(long, default_value = "teleecho")]
    pub fleet: String,
    /// The ambulance's name (its certificate's CN and DNS name).
    #[arg(long, default_value = "ambulance-1")]
    pub ambulance: String,
    /// The commanding console's name.
    #[arg(long, default_value = "console-1")]
    pub console: String,
    /// The observer's name.
    #[arg(long, default_value = "observer-1")]
    pub observer: String,
    /// Validity of every certificate, days (at most 3660).
    #[arg(long, default_value_t = 365, value_parser = clap::value_parser!(i64).range(1..=3660))]
    pub days: i64,
    /// Overwrite an existing CA in DIR.
    #[arg(long)]
    pub force: bool,
}

/// Where a console's zenoh session goes, and which fleet it looks at.
#[derive(Debug, Args)]
pub struct ZenohArgs {
    /// zenoh endpoint to connect to: an ambulance or a router, e.g. tcp/127.0.0.1:7447.
    #[arg(
        long,
        value_name = "ENDPOINT",
        required_unless_present = "zenoh_listen"
    )]
    pub zenoh_connect: Vec<String>,
    /// zenoh endpoint to listen on, for ambulances that connect to the console.
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh_listen: Vec<String>,
    /// Fleet name: the second chunk of every zenoh key [default: fleet].
    #[arg(long, value_name = "NAME", default_value = "fleet")]
    pub fleet: String,
    /// How long to wait for answers, seconds.
    #[arg(long, value_name = "S", default_value_t = 2.0)]
    pub timeout_s: f64,
}

/// `stream` options.
#[derive(Debug, Args)]
pub struct StreamArgs {
    /// Where to connect and which fleet.
    #[command(flatten)]
    pub zenoh: ZenohArgs,
    /// The ambulance whose cloud to receive.
    #[arg(long, value_name = "NAME")]
    pub ambulance: String,
    /// Receive for this long, seconds.
    #[arg(long, value_name = "S", default_value_t = 10.0)]
    pub seconds: f64,
    /// Print the report as one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `registration` options.
#[derive(Debug, Args)]
pub struct RegistrationArgs {
    /// Where to connect and which fleet.
    #[command(flatten)]
    pub zenoh: ZenohArgs,
    /// The ambulance to ask.
    #[arg(long, value_name = "NAME")]
    pub ambulance: String,
    /// Co-register the cameras afresh first (the markers must be uncovered).
    #[arg(long)]
    pub redo: bool,
}

/// Benchmarks.
#[derive(Debug, Subcommand)]
pub enum BenchTarget {
    /// Command round trip over loopback QUIC, and message encode/decode throughput.
    Link {
        /// Commands to time.
        #[arg(long, default_value_t = 2000)]
        iterations: usize,
    },
}

/// The config file: every field optional, same meaning as the flag of the same name.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MasterFile {
    /// See `--connect`.
    pub connect: Option<SocketAddr>,
    /// See `--certs`.
    pub certs: Option<PathBuf>,
    /// See `--identity`.
    pub identity: Option<String>,
    /// See `--ambulance`.
    pub ambulance: Option<String>,
    /// See `--operator`.
    pub operator: Option<String>,
    /// See `--heartbeat-ms`.
    pub heartbeat_ms: Option<u64>,
    /// See `--peer-timeout-ms`.
    pub peer_timeout_ms: Option<u64>,
    /// See `--connect-timeout-s`.
    pub connect_timeout_s: Option<u64>,
    /// How long an approval stays valid, seconds [default: 10].
    pub approval_validity_s: Option<f64>,
}

impl MasterFile {
    /// Reads and parses a config file.
    pub fn load(path: &Path) -> anyhow::Result<MasterFile> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read config file {}", path.display()))?;
        toml::from_str(&text).with_context(|| format!("invalid config file {}", path.display()))
    }
}

/// Where the session goes.
pub enum Target {
    /// An in-process simulated ambulance, its data plane listening on the endpoint if any.
    Loopback(LoopbackRequest),
    /// A remote ambulance.
    Remote(ConsoleOptions),
}

/// The settings a run uses, after merging flags, file and defaults.
pub struct Resolved {
    /// Where to connect.
    pub target: Target,
    /// Session settings.
    pub session: MasterConfig,
    /// Transport settings.
    pub link: LinkSettings,
    /// How long to run.
    pub seconds: Option<u64>,
    /// Operator name for approvals.
    pub operator: String,
    /// The headless exam to run, if `--protocol` was given.
    pub exam: Option<ExamRequest>,
}

/// The session settings every run takes from the flags, the config file and the
/// defaults, wherever it connects (the window's menu connects later, with these).
pub struct Settings {
    /// The config file (empty without `--config`).
    pub file: MasterFile,
    /// Session settings (role, heartbeat, approval validity).
    pub session: MasterConfig,
    /// Transport settings.
    pub link: LinkSettings,
    /// Operator name for approvals.
    pub operator: String,
    /// The identity in the certificate directory (`console` or `observer`).
    pub identity: String,
}

impl RunArgs {
    /// Merges the session flags over the config file over defaults.
    pub fn settings(&self) -> anyhow::Result<Settings> {
        let file = match &self.config {
            Some(path) => MasterFile::load(path)?,
            None => MasterFile::default(),
        };
        let defaults = MasterConfig::default();
        let heartbeat = HeartbeatConfig {
            interval: millis(
                self.heartbeat_ms.or(file.heartbeat_ms),
                defaults.heartbeat.interval,
            ),
            peer_timeout: millis(
                self.peer_timeout_ms.or(file.peer_timeout_ms),
                defaults.heartbeat.peer_timeout,
            ),
        };
        heartbeat.check()?;
        let identity = self
            .identity
            .clone()
            .or(file.identity.clone())
            .unwrap_or_else(|| "console".into());
        let role = Role::from_name(&identity)
            .filter(|r| *r != Role::Ambulance)
            .with_context(|| format!("--identity must be console or observer, not {identity}"))?;
        let approval_validity = match file.approval_validity_s {
            Some(s) if s > 0.0 && s <= 300.0 => Duration::from_secs_f64(s),
            Some(s) => bail!("approval_validity_s must be in (0, 300] seconds, got {s}"),
            None => defaults.approval_validity,
        };
        let session = MasterConfig {
            role,
            heartbeat,
            approval_validity,
            ..defaults
        };
        let operator = self
            .operator
            .clone()
            .or(file.operator.clone())
            .or_else(|| std::env::var("USER").ok())
            .unwrap_or_else(|| "operator".into());
        Ok(Settings {
            file,
            session,
            link: LinkSettings::default(),
            operator,
            identity,
        })
    }

    /// Merges flags over the config file over defaults; loads certificates for `--connect`.
    pub fn resolve(self) -> anyhow::Result<Resolved> {
        let Settings {
            file,
            session,
            link,
            operator,
            identity,
        } = self.settings()?;
        let connect = self.connect.or(file.connect);
        let target = if self.loopback {
            if let Some(mm) = self.voxel_mm {
                anyhow::ensure!(
                    mm.is_finite() && (2.0..=50.0).contains(&mm),
                    "--voxel-mm must be between 2 and 50, got {mm}"
                );
            }
            Target::Loopback(LoopbackRequest {
                breathing: !self.no_breathing,
                patient: self.patient.clone(),
                seed: self.seed,
                voxel_mm: self.voxel_mm,
                colour: false,
                zenoh_listen: (!self.no_cloud).then(|| {
                    self.zenoh_listen
                        .clone()
                        .unwrap_or_else(|| LOOPBACK_ZENOH_LISTEN.into())
                }),
            })
        } else if let Some(remote) = connect {
            let certs = self.certs.or(file.certs).context(
                "--connect needs --certs DIR with ca.crt and console.crt/.key \
                 (teleecho-master certs --out DIR makes them)",
            )?;
            let fleet = FleetFiles::new(certs);
            Target::Remote(ConsoleOptions {
                remote,
                ambulance: self
                    .ambulance
                    .or(file.ambulance)
                    .unwrap_or_else(|| "ambulance-1".into()),
                ca: fleet.ca()?,
                identity: Some(fleet.identity(&identity)?),
                session: session.clone(),
                link,
                connect_timeout: Duration::from_secs(
                    self.connect_timeout_s
                        .or(file.connect_timeout_s)
                        .unwrap_or(5),
                ),
            })
        } else {
            bail!(
                "say where to connect: --connect ADDR:PORT, or --loopback for a simulated ambulance"
            );
        };
        let seconds = match (&target, self.seconds) {
            (_, Some(n)) => Some(n),
            (Target::Loopback(_), None) => Some(5),
            (Target::Remote(_), None) => None,
        };
        let exam = match self.protocol.as_deref() {
            None => None,
            Some(name) => Some(ExamRequest {
                protocol: match name {
                    "fast" => teleecho_master_core::shape::Protocol::Fast,
                    "lung" => teleecho_master_core::shape::Protocol::Lung,
                    "cardiac" => teleecho_master_core::shape::Protocol::Cardiac,
                    other => bail!("unknown protocol {other:?} (fast, lung or cardiac)"),
                },
                report: self.report.clone(),
                export_model: self.export_model.clone(),
            }),
        };
        Ok(Resolved {
            target,
            session,
            link,
            seconds,
            operator,
            exam,
        })
    }
}

fn millis(value: Option<u64>, default: Duration) -> Duration {
    value.map_or(default, Duration::from_millis)
}
