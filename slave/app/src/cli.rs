//! The `teleecho-slave` command line and its optional TOML config file. Flags win over the
//! file, the file over the defaults.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Context, bail};
use clap::{Parser, Subcommand};
use serde::Deserialize;
use teleecho_body::{Breathing, PatientPose};
use teleecho_dataplane::DataPlaneOptions;
use teleecho_link::{FleetFiles, LinkSettings, certified_peer};
use teleecho_protocol::link::HeartbeatConfig;
use teleecho_slave_agent::budget::{BudgetConfig, MBIT};
use teleecho_slave_agent::{AgentOptions, CloudSettings};
use teleecho_slave_core::robot::{ControllerConfig, RobotLimits};
use teleecho_slave_core::{Envelope, SlaveConfig};
use teleecho_slave_sim::drivers::SimCameraOptions;
use teleecho_slave_sim::{PatientSource, WorldOptions};

/// The TeleEcho ambulance agent: holds the robot and its safety limits, serves one
/// commanding console and any number of observers over QUIC with mutual TLS.
#[derive(Debug, Parser)]
#[command(name = "teleecho-slave", version)]
pub struct SlaveArgs {
    /// A tool instead of running the agent (the flags below are then ignored).
    #[command(subcommand)]
    pub command: Option<SlaveTool>,
    /// Run the simulated ambulance (arm, patient, cameras) instead of real hardware.
    /// Required until hardware drivers are built in.
    #[arg(long)]
    pub sim: bool,
    /// UDP address for the control link, e.g. 0.0.0.0:4433.
    #[arg(long, value_name = "ADDR:PORT")]
    pub listen: Option<SocketAddr>,
    /// Certificate directory: ca.crt, ambulance.crt, ambulance.key
    /// (create one with `teleecho-master certs --out DIR`).
    #[arg(long, value_name = "DIR")]
    pub certs: Option<PathBuf>,
    /// zenoh endpoint for the point-cloud and telemetry data plane, e.g. tcp/127.0.0.1:7447.
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh_listen: Option<String>,
    /// zenoh router to connect to, e.g. tcp/router.example:7447.
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh_connect: Option<String>,
    /// TOML file with any of these settings (see docs/config.md).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Heartbeat interval, milliseconds [default: 50].
    #[arg(long, value_name = "MS")]
    pub heartbeat_ms: Option<u64>,
    /// Silence after which a console counts as lost, milliseconds [default: 200].
    #[arg(long, value_name = "MS")]
    pub peer_timeout_ms: Option<u64>,
    /// Hard cap on the contact force a plan may ask for, newtons [default: 15, at most 20].
    #[arg(long, value_name = "N")]
    pub force_cap_n: Option<f64>,
    /// Fleet name: the second chunk of every zenoh key (`teleecho/<fleet>/<ambulance>/...`)
    /// [default: fleet].
    #[arg(long, value_name = "NAME")]
    pub fleet: Option<String>,
    /// Simulated patient mesh: an OBJ file in metres in the supine bed frame (z up from the
    /// bed, y towards the head, x the patient's left) [default: an average adult
    /// synthesised from the vendored MakeHuman data].
    #[arg(long, value_name = "FILE")]
    pub patient: Option<PathBuf>,
    /// Where the patient lies on the bed: `x,y,yaw_deg` (metres, metres, degrees).
    #[arg(long, value_name = "X,Y,YAW_DEG", allow_hyphen_values = true)]
    pub patient_pose: Option<String>,
    /// The simulated patient does not breathe.
    #[arg(long)]
    pub no_breathing: bool,
    /// Do not run the cameras' point-cloud stream (telemetry still goes out on zenoh).
    #[arg(long)]
    pub no_cloud: bool,
    /// Voxel edge of the cloud's downsampling, millimetres [default: 10, about 1/10 of
    /// the points].
    #[arg(long, value_name = "MM")]
    pub cloud_voxel_mm: Option<f64>,
    /// Largest Draco quantisation step of the cloud, millimetres [default: 1].
    #[arg(long, value_name = "MM")]
    pub cloud_precision_mm: Option<f64>,
    /// Send the cameras' colour with each point (about 14 more bits per point).
    #[arg(long)]
    pub cloud_colour: bool,
    /// Uplink budget for everything the agent publishes on zenoh (cloud, video,
    /// telemetry), megabits per second: the cloud's voxel, step and region coarsen from
    /// the settings above to stay within it [default: 6].
    #[arg(long, value_name = "MBIT_PER_S")]
    pub uplink_budget_mbps: Option<f64>,
}

