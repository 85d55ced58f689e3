//! [`Rig`]: the robot loop's controller driving the simulated arm against a simulated
//! patient, on virtual time at 1 kHz. A second of motion costs a few milliseconds and
//! every run is the same; ground truth (the real contact force) is recorded every tick.

use std::sync::Arc;

use nalgebra::{Isometry3, Point3, Vector3};
use teleecho_protocol::{Plan, PlanHash, RobotMode};
use teleecho_robot_model::Arm;
use teleecho_slave_core::robot::surface::SurfaceView;
use teleecho_slave_core::robot::{Controller, ControllerConfig, ControllerEvent, RobotDriver};
use teleecho_slave_core::{ApprovedPlan, ExecRequest};
use teleecho_slave_sim::demo_plan::landing_plan;
use teleecho_slave_sim::{SimRobot, SimRobotConfig, Skin};

/// One tick of ground truth and controller state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceRow {
    /// Virtual time, seconds.
    pub t_s: f64,
    /// True force along the probe axis (pressing positive), newtons.
    pub true_axial_n: f64,
    /// True force norm, newtons.
    pub true_total_n: f64,
    /// The controller's tared, filtered axial force.
    pub sensed_axial_n: f64,
    /// The controller's mode after the tick.
    pub mode: RobotMode,
    /// True probe tip position, robot base frame.
    pub tip_m: Vector3<f64>,
}

/// The controller, the simulated arm and a patient on one virtual clock.
pub struct Rig {
    /// The simulated arm.
    pub robot: SimRobot,
    /// The controller under test.
    pub controller: Controller,
    /// The slave's own view of the patient (what the controller checks clearance against).
    pub view: Arc<SurfaceView>,
    /// Virtual time, seconds.
    pub now_s: f64,
    /// Every controller event with its time.
    pub events: Vec<(f64, ControllerEvent)>,
    /// Ground truth per tick.
    pub trace: Vec<TraceRow>,
    /// Whether the network side feeds the watchdog (a live console).
    pub link_alive: bool,
    /// Ticks the controller skips (dropped control ticks); the arm keeps integrating.
    pub skip_ticks: u32,
}

impl Rig {
    /// A rig with the arm at home in front of `skin`, the controller seeing `view`.
    pub fn new(skin: Arc<dyn Skin>, view: SurfaceView, config: ControllerConfig) -> Rig {
        let mut robot = SimRobot::new(SimRobotConfig::default());
        robot.set_skin(skin);
        Rig::with_robot(robot, view, config)
    }

    /// A rig for a simulated ambulance: its arm (with the patient as skin) and its view,
    /// the controller at its defaults.
    pub fn from_world(world: teleecho_slave_sim::World) -> Rig {
        Rig::with_robot(world.robot, world.view, ControllerConfig::default())
    }

    /// The default simulated ambulance: the average adult breathing, the arm at home.
    pub fn default_world() -> Rig {
        let options = teleecho_slave_sim::WorldOptions::default();
        Rig::from_world(teleecho_slave_sim::World::build(&options).expect("default world"))
    }

    /// A rig driving `robot` with a controller that sees `view`.
    pub fn with_robot(robot: SimRobot, view: SurfaceView, config: ControllerConfig) -> Rig {
        let view = Arc::new(view);
        let mut controller = Controller::new(config, controller_arm(&robot));
        controller.set_surface(Arc::clone(&view));
        let mut rig = Rig {
            robot,
            controller,
            view,
            now_s: 0.0,
            events: Vec::new(),
            trace: Vec::new(),
            link_alive: true,
            skip_ticks: 0,
        };
        rig.tick();
        rig
    }

