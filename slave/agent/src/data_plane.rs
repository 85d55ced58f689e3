//! The agent's zenoh data plane for telemetry (docs/wire.md, "Data plane (zenoh)").
//!
//! [`DataPlane::open`] opens a zenoh peer session, declares a liveliness token at
//! `teleecho/<fleet>/<ambulance>` and one publisher per telemetry stream:
//!
//! | key expression | payload |
//! |---|---|
//! | `teleecho/<fleet>/<ambulance>/probe_pose` | [`PoseStamped`] as little-endian CDR |
//! | `teleecho/<fleet>/<ambulance>/wrench` | [`WrenchStamped`] as little-endian CDR |
//!
//! The robot loop (a plain thread at 1 kHz) must never wait on the network, so it does not
//! touch zenoh: [`DataPlane::spawn_publisher`] moves the session into a tokio task and hands
//! back a [`TelemetryFeed`], whose [`try_publish`](TelemetryFeed::try_publish) puts a
//! sample on a bounded queue or, if the queue is full, drops and counts it. The task encodes
//! CDR and puts it on zenoh with congestion control `Drop`, so a slow network drops samples
//! instead of stalling the task or the loop. Telemetry is latest-value: a dropped sample is
//! superseded by the next one a millisecond later.
//!
//! Priority: both streams use `Priority::InteractiveHigh` ([`TELEMETRY_PRIORITY`]): they are small (76–84 bytes)
//! and feed the operator's force and pose displays, so latency matters more than
//! throughput. `RealTime` is left free for anything safety-related that may later travel
//! over zenoh, and bulk data (point clouds) is meant to use `Data` or lower so a large
//! cloud never queues ahead of a wrench. The control link (commands, approvals) does not
//! use zenoh at all.
//!
//! Express is **off**. zenoh batches opportunistically: on an idle link a sample is sent
//! at once, so at 1 kHz the latency is the same as with express (median about 0.2 ms on
//! loopback, measured), but a burst (the task catching up after a stall) is coalesced into
//! one batch. With express each sample takes a whole transmit batch, zenoh keeps only two
//! per priority, and in the same measurement bursts of 200 samples lost 4–17% to the Drop
//! policy (none without express).

use std::fmt;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use teleecho_dataplane::ros2::{CdrError, CdrMessage, PoseStamped, WrenchStamped};
use teleecho_dataplane::{ConfigError, DataPlaneKeys, DataPlaneOptions, TELEMETRY_PRIORITY};
use tokio::sync::{mpsc, oneshot};
use tokio::task::JoinHandle;
use tracing::{debug, info, warn};
use zenoh::Session;
use zenoh::bytes::Encoding;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Publisher;
use zenoh::qos::CongestionControl;

/// Why the data plane could not be opened or run.
#[derive(Debug, thiserror::Error)]
pub enum DataPlaneError {
    /// The options do not make a data plane (a name, an endpoint).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A zenoh operation failed.
    #[error("zenoh {operation}: {source}")]
    Zenoh {
        /// What was being done, e.g. `open` or `declare publisher`.
        operation: &'static str,
        /// zenoh's error.
        source: zenoh::Error,
    },
    /// A sample could not be encoded (non-finite value, bad frame id).
    #[error("telemetry sample not encodable: {0}")]
    Encode(#[from] CdrError),
    /// The publisher task panicked or was cancelled.
    #[error("data plane publisher task failed: {0}")]
    Task(String),
}

fn zenoh_error(operation: &'static str) -> impl FnOnce(zenoh::Error) -> DataPlaneError {
    move |source| DataPlaneError::Zenoh { operation, source }
}

/// How often the publisher task drains the robot loop's telemetry queue.
pub const DRAIN_PERIOD: std::time::Duration = std::time::Duration::from_millis(2);

/// One telemetry sample for the data plane.
#[derive(Debug, Clone, PartialEq)]
pub enum TelemetrySample {
    /// The probe tip pose in the robot base frame, for `.../probe_pose`.
    ProbePose(PoseStamped),
    /// The force/torque at the probe tip, for `.../wrench`.
    Wrench(WrenchStamped),
}

/// An open data plane: a zenoh session, the liveliness token and the telemetry publishers.
pub struct DataPlane {
    session: Session,
    token: LivelinessToken,
    probe_pose: Publisher<'static>,
    wrench: Publisher<'static>,
    keys: DataPlaneKeys,
}

impl fmt::Debug for DataPlane {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("DataPlane")
            .field("zid", &self.session.zid())
            .field("keys", &self.keys)
            .finish_non_exhaustive()
    }
}

