//! The operator's stops at each stage: abort, discard, emergency stop.

use teleecho_protocol::{CommandBody, NackReason, RobotMode};

use super::{Bench, TICK, failed, plan};
use crate::flow::{Approver, FlowConfig, FlowError, FlowOutput, Outcome, PlanFate, Stage};

fn abort(bench: &mut Bench) -> u64 {
    let seq = bench
        .flow
        .abort(bench.now, &mut bench.session)
        .expect("an abort is always sent");
    bench.pump();
    seq
}

fn aborted() -> Outcome {
    Outcome::Aborted("aborted by the operator".into())
}

fn proposals(bench: &Bench) -> usize {
    bench
        .commands()
        .iter()
        .filter(|c| matches!(c.body, CommandBody::Plan(_)))
        .count()
}

#[test]
fn an_abort_while_planning_drops_the_late_plan_which_is_never_proposed() {
    let mut bench = Bench::ready(FlowConfig::default());
    let plan_id = bench.choose("FAST RUQ");
    abort(&mut bench);
    assert_eq!(bench.outcome().outcome, aborted());
    let fate = bench
        .flow
        .planned(bench.now, plan_id, Ok(plan(plan_id)), &mut bench.session);
    bench.pump();
    assert_eq!(fate, PlanFate::Dropped);
    assert_eq!(proposals(&bench), 0);
    assert_eq!(bench.outcomes().len(), 1, "one outcome per target");

    // The next target's plan is a new one; the old result stays stale for it too.
    let next = bench.choose("FAST LUQ");
    assert_ne!(next, plan_id);
    let fate = bench
        .flow
        .planned(bench.now, plan_id, Ok(plan(plan_id)), &mut bench.session);
    assert_eq!(fate, PlanFate::Dropped);
    assert!(matches!(bench.flow.stage(), Stage::Planning { plan_id, .. } if *plan_id == next));
}

#[test]
fn an_abort_while_held_voids_the_plan_and_nothing_is_approvable() {
    let mut bench = Bench::ready(FlowConfig::default());
    let (plan_id, hash) = bench.held("FAST RUQ");
    abort(&mut bench);
    assert!(matches!(
        bench.last_command().body,
        CommandBody::Abort(ref a) if a.plan_id == Some(plan_id)
    ));
    assert_eq!(bench.outcome().outcome, aborted());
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
    // The ambulance's answers and statuses after the abort change nothing.
    bench.ack(bench.seq_of("abort"));
    bench.status(RobotMode::Holding, None, None);
    assert!(bench.approvals().is_empty());
    assert_eq!(bench.outcomes().len(), 1);
}

#[test]
fn a_discarded_plan_is_aborted_and_the_ambulance_told() {
    let mut bench = Bench::ready(FlowConfig::default());
    bench.held("FAST RUQ");
    bench.flow.discard(&mut bench.session).expect("held");
    bench.pump();
    assert!(matches!(bench.last_command().body, CommandBody::Abort(_)));
    assert_eq!(
        bench.outcome().outcome,
        Outcome::Aborted("discarded by the operator".into())
    );
    assert_eq!(
        bench.flow.discard(&mut bench.session),
        Err(FlowError::NothingToDiscard)
    );
}

#[test]
fn an_abort_while_moving_is_followed_to_rest_and_reported_aborted() {
    let mut bench = Bench::ready(FlowConfig::default());
    let plan_id = bench.running("FAST RUQ");
    let seq = abort(&mut bench);
    assert!(bench.flow.stage().is_running(), "followed to rest");
    // Still moving when the abort arrives: the status before its Ack does not count.
    bench.status(RobotMode::Idle, None, Some(plan_id));
    assert!(bench.outcomes().is_empty());
    bench.ack(seq);
    bench.status(RobotMode::Holding, None, None);
    let outcome = bench.outcome();
    assert_eq!(outcome.outcome, aborted());
    assert!(!outcome.contact);
    assert!(
        !bench
            .commands()
            .iter()
            .any(|c| matches!(c.body, CommandBody::ModeRequest(_))),
        "an abort is not followed by the flow's own retraction"
    );
}

