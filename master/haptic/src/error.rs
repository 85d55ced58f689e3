//! The crate's error type.

/// Why a device, mesh or protocol operation failed.
///
/// Every failure on input from outside (sockets, OS device layers, meshes handed in by
/// the fitting) surfaces as one of these rather than a panic, so the console can show
/// it and fall back to another device.
#[derive(thiserror::Error, Debug)]
pub enum HapticError {
    /// An OS-level I/O failure talking to a device (socket connect, read, configuration).
    #[error("device I/O: {0}")]
    Io(#[from] std::io::Error),
    /// A device or daemon sent bytes that do not follow its protocol.
    #[error("device protocol: {0}")]
    Protocol(String),
    /// The device backend cannot be used on this machine (no udev, no daemon, unsupported
    /// platform); the console should offer another device.
    #[error("device unavailable: {0}")]
    Unavailable(String),
    /// The device or its daemon went away after it had been connected.
    #[error("device disconnected: {0}")]
    Disconnected(String),
    /// A surface mesh was rejected (index out of range, non-finite vertex, too large).
    #[error("invalid mesh: {0}")]
    InvalidMesh(String),
}
