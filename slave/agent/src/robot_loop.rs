//! The robot loop's shell: a named OS thread that runs the sans-IO [`Controller`] against a
//! [`RobotDriver`] at 1 kHz. It talks to the rest of the agent only through bounded,
//! non-blocking queues, so networking and point-cloud work can never stall it: it drains
//! its inbox with `try_recv`, and everything it reports is `try_send` (a full queue drops
//! the report and counts it, the loop goes on).

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use std::borrow::Cow;
use teleecho_link::clock;

use teleecho_dataplane::ros2::{self, Header, PoseStamped, Time, Wrench, WrenchStamped};
use teleecho_slave_core::ExecRequest;
use teleecho_slave_core::robot::pose::pose_from_isometry;
use teleecho_slave_core::robot::surface::SurfaceView;
use teleecho_slave_core::robot::{
    ArmSample, Controller, ControllerEvent, ControllerStatus, RobotDriver, WrenchReading,
};
use tokio::sync::mpsc;
use tracing::{error, warn};

use crate::data_plane::{TelemetryFeed, TelemetrySample};
use crate::loop_stats::LoopStats;

/// Requests queued for the loop before senders see a full queue.
const INBOX: usize = 256;
/// Reports queued towards the core task.
pub(crate) const OUTBOX: usize = 1024;
/// A snapshot goes to the core task every this many ticks (100 Hz).
const SNAPSHOT_EVERY: u64 = 10;
/// Probe pose on zenoh every this many ticks (100 Hz; never less than 50 Hz).
const POSE_EVERY: u64 = 10;
/// Wrench on zenoh every this many ticks (500 Hz; never less than 100 Hz).
const WRENCH_EVERY: u64 = 2;
/// The loop sleeps until this long before a deadline and spins the rest. Zero: sleep
/// only. On this kind of shared 2-core machine spinning buys tens of microseconds of
/// lateness and costs a sixth of a core per loop; the controller tolerates ~100 µs.
const SPIN: Duration = Duration::from_micros(0);

/// What the rest of the agent tells the loop.
#[derive(Debug)]
pub enum ToRobot {
    /// A request from the supervisor.
    Exec(ExecRequest),
    /// A new view of the patient surface.
    Surface(Arc<SurfaceView>),
    /// Stop the loop; the arm holds its last rest pose.
    Shutdown,
}

/// What the loop reports to the core task.
#[derive(Debug, Clone)]
pub enum FromRobot {
    /// Something happened in the controller.
    Event(ControllerEvent),
    /// The latest state, at 100 Hz.
    Snapshot {
        /// The controller's state.
        status: ControllerStatus,
        /// The arm as measured.
        arm: ArmSample,
        /// The F/T sample as read.
        wrench: WrenchReading,
    },
}

/// `header.frame_id` of the probe pose: it is the probe tip in the robot base frame.
pub const POSE_FRAME_ID: &str = "robot_base";
/// `header.frame_id` of the wrench: it is expressed in the probe tip frame.
pub const WRENCH_FRAME_ID: &str = "probe_tip";

/// Where the loop publishes telemetry on zenoh.
pub struct Telemetry {
    /// The data plane's non-blocking feed.
    pub feed: TelemetryFeed,
}

/// The handle the agent keeps.
pub struct RobotLoop {
    inbox: SyncSender<ToRobot>,
    /// When the commanding console was last heard, microseconds since the loop's epoch
    /// plus one (0: never). An atomic rather than a queued message: pulses can never fill
    /// the inbox ahead of an e-stop, and a stale pulse cannot pass for a fresh one.
    pulse_us: Arc<AtomicU64>,
    epoch: Instant,
    thread: Option<JoinHandle<()>>,
    stats: Arc<LoopStats>,
    dropped_requests: AtomicU64,
}