impl DataPlane {
    /// Opens the zenoh session, declares the liveliness token and the publishers.
    ///
    /// Fails on bad options, or if zenoh cannot listen on an endpoint. An unreachable
    /// connect endpoint is not an error: zenoh keeps retrying it.
    pub async fn open(options: DataPlaneOptions) -> Result<DataPlane, DataPlaneError> {
        let keys = options.keys()?;
        let config = options.zenoh_config()?;
        let session = zenoh::open(config).await.map_err(zenoh_error("open"))?;
        let token = session
            .liveliness()
            .declare_token(keys.liveliness.clone())
            .await
            .map_err(zenoh_error("declare liveliness token"))?;
        let probe_pose =
            declare_telemetry_publisher(&session, keys.probe_pose.clone(), PoseStamped::TYPE_NAME)
                .await?;
        let wrench =
            declare_telemetry_publisher(&session, keys.wrench.clone(), WrenchStamped::TYPE_NAME)
                .await?;
        info!(zid = %session.zid(), key = %keys.liveliness, listen = ?options.listen,
            connect = ?options.connect, "zenoh data plane open");
        Ok(DataPlane {
            session,
            token,
            probe_pose,
            wrench,
            keys,
        })
    }

    /// The key expressions in use.
    pub fn keys(&self) -> &DataPlaneKeys {
        &self.keys
    }

    /// The zenoh session, for publishers declared elsewhere (e.g. point clouds).
    pub fn session(&self) -> &Session {
        &self.session
    }

    /// Encodes one sample and puts it on zenoh. Never waits on a congested network (the
    /// publishers drop instead), but allocates the encoded payload: the robot loop uses a
    /// [`TelemetryFeed`] instead.
    pub async fn publish(&self, sample: &TelemetrySample) -> Result<(), DataPlaneError> {
        self.publish_counted(sample).await.map(|_| ())
    }

    /// [`publish`](Self::publish), returning the payload's size in bytes.
    async fn publish_counted(&self, sample: &TelemetrySample) -> Result<usize, DataPlaneError> {
        let (publisher, payload) = match sample {
            TelemetrySample::ProbePose(pose) => (&self.probe_pose, pose.encode_cdr()?),
            TelemetrySample::Wrench(wrench) => (&self.wrench, wrench.encode_cdr()?),
        };
        let len = payload.len();
        publisher
            .put(payload)
            .await
            .map_err(zenoh_error("put telemetry"))?;
        Ok(len)
    }

    /// Moves the data plane into a tokio task fed by a queue of `capacity` samples
    /// (at least 1) and returns the feed for the robot loop and the task's handle.
    ///
    /// The task ends, closing the data plane as [`close`](Self::close) does, when
    /// [`PublisherTask::close`] is called, when the `PublisherTask` is dropped, or when every
    /// [`TelemetryFeed`] clone is dropped. Samples still queued then are discarded.
    ///
    /// Call from inside a tokio runtime (the task is started with `tokio::spawn`).
    pub fn spawn_publisher(self, capacity: usize) -> (TelemetryFeed, PublisherTask) {
        let (tx, rx) = mpsc::channel(capacity.max(1));
        let (shutdown_tx, shutdown_rx) = oneshot::channel();
        let counters = Arc::new(FeedCounters::default());
        let feed = TelemetryFeed {
            tx,
            counters: Arc::clone(&counters),
        };
        let join = tokio::spawn(self.run(rx, shutdown_rx, counters));
        (
            feed,
            PublisherTask {
                shutdown: Some(shutdown_tx),
                join,
            },
        )
    }

