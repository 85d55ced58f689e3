//! The point-cloud stream's shell: a named thread (`perception`) that co-registers the
//! cameras at start-up (and again on request), then runs [`Perception::next_frame`] at the
//! cameras' rate and puts each frame on zenoh at `teleecho/<fleet>/<ambulance>/cloud`.
//!
//! Latest-value all the way: the cameras deliver the newest frame, not a backlog; the
//! thread publishes each frame at once with congestion control `Drop`, so a slow network
//! or subscriber drops whole frames at zenoh's transmit queue instead of growing a queue
//! here; a subscriber that keeps only the newest sample (a ring of one) gets the newest
//! frame after any stall.
//!
//! The co-registration is also served: [`serve_registration`] answers queries on
//! `teleecho/<fleet>/<ambulance>/registration` with the latest [`RegistrationReport`], and
//! redoes it first when the query carries `redo`.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use tracing::{info, warn};
use zenoh::Session;
use zenoh::Wait;
use zenoh::bytes::Encoding;
use zenoh::pubsub::Publisher;
use zenoh::qos::CongestionControl;

use teleecho_cloud::{CameraRegistration, REGISTRATION_REPORT_VERSION, RegistrationReport};
use tokio::sync::watch;

use teleecho_dataplane::CLOUD_PRIORITY;

use crate::data_plane::DataPlaneError;
use crate::perception::{CloudSink, EncodedFrame, Perception};
use crate::uplink::UplinkGovernor;

/// zenoh encoding of the cloud payload: bytes, schema `draco` (a plain Draco bitstream).
pub fn cloud_encoding() -> Encoding {
    Encoding::APPLICATION_OCTET_STREAM.with_schema("draco")
}

/// Puts frames on zenoh: the Draco payload, the metadata JSON as the attachment.
pub struct ZenohCloudSink {
    publisher: Publisher<'static>,
}

impl ZenohCloudSink {
    /// Declares the cloud publisher on `key` (congestion control `Drop`, priority
    /// [`CLOUD_PRIORITY`]).
    pub fn declare(session: &Session, key: String) -> Result<ZenohCloudSink, DataPlaneError> {
        let publisher = session
            .declare_publisher(key)
            .encoding(cloud_encoding())
            .congestion_control(CongestionControl::Drop)
            .priority(CLOUD_PRIORITY)
            .wait()
            .map_err(|source| DataPlaneError::Zenoh {
                operation: "declare cloud publisher",
                source,
            })?;
        Ok(ZenohCloudSink { publisher })
    }
}

impl CloudSink for ZenohCloudSink {
    fn publish(&mut self, frame: &EncodedFrame) -> Result<(), String> {
        let attachment = frame.meta.to_json_bytes().map_err(|e| e.to_string())?;
        self.publisher
            .put(frame.payload.clone())
            .attachment(attachment)
            .wait()
            .map_err(|e| e.to_string())
    }
}

/// Counters the stream thread keeps, readable from anywhere.
#[derive(Debug, Default)]
pub struct StreamStats {
    /// Frames put on zenoh.
    pub published: AtomicU64,
    /// Frames the pipeline could not produce (camera, encoding) or zenoh refused.
    pub failed: AtomicU64,
    /// Points in the last frame published.
    pub last_points: AtomicU64,
    /// Payload bytes of the last frame published.
    pub last_bytes: AtomicU64,
    /// Whether every camera is co-registered.
    pub registered: AtomicBool,
    /// Frames held back because they would have overrun the uplink budget.
    pub held: AtomicU64,
}

/// The running stream.
pub struct CloudStream {
    stop: Arc<AtomicBool>,
    reregister: Arc<AtomicBool>,
    stats: Arc<StreamStats>,
    reports: watch::Receiver<Option<RegistrationReport>>,
    thread: Option<JoinHandle<()>>,
}

/// What the zenoh queryable needs of the stream: ask for a co-registration, read reports.
#[derive(Clone)]
pub struct RegistrationHandle {
    reregister: Arc<AtomicBool>,
    reports: watch::Receiver<Option<RegistrationReport>>,
}

/// How long a `redo` query waits for the fresh co-registration.
pub const REDO_TIMEOUT: Duration = Duration::from_secs(5);

