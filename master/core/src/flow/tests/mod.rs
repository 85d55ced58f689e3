//! The exam flow against a scripted ambulance on virtual time: a real [`MasterSession`]
//! fed the HelloAck, heartbeats, answers, statuses, telemetry and faults an ambulance
//! would send, with the flow driven from the session's events as a shell drives it.

mod approval;
mod follow;
mod guards;
mod link;
mod stops;

use std::time::{Duration, Instant};

use teleecho_protocol::{
    Ack, Command, CommandBody, Fault, FaultCode, Heartbeat, HelloAck, Message, Nack, NackReason,
    Plan, PlanHash, PlanId, Pose, RobotMode, RobotState, Role, SessionNonce, Status, Waypoint,
    WrenchSample,
};

use super::{Approver, ExamFlow, FlowConfig, FlowOutput, Outcome, PlanFate, TargetOutcome};
use crate::fit::FitQuality;
use crate::{MasterConfig, MasterSession};

/// The step the bench advances virtual time by.
const TICK: Duration = Duration::from_millis(10);
/// The scripted ambulance's heartbeat interval.
const BEAT: Duration = Duration::from_millis(50);

#[allow(
    clippy::disallowed_methods,
    reason = "an arbitrary origin for virtual time"
)]
fn origin() -> Instant {
    Instant::now()
}

/// A fit quality, trustworthy or not.
fn quality(trustworthy: bool) -> FitQuality {
    FitQuality {
        rms_m: 0.002,
        offset_rms_m: 0.0,
        inlier_share: 0.9,
        front_vertices: 500,
        correspondences: 450,
        max_param_sd: 1.0,
        clamped: 0,
        iterations: 10,
        cloud_points: 10_000,
        rejected_points: 0,
        trustworthy,
        reason: None,
    }
}

/// A short descent, as a planner would return it for `plan_id`.
fn plan(plan_id: PlanId) -> Plan {
    let start = Pose {
        translation_m: [0.5, 0.0, 0.45],
        rotation_xyzw: [1.0, 0.0, 0.0, 0.0],
    };
    let end = Pose {
        translation_m: [0.5, 0.0, 0.40],
        ..start
    };
    Plan {
        plan_id,
        label: "FAST RUQ".into(),
        waypoints: vec![
            Waypoint {
                time_from_start_s: 0.0,
                robot_base_from_probe_tip: start,
            },
            Waypoint {
                time_from_start_s: 1.5,
                robot_base_from_probe_tip: end,
            },
        ],
        robot_base_from_goal: end,
        contact_force_n: 5.0,
        max_speed_m_per_s: 0.1,
        scan: Vec::new(),
        force_band_n: 1.0,
    }
}

/// A console session and its flow, with the ambulance scripted by the test.
struct Bench {
    now: Instant,
    /// The ambulance's link clock zero.
    epoch: Instant,
    session: MasterSession,
    flow: ExamFlow,
    /// Everything the console put on the wire.
    sent: Vec<Message>,
    /// Everything the flow output.
    outputs: Vec<FlowOutput>,
    beat_seq: u64,
    next_beat: Instant,
    /// While true the ambulance sends nothing (its heartbeats stop).
    silent: bool,
}

impl Bench {
    /// Connected (HelloAck and a first heartbeat heard), nothing registered.
    fn connected(config: FlowConfig) -> Bench {
        let now = origin();
        let session = MasterSession::new(MasterConfig::default(), now, now);
        let mut bench = Bench {
            now,
            epoch: now,
            session,
            flow: ExamFlow::new(config),
            sent: Vec::new(),
            outputs: Vec::new(),
            beat_seq: 0,
            next_beat: now,
            silent: false,
        };
        bench.receive(Message::HelloAck(HelloAck {
            protocol_version: teleecho_protocol::PROTOCOL_VERSION,
            software_version: "teleecho-slave test".into(),
            ambulance_id: "ambulance-test".into(),
            granted_role: Role::Console,
            session_nonce: SessionNonce([7; 16]),
            heartbeat_interval_ms: 50,
            peer_timeout_ms: 200,
            ambulance: teleecho_robot_model::RobotModel::default().describe(),
        }));
        bench.advance(TICK);
        assert!(bench.session.is_established());
        bench
    }

