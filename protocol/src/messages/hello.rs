//! The handshake: the console's [`Hello`], the ambulance's [`HelloAck`] or [`HelloReject`].

use serde::{Deserialize, Serialize};

use crate::messages::AmbulanceDescription;
use crate::types::{Role, SessionNonce};
use crate::validate::{self, Validate, ValidationError};

/// First message on the control stream, console to ambulance.
///
/// Layout (postcard, in field order): `protocol_version` varint u16, `role` varint tag
/// ([`Role`]), `software_version` varint length + UTF-8 (at most 256 bytes).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub struct Hello {
    /// The sender's [`crate::PROTOCOL_VERSION`].
    pub protocol_version: u16,
    /// The role the sender believes its certificate grants; the ambulance refuses a claim
    /// that differs from what the certificate says.
    pub role: Role,
    /// The sender's software version (e.g. `teleecho-master 0.1.0`), for logs.
    pub software_version: String,
}

/// The ambulance accepts the session.
///
/// Layout: `protocol_version` varint u16, `software_version` string, `ambulance_id` string,
/// `granted_role` tag, `session_nonce` 16 bytes, `heartbeat_interval_ms` varint u32,
/// `peer_timeout_ms` varint u32, then (protocol version 2 on) `ambulance`
/// ([`AmbulanceDescription`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub struct HelloAck {
    /// The ambulance's [`crate::PROTOCOL_VERSION`] (equal to the console's, or it would reject).
    pub protocol_version: u16,
    /// The ambulance agent's software version.
    pub software_version: String,
    /// Which ambulance this is (its certificate's common name).
    pub ambulance_id: String,
    /// The role the ambulance grants, taken from the console's certificate.
    pub granted_role: Role,
    /// The nonce every command on this session must carry.
    pub session_nonce: SessionNonce,
    /// How often the ambulance sends heartbeats, milliseconds.
    pub heartbeat_interval_ms: u32,
    /// After this much silence the ambulance treats the console as lost, milliseconds.
    pub peer_timeout_ms: u32,
    /// The ambulance's arm, probe and mount, which the console plans with (protocol
    /// version 2 on).
    pub ambulance: AmbulanceDescription,
}

/// The ambulance refuses the session; it closes the connection right after sending this.
///
/// Layout: `reason` tag + fields ([`RejectReason`]), `detail` string.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub struct HelloReject {
    /// Why.
    pub reason: RejectReason,
    /// A human-readable explanation with what to do about it.
    pub detail: String,
}

/// Why a handshake was refused.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub enum RejectReason {
    /// Tag 0: the two sides speak different protocol versions.
    VersionMismatch {
        /// The ambulance's version.
        ambulance: u16,
        /// The console's version.
        console: u16,
    },
    /// Tag 1: the claimed role is not the one the certificate grants.
    RoleMismatch {
        /// What the Hello claimed.
        claimed: Role,
        /// What the certificate grants.
        certified: Role,
    },
    /// Tag 2: another console already commands this ambulance.
    Busy {
        /// The identity of the console in command.
        holder: String,
    },
    /// Tag 3: the first message was not a Hello.
    ExpectedHello,
    /// Tag 4: the ambulance already serves as many sessions as it allows.
    TooManySessions {
        /// Its limit.
        max: u32,
    },
}

impl Validate for Hello {
    fn validate(&self) -> Result<(), ValidationError> {
        validate::text("hello.software_version", &self.software_version)
    }
}

impl Validate for HelloAck {
    fn validate(&self) -> Result<(), ValidationError> {
        validate::text("hello_ack.software_version", &self.software_version)?;
        validate::text("hello_ack.ambulance_id", &self.ambulance_id)?;
        self.ambulance.validate()
    }
}

impl Validate for HelloReject {
    fn validate(&self) -> Result<(), ValidationError> {
        if let RejectReason::Busy { holder } = &self.reason {
            validate::text("hello_reject.reason.holder", holder)?;
        }
        validate::text("hello_reject.detail", &self.detail)
    }
}
