//! The console's side of the point-cloud stream: lists the ambulances online (zenoh
//! liveliness), subscribes to one ambulance's `teleecho/<fleet>/<ambulance>/cloud`,
//! decodes each frame with Draco and meters rate, latency and bandwidth.
//!
//! The subscriber keeps only the newest sample (a zenoh ring channel of one): a console
//! that stalls (a slow frame, a busy GPU) resumes on the newest cloud, never on a queue of
//! stale ones, and its memory stays flat whatever the publisher's rate. Every sample is
//! metered as it arrives, in zenoh's callback before the ring, so the report's rate,
//! latency and bandwidth are the stream's, however few frames the console reads.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::{Context, anyhow};
use teleecho_cloud::{DecodedCloud, FrameMeta};
use teleecho_dataplane::DataPlaneKeys;
use teleecho_dataplane::DataPlaneOptions;
use teleecho_link::clock;
use teleecho_master_core::{FrameArrival, SampleArrival, StreamMeter, StreamReport};
use zenoh::Session;
use zenoh::handlers::{IntoHandler, RingChannel, RingChannelHandler};
use zenoh::pubsub::Subscriber;
use zenoh::sample::Sample;

/// Where the console's zenoh session goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StreamEndpoints {
    /// Endpoints to connect to (an ambulance, or a router).
    pub connect: Vec<String>,
    /// Endpoints to listen on (so ambulances can connect to the console).
    pub listen: Vec<String>,
}

/// Opens the console's zenoh session: multicast scouting off, exactly these endpoints.
///
/// A console that only connects is a zenoh *client*: everything goes through the router
/// (or ambulance) it connects to, which also relays the other ambulances' liveliness
/// tokens (a connect-only *peer* behind a router would not see them). It waits up to
/// `connect_timeout` for the first connection and fails with zenoh's reason after that.
/// A console that listens is a peer, as the agent is.
pub async fn open_session(
    endpoints: &StreamEndpoints,
    connect_timeout: Duration,
) -> anyhow::Result<Session> {
    // The fleet and ambulance names are not used by the session's configuration.
    let mut options = DataPlaneOptions::new("console", "console");
    options.connect.clone_from(&endpoints.connect);
    options.listen.clone_from(&endpoints.listen);
    let mut config = options.zenoh_config()?;
    if endpoints.listen.is_empty() {
        let timeout_ms = connect_timeout.as_millis().clamp(1, 86_400_000).to_string();
        for (key, value) in [("mode", "\"client\""), ("connect/timeout_ms", &timeout_ms)] {
            config
                .insert_json5(key, value)
                .map_err(|e| anyhow!("zenoh configuration {key}: {e}"))?;
        }
    }
    zenoh::open(config)
        .await
        .map_err(|e| anyhow!("opening the zenoh session: {e}"))
}

/// The ambulances of `fleet` whose liveliness token is visible now, sorted.
pub async fn list_ambulances(
    session: &Session,
    fleet: &str,
    timeout: Duration,
) -> anyhow::Result<Vec<String>> {
    let selector = DataPlaneKeys::fleet_ambulances(fleet)?;
    let replies = session
        .liveliness()
        .get(selector)
        .timeout(timeout)
        .await
        .map_err(|e| anyhow!("liveliness query: {e}"))?;
    let mut names = Vec::new();
    while let Ok(reply) = replies.recv_async().await {
        if let Ok(sample) = reply.into_result()
            && let Some(name) = DataPlaneKeys::ambulance_of(fleet, sample.key_expr().as_str())
        {
            names.push(name.to_owned());
        }
    }
    names.sort();
    names.dedup();
    Ok(names)
}

/// How long a listing waits for more tokens once it has enough: the ones already online
/// arrive together.
const LISTING_QUIET: Duration = Duration::from_millis(500);

/// Lists the ambulances of `fleet` until at least `at_least` are online or `timeout`
/// passes, whichever comes first, plus any that arrive within [`LISTING_QUIET`] after;
/// returns what was seen last. A new session learns the
/// network's liveliness tokens only after it has connected, so a single query right after
/// opening can come back empty.
pub async fn wait_for_ambulances(
    session: &Session,
    fleet: &str,
    at_least: usize,
    timeout: Duration,
) -> anyhow::Result<Vec<String>> {
    let selector = DataPlaneKeys::fleet_ambulances(fleet)?;
    let watcher = session
        .liveliness()
        .declare_subscriber(selector)
        .history(true)
        .await
        .map_err(|e| anyhow!("liveliness subscriber: {e}"))?;
    let mut online = std::collections::BTreeSet::new();
    let deadline = tokio::time::Instant::from_std(clock::now()) + timeout;
    loop {
        // Until `at_least` are in, wait up to the deadline; then keep taking the tokens
        // that arrive together (history comes in a burst) until a quiet spell.
        let until = if online.len() < at_least {
            deadline
        } else {
            deadline.min(tokio::time::Instant::from_std(clock::now()) + LISTING_QUIET)
        };
        let Ok(sample) = tokio::time::timeout_at(until, watcher.recv_async()).await else {
            break;
        };
        let sample = sample.map_err(|e| anyhow!("liveliness subscriber closed: {e}"))?;
        let Some(name) = DataPlaneKeys::ambulance_of(fleet, sample.key_expr().as_str()) else {
            continue;
        };
        match sample.kind() {
            zenoh::sample::SampleKind::Put => online.insert(name.to_owned()),
            zenoh::sample::SampleKind::Delete => online.remove(name),
        };
    }
    // Then what the network holds now: tokens may have appeared meanwhile.
    let mut names = list_ambulances(session, fleet, Duration::from_millis(500)).await?;
    names.extend(online);
    names.sort();
    names.dedup();
    Ok(names)
}

