//! The zenoh data plane's key space (docs/wire.md, "Data plane (zenoh)"), shared by the
//! ambulance agent that publishes and the consoles and tools that subscribe. This is an
//! interface other tools rely on: keys may be added, never renamed.
//!
//! | key expression | what |
//! |---|---|
//! | `teleecho/<fleet>/<ambulance>` | liveliness token: the ambulance is online |
//! | `teleecho/<fleet>/<ambulance>/probe_pose` | `geometry_msgs/msg/PoseStamped`, CDR |
//! | `teleecho/<fleet>/<ambulance>/wrench` | `geometry_msgs/msg/WrenchStamped`, CDR |
//! | `teleecho/<fleet>/<ambulance>/cloud` | Draco point cloud; JSON metadata attached |
//! | `teleecho/<fleet>/<ambulance>/registration` | queryable: the cameras' co-registration (JSON); `?redo` redoes it |

use thiserror::Error;

/// First chunk of every TeleEcho key expression.
pub const KEY_PREFIX: &str = "teleecho";

/// Last chunk of the probe pose key: `teleecho/<fleet>/<ambulance>/probe_pose`.
pub const PROBE_POSE_CHUNK: &str = "probe_pose";

/// Last chunk of the wrench key: `teleecho/<fleet>/<ambulance>/wrench`.
pub const WRENCH_CHUNK: &str = "wrench";

/// Last chunk of the point-cloud key: `teleecho/<fleet>/<ambulance>/cloud`.
pub const CLOUD_CHUNK: &str = "cloud";

/// Last chunk of the co-registration queryable: `teleecho/<fleet>/<ambulance>/registration`.
pub const REGISTRATION_CHUNK: &str = "registration";

/// A fleet or ambulance name that cannot be one key-expression chunk.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
#[error("{what} {value:?} cannot be a key-expression chunk: {reason}")]
pub struct BadKeyName {
    /// `"fleet"` or `"ambulance"`.
    pub what: &'static str,
    /// The name given.
    pub value: String,
    /// What is wrong with it.
    pub reason: &'static str,
}

/// The data plane's key expressions for one ambulance.
///
/// `fleet` and `ambulance` must each be one key-expression chunk: non-empty, without `/`,
/// the wildcards `*` and `$`, the reserved `?` and `#`, and not starting with `@`
/// (zenoh's verbatim chunks).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DataPlaneKeys {
    /// `teleecho/<fleet>/<ambulance>`: the liveliness token. A console lists the
    /// ambulances online with a liveliness get (or subscriber) on
    /// [`fleet_ambulances`](Self::fleet_ambulances), `teleecho/<fleet>/*`.
    pub liveliness: String,
    /// `teleecho/<fleet>/<ambulance>/probe_pose`.
    pub probe_pose: String,
    /// `teleecho/<fleet>/<ambulance>/wrench`.
    pub wrench: String,
    /// `teleecho/<fleet>/<ambulance>/cloud`: Draco point clouds, metadata in the attachment.
    pub cloud: String,
    /// `teleecho/<fleet>/<ambulance>/registration`: a queryable answering the cameras'
    /// co-registration report; the parameter `redo` asks for a fresh one first.
    pub registration: String,
}

impl DataPlaneKeys {
    /// The keys for `ambulance` in `fleet`, after validating both names.
    pub fn new(fleet: &str, ambulance: &str) -> Result<DataPlaneKeys, BadKeyName> {
        check_chunk("fleet", fleet)?;
        check_chunk("ambulance", ambulance)?;
        let liveliness = format!("{KEY_PREFIX}/{fleet}/{ambulance}");
        Ok(DataPlaneKeys {
            probe_pose: format!("{liveliness}/{PROBE_POSE_CHUNK}"),
            wrench: format!("{liveliness}/{WRENCH_CHUNK}"),
            cloud: format!("{liveliness}/{CLOUD_CHUNK}"),
            registration: format!("{liveliness}/{REGISTRATION_CHUNK}"),
            liveliness,
        })
    }

    /// `teleecho/<fleet>/*`: matches the liveliness token of every ambulance in `fleet`
    /// (and nothing else: `*` spans one chunk).
    pub fn fleet_ambulances(fleet: &str) -> Result<String, BadKeyName> {
        check_chunk("fleet", fleet)?;
        Ok(format!("{KEY_PREFIX}/{fleet}/*"))
    }

    /// The ambulance name in a liveliness key `teleecho/<fleet>/<ambulance>` of `fleet`.
    pub fn ambulance_of<'k>(fleet: &str, liveliness_key: &'k str) -> Option<&'k str> {
        let rest = liveliness_key.strip_prefix(KEY_PREFIX)?.strip_prefix('/')?;
        let name = rest.strip_prefix(fleet)?.strip_prefix('/')?;
        (!name.is_empty() && !name.contains('/')).then_some(name)
    }
}

fn check_chunk(what: &'static str, value: &str) -> Result<(), BadKeyName> {
    let reason = if value.is_empty() {
        "empty"
    } else if value.contains('/') {
        "contains '/'"
    } else if value.contains(['*', '$']) {
        "contains a wildcard ('*' or '$')"
    } else if value.contains(['?', '#']) {
        "contains '?' or '#' (reserved by zenoh)"
    } else if value.starts_with('@') {
        "starts with '@' (a zenoh verbatim chunk)"
    } else {
        return Ok(());
    };
    Err(BadKeyName {
        what,
        value: value.to_owned(),
        reason,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_and_names() {
        let keys = DataPlaneKeys::new("demo", "amb-1").expect("valid names");
        assert_eq!(keys.cloud, "teleecho/demo/amb-1/cloud");
        assert_eq!(keys.liveliness, "teleecho/demo/amb-1");
        assert_eq!(
            DataPlaneKeys::ambulance_of("demo", &keys.liveliness),
            Some("amb-1")
        );
        assert_eq!(DataPlaneKeys::ambulance_of("other", &keys.liveliness), None);
        assert_eq!(DataPlaneKeys::ambulance_of("demo", &keys.cloud), None);
        for bad in ["", "a/b", "a*", "$x", "q?", "#", "@v"] {
            assert!(DataPlaneKeys::new("demo", bad).is_err(), "{bad:?}");
        }
    }
}