/// Tools.
#[derive(Debug, Subcommand)]
pub enum SlaveTool {
    /// Measure the robot loop on this machine (see docs/benchmarks.md).
    Bench {
        /// What to measure.
        #[command(subcommand)]
        what: BenchTarget,
    },
}

/// Benchmarks.
#[derive(Debug, Subcommand)]
pub enum BenchTarget {
    /// The real agent's 1 kHz loop in this process: tick lateness, work, missed periods,
    /// with zenoh telemetry flowing and a 30 Hz point-cloud stand-in loading the machine.
    RobotLoop {
        /// How long to measure, seconds.
        #[arg(long, default_value_t = 60)]
        seconds: u64,
        /// Leave out the point-cloud stand-in (telemetry only).
        #[arg(long)]
        no_load: bool,
    },
    /// The point-cloud stream end to end in real time: render two cameras, deproject,
    /// merge, crop, downsample, Draco-encode, publish on zenoh, receive, decode.
    Cloud {
        /// How long to measure, seconds.
        #[arg(long, default_value_t = 60.0)]
        seconds: f64,
        /// Voxel edge of the downsampling, millimetres.
        #[arg(long, value_name = "MM")]
        voxel_mm: Option<f64>,
        /// Largest Draco quantisation step, millimetres.
        #[arg(long, value_name = "MM")]
        precision_mm: Option<f64>,
        /// Draco encode speed, 0 to 10 (10: sequential coder, keeps scan order).
        #[arg(long)]
        speed: Option<u8>,
        /// Send colours too.
        #[arg(long)]
        colour: bool,
        /// The simulated patient: `N` for held-out test body N (0-9), or MakeHuman
        /// parameters as `name=value,...` (gender, age, muscle, weight, height,
        /// proportions, african, asian, caucasian and the local modifiers, e.g.
        /// `weight=0.8,belly=0.5`; unnamed ones at their defaults) [default: the average
        /// adult].
        #[arg(long, value_name = "SPEC")]
        body: Option<String>,
    },
    /// The simulated camera's CPU per frame (scene, raster, Kinect model), the current
    /// path against the earlier one in the same run, in virtual time.
    Camera {
        /// Frame pairs (both cameras) to time on each path.
        #[arg(long, default_value_t = 300)]
        frames: usize,
        /// The simulated patient, as for `bench cloud --body`.
        #[arg(long, value_name = "SPEC")]
        body: Option<String>,
    },
    /// The uplink budget on the simulated ambulance in virtual time: the real pipeline's
    /// frames under a budget that steps down mid-stream (and back up), with the time to
    /// adapt, the worst 1 s window against the budget and the steady state at each.
    Budget {
        /// Virtual time to stream, seconds.
        #[arg(long, default_value_t = 36.0)]
        seconds: f64,
        /// The budget before the step, Mbit/s.
        #[arg(long, default_value_t = 6.0)]
        from_mbps: f64,
        /// The budget after the step, Mbit/s.
        #[arg(long, default_value_t = 2.0)]
        to_mbps: f64,
        /// When the budget steps down, seconds.
        #[arg(long, default_value_t = 12.0)]
        step_at_s: f64,
        /// When it steps back up to `--from-mbps`, seconds (past `--seconds`: never).
        #[arg(long, default_value_t = 26.0)]
        rise_at_s: f64,
        /// The simulated patient, as for `bench cloud --body`.
        #[arg(long, value_name = "SPEC")]
        body: Option<String>,
        /// Write the last frame's cloud at each budget as `budget_<mbps>.xyz` (metres,
        /// robot base frame) into this directory.
        #[arg(long, value_name = "DIR")]
        dump: Option<PathBuf>,
    },
    /// Draco settings (quantisation bits 9-12, speeds, colour) on real frames.
    Draco {
        /// Frames of the default scene to measure on.
        #[arg(long, default_value_t = 5)]
        frames: usize,
    },
    /// The sans-IO controller's step cost per mode (and the simulator's per tick) over a
    /// landing run in virtual time.
    Controller {
        /// Virtual time to simulate, seconds.
        #[arg(long, default_value_t = 30.0)]
        seconds: f64,
    },
}

