//! The data plane's session configuration, the same on both sides: a zenoh peer with
//! exactly the endpoints given and multicast scouting off unless asked for, and the
//! publishers' priorities. The ambulance opens it to publish (its agent's `data_plane`),
//! consoles and tools to subscribe.

use std::str::FromStr;

use zenoh::Config;
use zenoh::config::EndPoint;
use zenoh::qos::Priority;

use crate::keys::{BadKeyName, DataPlaneKeys};

/// Priority of the point-cloud publisher: bulk data, below telemetry, so a 20 KB cloud
/// never queues ahead of a wrench sample.
pub const CLOUD_PRIORITY: Priority = Priority::Data;

/// Priority of the telemetry publishers (probe pose, wrench): small samples that feed the
/// operator's force and pose displays, so latency matters more than throughput.
/// `RealTime` is left free for anything safety-related that may later travel over zenoh.
pub const TELEMETRY_PRIORITY: Priority = Priority::InteractiveHigh;

/// Why a data-plane configuration is refused.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The fleet or ambulance name cannot be a key-expression chunk.
    #[error(transparent)]
    BadName(#[from] BadKeyName),
    /// An endpoint is not a zenoh endpoint (`tcp/host:port`, `udp/host:port`, ...).
    #[error("bad zenoh endpoint {endpoint:?}: {reason}")]
    BadEndpoint {
        /// The endpoint given.
        endpoint: String,
        /// zenoh's reason.
        reason: String,
    },
    /// No listen or connect endpoint and multicast scouting off: the session could never
    /// reach a peer.
    #[error("the zenoh data plane needs a listen or connect endpoint (or multicast scouting)")]
    NoEndpoints,
    /// zenoh refused the configuration built from the options.
    #[error("zenoh configuration {key}: {reason}")]
    Config {
        /// The configuration key being set.
        key: &'static str,
        /// zenoh's reason.
        reason: String,
    },
}

/// How to open the data plane.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DataPlaneOptions {
    /// zenoh endpoints to listen on, e.g. `tcp/0.0.0.0:7447`. Nothing else is listened on
    /// (zenoh's default `tcp/[::]:0` is replaced).
    pub listen: Vec<String>,
    /// zenoh endpoints (routers or peers) to connect to, e.g. `tcp/router.example:7447`.
    /// zenoh keeps retrying in the background if one is down.
    pub connect: Vec<String>,
    /// Whether to discover peers by UDP multicast scouting. Off by default: an ambulance
    /// on a shared network should reach only the endpoints it was given.
    pub multicast_scouting: bool,
    /// The fleet name: the second key chunk.
    pub fleet: String,
    /// This ambulance's name: the third key chunk.
    pub ambulance: String,
}

impl DataPlaneOptions {
    /// Options with no endpoints and multicast scouting off.
    pub fn new(fleet: impl Into<String>, ambulance: impl Into<String>) -> DataPlaneOptions {
        DataPlaneOptions {
            listen: Vec::new(),
            connect: Vec::new(),
            multicast_scouting: false,
            fleet: fleet.into(),
            ambulance: ambulance.into(),
        }
    }

    /// The key expressions these options give (validates the names).
    pub fn keys(&self) -> Result<DataPlaneKeys, ConfigError> {
        Ok(DataPlaneKeys::new(&self.fleet, &self.ambulance)?)
    }

    /// The zenoh configuration: peer mode, exactly the listen and connect endpoints given,
    /// multicast scouting as set (gossip scouting stays at zenoh's default, on). Connect
    /// endpoints that are down are retried in the background.
    pub fn zenoh_config(&self) -> Result<Config, ConfigError> {
        if self.listen.is_empty() && self.connect.is_empty() && !self.multicast_scouting {
            return Err(ConfigError::NoEndpoints);
        }
        let listen = endpoints_json(&self.listen)?;
        let connect = endpoints_json(&self.connect)?;
        let multicast = if self.multicast_scouting {
            "true"
        } else {
            "false"
        };
        // A peer that cannot accept links (nothing to listen on) must not be told about
        // the other peers by gossip: it would take them for its direct neighbours and
        // expect their declarations over links that can never exist; without gossip the
        // router it connects to brokers everything (zenoh's peers_failover_brokering).
        let gossip = if self.listen.is_empty() {
            "false"
        } else {
            "true"
        };
        let mut config = Config::default();
        for (key, value) in [
            ("mode", "\"peer\""),
            ("scouting/gossip/enabled", gossip),
            ("scouting/multicast/enabled", multicast),
            ("listen/endpoints", listen.as_str()),
            ("connect/endpoints", connect.as_str()),
        ] {
            config
                .insert_json5(key, value)
                .map_err(|e| ConfigError::Config {
                    key,
                    reason: e.to_string(),
                })?;
        }
        Ok(config)
    }
}