impl RobotLoop {
    /// Starts the loop thread `robot-loop`. Events (rare, and each one matters) go out on
    /// `events`; snapshots (latest value only) on `snapshots`, where a queue still holding
    /// an unread one means this one is dropped, so a starved core task can never make the
    /// loop lose an event behind a pile of stale snapshots. `epoch` is the link clock's
    /// epoch, so the loop's times and the control link's agree.
    pub fn spawn(
        driver: Box<dyn RobotDriver + Send>,
        controller: Controller,
        events: mpsc::Sender<FromRobot>,
        snapshots: mpsc::Sender<FromRobot>,
        telemetry: Option<Telemetry>,
        epoch: Instant,
    ) -> std::io::Result<RobotLoop> {
        let (inbox, requests) = sync_channel(INBOX);
        let stats = Arc::new(LoopStats::new(controller.config().period_s));
        let thread_stats = Arc::clone(&stats);
        let pulse_us = Arc::new(AtomicU64::new(0));
        let thread_pulse = Arc::clone(&pulse_us);
        let thread = std::thread::Builder::new()
            .name("robot-loop".into())
            .spawn(move || {
                crate::priority::raise_current_thread_to_realtime();
                let mut state = LoopState {
                    driver,
                    controller,
                    requests,
                    events,
                    snapshots,
                    telemetry,
                    stats: thread_stats,
                    epoch,
                    pulse_us: thread_pulse,
                    last_pulse_us: 0,
                };
                state.run();
            })?;
        Ok(RobotLoop {
            inbox,
            pulse_us,
            epoch,
            thread: Some(thread),
            stats,
            dropped_requests: AtomicU64::new(0),
        })
    }

    /// Queues a message for the loop without blocking. Returns false if the loop's inbox
    /// is full (it then counts as dropped; the loop's own watchdog covers lost pulses).
    pub fn send(&self, message: ToRobot) -> bool {
        match self.inbox.try_send(message) {
            Ok(()) => true,
            Err(e) => {
                self.dropped_requests.fetch_add(1, Ordering::Relaxed);
                if let std::sync::mpsc::TrySendError::Full(ToRobot::Exec(request)) = e {
                    error!(?request, "robot loop inbox full: request dropped");
                }
                false
            }
        }
    }

    /// The commanding console was heard at `at` (feeds the loop's own watchdog).
    pub fn link_alive(&self, at: Instant) {
        let us = u64::try_from(at.saturating_duration_since(self.epoch).as_micros())
            .unwrap_or(u64::MAX - 1);
        self.pulse_us.fetch_max(us + 1, Ordering::Relaxed);
    }

    /// The loop's timing statistics.
    pub fn stats(&self) -> Arc<LoopStats> {
        Arc::clone(&self.stats)
    }

    /// Stops the thread and waits for it.
    pub fn shutdown(mut self) {
        // A full inbox still sees the disconnect when `self.inbox` drops below.
        let _ = self.inbox.try_send(ToRobot::Shutdown);
        self.join();
    }

    fn join(&mut self) {
        let (stand_in, _) = sync_channel(1);
        drop(std::mem::replace(&mut self.inbox, stand_in));
        if let Some(thread) = self.thread.take()
            && thread.join().is_err()
        {
            error!("robot loop thread panicked");
        }
    }
}

impl Drop for RobotLoop {
    fn drop(&mut self) {
        self.join();
    }
}

struct LoopState {
    driver: Box<dyn RobotDriver + Send>,
    controller: Controller,
    requests: Receiver<ToRobot>,
    events: mpsc::Sender<FromRobot>,
    snapshots: mpsc::Sender<FromRobot>,
    telemetry: Option<Telemetry>,
    stats: Arc<LoopStats>,
    epoch: Instant,
    pulse_us: Arc<AtomicU64>,
    last_pulse_us: u64,
}

