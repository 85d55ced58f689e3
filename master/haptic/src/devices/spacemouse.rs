//! 3Dconnexion SpaceMouse through spacenavd's AF_UNIX socket.

use std::ffi::OsString;
use std::io::Read;
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TryRecvError, sync_channel};
use std::time::Duration;

use super::spacemouse_map::{SpaceMouseConfig, SpaceMouseState};
use super::spnav::{SpnavDecoder, SpnavEvent};
use crate::{DeviceSample, HapticDevice, HapticError};

/// Where spacenavd listens when `SPNAV_SOCKET` is not set.
pub const DEFAULT_SPNAV_SOCKET: &str = "/var/run/spnav.sock";

/// Events buffered between the reader thread and `poll`; a full queue makes the reader
/// wait (the daemon then buffers), it never drops a button.
const QUEUE_DEPTH: usize = 256;

/// The socket path: `SPNAV_SOCKET` if set and non-empty, else [`DEFAULT_SPNAV_SOCKET`].
pub fn spnav_socket_path(spnav_socket_env: Option<OsString>) -> PathBuf {
    match spnav_socket_env {
        Some(path) if !path.is_empty() => PathBuf::from(path),
        _ => PathBuf::from(DEFAULT_SPNAV_SOCKET),
    }
}

enum ReaderMsg {
    Event(SpnavEvent),
    Closed,
    Failed(String),
}

/// A 3Dconnexion SpaceMouse through spacenavd (protocol v0, no hardware access of our
/// own). A named reader thread decodes the socket into a bounded channel; `poll` drains
/// it, so the console never blocks on the device. The cap's deflection is a velocity,
/// integrated into a pose in a bounded workspace.
///
/// Device axes are spacenavd's: x right, y up, z towards the user; align them with the
/// scene through [`crate::CursorMapping::scene_from_device`].
pub struct SpaceMouse {
    name: String,
    state: SpaceMouseState,
    events: Receiver<ReaderMsg>,
    stream: UnixStream,
    failure: Option<String>,
}

impl SpaceMouse {
    /// Connects to spacenavd at `SPNAV_SOCKET` or [`DEFAULT_SPNAV_SOCKET`] with the
    /// default configuration.
    pub fn connect() -> Result<Self, HapticError> {
        Self::connect_to(&spnav_socket_path(std::env::var_os("SPNAV_SOCKET")))
    }

    /// Connects to a spacenavd socket at `path` with the default configuration.
    pub fn connect_to(path: &Path) -> Result<Self, HapticError> {
        Self::connect_with(path, SpaceMouseConfig::default())
    }

    /// Connects to a spacenavd socket at `path` with `config`. A missing socket or a
    /// refused connection (daemon not running) is [`HapticError::Unavailable`].
    pub fn connect_with(path: &Path, config: SpaceMouseConfig) -> Result<Self, HapticError> {
        let stream = UnixStream::connect(path).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound | std::io::ErrorKind::ConnectionRefused => {
                HapticError::Unavailable(format!("spacenavd at {}: {e}", path.display()))
            }
            _ => HapticError::Io(e),
        })?;
        let reader = stream.try_clone()?;
        let (tx, events) = sync_channel(QUEUE_DEPTH);
        std::thread::Builder::new()
            .name("spnav-reader".into())
            .spawn(move || read_socket(reader, &tx))?;
        Ok(Self {
            name: format!("SpaceMouse ({})", path.display()),
            state: SpaceMouseState::new(config),
            events,
            stream,
            failure: None,
        })
    }

    /// Waits up to `timeout` for the next event from the daemon and applies it; `true`
    /// if something arrived (an event or the hang-up, which the next `poll` reports).
    /// For a device thread that wants to sleep on input, and for tests.
    pub fn wait_for_input(&mut self, timeout: Duration) -> bool {
        if self.failure.is_some() {
            return true;
        }
        match self.events.recv_timeout(timeout) {
            Ok(msg) => {
                self.handle(msg);
                true
            }
            Err(RecvTimeoutError::Timeout) => false,
            Err(RecvTimeoutError::Disconnected) => {
                self.failure = Some("spacenavd reader stopped".into());
                true
            }
        }
    }

    fn handle(&mut self, msg: ReaderMsg) {
        match msg {
            ReaderMsg::Event(event) => self.state.apply(&event),
            ReaderMsg::Closed => self.failure = Some("spacenavd closed the socket".into()),
            ReaderMsg::Failed(why) => self.failure = Some(why),
        }
    }
}