/// The config file: every field optional, same meaning as the flag of the same name.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlaveFile {
    /// See `--sim`.
    pub sim: Option<bool>,
    /// See `--listen`.
    pub listen: Option<SocketAddr>,
    /// See `--certs`.
    pub certs: Option<PathBuf>,
    /// See `--zenoh-listen`.
    pub zenoh_listen: Option<String>,
    /// See `--zenoh-connect`.
    pub zenoh_connect: Option<String>,
    /// See `--heartbeat-ms`.
    pub heartbeat_ms: Option<u64>,
    /// See `--peer-timeout-ms`.
    pub peer_timeout_ms: Option<u64>,
    /// See `--force-cap-n`.
    pub force_cap_n: Option<f64>,
    /// Longest approval validity accepted, seconds [default: 30].
    pub max_approval_validity_s: Option<f64>,
    /// See `--fleet`.
    pub fleet: Option<String>,
    /// See `--patient`.
    pub patient: Option<PathBuf>,
    /// See `--patient-pose`.
    pub patient_pose: Option<String>,
    /// See `--no-breathing`.
    pub no_breathing: Option<bool>,
}

impl SlaveFile {
    /// Reads and parses a config file.
    pub fn load(path: &Path) -> anyhow::Result<SlaveFile> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read config file {}", path.display()))?;
        toml::from_str(&text).with_context(|| format!("invalid config file {}", path.display()))
    }
}

/// The settings the agent runs with, after merging flags, file and defaults.
#[derive(Debug)]
pub struct Resolved {
    /// The agent's options.
    pub options: AgentOptions,
    /// The hardware to drive.
    pub hardware: HardwareChoice,
    /// zenoh listen endpoint, if any.
    pub zenoh_listen: Option<String>,
    /// zenoh connect endpoint, if any.
    pub zenoh_connect: Option<String>,
}

/// Which drivers the agent runs.
#[derive(Debug, Clone, PartialEq)]
pub enum HardwareChoice {
    /// The simulated ambulance: its world, and its cameras unless the stream is off.
    Simulated {
        /// The patient, breathing and arm.
        world: WorldOptions,
        /// The simulated cameras, if the point-cloud stream runs.
        cameras: Option<SimCameraOptions>,
    },
}