impl RegistrationHandle {
    /// The latest report (`None` before the first attempt finished).
    pub fn latest(&self) -> Option<RegistrationReport> {
        self.reports.borrow().clone()
    }

    /// Asks for a fresh co-registration and waits (up to [`REDO_TIMEOUT`]) for its report.
    pub async fn redo(&mut self) -> Option<RegistrationReport> {
        let before = self
            .reports
            .borrow_and_update()
            .as_ref()
            .map_or(0, |r| r.attempt);
        self.reregister.store(true, Ordering::Relaxed);
        let fresh = tokio::time::timeout(
            REDO_TIMEOUT,
            self.reports
                .wait_for(|r| r.as_ref().is_some_and(|r| r.attempt > before)),
        )
        .await
        .ok()
        .and_then(Result::ok)
        .and_then(|report| report.clone());
        fresh.or_else(|| self.latest())
    }
}

/// The report of registration attempt `attempt`, which ended with `error` (if any).
fn report(
    perception: &Perception,
    attempt: u64,
    time_s: f64,
    error: Option<String>,
) -> RegistrationReport {
    let cameras = perception
        .cameras()
        .iter()
        .zip(perception.registrations())
        .filter_map(|(camera, registration)| {
            let r = registration.as_ref()?;
            Some(CameraRegistration {
                pose: crate::perception::camera_pose(&camera.id, r),
                residual_rms_m: r.residual_rms_m,
                residual_max_m: r.residual_max_m,
                marker_points: r.marker_points.iter().map(|&n| n as u64).collect(),
            })
        })
        .collect();
    RegistrationReport {
        version: REGISTRATION_REPORT_VERSION,
        attempt,
        time_s,
        ok: error.is_none(),
        error,
        cameras,
    }
}

/// Answers queries on `key` (`teleecho/<fleet>/<ambulance>/registration`) with the JSON
/// [`RegistrationReport`]; a query with the parameter `redo` first asks for a fresh
/// co-registration and answers with its report. Runs until the session closes.
pub async fn serve_registration(
    session: &Session,
    key: String,
    handle: RegistrationHandle,
) -> Result<tokio::task::JoinHandle<()>, DataPlaneError> {
    let queryable = session
        .declare_queryable(key.clone())
        .await
        .map_err(|source| DataPlaneError::Zenoh {
            operation: "declare registration queryable",
            source,
        })?;
    Ok(tokio::spawn(async move {
        let mut handle = handle;
        while let Ok(query) = queryable.recv_async().await {
            let report = if query.parameters().contains_key("redo") {
                handle.redo().await
            } else {
                handle.latest()
            };
            let reply = match report.map(|r| r.to_json_bytes()) {
                Some(Ok(json)) => query.reply(key.clone(), json).await,
                Some(Err(e)) => query.reply_err(e.to_string()).await,
                None => query.reply_err("no co-registration yet".to_owned()).await,
            };
            if let Err(error) = reply {
                warn!(%error, "registration reply not sent");
            }
        }
    }))
}

/// Makes the next frame and publishes it, under the budget if there is one: the frame
/// published, or `None` if the budget held it back.
fn produce(
    perception: &mut Perception,
    sink: &mut (dyn CloudSink + Send),
    governor: Option<&mut UplinkGovernor>,
) -> Result<Option<EncodedFrame>, String> {
    let Some(governor) = governor else {
        let frame = perception.next_frame().map_err(|e| e.to_string())?;
        return sink.publish(&frame).map(|()| Some(frame));
    };
    governor.before_frame(perception.seconds_since_epoch(), perception);
    let mut frame = perception.next_frame().map_err(|e| e.to_string())?;
    let now_s = perception.seconds_since_epoch();
    let Some(bytes) = governor.admit(now_s, &mut frame) else {
        return Ok(None);
    };
    sink.publish(&frame)?;
    governor.published(now_s, bytes);
    Ok(Some(frame))
}

/// Pause between start-up registration attempts while a marker is not found.
const REGISTER_RETRY: Duration = Duration::from_millis(200);