fn read_socket(mut stream: UnixStream, tx: &SyncSender<ReaderMsg>) {
    let mut decoder = SpnavDecoder::new();
    let mut buf = [0u8; 512];
    loop {
        match stream.read(&mut buf) {
            Ok(0) => {
                let _ = tx.send(ReaderMsg::Closed);
                return;
            }
            Ok(n) => {
                for event in decoder.push(&buf[..n]) {
                    if tx.send(ReaderMsg::Event(event)).is_err() {
                        return; // The SpaceMouse was dropped.
                    }
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => {
                let _ = tx.send(ReaderMsg::Failed(format!("reading spacenavd: {e}")));
                return;
            }
        }
    }
}

impl HapticDevice for SpaceMouse {
    fn name(&self) -> &str {
        &self.name
    }

    /// Applies every event received since the last poll, then integrates to `now_s`.
    /// After the daemon hangs up every poll is [`HapticError::Disconnected`].
    fn poll(&mut self, now_s: f64) -> Result<Option<DeviceSample>, HapticError> {
        while self.failure.is_none() {
            match self.events.try_recv() {
                Ok(msg) => self.handle(msg),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    self.failure = Some("spacenavd reader stopped".into());
                }
            }
        }
        if let Some(why) = &self.failure {
            return Err(HapticError::Disconnected(why.clone()));
        }
        Ok(Some(self.state.sample(now_s)))
    }
}

impl Drop for SpaceMouse {
    fn drop(&mut self) {
        // Wakes the reader thread's blocking read so it exits.
        let _ = self.stream.shutdown(std::net::Shutdown::Both);
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::devices::spnav::encode_record;
    use std::io::Write;
    use std::os::unix::net::UnixListener;

    const STEP: Duration = Duration::from_millis(100);
    /// 50 waits of at most 100 ms: a 5 s deadline.
    const ATTEMPTS: usize = 50;

    #[test]
    fn speaks_spacenavd_protocol_end_to_end() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("spnav.sock");
        let listener = UnixListener::bind(&path).unwrap();
        let mut mouse = SpaceMouse::connect_to(&path).unwrap();
        let (mut daemon, _) = listener.accept().unwrap();

        let mut stream = Vec::new();
        stream.extend(encode_record(0, [350, 0, 0, 0, 0, 0, 16])); // full +x
        stream.extend(encode_record(1, [0, 0, 0, 0, 0, 0, 0])); // button 0 down
        assert_eq!(stream.len(), 64);
        for part in [&stream[..5], &stream[5..45], &stream[45..]] {
            daemon.write_all(part).unwrap();
            daemon.flush().unwrap();
        }

        let mut now_s = 0.0;
        let mut picked = None;
        for _ in 0..ATTEMPTS {
            mouse.wait_for_input(STEP);
            let sample = mouse.poll(now_s).unwrap().unwrap();
            if sample.buttons.pick {
                picked = Some(sample);
                break;
            }
        }
        let picked = picked.expect("button 0 press never arrived");
        now_s += 0.05;
        let moved = mouse.poll(now_s).unwrap().unwrap();
        let dx = moved.device_from_handle.translation.vector
            - picked.device_from_handle.translation.vector;
        assert!(dx.x > 0.0, "full +x deflection must move +x, moved {dx:?}");
        assert!(dx.y.abs() < 1e-12 && dx.z.abs() < 1e-12);
        assert!(moved.buttons.pick, "button 0 is still held");

        // The daemon hangs up: a typed error, and it stays an error.
        drop(daemon);
        let mut err = None;
        for _ in 0..ATTEMPTS {
            mouse.wait_for_input(STEP);
            if let Err(e) = mouse.poll(now_s) {
                err = Some(e);
                break;
            }
        }
        assert!(matches!(err, Some(HapticError::Disconnected(_))), "{err:?}");
        assert!(matches!(
            mouse.poll(now_s),
            Err(HapticError::Disconnected(_))
        ));
    }

    #[test]
    fn missing_daemon_is_unavailable() {
        let dir = tempfile::tempdir().unwrap();
        let err = SpaceMouse::connect_to(&dir.path().join("none.sock")).err();
        assert!(matches!(err, Some(HapticError::Unavailable(_))), "{err:?}");
    }

    #[test]
    fn socket_path_prefers_the_environment() {
        assert_eq!(
            spnav_socket_path(Some("/tmp/x.sock".into())),
            PathBuf::from("/tmp/x.sock")
        );
        assert_eq!(
            spnav_socket_path(Some(OsString::new())),
            PathBuf::from(DEFAULT_SPNAV_SOCKET)
        );
        assert_eq!(spnav_socket_path(None), PathBuf::from(DEFAULT_SPNAV_SOCKET));
    }
}