impl SlaveArgs {
    /// Merges flags over the config file over defaults, and loads the certificates.
    pub fn resolve(self) -> anyhow::Result<Resolved> {
        let file = match &self.config {
            Some(path) => SlaveFile::load(path)?,
            None => SlaveFile::default(),
        };
        if !(self.sim || file.sim.unwrap_or(false)) {
            bail!(
                "no hardware drivers are built into this agent: run with --sim for the \
                 simulated ambulance"
            );
        }
        let listen = self
            .listen
            .or(file.listen)
            .context("no address to listen on: pass --listen ADDR:PORT")?;
        let certs = self.certs.or(file.certs).context(
            "no certificates: pass --certs DIR (teleecho-master certs --out DIR makes one)",
        )?;
        let defaults = SlaveConfig::default();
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
        let fleet = FleetFiles::new(&certs);
        let ca = fleet.ca()?;
        let identity = fleet.identity("ambulance")?;
        let me = certified_peer(&identity.chain)
            .with_context(|| format!("{}/ambulance.crt", certs.display()))?;
        let envelope = Envelope {
            force_cap_n: self
                .force_cap_n
                .or(file.force_cap_n)
                .unwrap_or(defaults.envelope.force_cap_n),
            ..defaults.envelope.clone()
        };
        if !(envelope.force_cap_n > 0.0
            && envelope.force_cap_n <= teleecho_slave_core::MAX_FORCE_CAP_N)
        {
            bail!(
                "--force-cap-n must be in (0, {}] N",
                teleecho_slave_core::MAX_FORCE_CAP_N
            );
        }
        let max_approval_validity = match file.max_approval_validity_s {
            Some(s) if s > 0.0 && s <= 300.0 => Duration::from_secs_f64(s),
            Some(s) => bail!("max_approval_validity_s must be in (0, 300] seconds, got {s}"),
            None => defaults.max_approval_validity,
        };
        let controller = ControllerConfig {
            limits: RobotLimits::from_envelope(&envelope),
            ..ControllerConfig::default()
        };
        let world = WorldOptions {
            patient: match self.patient.or(file.patient) {
                Some(path) => PatientSource::Obj(path),
                None => WorldOptions::default().patient,
            },
            pose: match self.patient_pose.or(file.patient_pose) {
                Some(text) => parse_patient_pose(&text)?,
                None => PatientPose::default(),
            },
            breathing: if self.no_breathing || file.no_breathing.unwrap_or(false) {
                Breathing::off()
            } else {
                Breathing::default()
            },
            ..WorldOptions::default()
        };
        let zenoh_listen = self.zenoh_listen.or(file.zenoh_listen);
        let zenoh_connect = self.zenoh_connect.or(file.zenoh_connect);
        let data_plane = if zenoh_listen.is_some() || zenoh_connect.is_some() {
            let mut options = DataPlaneOptions::new(
                self.fleet
                    .or(file.fleet)
                    .unwrap_or_else(|| DEFAULT_FLEET.into()),
                me.name.clone(),
            );
            options.listen.extend(zenoh_listen.clone());
            options.connect.extend(zenoh_connect.clone());
            options.keys()?;
            Some(options)
        } else {
            None
        };
        let mut cloud = CloudSettings::default();
        if let Some(mm) = self.cloud_voxel_mm {
            anyhow::ensure!(
                mm.is_finite() && (1.0..=100.0).contains(&mm),
                "--cloud-voxel-mm {mm} is outside 1 to 100 mm"
            );
            cloud.voxel_m = mm * 1e-3;
        }
        if let Some(mm) = self.cloud_precision_mm {
            anyhow::ensure!(
                mm.is_finite() && (0.01..=50.0).contains(&mm),
                "--cloud-precision-mm {mm} is outside 0.01 to 50 mm"
            );
            cloud.codec.precision_m = mm * 1e-3;
        }
        cloud.codec.colour = self.cloud_colour;
        if let Some(mbps) = self.uplink_budget_mbps {
            anyhow::ensure!(
                mbps.is_finite() && (0.1..=10_000.0).contains(&mbps),
                "--uplink-budget-mbps {mbps} is outside 0.1 to 10000 Mbit/s"
            );
            cloud.budget = Some(BudgetConfig {
                budget_bit_per_s: mbps * MBIT,
                ..BudgetConfig::default()
            });
        }
        let stream = !self.no_cloud && data_plane.is_some();
        Ok(Resolved {
            hardware: HardwareChoice::Simulated {
                world,
                cameras: stream.then(SimCameraOptions::default),
            },
            options: AgentOptions {
                listen,
                ca,
                identity,
                core: SlaveConfig {
                    ambulance_id: me.name,
                    heartbeat,
                    envelope,
                    max_approval_validity,
                    ..defaults
                },
                link: LinkSettings::default(),
                controller,
                cloud: stream.then_some(cloud),
                data_plane,
            },
            zenoh_listen,
            zenoh_connect,
        })
    }
}

/// Fleet name used when none is given.
pub const DEFAULT_FLEET: &str = "fleet";

/// Parses `--patient-pose x,y,yaw_deg`.
pub fn parse_patient_pose(text: &str) -> anyhow::Result<PatientPose> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [x, y, yaw_deg] = parts.as_slice() else {
        bail!("--patient-pose wants x,y,yaw_deg (three numbers), got {text:?}");
    };
    let number = |what: &str, s: &str| -> anyhow::Result<f64> {
        let v: f64 = s
            .parse()
            .with_context(|| format!("--patient-pose {what} {s:?} is not a number"))?;
        if v.is_finite() {
            Ok(v)
        } else {
            bail!("--patient-pose {what} must be finite")
        }
    };
    let (x_m, y_m, yaw_deg) = (number("x", x)?, number("y", y)?, number("yaw", yaw_deg)?);
    if x_m.abs() > 0.5 || y_m.abs() > 1.0 {
        bail!("--patient-pose puts the patient off the bed: x within 0.5 m, y within 1 m");
    }
    Ok(PatientPose {
        x_m,
        y_m,
        yaw_rad: yaw_deg.to_radians(),
    })
}

fn millis(value: Option<u64>, default: Duration) -> Duration {
    value.map_or(default, Duration::from_millis)
}