/// Asks `ambulance` for its cameras' co-registration report; with `redo`, for a fresh
/// co-registration first (the ambulance waits up to 5 s for it).
pub async fn query_registration(
    session: &Session,
    fleet: &str,
    ambulance: &str,
    redo: bool,
    timeout: Duration,
) -> anyhow::Result<teleecho_cloud::RegistrationReport> {
    let key = DataPlaneKeys::new(fleet, ambulance)?.registration;
    let selector = if redo { format!("{key}?redo") } else { key };
    let replies = session
        .get(selector)
        .timeout(timeout)
        .await
        .map_err(|e| anyhow!("registration query: {e}"))?;
    let reply = replies
        .recv_async()
        .await
        .map_err(|_| anyhow!("{ambulance} did not answer the registration query"))?;
    match reply.result() {
        Ok(sample) => Ok(teleecho_cloud::RegistrationReport::from_json_bytes(
            &sample.payload().to_bytes(),
        )?),
        Err(error) => Err(anyhow!(
            "{ambulance} refused the registration query: {}",
            String::from_utf8_lossy(&error.payload().to_bytes())
        )),
    }
}

/// One decoded frame.
#[derive(Debug, Clone)]
pub struct ReceivedCloud {
    /// The frame's metadata.
    pub meta: FrameMeta,
    /// The points (robot base frame) and colours.
    pub cloud: DecodedCloud,
    /// Payload size, bytes.
    pub payload_bytes: usize,
    /// Capture-to-decoded latency, seconds (both wall clocks).
    pub latency_s: f64,
    /// Decode time, seconds.
    pub decode_s: f64,
}

/// A latest-value subscriber to one ambulance's clouds.
pub struct CloudSubscriber {
    subscriber: Subscriber<RingChannelHandler<Sample>>,
    /// Shared with zenoh's callback, which meters every arriving sample.
    meter: Arc<Mutex<StreamMeter>>,
    rejected: u64,
    start: std::time::Instant,
}

/// The meter, whoever panicked while holding it (its figures stay usable).
fn lock(meter: &Mutex<StreamMeter>) -> std::sync::MutexGuard<'_, StreamMeter> {
    meter
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// What the stream meter learns from a sample on arrival: its size, and its sequence
/// number and capture time if its metadata reads (a hostile one is still counted).
fn arrival(sample: &Sample, arrived_at_s: f64) -> SampleArrival {
    let meta = sample
        .attachment()
        .and_then(|a| FrameMeta::from_json_bytes(&a.to_bytes()).ok());
    SampleArrival {
        sequence: meta.as_ref().map(|m| m.sequence),
        arrived_at_s,
        latency_s: meta
            .map(|m| clock::unix_now_ns().saturating_sub(m.capture_time_unix_ns) as f64 * 1e-9),
        payload_bytes: sample.payload().len(),
    }
}

impl CloudSubscriber {
    /// Subscribes to `teleecho/<fleet>/<ambulance>/cloud`, keeping only the newest sample.
    pub async fn declare(
        session: &Session,
        fleet: &str,
        ambulance: &str,
    ) -> anyhow::Result<CloudSubscriber> {
        let keys = DataPlaneKeys::new(fleet, ambulance)?;
        let start = clock::now();
        let meter = Arc::new(Mutex::new(StreamMeter::new()));
        let (ring, handler) = RingChannel::new(1).into_handler();
        let arrivals = Arc::clone(&meter);
        let metered = move |sample: Sample| {
            let arrived = arrival(&sample, (clock::now() - start).as_secs_f64());
            lock(&arrivals).arrived(&arrived);
            ring.call(sample);
        };
        let subscriber = session
            .declare_subscriber(keys.cloud)
            .with((metered, handler))
            .await
            .map_err(|e| anyhow!("declaring the cloud subscriber: {e}"))?;
        Ok(CloudSubscriber {
            subscriber,
            meter,
            rejected: 0,
            start,
        })
    }