#[test]
fn an_abort_in_contact_is_reported_aborted_with_the_contact_and_its_forces() {
    let mut bench = Bench::ready(FlowConfig::default());
    let plan_id = bench.running("FAST RUQ");
    bench.status(RobotMode::Contact, None, Some(plan_id));
    bench.wrench(5.1);
    let seq = abort(&mut bench);
    bench.wrench(7.0);
    bench.ack(seq);
    bench.status(RobotMode::Retracting, None, None);
    bench.status(RobotMode::Holding, None, None);
    let outcome = bench.outcome();
    assert_eq!(outcome.outcome, aborted());
    assert!(outcome.contact);
    assert_eq!(outcome.forces_n, vec![5.1]);
}

#[test]
fn an_abort_while_the_approval_is_in_flight_follows_the_plan_if_it_starts() {
    let mut bench = Bench::ready(FlowConfig::default());
    let (plan_id, hash) = bench.held("FAST RUQ");
    let approval = bench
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
    let seq = abort(&mut bench);
    bench.ack(approval);
    assert!(
        bench.flow.stage().is_running(),
        "the plan started before the abort arrived"
    );
    bench.status(RobotMode::Moving, None, Some(plan_id));
    bench.ack(seq);
    bench.status(RobotMode::Holding, None, None);
    assert_eq!(bench.outcome().outcome, aborted());

    // Refused instead: nothing ran, as the operator asked.
    let mut bench = Bench::ready(FlowConfig::default());
    let (plan_id, hash) = bench.held("FAST RUQ");
    let approval = bench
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
    abort(&mut bench);
    bench.nack(approval, NackReason::UnknownPlan { plan_id });
    assert_eq!(bench.outcome().outcome, aborted());
}

#[test]
fn an_emergency_stop_voids_everything_in_flight() {
    // A plan being made: dropped.
    let mut bench = Bench::ready(FlowConfig::default());
    let plan_id = bench.choose("FAST RUQ");
    bench
        .flow
        .estop(bench.now, "operator key", &mut bench.session)
        .expect("sent");
    bench.pump();
    assert!(matches!(bench.last_command().body, CommandBody::EStop(_)));
    assert_eq!(
        bench.outcome().outcome,
        Outcome::Aborted("emergency stop".into())
    );
    assert_eq!(
        bench
            .flow
            .planned(bench.now, plan_id, Ok(plan(plan_id)), &mut bench.session),
        PlanFate::Dropped
    );
    // Latched on the ambulance: no new plan until it is released.
    bench.status(RobotMode::EStop, None, None);
    assert_eq!(
        bench.flow.choose("FAST LUQ", &bench.session),
        Err(FlowError::EStopLatched)
    );
    bench.status(RobotMode::Holding, None, None);
    bench.choose("FAST LUQ");

    // A running plan: followed to the stop, and failed.
    let mut bench = Bench::ready(FlowConfig::default());
    let plan_id = bench.running("FAST RUQ");
    bench.status(RobotMode::Contact, None, Some(plan_id));
    let seq = bench
        .flow
        .estop(bench.now, "operator key", &mut bench.session)
        .expect("sent");
    bench.pump();
    bench.ack(seq);
    bench.status(RobotMode::EStop, None, None);
    let outcome = bench.outcome();
    assert_eq!(failed(outcome), "emergency stop");
    assert!(outcome.contact);
    assert!(
        !bench
            .commands()
            .iter()
            .any(|c| matches!(c.body, CommandBody::ModeRequest(_))),
        "nothing is asked of an e-stopped arm"
    );
}

#[test]
fn the_ambulances_own_emergency_stop_voids_a_held_plan_and_ends_a_running_one() {
    let mut bench = Bench::ready(FlowConfig::default());
    let (plan_id, hash) = bench.held("FAST RUQ");
    bench.advance(TICK);
    bench.status(RobotMode::EStop, None, None);
    assert_eq!(
        bench.outcome().outcome,
        Outcome::Aborted("emergency stop latched on the ambulance".into())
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

    // Unattended, the flow's retraction is refused (e-stop latched): the arm stands still.
    let mut bench = Bench::ready(FlowConfig::default());
    let plan_id = bench.running("FAST RUQ");
    bench.status(RobotMode::Contact, None, Some(plan_id));
    bench.fault(
        teleecho_protocol::FaultCode::EStop,
        "ambulance emergency stop: button",
    );
    bench.status(RobotMode::EStop, None, None);
    assert!(bench.outputs.contains(&FlowOutput::RetractRequested {
        plan_id,
        automatic: true
    }));
    bench.nack(bench.seq_of("mode_request"), NackReason::EStopLatched);
    let outcome = bench.outcome();
    assert!(failed(outcome).contains("EStop"), "{outcome:?}");
    assert_eq!(outcome.plan_id, plan_id);
}