impl LoopState {
    fn run(&mut self) {
        let period = Duration::from_secs_f64(self.controller.config().period_s);
        let mut deadline = clock::now() + period;
        let mut tick: u64 = 0;
        let mut driver_errors: u64 = 0;
        loop {
            if !self.drain_inbox() {
                return;
            }
            let started = clock::now();
            let now_s = (started - self.epoch).as_secs_f64();
            let reading = match self.driver.read() {
                Ok(reading) => reading,
                Err(e) => {
                    driver_errors += 1;
                    if driver_errors.is_power_of_two() {
                        warn!(error = %e, count = driver_errors, "arm read failed");
                    }
                    self.wait(&mut deadline, period, started);
                    continue;
                }
            };
            let command = self.controller.step(now_s, &reading);
            if let Err(e) = self.driver.command(&command) {
                driver_errors += 1;
                if driver_errors.is_power_of_two() {
                    warn!(error = %e, count = driver_errors, "arm refused the command");
                }
            }
            while let Some(event) = self.controller.poll_event() {
                if self.events.try_send(FromRobot::Event(event)).is_err() {
                    self.stats.count_dropped_report();
                }
            }
            if tick.is_multiple_of(SNAPSHOT_EVERY) {
                // Latest value: if the last one is still unread, this one is not needed.
                let _ = self.snapshots.try_send(FromRobot::Snapshot {
                    status: self.controller.status(),
                    arm: reading.arm.clone(),
                    wrench: reading.wrench,
                });
            }
            self.publish(tick, now_s, &reading.arm, &reading.wrench);
            self.stats.record_work(clock::now() - started);
            tick = tick.wrapping_add(1);
            self.wait(&mut deadline, period, started);
        }
    }

    /// Applies every queued message and the latest link pulse; false once the loop must stop.
    fn drain_inbox(&mut self) -> bool {
        let pulse = self.pulse_us.load(Ordering::Relaxed);
        if pulse != self.last_pulse_us {
            self.last_pulse_us = pulse;
            // The pulse's own time, so a late-read pulse is not younger than it is.
            self.controller.link_alive((pulse - 1) as f64 / 1e6);
        }
        loop {
            let now_s = (clock::now() - self.epoch).as_secs_f64();
            match self.requests.try_recv() {
                Ok(ToRobot::Exec(request)) => self.controller.handle(now_s, request),
                Ok(ToRobot::Surface(surface)) => self.controller.set_surface(surface),
                Ok(ToRobot::Shutdown) | Err(TryRecvError::Disconnected) => return false,
                Err(TryRecvError::Empty) => return true,
            }
        }
    }

    fn publish(&self, tick: u64, now_s: f64, arm: &ArmSample, wrench: &WrenchReading) {
        let Some(telemetry) = &self.telemetry else {
            return;
        };
        let stamp = Time::from_micros((now_s * 1e6) as u64);
        if tick.is_multiple_of(POSE_EVERY) {
            let pose = PoseStamped {
                header: Header {
                    stamp,
                    frame_id: Cow::Borrowed(POSE_FRAME_ID),
                },
                pose: pose_from_isometry(&arm.robot_base_from_probe_tip).into(),
            };
            telemetry.feed.try_publish(TelemetrySample::ProbePose(pose));
        }
        if tick.is_multiple_of(WRENCH_EVERY) {
            let vector = |v: &nalgebra::Vector3<f64>| ros2::Vector3 {
                x: v.x,
                y: v.y,
                z: v.z,
            };
            let sample = WrenchStamped {
                header: Header {
                    stamp,
                    frame_id: Cow::Borrowed(WRENCH_FRAME_ID),
                },
                wrench: Wrench {
                    force: vector(&wrench.force_n),
                    torque: vector(&wrench.torque_n_m),
                },
            };
            telemetry.feed.try_publish(TelemetrySample::Wrench(sample));
        }
    }

    /// Sleeps to the next deadline and records how late this tick started. A tick that
    /// could not start in its own period is missed: the schedule restarts from now rather
    /// than bursting to catch up.
    fn wait(&self, deadline: &mut Instant, period: Duration, started: Instant) {
        self.stats.record_start(started, *deadline - period);
        let now = clock::now();
        if now >= *deadline + period {
            let missed = ((now - *deadline).as_secs_f64() / period.as_secs_f64()) as u64;
            self.stats.count_missed(missed.max(1));
            *deadline = now + period;
            return;
        }
        if let Some(sleep) = deadline.checked_duration_since(now + SPIN) {
            std::thread::sleep(sleep);
        }
        while clock::now() < *deadline {
            std::hint::spin_loop();
        }
        *deadline += period;
    }
}
