//! When a goal may be chosen, and the registration it depends on.

use teleecho_protocol::{Message, RobotMode};

use super::{Bench, plan, quality, robot_state};
use crate::flow::{Approver, ExamFlow, FlowConfig, FlowError, Outcome, PlanFate};
use crate::{MasterConfig, MasterSession};

fn alice() -> Approver {
    Approver::Operator("alice".into())
}

#[test]
fn no_plan_without_a_session_an_approved_fit_or_the_arms_state() {
    let now = super::origin();
    let session = MasterSession::new(MasterConfig::default(), now, now);
    let mut flow = ExamFlow::new(FlowConfig::default());
    assert_eq!(
        flow.choose("FAST RUQ", &session),
        Err(FlowError::NotConnected)
    );

    let mut bench = Bench::connected(FlowConfig::default());
    assert_eq!(bench.flow.approve_fit(&alice()), Err(FlowError::NoFit));
    assert_eq!(
        bench.flow.choose("FAST RUQ", &bench.session),
        Err(FlowError::FitNotApproved)
    );
    bench.flow.fit_updated(&quality(false));
    assert_eq!(
        bench.flow.approve_fit(&alice()),
        Err(FlowError::FitNotTrustworthy)
    );
    bench.flow.fit_updated(&quality(true));
    assert_eq!(
        bench.flow.choose("FAST RUQ", &bench.session),
        Err(FlowError::FitNotApproved),
        "trustworthy is not approved"
    );
    bench.flow.approve_fit(&alice()).expect("trustworthy");
    bench.pump();
    assert!(bench.logged("registration approved (alice)"));
    assert_eq!(
        bench.flow.choose("FAST RUQ", &bench.session),
        Err(FlowError::NoRobotState)
    );
    bench.receive(Message::RobotState(robot_state(RobotMode::Idle)));
    let ticket = bench
        .flow
        .choose("FAST RUQ", &bench.session)
        .expect("ready");
    assert_eq!(ticket.state, robot_state(RobotMode::Idle));
    assert_eq!(
        bench.flow.choose("FAST LUQ", &bench.session),
        Err(FlowError::Busy(ticket.plan_id)),
        "one target at a time"
    );
}

#[test]
fn a_fit_that_stops_being_trustworthy_must_be_approved_again() {
    let mut bench = Bench::ready(FlowConfig::default());
    bench.flow.fit_updated(&quality(true));
    assert!(bench.flow.fit_approved(), "a trustworthy update keeps it");
    let mut bad = quality(false);
    bad.reason = Some(crate::fit::Untrustworthy::TooFewInliers {
        share: 0.2,
        needed: 0.5,
    });
    bench.flow.fit_updated(&bad);
    bench.pump();
    assert!(!bench.flow.fit_approved());
    assert!(bench.logged("the registration must be approved again"));
    assert_eq!(
        bench.flow.choose("FAST RUQ", &bench.session),
        Err(FlowError::FitNotTrustworthy)
    );
    bench.flow.fit_updated(&quality(true));
    assert_eq!(
        bench.flow.choose("FAST RUQ", &bench.session),
        Err(FlowError::FitNotApproved),
        "trustworthy again, but not approved again"
    );
}

#[test]
fn a_refit_drops_the_plan_being_made() {
    let mut bench = Bench::ready(FlowConfig::default());
    let plan_id = bench.choose("FAST RUQ");
    bench.flow.refit();
    bench.pump();
    assert_eq!(
        bench.outcome().outcome,
        Outcome::Aborted("the fit was restarted".into())
    );
    let fate = bench
        .flow
        .planned(bench.now, plan_id, Ok(plan(plan_id)), &mut bench.session);
    assert_eq!(fate, PlanFate::Dropped);
    assert!(bench.commands().is_empty());
    assert!(!bench.flow.fit_approved());
}

#[test]
fn a_plan_carrying_another_id_is_not_proposed() {
    let mut bench = Bench::ready(FlowConfig::default());
    let plan_id = bench.choose("FAST RUQ");
    let other = teleecho_protocol::PlanId(plan_id.0 + 7);
    let fate = bench
        .flow
        .planned(bench.now, plan_id, Ok(plan(other)), &mut bench.session);
    bench.pump();
    assert_eq!(fate, PlanFate::Ended);
    assert!(matches!(bench.outcome().outcome, Outcome::Failed(_)));
    assert!(bench.commands().is_empty());
}

#[test]
fn without_a_required_registration_only_the_session_and_the_arms_state_are_needed() {
    let config = FlowConfig {
        require_registration: false,
        ..FlowConfig::unattended(std::time::Duration::from_secs(1))
    };
    let mut bench = Bench::connected(config);
    assert_eq!(
        bench.flow.choose("xiphoid", &bench.session),
        Err(FlowError::NoRobotState)
    );
    bench.receive(Message::RobotState(robot_state(RobotMode::Idle)));
    bench.choose("xiphoid");
    assert!(!bench.flow.fit_approved(), "nothing was registered");
}
