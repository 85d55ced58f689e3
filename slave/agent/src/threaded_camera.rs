//! A camera on its own thread: [`ThreadedCamera`] runs any [`CameraDriver`] in a named
//! thread that captures continuously and keeps only the newest frame, as a real camera's
//! USB callback does. The pipeline then captures every camera in parallel (each on its own
//! core) and processes one frame while the cameras are already taking the next, instead of
//! waiting for each camera in turn.

use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use teleecho_slave_core::perception::{CameraDriver, CameraError, CameraInfo, RgbdFrame};
use tracing::warn;

/// How long [`ThreadedCamera::capture`] waits for a frame before giving up.
pub const CAPTURE_TIMEOUT: Duration = Duration::from_secs(2);

#[derive(Default)]
struct Slot {
    /// The newest frame not yet handed out, or the error that stopped the camera.
    newest: Option<Result<RgbdFrame, CameraError>>,
    /// Frames the thread captured that were replaced before anyone took them.
    overwritten: u64,
    stop: bool,
    /// The thread has ended (stopped, or its driver panicked).
    finished: bool,
}

/// How long dropping a [`ThreadedCamera`] waits for its thread; a driver stuck in a read
/// longer than this is left behind (detached) rather than hanging the agent's shutdown.
pub const STOP_TIMEOUT: Duration = Duration::from_secs(1);

/// See the module docs.
pub struct ThreadedCamera {
    info: CameraInfo,
    shared: Arc<(Mutex<Slot>, Condvar)>,
    thread: Option<JoinHandle<()>>,
}

impl ThreadedCamera {
    /// Starts the thread `camera-<id>` capturing from `driver`.
    pub fn spawn(mut driver: Box<dyn CameraDriver>) -> std::io::Result<ThreadedCamera> {
        let info = driver.info();
        let shared = Arc::new((Mutex::new(Slot::default()), Condvar::new()));
        let thread_shared = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name(format!("camera-{}", info.id))
            .spawn(move || {
                crate::priority::lower_current_thread();
                let (slot, ready) = &*thread_shared;
                loop {
                    // A driver that panics is a disconnected camera, not a silent one.
                    let result =
                        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| driver.capture()))
                            .unwrap_or_else(|_| {
                                Err(CameraError::Disconnected("driver panicked".into()))
                            });
                    let failed = result.is_err();
                    let Ok(mut slot) = slot.lock() else { return };
                    if slot.stop {
                        slot.finished = true;
                        drop(slot);
                        ready.notify_all();
                        return;
                    }
                    if matches!(slot.newest, Some(Ok(_))) {
                        slot.overwritten += 1;
                    }
                    slot.newest = Some(result);
                    drop(slot);
                    ready.notify_all();
                    if failed {
                        // A failing device is retried at a gentle pace, not in a spin.
                        std::thread::sleep(Duration::from_millis(100));
                    }
                }
            })?;
        Ok(ThreadedCamera {
            info,
            shared,
            thread: Some(thread),
        })
    }

    /// Frames captured but replaced by a newer one before the pipeline took them.
    pub fn overwritten(&self) -> u64 {
        self.shared.0.lock().map_or(0, |slot| slot.overwritten)
    }
}

impl CameraDriver for ThreadedCamera {
    fn info(&self) -> CameraInfo {
        self.info.clone()
    }

    /// The newest frame not handed out yet, waiting for one if needed.
    fn capture(&mut self) -> Result<RgbdFrame, CameraError> {
        let (slot, ready) = &*self.shared;
        let slot = slot
            .lock()
            .map_err(|_| CameraError::Disconnected("camera thread panicked".into()))?;
        let (mut slot, timeout) = ready
            .wait_timeout_while(slot, CAPTURE_TIMEOUT, |s| s.newest.is_none())
            .map_err(|_| CameraError::Disconnected("camera thread panicked".into()))?;
        if timeout.timed_out() {
            return Err(CameraError::Timeout);
        }
        slot.newest.take().unwrap_or(Err(CameraError::Timeout))
    }
}

impl Drop for ThreadedCamera {
    /// Stops the thread: waits up to [`STOP_TIMEOUT`] for its current capture to return,
    /// then joins it, or leaves it detached if the driver is stuck.
    fn drop(&mut self) {
        let (slot, ready) = &*self.shared;
        let finished = match slot.lock() {
            Ok(mut guard) => {
                guard.stop = true;
                ready
                    .wait_timeout_while(guard, STOP_TIMEOUT, |s| !s.finished)
                    .map(|(guard, _)| guard.finished)
                    .unwrap_or(false)
            }
            Err(_) => false,
        };
        let Some(thread) = self.thread.take() else {
            return;
        };
        if !finished {
            warn!(camera = %self.info.id, "camera driver stuck; thread left behind");
        } else if thread.join().is_err() {
            warn!(camera = %self.info.id, "camera thread panicked");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use teleecho_slave_core::perception::Intrinsics;

    /// A camera that numbers its frames in the capture time and fails on request.
    struct Counting {
        next: u64,
        fail_from: u64,
    }

    impl CameraDriver for Counting {
        fn info(&self) -> CameraInfo {
            CameraInfo {
                id: "count".into(),
                intrinsics: Intrinsics::kinect_v1(),
                rate_hz: 1000.0,
                min_depth_m: 0.5,
                max_depth_m: 4.0,
            }
        }

        fn capture(&mut self) -> Result<RgbdFrame, CameraError> {
            self.next += 1;
            if self.next >= self.fail_from {
                return Err(CameraError::Disconnected("unplugged".into()));
            }
            std::thread::sleep(Duration::from_millis(1));
            Ok(RgbdFrame {
                camera_id: "count".into(),
                capture_time_s: self.next as f64,
                intrinsics: Intrinsics {
                    width: 1,
                    height: 1,
                    ..Intrinsics::kinect_v1()
                },
                depth_mm: vec![0],
                rgb: vec![0; 3],
            })
        }
    }

    #[test]
    fn hands_out_each_frame_once_newest_first_then_the_error() {
        let mut camera = ThreadedCamera::spawn(Box::new(Counting {
            next: 0,
            fail_from: 40,
        }))
        .expect("thread");
        let mut last = 0.0;
        let mut errors = 0;
        for _ in 0..60 {
            match camera.capture() {
                Ok(frame) => {
                    assert!(frame.capture_time_s > last, "a frame was handed out twice");
                    last = frame.capture_time_s;
                }
                Err(CameraError::Disconnected(_)) => errors += 1,
                Err(other) => panic!("{other}"),
            }
            if errors > 0 {
                break;
            }
        }
        assert_eq!(errors, 1, "the driver's error reaches the caller");
        assert!(last < 40.0);
    }

    struct Panicking;

    impl CameraDriver for Panicking {
        fn info(&self) -> CameraInfo {
            Counting {
                next: 0,
                fail_from: 0,
            }
            .info()
        }

        fn capture(&mut self) -> Result<RgbdFrame, CameraError> {
            std::thread::sleep(Duration::from_millis(1));
            panic!("driver bug");
        }
    }

    #[test]
    fn a_panicking_driver_is_a_disconnected_camera_and_drop_returns() {
        let mut camera = ThreadedCamera::spawn(Box::new(Panicking)).expect("thread");
        assert!(matches!(
            camera.capture(),
            Err(CameraError::Disconnected(_))
        ));
        drop(camera);
    }
}
