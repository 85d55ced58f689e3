//! QUIC application close codes: how a side says why it ends a connection. They are read
//! even by a peer of another protocol version, which is why a version mismatch is reported
//! here as well as in [`crate::HelloReject`].

/// Application error codes carried in QUIC `CONNECTION_CLOSE` frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CloseCode {
    /// 0: orderly end of session.
    Normal,
    /// 1: the peers speak different protocol versions.
    VersionMismatch,
    /// 2: the certificate's role may not do what the peer tried (e.g. a second console).
    Refused,
    /// 3: the peer sent bytes that do not decode, or broke the message order.
    ProtocolViolation,
    /// 4: the handshake did not finish in time.
    HandshakeTimeout,
    /// 5: the peer cannot keep up (its send queue is full).
    Overloaded,
    /// 6: the agent is shutting down.
    Shutdown,
}

impl CloseCode {
    /// The code as sent on the wire.
    pub fn code(self) -> u32 {
        match self {
            CloseCode::Normal => 0,
            CloseCode::VersionMismatch => 1,
            CloseCode::Refused => 2,
            CloseCode::ProtocolViolation => 3,
            CloseCode::HandshakeTimeout => 4,
            CloseCode::Overloaded => 5,
            CloseCode::Shutdown => 6,
        }
    }

    /// The code for a wire value; `None` for values this build does not know.
    pub fn from_code(code: u64) -> Option<CloseCode> {
        Some(match code {
            0 => CloseCode::Normal,
            1 => CloseCode::VersionMismatch,
            2 => CloseCode::Refused,
            3 => CloseCode::ProtocolViolation,
            4 => CloseCode::HandshakeTimeout,
            5 => CloseCode::Overloaded,
            6 => CloseCode::Shutdown,
            _ => return None,
        })
    }
}