    /// Connected, the registration approved and the arm's state heard: ready to plan.
    fn ready(config: FlowConfig) -> Bench {
        let mut bench = Bench::connected(config);
        bench.flow.fit_updated(&quality(true));
        bench
            .flow
            .approve_fit(&Approver::Operator("alice".into()))
            .expect("a trustworthy fit is approvable");
        bench.receive(Message::RobotState(robot_state(RobotMode::Idle)));
        bench
    }

    /// The ambulance's link clock now, microseconds.
    fn ambulance_us(&self) -> u64 {
        u64::try_from((self.now - self.epoch).as_micros()).expect("fits")
    }

    /// Moves what the session and the flow queued: events into the flow (as a shell
    /// does), messages onto the bench's wire, outputs into the record.
    fn pump(&mut self) {
        while let Some(event) = self.session.poll_event() {
            self.flow.handle_event(self.now, &event, &mut self.session);
        }
        while let Some(message) = self.session.poll_transmit() {
            self.sent.push(message);
        }
        while let Some(output) = self.flow.poll_output() {
            self.outputs.push(output);
        }
    }

    /// A message from the ambulance, now.
    fn receive(&mut self, message: Message) {
        self.session.handle_message(self.now, message);
        self.pump();
    }

    /// Runs virtual time on by `duration` in ticks: the ambulance's heartbeats (unless
    /// silent), the session's and the flow's timers.
    fn advance(&mut self, duration: Duration) {
        let until = self.now + duration;
        while self.now < until {
            self.now = (self.now + TICK).min(until);
            if !self.silent && self.now >= self.next_beat {
                self.beat_seq += 1;
                self.next_beat = self.now + BEAT;
                let beat = Heartbeat {
                    seq: self.beat_seq,
                    sent_at_us: self.ambulance_us(),
                    last_seen: None,
                };
                self.session
                    .handle_message(self.now, Message::Heartbeat(beat));
            }
            if self.session.poll_timeout().is_some_and(|t| t <= self.now) {
                self.session.handle_timeout(self.now);
            }
            self.pump();
            if self.flow.poll_timeout().is_some_and(|t| t <= self.now) {
                self.flow.handle_timeout(self.now, &mut self.session);
            }
            self.pump();
        }
    }

    /// The commands the console sent, in order.
    fn commands(&self) -> Vec<&Command> {
        self.sent
            .iter()
            .filter_map(|m| match m {
                Message::Command(c) => Some(c),
                _ => None,
            })
            .collect()
    }

    /// The latest command sent.
    fn last_command(&self) -> Command {
        (*self.commands().last().expect("a command was sent")).clone()
    }

    /// The sequence number of the latest command named `name` (plan, approval, ...).
    fn seq_of(&self, name: &str) -> u64 {
        self.commands()
            .iter()
            .rev()
            .find(|c| c.body.name() == name)
            .map(|c| c.seq)
            .unwrap_or_else(|| panic!("no {name} was sent"))
    }

    /// Approvals on the wire.
    fn approvals(&self) -> Vec<teleecho_protocol::Approval> {
        self.commands()
            .iter()
            .filter_map(|c| match &c.body {
                CommandBody::Approval(a) => Some(a.clone()),
                _ => None,
            })
            .collect()
    }

    fn ack(&mut self, seq: u64) {
        self.receive(Message::Ack(Ack { command_seq: seq }));
    }

    fn nack(&mut self, seq: u64, reason: NackReason) {
        self.receive(Message::Nack(Nack {
            command_seq: seq,
            reason,
        }));
    }

    /// The ambulance's status: `mode`, the plan it holds for approval, the plan it runs.
    fn status(&mut self, mode: RobotMode, awaiting: Option<PlanId>, active: Option<PlanId>) {
        let status = Status {
            at_us: self.ambulance_us(),
            mode,
            estop_latched: mode == RobotMode::EStop,
            awaiting_approval: awaiting,
            active_plan: active,
            console: Some("console-test".into()),
        };
        self.receive(Message::Status(status));
    }