    /// One 1 ms tick.
    pub fn tick(&mut self) {
        if self.link_alive {
            self.controller.link_alive(self.now_s);
        }
        if self.skip_ticks > 0 {
            self.skip_ticks -= 1;
            self.robot.advance();
        } else {
            let reading = self.robot.read().expect("the simulator always reads");
            let command = self.controller.step(self.now_s, &reading);
            // A refusal (unreachable pose) leaves the arm stopped; the controller sees it.
            let _ = self.robot.command(&command);
        }
        while let Some(event) = self.controller.poll_event() {
            self.events.push((self.now_s, event));
        }
        let truth = self.robot.true_force_n();
        self.trace.push(TraceRow {
            t_s: self.now_s,
            true_axial_n: self.robot.true_axial_force_n(),
            true_total_n: truth.norm(),
            sensed_axial_n: self.controller.status().axial_force_n,
            mode: self.controller.mode(),
            tip_m: self.robot.robot_base_from_probe_tip().translation.vector,
        });
        self.now_s += 0.001;
    }

    /// Runs for `seconds` of virtual time.
    pub fn run_for(&mut self, seconds: f64) {
        let ticks = (seconds * 1000.0).round() as u64;
        for _ in 0..ticks {
            self.tick();
        }
    }

    /// Runs until `done` holds (checked after each tick), at most `limit_s`. Returns the
    /// time it held, or `None`.
    pub fn run_until(&mut self, limit_s: f64, mut done: impl FnMut(&Rig) -> bool) -> Option<f64> {
        let until = self.now_s + limit_s;
        while self.now_s < until {
            self.tick();
            if done(self) {
                return Some(self.now_s);
            }
        }
        None
    }

    /// Hands the controller a request now.
    pub fn request(&mut self, request: ExecRequest) {
        self.controller.handle(self.now_s, request);
    }

    /// Hands the controller a plan as if the supervisor had approved it.
    pub fn run_plan(&mut self, plan: Plan) {
        let hash = PlanHash::of(&plan).expect("plan hashes");
        self.request(ExecRequest::RunPlan(ApprovedPlan {
            plan,
            hash,
            operator: "test".into(),
            console: "console-sim".into(),
        }));
    }

    /// The highest true force norm seen so far, newtons.
    pub fn peak_force_n(&self) -> f64 {
        self.trace
            .iter()
            .map(|r| r.true_total_n)
            .fold(0.0, f64::max)
    }

    /// When the controller first entered `mode`.
    pub fn first_time_in(&self, mode: RobotMode) -> Option<f64> {
        self.trace.iter().find(|r| r.mode == mode).map(|r| r.t_s)
    }

    /// Every fault event so far.
    pub fn faults(&self) -> Vec<(teleecho_protocol::FaultCode, String)> {
        self.events
            .iter()
            .filter_map(|(_, e)| match e {
                ControllerEvent::Fault { code, detail } => Some((*code, detail.clone())),
                _ => None,
            })
            .collect()
    }

    /// The controller's latest face-imbalance torque about the probe's y axis, N m.
    pub fn controller_torque_y(&self) -> f64 {
        self.controller.status().torque_y_n_m
    }

    /// The probe tip pose now (ground truth).
    pub fn tip(&self) -> Isometry3<f64> {
        self.robot.robot_base_from_probe_tip()
    }

    /// A landing plan to the skin point under bed-frame `(x, y)`; see [`landing_plan`].
    pub fn plan_to(&self, id: u64, x_m: f64, y_m: f64, force_n: f64) -> Plan {
        self.try_plan_to(id, x_m, y_m, force_n)
            .expect("a reachable landing")
    }

    /// A landing plan to the skin point under bed-frame `(x, y)`, or why there is none.
    pub fn try_plan_to(
        &self,
        id: u64,
        x_m: f64,
        y_m: f64,
        force_n: f64,
    ) -> Result<Plan, teleecho_slave_sim::demo_plan::DemoPlanError> {
        landing_plan(
            id,
            &self.view,
            &controller_arm(&self.robot),
            &self.robot.arm_sample(),
            Point3::new(x_m, y_m, 0.0),
            force_n,
            &self.controller.config().limits,
        )
    }
}