    async fn run(
        self,
        mut rx: mpsc::Receiver<TelemetrySample>,
        mut shutdown: oneshot::Receiver<()>,
        counters: Arc<FeedCounters>,
    ) -> Result<(), DataPlaneError> {
        // Drained on a timer with `try_recv`, never parked in `recv`: the robot loop's
        // `try_send` then finds no waker to wake, so publishing costs the 1 kHz thread an
        // atomic push instead of a futex call per sample. Telemetry waits at most one
        // drain period longer.
        let mut drain = tokio::time::interval(DRAIN_PERIOD);
        drain.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        'run: loop {
            tokio::select! {
                biased;
                _ = &mut shutdown => break 'run,
                _ = drain.tick() => {}
            }
            loop {
                let sample = match rx.try_recv() {
                    Ok(sample) => sample,
                    Err(mpsc::error::TryRecvError::Empty) => break,
                    Err(mpsc::error::TryRecvError::Disconnected) => break 'run,
                };
                match self.publish_counted(&sample).await {
                    Ok(len) => {
                        counters.published.fetch_add(1, Ordering::Relaxed);
                        counters.bytes.fetch_add(len as u64, Ordering::Relaxed);
                    }
                    Err(DataPlaneError::Encode(error)) => {
                        let n = counters.rejected.fetch_add(1, Ordering::Relaxed) + 1;
                        // Logs the 1st, 2nd, 4th, 8th... so a stuck sensor cannot flood
                        // the log.
                        if n.is_power_of_two() {
                            warn!(%error, rejected = n, "telemetry sample not published");
                        }
                    }
                    Err(error) => {
                        let n = counters.failed.fetch_add(1, Ordering::Relaxed) + 1;
                        if n.is_power_of_two() {
                            warn!(%error, failed = n, "zenoh put failed");
                        }
                    }
                }
            }
        }
        debug!(
            published = counters.published.load(Ordering::Relaxed),
            dropped = counters.dropped.load(Ordering::Relaxed),
            "telemetry publisher stopping"
        );
        self.close().await
    }

    /// Undeclares the liveliness token (consoles watching `teleecho/<fleet>/*` see the
    /// ambulance go), then closes the session, which undeclares the publishers. The session
    /// is closed even if the undeclaration fails; the first error is returned.
    pub async fn close(self) -> Result<(), DataPlaneError> {
        let DataPlane {
            session,
            token,
            probe_pose,
            wrench,
            keys,
        } = self;
        let undeclared = token
            .undeclare()
            .await
            .map_err(zenoh_error("undeclare liveliness token"));
        drop((probe_pose, wrench));
        let closed = session.close().await.map_err(zenoh_error("close"));
        info!(key = %keys.liveliness, "zenoh data plane closed");
        undeclared.and(closed)
    }
}

async fn declare_telemetry_publisher(
    session: &Session,
    key: String,
    type_name: &'static str,
) -> Result<Publisher<'static>, DataPlaneError> {
    session
        .declare_publisher(key)
        .encoding(Encoding::APPLICATION_CDR.with_schema(type_name))
        .congestion_control(CongestionControl::Drop)
        .priority(TELEMETRY_PRIORITY)
        .express(false)
        .await
        .map_err(zenoh_error("declare publisher"))
}

#[derive(Debug, Default)]
struct FeedCounters {
    published: AtomicU64,
    bytes: AtomicU64,
    dropped: AtomicU64,
    rejected: AtomicU64,
    failed: AtomicU64,
}

/// Counts of what happened to the samples offered to a [`TelemetryFeed`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FeedStats {
    /// Put on zenoh.
    pub published: u64,
    /// Not queued: the queue was full or the publisher task had ended.
    pub dropped: u64,
    /// Not encodable (non-finite value, bad frame id): see [`CdrError`].
    pub rejected: u64,
    /// Encoded but zenoh's put failed.
    pub failed: u64,
}

/// The robot loop's side of the data plane: a bounded, never-blocking queue to the
/// publisher task. Cheap to clone; works from any thread, inside a runtime or not.
#[derive(Debug, Clone)]
pub struct TelemetryFeed {
    tx: mpsc::Sender<TelemetrySample>,
    counters: Arc<FeedCounters>,
}

