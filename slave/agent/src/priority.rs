//! Keeping bulk work out of the 1 kHz robot loop's way. The cameras and the point-cloud
//! pipeline are CPU-bound; at the OS's default priority they shared the cores with the
//! robot loop as equals, and in loopback runs the loop was starved for 20-50 ms (measured:
//! `ControllerOverrun` faults, 20-50 ticks missed in a row, on a loaded 2-core machine).
//! Two measures, each falling back to a logged warning where the OS refuses:
//! - the robot loop asks for real-time scheduling (`SCHED_FIFO`, a middling priority), as
//!   a real controller host runs its servo loop; it sleeps every tick, so it never holds a
//!   core, and the kernel's real-time throttling caps it anyway;
//! - the camera and perception threads run at a lowered normal priority (nice 9). Lowering
//!   a thread's own priority needs no privileges; real-time needs `CAP_SYS_NICE` or an
//!   rtprio limit.

use thread_priority::ThreadPriority;
#[cfg(not(target_os = "linux"))]
use thread_priority::set_current_thread_priority;

/// The robot loop's real-time priority, on the crate's 0-99 scale: above ordinary
/// real-time helpers (IRQ threads run at 50), below the kernel's watchdogs (99).
const ROBOT_LOOP_PRIORITY: u8 = 80;

/// The cameras' and pipeline's priority on the crate's 0-99 scale, which it maps onto
/// nice values for the normal policy: 23 is nice 9.
const BACKGROUND_PRIORITY: u8 = 23;

/// Lowers the calling thread to a background priority, nice 9 under the normal policy,
/// so a busy pipeline yields to the rest of the agent (the robot loop when it cannot get
/// real-time priority, the control link's tasks). Not nice 19 nor the batch policy: those
/// starved the stream to under 1 Hz whenever anything else on the machine was busy
/// (measured: a 2 s gap in the cloud stream during a parallel build). Logs if the OS
/// refuses, and carries on at the default priority.
pub fn lower_current_thread() {
    #[cfg(target_os = "linux")]
    let result = thread_priority::unix::set_thread_priority_and_policy(
        thread_priority::unix::thread_native_id(),
        ThreadPriority::Crossplatform(BACKGROUND_PRIORITY.try_into().unwrap_or_default()),
        thread_priority::unix::ThreadSchedulePolicy::Normal(
            thread_priority::unix::NormalThreadSchedulePolicy::Other,
        ),
    );
    #[cfg(not(target_os = "linux"))]
    let result = set_current_thread_priority(ThreadPriority::Min);
    if let Err(error) = result {
        tracing::warn!(?error, "could not lower this thread's priority");
    }
}

/// Gives the calling thread (the robot loop) real-time priority. Returns whether it
/// got it; logs a warning if not (the loop then runs at normal priority, where a loaded
/// machine can starve it into a `ControllerOverrun` stop, which is safe but ends the exam).
pub fn raise_current_thread_to_realtime() -> bool {
    #[cfg(target_os = "linux")]
    let result = thread_priority::unix::set_thread_priority_and_policy(
        thread_priority::unix::thread_native_id(),
        ThreadPriority::Crossplatform(ROBOT_LOOP_PRIORITY.try_into().unwrap_or_default()),
        thread_priority::unix::ThreadSchedulePolicy::Realtime(
            thread_priority::unix::RealtimeThreadSchedulePolicy::Fifo,
        ),
    );
    #[cfg(not(target_os = "linux"))]
    let result = set_current_thread_priority(ThreadPriority::Max);
    match result {
        Ok(()) => true,
        Err(error) => {
            tracing::warn!(
                ?error,
                "robot loop: no real-time priority (needs CAP_SYS_NICE or an rtprio limit); \
                 running at normal priority"
            );
            false
        }
    }
}
