//! The control link's thin I/O shell, shared by both binaries: QUIC (quinn) with mutual TLS
//! (rustls, ring provider), the fleet's certificates (rcgen), the mapping of a verified
//! certificate to a role, and framed reads and writes of [`teleecho_protocol::Message`]s
//! on a QUIC stream. Protocol decisions live in the sans-IO cores, not here.

pub mod certs;
pub mod clock;
pub mod error;
pub mod framed;
pub mod identity;
pub mod tls;

pub use certs::{CertificateAuthority, FleetFiles, IdentityRequest, IssuedIdentity};
pub use error::{LinkError, explain_connection_error};
pub use framed::{FrameReader, FrameWriter};
pub use identity::{CertifiedPeer, certified_peer};
pub use tls::{Identity, LinkSettings, client_config, server_config};

/// ALPN protocol name for the control link; a peer offering anything else is refused.
pub const ALPN: &[u8] = b"teleecho-control/1";