impl TelemetryFeed {
    /// Queues `sample` for publishing, or drops it if the queue is full or the publisher
    /// has stopped; returns whether it was queued. Never blocks, and the queue never grows
    /// past its capacity.
    pub fn try_publish(&self, sample: TelemetrySample) -> bool {
        match self.tx.try_send(sample) {
            Ok(()) => true,
            Err(_) => {
                self.counters.dropped.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }

    /// Samples dropped so far because the queue was full or the publisher had stopped.
    pub fn dropped(&self) -> u64 {
        self.counters.dropped.load(Ordering::Relaxed)
    }

    /// All counters (each read atomically, not all together).
    pub fn stats(&self) -> FeedStats {
        FeedStats {
            published: self.counters.published.load(Ordering::Relaxed),
            dropped: self.counters.dropped.load(Ordering::Relaxed),
            rejected: self.counters.rejected.load(Ordering::Relaxed),
            failed: self.counters.failed.load(Ordering::Relaxed),
        }
    }

    /// A reader of the payload bytes put on zenoh so far, for the uplink budget (it does
    /// not keep the publisher task alive as a feed does).
    pub fn published_bytes(&self) -> PublishedBytes {
        PublishedBytes(Arc::clone(&self.counters))
    }

    /// Whether the publisher task has stopped (every later sample is dropped).
    pub fn is_closed(&self) -> bool {
        self.tx.is_closed()
    }
}

/// The telemetry payload bytes put on zenoh so far (CDR, without zenoh's framing).
#[derive(Debug, Clone)]
pub struct PublishedBytes(Arc<FeedCounters>);

impl PublishedBytes {
    /// Bytes published since the feed was made.
    pub fn total(&self) -> u64 {
        self.0.bytes.load(Ordering::Relaxed)
    }
}

/// The publisher task started by [`DataPlane::spawn_publisher`]. Dropping it stops the task
/// (which still closes the data plane) without waiting for it.
#[derive(Debug)]
pub struct PublisherTask {
    shutdown: Option<oneshot::Sender<()>>,
    join: JoinHandle<Result<(), DataPlaneError>>,
}

impl PublisherTask {
    /// Stops publishing, undeclares the liveliness token, closes the session and waits
    /// for all of it.
    pub async fn close(mut self) -> Result<(), DataPlaneError> {
        if let Some(shutdown) = self.shutdown.take() {
            // Err means the task already ended (all feeds dropped); join reports how.
            let _ = shutdown.send(());
        }
        (&mut self.join)
            .await
            .map_err(|e| DataPlaneError::Task(e.to_string()))?
    }

    /// Whether the task has ended.
    pub fn is_finished(&self) -> bool {
        self.join.is_finished()
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "tests")]
mod tests {
    use std::borrow::Cow;

    use teleecho_dataplane::ros2::{Header, Time, Vector3, Wrench};

    use super::*;

    fn wrench(z: f64) -> TelemetrySample {
        TelemetrySample::Wrench(WrenchStamped {
            header: Header {
                stamp: Time::from_micros(1),
                frame_id: Cow::Borrowed("probe_tip"),
            },
            wrench: Wrench {
                force: Vector3 { x: 0.0, y: 0.0, z },
                torque: Vector3::default(),
            },
        })
    }

    #[test]
    fn full_feed_drops_and_counts() {
        let (tx, mut rx) = mpsc::channel(2);
        let feed = TelemetryFeed {
            tx,
            counters: Arc::default(),
        };
        assert!(feed.try_publish(wrench(1.0)));
        assert!(feed.try_publish(wrench(2.0)));
        assert!(!feed.try_publish(wrench(3.0)));
        assert!(!feed.try_publish(wrench(4.0)));
        assert_eq!(feed.dropped(), 2);
        assert_eq!(rx.try_recv().unwrap(), wrench(1.0));
        assert!(feed.try_publish(wrench(5.0)));
        drop(rx);
        assert!(feed.is_closed());
        assert!(!feed.try_publish(wrench(6.0)));
        assert_eq!(
            feed.stats(),
            FeedStats {
                dropped: 3,
                ..FeedStats::default()
            }
        );
    }
}