    fn wrench(&mut self, axial_n: f64) {
        let sample = WrenchSample {
            measured_at_us: self.ambulance_us(),
            force_n: [0.0, 0.0, axial_n],
            torque_n_m: [0.0; 3],
        };
        self.receive(Message::WrenchSample(sample));
    }

    fn fault(&mut self, code: FaultCode, detail: &str) {
        let fault = Fault {
            at_us: self.ambulance_us(),
            code,
            detail: detail.into(),
        };
        self.receive(Message::Fault(fault));
    }

    /// Chooses `target` and returns its plan id (the PlanRequested output is checked).
    fn choose(&mut self, target: &str) -> PlanId {
        let ticket = self
            .flow
            .choose(target, &self.session)
            .expect("ready to plan");
        self.pump();
        assert!(self.outputs.iter().any(|o| matches!(
            o,
            FlowOutput::PlanRequested { plan_id, target: t, .. } if *plan_id == ticket.plan_id && t == target
        )));
        ticket.plan_id
    }

    /// Hands the flow the plan for `plan_id`; returns its hash.
    fn planned(&mut self, plan_id: PlanId) -> PlanHash {
        let fate = self
            .flow
            .planned(self.now, plan_id, Ok(plan(plan_id)), &mut self.session);
        self.pump();
        match fate {
            PlanFate::Proposed(hash) => hash,
            other => panic!("not proposed: {other:?}"),
        }
    }

    /// Chooses `target`, proposes its plan and has the ambulance hold it.
    fn held(&mut self, target: &str) -> (PlanId, PlanHash) {
        let plan_id = self.choose(target);
        let hash = self.planned(plan_id);
        self.advance(TICK);
        self.ack(self.seq_of("plan"));
        self.status(RobotMode::Idle, Some(plan_id), None);
        assert!(self.flow.stage().is_held(), "{:?}", self.flow.stage());
        (plan_id, hash)
    }

    /// A held plan for `target`, approved by alice and accepted by the ambulance.
    fn running(&mut self, target: &str) -> PlanId {
        let (plan_id, hash) = self.held(target);
        self.flow
            .approve(
                self.now,
                plan_id,
                hash,
                Approver::Operator("alice".into()),
                &mut self.session,
            )
            .expect("the held plan is approvable");
        self.pump();
        self.advance(TICK);
        self.ack(self.seq_of("approval"));
        self.status(RobotMode::Moving, None, Some(plan_id));
        assert!(self.flow.stage().is_running());
        plan_id
    }

    /// The outcomes the flow reported.
    fn outcomes(&self) -> Vec<&TargetOutcome> {
        self.outputs
            .iter()
            .filter_map(|o| match o {
                FlowOutput::Outcome(outcome) => Some(outcome),
                _ => None,
            })
            .collect()
    }

    /// The one outcome reported so far.
    fn outcome(&self) -> &TargetOutcome {
        match self.outcomes().as_slice() {
            [one] => one,
            other => panic!("expected one outcome, got {other:?}"),
        }
    }

    /// Whether the flow wrote a log line containing `text`.
    fn logged(&self, text: &str) -> bool {
        self.outputs
            .iter()
            .any(|o| matches!(o, FlowOutput::Log(line) if line.text.contains(text)))
    }
}

/// The arm's state in `mode` at the descent's start.
fn robot_state(mode: RobotMode) -> RobotState {
    RobotState {
        measured_at_us: 0,
        mode,
        robot_base_from_probe_tip: Pose {
            translation_m: [0.5, 0.0, 0.45],
            rotation_xyzw: [1.0, 0.0, 0.0, 0.0],
        },
        joint_positions_rad: [0.0; 7],
        joint_velocities_rad_per_s: [0.0; 7],
        active_plan: None,
    }
}

/// An outcome's failure reason, or a panic naming what it was.
fn failed(outcome: &TargetOutcome) -> &str {
    match &outcome.outcome {
        Outcome::Failed(why) => why,
        other => panic!("expected a failure, got {other:?}"),
    }
}