/// Validates each endpoint and renders the list as a JSON array of strings.
fn endpoints_json(endpoints: &[String]) -> Result<String, ConfigError> {
    let mut json = String::from("[");
    for (i, endpoint) in endpoints.iter().enumerate() {
        EndPoint::from_str(endpoint).map_err(|e| ConfigError::BadEndpoint {
            endpoint: endpoint.clone(),
            reason: e.to_string(),
        })?;
        if i > 0 {
            json.push(',');
        }
        push_json_string(&mut json, endpoint);
    }
    json.push(']');
    Ok(json)
}

fn push_json_string(json: &mut String, s: &str) {
    json.push('"');
    for c in s.chars() {
        match c {
            '"' => json.push_str("\\\""),
            '\\' => json.push_str("\\\\"),
            c if u32::from(c) < 0x20 => json.push_str(&format!("\\u{:04x}", u32::from(c))),
            c => json.push(c),
        }
    }
    json.push('"');
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "tests")]
mod tests {
    use super::*;

    #[test]
    fn keys_are_exactly_the_interface() {
        let keys = DataPlaneKeys::new("north", "amb-07").unwrap();
        assert_eq!(keys.liveliness, "teleecho/north/amb-07");
        assert_eq!(keys.probe_pose, "teleecho/north/amb-07/probe_pose");
        assert_eq!(keys.wrench, "teleecho/north/amb-07/wrench");
        assert_eq!(
            DataPlaneKeys::fleet_ambulances("north").unwrap(),
            "teleecho/north/*"
        );
        for key in [keys.liveliness, keys.probe_pose, keys.wrench, keys.cloud] {
            zenoh::key_expr::KeyExpr::try_from(key).unwrap();
        }
    }

    #[test]
    fn bad_names_are_refused() {
        for bad in ["", "a/b", "*", "a*", "$*", "a?b", "#", "@x", "**"] {
            for (fleet, ambulance) in [(bad, "amb"), ("fleet", bad)] {
                let mut options = DataPlaneOptions::new(fleet, ambulance);
                options.listen.push("tcp/127.0.0.1:7447".into());
                let err = options.keys().unwrap_err();
                assert!(matches!(err, ConfigError::BadName(_)), "{bad:?}: {err}");
            }
            assert!(DataPlaneKeys::fleet_ambulances(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn config_has_the_endpoints_and_scouting_off() {
        let mut options = DataPlaneOptions::new("f", "a");
        options.listen = vec!["tcp/127.0.0.1:7447".to_owned()];
        options.connect = vec!["tcp/192.0.2.1:7447".to_owned(), "udp/[::1]:7447".to_owned()];
        let config = options.zenoh_config().unwrap();
        assert_eq!(config.get_json("mode").unwrap(), "\"peer\"");
        assert_eq!(
            config.get_json("scouting/multicast/enabled").unwrap(),
            "false"
        );
        assert_eq!(
            config.get_json("listen/endpoints").unwrap(),
            r#"["tcp/127.0.0.1:7447"]"#
        );
        assert_eq!(
            config.get_json("connect/endpoints").unwrap(),
            r#"["tcp/192.0.2.1:7447","udp/[::1]:7447"]"#
        );
        options.multicast_scouting = true;
        let config = options.zenoh_config().unwrap();
        assert_eq!(
            config.get_json("scouting/multicast/enabled").unwrap(),
            "true"
        );
    }

    #[test]
    fn bad_endpoints_are_refused() {
        for bad in ["", "127.0.0.1:7447", "tcp/", "tcp/\"x\"?"] {
            let mut options = DataPlaneOptions::new("f", "a");
            options.listen = vec![bad.to_owned()];
            let err = options.zenoh_config().unwrap_err();
            assert!(
                matches!(
                    err,
                    ConfigError::BadEndpoint { .. } | ConfigError::Config { .. }
                ),
                "{bad:?}: {err}"
            );
        }
        assert!(matches!(
            DataPlaneOptions::new("f", "a").zenoh_config(),
            Err(ConfigError::NoEndpoints)
        ));
    }

    #[test]
    fn json_strings_are_escaped() {
        let mut json = String::new();
        push_json_string(&mut json, "a\"b\\c\n");
        assert_eq!(json, r#""a\"b\\c\u000a""#);
    }
}