/// The arm model the controller uses: the simulator's tool with the controller's margin.
pub fn controller_arm(robot: &SimRobot) -> Arm {
    let mut arm = *robot.arm();
    arm.joint_margin_rad = teleecho_robot_model::DEFAULT_JOINT_MARGIN_RAD;
    arm
}

/// A [`Rig`] behind the real session stack: the console's [`MasterSession`] and the
/// ambulance's [`SlaveCore`] on a simulated link, the supervisor's requests handed to the
/// controller and its events back, all on one virtual clock at 1 kHz.
///
/// [`MasterSession`]: teleecho_master_core::MasterSession
/// [`SlaveCore`]: teleecho_slave_core::SlaveCore
pub struct LinkedRig {
    /// The session stack.
    pub link: crate::sim::SimLink,
    /// The robot side.
    pub rig: Rig,
    /// How long the controller's events take to reach the ambulance core, seconds (0:
    /// within the tick). The agent's core task reads them from a queue when it gets to
    /// it, while requests reach the loop within a tick: with a lag, a report made before
    /// the loop handled a request can reach the core after the request went out.
    pub report_lag_s: f64,
    forwarded: usize,
    /// How many of the rig's events the core has been given.
    reported: usize,
    offset_s: f64,
}

impl LinkedRig {
    /// A connected console and ambulance with the rig's robot behind the supervisor.
    pub fn new(rig: Rig) -> LinkedRig {
        LinkedRig::with_link(rig, crate::sim::SimLink::connected())
    }

    /// The rig behind an already connected `link`.
    pub fn with_link(rig: Rig, link: crate::sim::SimLink) -> LinkedRig {
        let offset_s = link.elapsed().as_secs_f64() - rig.now_s;
        let reported = rig.events.len();
        let mut linked = LinkedRig {
            link,
            rig,
            report_lag_s: 0.0,
            forwarded: 0,
            reported,
            offset_s,
        };
        linked.tick();
        linked
    }

    /// Link time corresponding to the rig's clock.
    fn instant(&self, t_s: f64) -> std::time::Instant {
        self.link.start + std::time::Duration::from_secs_f64((t_s + self.offset_s).max(0.0))
    }

    /// One 1 ms tick of everything.
    pub fn tick(&mut self) {
        let now = self.instant(self.rig.now_s);
        self.link.run_until(now);
        self.link.pump_now();
        while let Some((_, request)) = self.link.exec.get(self.forwarded).cloned() {
            self.forwarded += 1;
            self.rig.request(request);
        }
        self.rig.link_alive = self.link.slave.commander_alive();
        let tick_s = self.rig.now_s;
        self.rig.tick();
        // Half a tick of slack: event times are sums of 1 ms steps.
        while let Some((at_s, event)) = self.rig.events.get(self.reported)
            && *at_s + self.report_lag_s <= tick_s + 0.0005
        {
            self.reported += 1;
            self.link.slave.on_controller_event(now, event);
        }
        {
            let sample = self.rig.robot.arm_sample();
            self.link
                .slave
                .set_robot_view(teleecho_slave_core::robot::RobotView {
                    arm: controller_arm(&self.rig.robot),
                    limits: self.rig.controller.config().limits.clone(),
                    sample,
                    surface: Some(Arc::clone(&self.rig.view)),
                });
        }
    }

    /// Runs for `seconds`.
    pub fn run_for(&mut self, seconds: f64) {
        for _ in 0..(seconds * 1000.0).round() as u64 {
            self.tick();
        }
    }

    /// Runs until `done`, at most `limit_s`; the time it held.
    pub fn run_until(
        &mut self,
        limit_s: f64,
        mut done: impl FnMut(&LinkedRig) -> bool,
    ) -> Option<f64> {
        let until = self.rig.now_s + limit_s;
        while self.rig.now_s < until {
            self.tick();
            if done(self) {
                return Some(self.rig.now_s);
            }
        }
        None
    }
}
