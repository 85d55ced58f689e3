//! The `teleecho-slave` command line and its optional TOML config file. Flags win over the
//! file, the file over the defaults.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Context, bail};
use clap::Parser;
use serde::Deserialize;
use teleecho_link::{FleetFiles, LinkSettings, certified_peer};
use teleecho_protocol::link::HeartbeatConfig;
use teleecho_slave_core::{Envelope, SlaveConfig};

use crate::AgentOptions;

/// The TeleEcho ambulance agent: holds the robot and its safety limits, serves one
/// commanding console and any number of observers over QUIC with mutual TLS.
#[derive(Debug, Parser)]
#[command(name = "teleecho-slave", version)]
pub struct SlaveArgs {
    /// Run the simulated ambulance (arm, patient, cameras) instead of real hardware.
    /// Required until hardware drivers exist.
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
    /// zenoh listen endpoint, if any.
    pub zenoh_listen: Option<String>,
    /// zenoh connect endpoint, if any.
    pub zenoh_connect: Option<String>,
}

impl std::fmt::Debug for AgentOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AgentOptions")
            .field("listen", &self.listen)
            .field("core", &self.core)
            .finish_non_exhaustive()
    }
}

impl SlaveArgs {
    /// Merges flags over the config file over defaults, and loads the certificates.
    pub fn resolve(self) -> anyhow::Result<Resolved> {
        let file = match &self.config {
            Some(path) => SlaveFile::load(path)?,
            None => SlaveFile::default(),
        };
        if !(self.sim || file.sim.unwrap_or(false)) {
            bail!("no hardware drivers are built into this agent yet: run with --sim");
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
        Ok(Resolved {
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
            },
            zenoh_listen: self.zenoh_listen.or(file.zenoh_listen),
            zenoh_connect: self.zenoh_connect.or(file.zenoh_connect),
        })
    }
}

fn millis(value: Option<u64>, default: Duration) -> Duration {
    value.map_or(default, Duration::from_millis)
}
