//! Proposals and approvals: the ambulance's refusals with their reasons, and approvals the
//! flow refuses to send.

use std::time::Duration;

use teleecho_protocol::{NackReason, PlanHash, PlanId, RobotMode};

use super::{Bench, TICK, failed};
use crate::flow::{Approver, FlowConfig, FlowError, FlowOutput, Outcome, PlanFate};

#[test]
fn a_plan_the_ambulance_refuses_is_refused_with_its_reason() {
    let mut bench = Bench::ready(FlowConfig::default());
    let plan_id = bench.choose("FAST RUQ");
    bench.planned(plan_id);
    let reason = NackReason::OutsideEnvelope {
        detail: "waypoint 3 is 4 mm from the patient".into(),
    };
    bench.nack(bench.seq_of("plan"), reason.clone());
    let outcome = bench.outcome();
    assert_eq!(
        outcome.outcome,
        Outcome::Refused(format!("the ambulance refused the plan: {reason}"))
    );
    assert!(outcome.approver.is_none());
    assert!(bench.flow.stage().is_idle());
    assert!(bench.logged("the ambulance refused the plan (#1)"));
}

#[test]
fn a_plan_the_planner_refuses_is_refused_and_nothing_is_sent() {
    let mut bench = Bench::ready(FlowConfig::default());
    let plan_id = bench.choose("FAST RUQ");
    let fate = bench.flow.planned(
        bench.now,
        plan_id,
        Err("no arc clears the patient".into()),
        &mut bench.session,
    );
    bench.pump();
    assert_eq!(fate, PlanFate::Ended);
    assert_eq!(
        bench.outcome().outcome,
        Outcome::Refused("plan refused: no arc clears the patient".into())
    );
    assert!(bench.commands().is_empty());
}

#[test]
fn an_approval_the_ambulance_refuses_is_refused_with_its_reason() {
    let mut bench = Bench::ready(FlowConfig::default());
    let (plan_id, hash) = bench.held("FAST RUQ");
    let seq = bench
        .flow
        .approve(
            bench.now,
            plan_id,
            hash,
            Approver::Operator("alice".into()),
            &mut bench.session,
        )
        .expect("approvable");
    bench.pump();
    bench.nack(seq, NackReason::ApprovalReplayed);
    assert_eq!(
        bench.outcome().outcome,
        Outcome::Refused("the ambulance refused the approval: approval already used".into())
    );
}

#[test]
fn an_approval_expired_on_arrival_is_refused_with_the_expiry() {
    let mut bench = Bench::ready(FlowConfig::default());
    let (plan_id, hash) = bench.held("FAST RUQ");
    let seq = bench
        .flow
        .approve(
            bench.now,
            plan_id,
            hash,
            Approver::Operator("alice".into()),
            &mut bench.session,
        )
        .expect("approvable");
    bench.pump();
    let expires_at_us = bench.approvals()[0].expires_at_us;
    bench.advance(Duration::from_millis(40));
    let reason = NackReason::ApprovalExpired {
        expires_at_us,
        now_us: expires_at_us + 1,
    };
    bench.nack(seq, reason.clone());
    let outcome = bench.outcome();
    assert_eq!(
        outcome.outcome,
        Outcome::Refused(format!("the ambulance refused the approval: {reason}"))
    );
    assert_eq!(outcome.approver, Some(Approver::Operator("alice".into())));
}