    /// Waits up to `timeout` for the newest frame and decodes it. `Ok(None)`: nothing
    /// arrived in time. A frame that does not decode (hostile or corrupt payload, bad
    /// metadata) is counted in [`rejected`](Self::rejected), logged, and skipped.
    pub async fn next(&mut self, timeout: Duration) -> anyhow::Result<Option<ReceivedCloud>> {
        let deadline = tokio::time::Instant::from_std(clock::now()) + timeout;
        loop {
            let remaining =
                deadline.saturating_duration_since(tokio::time::Instant::from_std(clock::now()));
            match self.next_attempt(remaining).await? {
                None => return Ok(None),
                Some(Ok(received)) => return Ok(Some(received)),
                Some(Err(error)) => {
                    if self.rejected.is_power_of_two() {
                        tracing::warn!(error = %format!("{error:#}"), rejected = self.rejected,
                            "cloud frame rejected");
                    }
                }
            }
        }
    }

    /// Waits up to `timeout` for the newest sample and tries to decode it: `Ok(None)` if
    /// nothing arrived, `Ok(Some(Err(why)))` for a sample that does not decode (also
    /// counted in [`rejected`](Self::rejected)). Errs only when the subscriber is gone.
    pub async fn next_attempt(
        &mut self,
        timeout: Duration,
    ) -> anyhow::Result<Option<anyhow::Result<ReceivedCloud>>> {
        let received = tokio::time::timeout(timeout, self.subscriber.handler().recv_async()).await;
        let sample = match received {
            Err(_) => return Ok(None),
            Ok(sample) => sample.map_err(|e| anyhow!("cloud subscriber closed: {e}"))?,
        };
        let decoded = self.decode(&sample);
        if decoded.is_err() {
            self.rejected += 1;
            lock(&self.meter).record_rejected();
        }
        Ok(Some(decoded))
    }

    fn decode(&mut self, sample: &Sample) -> anyhow::Result<ReceivedCloud> {
        let attachment = sample
            .attachment()
            .context("the frame has no metadata attachment")?;
        let meta = FrameMeta::from_json_bytes(&attachment.to_bytes())?;
        let payload = sample.payload().to_bytes();
        let t = clock::now();
        let cloud = teleecho_cloud::decode(&payload)?;
        let decode_s = (clock::now() - t).as_secs_f64();
        anyhow::ensure!(
            cloud.points_m.len() as u64 == meta.codec.point_count,
            "the payload has {} points, the metadata says {}",
            cloud.points_m.len(),
            meta.codec.point_count
        );
        let now_ns = clock::unix_now_ns();
        let latency_s = now_ns.saturating_sub(meta.capture_time_unix_ns) as f64 * 1e-9;
        lock(&self.meter).record(&FrameArrival {
            sequence: meta.sequence,
            decoded_at_s: (clock::now() - self.start).as_secs_f64(),
            latency_s,
            payload_bytes: payload.len(),
            points: cloud.points_m.len(),
            decode_s,
        });
        Ok(ReceivedCloud {
            meta,
            cloud,
            payload_bytes: payload.len(),
            latency_s,
            decode_s,
        })
    }

    /// The stream's figures so far: the stream as it arrives (every sample, also those
    /// the ring replaced before they were read) and the frames read (see [`StreamReport`]).
    pub fn report(&self) -> StreamReport {
        lock(&self.meter).report()
    }

    /// Frames received that did not decode.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }
}

/// A background task that receives and meters one ambulance's clouds until finished.
pub struct StreamWatch {
    stop: tokio::sync::oneshot::Sender<()>,
    task: tokio::task::JoinHandle<(StreamReport, u64)>,
}

/// How long [`watch`] waits for the ambulance's data plane at first.
const WATCH_CONNECT_TIMEOUT: Duration = Duration::from_secs(10);

/// Connects to `endpoint` and meters `ambulance`'s cloud stream in a task.
pub async fn watch(endpoint: String, fleet: &str, ambulance: &str) -> anyhow::Result<StreamWatch> {
    let session = open_session(
        &StreamEndpoints {
            connect: vec![endpoint],
            listen: Vec::new(),
        },
        WATCH_CONNECT_TIMEOUT,
    )
    .await?;
    let mut subscriber = CloudSubscriber::declare(&session, fleet, ambulance).await?;
    let (stop, mut stopped) = tokio::sync::oneshot::channel();
    let task = tokio::spawn(async move {
        loop {
            tokio::select! {
                _ = &mut stopped => break,
                next = subscriber.next(Duration::from_secs(1)) => {
                    if let Err(error) = next {
                        tracing::warn!(%error, "point-cloud stream ended");
                        break;
                    }
                }
            }
        }
        let result = (subscriber.report(), subscriber.rejected());
        let _ = session.close().await;
        result
    });
    Ok(StreamWatch { stop, task })
}

impl StreamWatch {
    /// Stops receiving and returns the stream's figures and the count of rejected frames.
    pub async fn finish(self) -> (StreamReport, u64) {
        let _ = self.stop.send(());
        self.task.await.unwrap_or_default()
    }
}
