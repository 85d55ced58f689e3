//! Link errors, and the translation of QUIC/TLS failures into advice an operator can act on.

use std::path::PathBuf;

use quinn::ConnectionError;
use teleecho_protocol::CloseCode;

/// What can go wrong setting up or using the control link.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// A certificate or key file is missing or unreadable.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A certificate or key file could not be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A PEM file holds no usable certificate or key.
    #[error("{path} holds no {what} in PEM form")]
    NoPem {
        /// The file.
        path: PathBuf,
        /// `certificate` or `private key`.
        what: &'static str,
    },
    /// Certificate generation failed.
    #[error("certificate generation failed: {0}")]
    Generate(#[from] rcgen::Error),
    /// The TLS configuration was refused (e.g. a key that does not match its certificate).
    #[error("TLS configuration refused: {0}")]
    Tls(#[from] rustls::Error),
    /// The client verifier could not be built from the fleet CA.
    #[error("cannot trust the fleet CA: {0}")]
    Verifier(#[from] rustls::server::VerifierBuilderError),
    /// The TLS provider lacks the cipher suite QUIC's initial packets need.
    #[error("TLS provider unusable for QUIC: {0}")]
    Quic(#[from] quinn::crypto::rustls::NoInitialCipherSuite),
    /// The peer's certificate does not say which role it holds.
    #[error("peer certificate: {0}")]
    Certificate(String),
    /// A stream read or write failed.
    #[error("stream closed: {0}")]
    Stream(String),
    /// A frame did not decode.
    #[error(transparent)]
    Decode(#[from] teleecho_protocol::DecodeError),
    /// A message did not encode.
    #[error(transparent)]
    Encode(#[from] teleecho_protocol::EncodeError),
}

/// An operator-facing explanation of why a connection ended, with what to do next.
pub fn explain_connection_error(error: &ConnectionError) -> String {
    match error {
        ConnectionError::TimedOut => "no answer from the ambulance: check the address, that \
             teleecho-slave is running, and that UDP to its port is allowed"
            .into(),
        ConnectionError::ApplicationClosed(close) => {
            let reason = String::from_utf8_lossy(&close.reason);
            let code = u64::from(close.error_code);
            match CloseCode::from_code(code) {
                Some(CloseCode::VersionMismatch) => {
                    format!("protocol version mismatch: {reason}")
                }
                Some(CloseCode::Refused) => format!("the ambulance refused the session: {reason}"),
                Some(CloseCode::HandshakeTimeout) => {
                    format!("the ambulance gave up waiting for our hello: {reason}")
                }
                Some(CloseCode::Shutdown) => format!("the ambulance is shutting down: {reason}"),
                Some(other) => format!("closed by the ambulance ({other:?}): {reason}"),
                None => format!("closed by the peer with code {code}: {reason}"),
            }
        }
        ConnectionError::TransportError(e) => format!(
            "we did not accept the ambulance ({e}): its certificate must carry the name \
             given with --ambulance and be signed by this fleet's ca.crt"
        ),
        ConnectionError::ConnectionClosed(close) => {
            let code = u64::from(close.error_code);
            if (0x100..0x200).contains(&code) {
                format!(
                    "the ambulance refused our certificate (TLS alert {}, {}): use a \
                     console certificate signed by this fleet's CA (teleecho-master certs \
                     --out DIR), within its validity dates",
                    code - 0x100,
                    String::from_utf8_lossy(&close.reason)
                )
            } else {
                format!("connection closed by the ambulance: {close}")
            }
        }
        other => format!("connection failed: {other}"),
    }
}