#[test]
fn only_the_plan_held_with_the_hash_shown_is_approvable() {
    let mut bench = Bench::ready(FlowConfig::default());
    let plan_id = bench.choose("FAST RUQ");
    let alice = || Approver::Operator("alice".into());
    assert_eq!(
        bench.flow.approve(
            bench.now,
            plan_id,
            PlanHash([0; 32]),
            alice(),
            &mut bench.session
        ),
        Err(FlowError::NotHeld(plan_id)),
        "still being planned"
    );
    let hash = bench.planned(plan_id);
    assert_eq!(
        bench
            .flow
            .approve(bench.now, plan_id, hash, alice(), &mut bench.session),
        Err(FlowError::NotHeld(plan_id)),
        "proposed, not yet held"
    );
    bench.ack(bench.seq_of("plan"));
    let mut other = hash;
    other.0[0] ^= 1;
    assert_eq!(
        bench
            .flow
            .approve(bench.now, plan_id, other, alice(), &mut bench.session),
        Err(FlowError::HashMismatch(plan_id))
    );
    assert_eq!(
        bench
            .flow
            .approve(bench.now, PlanId(99), hash, alice(), &mut bench.session),
        Err(FlowError::NotHeld(PlanId(99)))
    );
    bench.pump();
    assert!(
        bench.approvals().is_empty(),
        "nothing refused reached the wire"
    );
    assert!(bench.flow.stage().is_held(), "still approvable");
}

#[test]
fn a_held_plan_is_never_approved_without_an_operator_act() {
    let mut bench = Bench::ready(FlowConfig::default());
    let (plan_id, _) = bench.held("FAST RUQ");
    for _ in 0..60 {
        bench.advance(Duration::from_secs(1));
        bench.status(RobotMode::Idle, Some(plan_id), None);
    }
    assert!(bench.approvals().is_empty());
    assert!(bench.flow.stage().is_held());
    assert_eq!(
        bench.flow.poll_timeout(),
        None,
        "the operator takes their time"
    );
}

#[test]
fn the_autopilot_approves_only_where_allowed_and_is_recorded_as_the_autopilot() {
    let mut bench = Bench::ready(FlowConfig::window());
    let (plan_id, hash) = bench.held("FAST RUQ");
    assert_eq!(
        bench.flow.approve(
            bench.now,
            plan_id,
            hash,
            Approver::Autopilot("alice".into()),
            &mut bench.session
        ),
        Err(FlowError::AutopilotNotAllowed)
    );
    assert_eq!(
        bench.flow.approve_fit(&Approver::Autopilot("alice".into())),
        Err(FlowError::AutopilotNotAllowed)
    );
    bench.pump();
    assert!(bench.approvals().is_empty());

    let mut bench = Bench::ready(FlowConfig::unattended(Duration::from_secs(1)));
    let (plan_id, hash) = bench.held("FAST RUQ");
    let autopilot = Approver::Autopilot("alice".into());
    let seq = bench
        .flow
        .approve(
            bench.now,
            plan_id,
            hash,
            autopilot.clone(),
            &mut bench.session,
        )
        .expect("the autopilot may approve on a simulated ambulance");
    bench.pump();
    assert_eq!(bench.approvals()[0].operator, "alice (autopilot)");
    assert!(bench.outputs.contains(&FlowOutput::Approved {
        plan_id,
        approver: autopilot.clone()
    }));
    assert!(bench.logged("approved by alice (autopilot)"));
    bench.ack(seq);
    bench.status(RobotMode::Contact, None, Some(plan_id));
    bench.advance(Duration::from_millis(1_100));
    bench.ack(bench.seq_of("mode_request"));
    bench.status(RobotMode::Holding, None, None);
    let outcome = bench.outcome();
    assert_eq!(outcome.outcome, Outcome::Reached);
    assert_eq!(outcome.approver, Some(autopilot));
}

#[test]
fn a_held_plan_the_ambulance_stops_naming_is_void() {
    let mut bench = Bench::ready(FlowConfig::default());
    let (plan_id, hash) = bench.held("FAST RUQ");
    bench.advance(TICK);
    bench.status(RobotMode::Holding, None, None);
    assert_eq!(
        failed(bench.outcome()),
        "voided by the ambulance: it no longer holds the plan for approval"
    );
    assert_eq!(
        bench.flow.approve(
            bench.now,
            plan_id,
            hash,
            Approver::Operator("alice".into()),
            &mut bench.session
        ),
        Err(FlowError::NotHeld(plan_id))
    );
    assert!(bench.approvals().is_empty());
}