impl CloudStream {
    /// Starts the `perception` thread; with a `governor`, each frame's quality is set by
    /// the uplink budget and a frame that would overrun it is held back.
    pub fn spawn(
        mut perception: Perception,
        mut sink: Box<dyn CloudSink + Send>,
        mut governor: Option<UplinkGovernor>,
    ) -> std::io::Result<CloudStream> {
        let stop = Arc::new(AtomicBool::new(false));
        let reregister = Arc::new(AtomicBool::new(true));
        let stats = Arc::new(StreamStats::default());
        let (reports_tx, reports) = watch::channel(None);
        let (t_stop, t_reregister, t_stats) = (
            Arc::clone(&stop),
            Arc::clone(&reregister),
            Arc::clone(&stats),
        );
        let thread = std::thread::Builder::new()
            .name("perception".into())
            .spawn(move || {
                crate::priority::lower_current_thread();
                let mut failures: u64 = 0;
                let mut attempts: u64 = 0;
                while !t_stop.load(Ordering::Relaxed) {
                    if t_reregister.swap(false, Ordering::Relaxed) {
                        attempts += 1;
                        let result = perception.register().map(|_| ());
                        let time_s = perception.seconds_since_epoch();
                        let error = result.as_ref().err().map(ToString::to_string);
                        reports_tx.send_replace(Some(report(&perception, attempts, time_s, error)));
                        match result {
                            Ok(()) => {
                                let registrations = perception.registrations();
                                for (camera, r) in perception.cameras().iter().zip(registrations) {
                                    if let Some(r) = r {
                                        info!(camera = %camera.id,
                                            residual_rms_mm = r.residual_rms_m * 1e3,
                                            pose = ?r.robot_base_from_camera, "camera co-registered");
                                    }
                                }
                                t_stats.registered.store(true, Ordering::Relaxed);
                            }
                            // A camera never registered has nothing to stream with: retry.
                            // One that was keeps its pose and the stream goes on; the
                            // report says what failed.
                            Err(error) if perception.registrations().iter().any(Option::is_none) => {
                                warn!(%error, "co-registration failed; retrying");
                                t_reregister.store(true, Ordering::Relaxed);
                                std::thread::sleep(REGISTER_RETRY);
                                continue;
                            }
                            Err(error) => {
                                warn!(%error, "co-registration failed; keeping the previous poses");
                            }
                        }
                    }
                    match produce(&mut perception, sink.as_mut(), governor.as_mut()) {
                        Ok(None) => {
                            t_stats.held.fetch_add(1, Ordering::Relaxed);
                        }
                        Ok(Some(frame)) => {
                            perception.mark_published();
                            t_stats.published.fetch_add(1, Ordering::Relaxed);
                            t_stats
                                .last_points
                                .store(frame.meta.codec.point_count, Ordering::Relaxed);
                            t_stats
                                .last_bytes
                                .store(frame.payload.len() as u64, Ordering::Relaxed);
                        }
                        Err(error) => {
                            failures += 1;
                            t_stats.failed.fetch_add(1, Ordering::Relaxed);
                            if failures.is_power_of_two() {
                                warn!(%error, failures, "cloud frame not published");
                            }
                            // A camera that keeps failing must not turn this into a spin.
                            std::thread::sleep(Duration::from_millis(10));
                        }
                    }
                }
            })?;
        Ok(CloudStream {
            stop,
            reregister,
            stats,
            reports,
            thread: Some(thread),
        })
    }

    /// Asks for a fresh co-registration before the next frame.
    pub fn request_registration(&self) {
        self.reregister.store(true, Ordering::Relaxed);
    }

    /// A handle to request co-registrations and read their reports.
    pub fn registration(&self) -> RegistrationHandle {
        RegistrationHandle {
            reregister: Arc::clone(&self.reregister),
            reports: self.reports.clone(),
        }
    }

    /// The stream's counters.
    pub fn stats(&self) -> Arc<StreamStats> {
        Arc::clone(&self.stats)
    }

    /// Stops the thread and waits for it: at most one frame, or a camera's
    /// [`CAPTURE_TIMEOUT`](crate::threaded_camera::CAPTURE_TIMEOUT) if one hangs. Blocks:
    /// call it from a blocking context.
    pub fn stop(mut self) {
        self.stop_and_join();
    }

    fn stop_and_join(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take()
            && thread.join().is_err()
        {
            warn!("perception thread panicked");
        }
    }
}

impl Drop for CloudStream {
    fn drop(&mut self) {
        self.stop_and_join();
    }
}
