//! [`SimRobot`]: a 7-DoF arm under Cartesian impedance control with a probe on a 6-axis
//! F/T sensor, pressing on simulated tissue, behind the same [`RobotDriver`] trait a real
//! arm's driver implements.
//!
//! The probe tip moves as a mass on the impedance spring the controller commands (with
//! critical damping and bounded acceleration, integrated at 1 kHz in sub-steps), against
//! the tissue's contact force and any injected obstacle. Joint angles follow by damped
//! least-squares inverse kinematics warm-started from the previous tick, so joint limits
//! and unreachable poses behave as on the real arm: the arm stops and refuses.

use std::sync::Arc;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};
use teleecho_robot_model::{Arm, default_probe_tool};
use teleecho_slave_core::robot::{
    ArmSample, CartesianCommand, DriverError, JOINTS, RobotDriver, RobotReading, Stiffness,
    WrenchReading,
};

use crate::faults::{FaultState, SimFault};
use crate::tissue::{Skin, TissueModel};

/// Sub-steps per control period: the stiffest contact (25 N/mm on 3 kg) rings at ~15 Hz,
/// far below the 4 kHz integration rate.
const SUBSTEPS: u32 = 4;

/// How close to a data-sheet limit the simulated arm's joints may go, radians: its own
/// software limit, inside which the controller keeps a wider margin.
const SIM_JOINT_MARGIN_RAD: f64 = 0.5 * std::f64::consts::PI / 180.0;

/// The simulator's physical constants.
#[derive(Debug, Clone, PartialEq)]
pub struct SimRobotConfig {
    /// Control period, seconds.
    pub period_s: f64,
    /// Effective Cartesian mass at the probe tip, kilograms.
    pub mass_kg: f64,
    /// Damping ratio of the impedance (KUKA's default is 0.7; 1.0 is critical).
    pub damping_ratio: f64,
    /// Largest acceleration the arm produces, m/s^2.
    pub max_accel_m_per_s2: f64,
    /// Time constant of orientation tracking, seconds.
    pub rotation_time_constant_s: f64,
    /// Where the robot base stands in the bed frame.
    pub bed_from_robot_base: Isometry3<f64>,
    /// Tool transform.
    pub flange_from_probe_tip: Isometry3<f64>,
    /// Home joint angles, radians.
    pub home_rad: [f64; JOINTS],
    /// F/T force noise (standard deviation per axis), newtons.
    pub ft_noise_n: f64,
    /// F/T torque noise, N m.
    pub ft_torque_noise_n_m: f64,
    /// F/T bias, newtons (a real sensor's zero drifts; the controller tares it).
    pub ft_bias_n: Vector3<f64>,
    /// Tissue constants.
    pub tissue: TissueModel,
    /// Half the length of the probe face along its x axis (the transducer array), metres.
    pub probe_half_width_m: f64,
    /// Seed for the sensor noise.
    pub seed: u64,
}

/// The robot base stands on a cart at the patient's right, its mounting flange over the
/// bed's edge (0.45 m from the centre line) beside the lower chest and 0.1 m above the bed
/// top, its x axis turned 24 degrees headwards from straight across the bed so it faces the
/// torso centre (bed (0, 0.2)), the probe mounted turned half a turn on the flange
/// ([`probe_tool_for`]). `master/app/examples/reach_scan.rs` chose it: the iiwa
/// reaches 35 of the 13 exam targets on 5 bodies (65) from home along the planner's path,
/// against 32 from the former cart 0.55 m to the patient's left and 0.1 m below the bed
/// top; the cart 0.1 m higher or lower still reaches 35, 0.1 m further out or 0.15 m
/// footwards 33, 0.15 m headwards 30; the arm at home hides about 6 % of the torso from
/// `cam0` (on the same side) and nothing from `cam1`. (Placements reaching 36-38 hide a
/// fifth or more of `cam0`'s view, or leave joint 2 within 15 degrees of its limit at
/// some landing and fall to 24 targets with the cart 0.1 m further out.)
pub fn default_bed_from_robot_base() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(-0.45, 0.0, 0.1),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 24f64.to_radians()),
    )
}

/// Home: the probe tip 0.35 m above the bed centre, pointing straight down with the
/// transducer array across the bed towards the patient's left (the protocol's default
/// orientation; the probe is mounted for it, [`probe_tool_for`]); the lowest link (the
/// shoulder) 0.44 m above the bed top, the elbow (A4) 16 degrees inside its limit, every
/// other joint more than 55.
pub const HOME_RAD: [f64; JOINTS] = [-0.419, 0.250, 0.0, -1.821, 0.0, 1.071, 0.0];

/// The probe's mounting on the flange for a robot standing at `bed_from_robot_base`: the
/// default linear probe ([`default_probe_tool`]), turned half a turn about the flange axis
/// when the base faces the patient's left (bed +x), i.e. stands at their right. The
/// protocol's default probe orientation has the array along the patient's left; with the
/// arm in its usual elbow-up posture and joint 7 mid-range the array points back at the
/// base, so a robot at the patient's right would otherwise need a half turn of joint 7
/// (limit ±175°) at every landing.
pub fn probe_tool_for(bed_from_robot_base: &Isometry3<f64>) -> Isometry3<f64> {
    let base_x_in_bed = bed_from_robot_base.rotation * Vector3::x();
    if base_x_in_bed.x > 0.0 {
        default_probe_tool()
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    } else {
        default_probe_tool()
    }
}

impl Default for SimRobotConfig {
    fn default() -> Self {
        SimRobotConfig {
            period_s: 0.001,
            mass_kg: 3.0,
            damping_ratio: 1.0,
            max_accel_m_per_s2: 5.0,
            rotation_time_constant_s: 0.03,
            bed_from_robot_base: default_bed_from_robot_base(),
            flange_from_probe_tip: probe_tool_for(&default_bed_from_robot_base()),
            home_rad: HOME_RAD,
            ft_noise_n: 0.03,
            ft_torque_noise_n_m: 0.002,
            ft_bias_n: Vector3::new(0.12, -0.08, 0.2),
            tissue: TissueModel::default(),
            probe_half_width_m: 0.02,
            seed: 7,
        }
    }
}

/// An obstacle the cameras did not see: a stiff sphere in the robot base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacle {
    /// Centre, robot base frame, metres.
    pub centre_m: Vector3<f64>,
    /// Radius, metres.
    pub radius_m: f64,
    /// Stiffness, N/m.
    pub stiffness_n_per_m: f64,
}

/// The simulated arm. See the module docs.
pub struct SimRobot {
    config: SimRobotConfig,
    arm: Arm,
    skin: Option<Arc<dyn Skin>>,
    obstacle: Option<Obstacle>,
    t_s: f64,
    q_rad: [f64; JOINTS],
    q_velocity_rad_per_s: [f64; JOINTS],
    position_m: Vector3<f64>,
    velocity_m_per_s: Vector3<f64>,
    rotation: UnitQuaternion<f64>,
    command: Option<CartesianCommand>,
    contact_force_n: Vector3<f64>,
    contact_torque_n_m: Vector3<f64>,
    faults: FaultState,
    noise: Option<Normal<f64>>,
    torque_noise: Option<Normal<f64>>,
    rng: StdRng,
    refused: Option<String>,
}

impl std::fmt::Debug for SimRobot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimRobot")
            .field("t_s", &self.t_s)
            .field("position_m", &self.position_m)
            .field("q_rad", &self.q_rad)
            .finish_non_exhaustive()
    }
}

impl SimRobot {
    /// The arm at its home configuration, at rest, with no patient.
    pub fn new(config: SimRobotConfig) -> SimRobot {
        // The real arm stops at its data-sheet limits, not at the controller's margin.
        let mut arm = Arm::iiwa7(config.flange_from_probe_tip);
        arm.joint_margin_rad = SIM_JOINT_MARGIN_RAD;
        let q_rad = config.home_rad;
        let tip = arm.robot_base_from_probe_tip(&q_rad);
        // A non-finite noise setting means no noise rather than a panic.
        let noise = Normal::new(0.0, config.ft_noise_n.max(0.0)).ok();
        let torque_noise = Normal::new(0.0, config.ft_torque_noise_n_m.max(0.0)).ok();
        let rng = StdRng::seed_from_u64(config.seed);
        SimRobot {
            arm,
            skin: None,
            obstacle: None,
            t_s: 0.0,
            q_rad,
            q_velocity_rad_per_s: [0.0; JOINTS],
            position_m: tip.translation.vector,
            velocity_m_per_s: Vector3::zeros(),
            rotation: tip.rotation,
            command: None,
            contact_force_n: Vector3::zeros(),
            contact_torque_n_m: Vector3::zeros(),
            faults: FaultState::default(),
            noise,
            torque_noise,
            rng,
            refused: None,
            config,
        }
    }

    /// Puts a patient (or any skin) in front of the arm.
    pub fn set_skin(&mut self, skin: Arc<dyn Skin>) {
        self.skin = Some(skin);
    }

    /// Places an obstacle (or removes it with `None`).
    pub fn set_obstacle(&mut self, obstacle: Option<Obstacle>) {
        self.obstacle = obstacle;
    }

    /// Injects a fault from now on (see [`SimFault`]).
    pub fn inject(&mut self, fault: SimFault) {
        self.faults.inject(fault);
    }

    /// Clears every injected fault.
    pub fn clear_faults(&mut self) {
        self.faults = FaultState::default();
    }

    /// Simulation time, seconds.
    pub fn time_s(&self) -> f64 {
        self.t_s
    }

    /// The kinematics the simulator uses (the controller should use the same model).
    pub fn arm(&self) -> &Arm {
        &self.arm
    }

    /// Ground truth: the force the probe really exerts, robot base frame, newtons.
    pub fn true_force_n(&self) -> Vector3<f64> {
        -self.contact_force_n
    }

    /// Ground truth: the force along the probe axis (positive pressing), newtons.
    pub fn true_axial_force_n(&self) -> f64 {
        self.true_force_n().dot(&(self.rotation * Vector3::z()))
    }

    /// Ground truth probe tip pose.
    pub fn robot_base_from_probe_tip(&self) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::from(self.position_m), self.rotation)
    }

    /// The arm's true state (no injected encoder faults).
    pub fn arm_sample(&self) -> ArmSample {
        ArmSample {
            robot_base_from_probe_tip: self.robot_base_from_probe_tip(),
            tip_velocity_m_per_s: self.velocity_m_per_s,
            joint_positions_rad: self.q_rad,
            joint_velocities_rad_per_s: self.q_velocity_rad_per_s,
        }
    }

    /// The settings the arm was built with.
    pub fn config(&self) -> &SimRobotConfig {
        &self.config
    }

    /// Where the robot base stands on the bed.
    pub fn bed_from_robot_base(&self) -> Isometry3<f64> {
        self.config.bed_from_robot_base
    }

    /// Takes `command` and integrates `elapsed_s` of physics with it, in whole control
    /// periods (at least one, at most 50). A shell driving the simulator in real time
    /// passes the wall-clock time since the previous command, so a late tick moves the
    /// arm as far as a real arm would have moved meanwhile.
    pub fn command_for(
        &mut self,
        command: &CartesianCommand,
        elapsed_s: f64,
    ) -> Result<(), DriverError> {
        self.command = Some(command.clone());
        let periods = if elapsed_s.is_finite() {
            (elapsed_s / self.config.period_s).round().clamp(1.0, 50.0) as u32
        } else {
            1
        };
        for _ in 0..periods {
            self.advance();
        }
        match &self.refused {
            Some(reason) => Err(DriverError::Refused(reason.clone())),
            None => Ok(()),
        }
    }

    /// Integrates one control period with the last command (also what happens when the
    /// controller misses a tick: the arm keeps its last rest pose).
    pub fn advance(&mut self) {
        let dt_s = self.config.period_s / f64::from(SUBSTEPS);
        let Some(command) = self.command.clone() else {
            self.t_s += self.config.period_s;
            return;
        };
        let q_before = self.q_rad;
        for _ in 0..SUBSTEPS {
            self.substep(&command, dt_s);
        }
        self.follow_with_joints(&q_before);
        self.t_s += self.config.period_s;
    }

    fn substep(&mut self, command: &CartesianCommand, dt_s: f64) {
        let Stiffness {
            translational_n_per_m: k,
            ..
        } = command.stiffness;
        let k = k.max(0.0);
        let damping = 2.0 * self.config.damping_ratio * (k * self.config.mass_kg).sqrt();
        let spring = (command.robot_base_from_probe_tip.translation.vector - self.position_m) * k
            - self.velocity_m_per_s * damping;
        let (tissue_force, tissue_torque) = self.tissue_wrench(dt_s);
        self.contact_force_n = tissue_force + self.obstacle_force();
        self.contact_torque_n_m = tissue_torque;
        let mut accel = (spring + self.contact_force_n) / self.config.mass_kg;
        let max = self.config.max_accel_m_per_s2;
        if accel.norm() > max {
            accel *= max / accel.norm();
        }
        self.velocity_m_per_s += accel * dt_s;
        self.position_m += self.velocity_m_per_s * dt_s;
        let target = command.robot_base_from_probe_tip.rotation;
        let share = (dt_s / self.config.rotation_time_constant_s).min(1.0);
        self.rotation = self
            .rotation
            .try_slerp(&target, share, 1e-9)
            .unwrap_or(target);
    }

    /// The skin's force and torque on the probe (robot base frame, torque about the tip).
    /// The probe face is a line along its x axis, `probe_half_width_m` either side of the
    /// tip, pressing at both ends with half the tissue's stiffness each: a face tilted
    /// against the skin presses harder at one end, which the F/T sensor sees as torque
    /// about the probe's y axis (Yang et al.'s two-sided force sensing).
    fn tissue_wrench(&self, dt_s: f64) -> (Vector3<f64>, Vector3<f64>) {
        let Some(skin) = &self.skin else {
            return (Vector3::zeros(), Vector3::zeros());
        };
        let bed_from_base = self.config.bed_from_robot_base;
        let velocity_in_bed = bed_from_base.rotation * self.velocity_m_per_s;
        let half_width = self.rotation * Vector3::x() * self.config.probe_half_width_m;
        let mut force = Vector3::zeros();
        let mut torque = Vector3::zeros();
        for arm in [half_width, -half_width] {
            let point_in_bed = bed_from_base
                .transform_point(&(self.position_m + arm).into())
                .coords;
            let (Some(now), Some(before)) = (
                skin.skin_at(point_in_bed.x, point_in_bed.y, self.t_s),
                skin.skin_at(point_in_bed.x, point_in_bed.y, self.t_s - dt_s),
            ) else {
                continue;
            };
            let force_in_bed = self.config.tissue.force_on_probe(
                &now,
                &before,
                &point_in_bed,
                &velocity_in_bed,
                dt_s,
            ) * 0.5;
            let force_in_base = bed_from_base.rotation.inverse() * force_in_bed;
            force += force_in_base;
            torque += arm.cross(&force_in_base);
        }
        (force, torque)
    }

    fn obstacle_force(&self) -> Vector3<f64> {
        let Some(obstacle) = self.obstacle else {
            return Vector3::zeros();
        };
        let offset = self.position_m - obstacle.centre_m;
        let distance = offset.norm();
        if distance >= obstacle.radius_m {
            return Vector3::zeros();
        }
        match offset.try_normalize(1e-12) {
            Some(direction) => {
                direction * obstacle.stiffness_n_per_m * (obstacle.radius_m - distance)
            }
            None => Vector3::zeros(),
        }
    }

    /// Joint angles follow the tip. Where the arm cannot follow (out of reach or against a
    /// joint limit) it stops there, as a real arm's limits would stop it.
    fn follow_with_joints(&mut self, q_before: &[f64; JOINTS]) {
        let target = self.robot_base_from_probe_tip();
        match self.arm.solve_probe_tip(&target, q_before) {
            Ok(solution) => {
                self.q_rad = solution.q;
                self.refused = None;
            }
            Err(e) => {
                let stopped = self.arm.robot_base_from_probe_tip(q_before);
                self.position_m = stopped.translation.vector;
                self.rotation = stopped.rotation;
                self.velocity_m_per_s = Vector3::zeros();
                self.q_rad = *q_before;
                self.refused = Some(e.to_string());
            }
        }
        for ((v, q), q0) in self
            .q_velocity_rad_per_s
            .iter_mut()
            .zip(self.q_rad.iter())
            .zip(q_before.iter())
        {
            *v = (q - q0) / self.config.period_s;
        }
    }

    fn sensed_wrench(&mut self) -> WrenchReading {
        // The force the probe exerts, in the probe tip frame.
        let in_tip = self.rotation.inverse() * self.true_force_n();
        let noise = sample3(self.noise.as_ref(), &mut self.rng);
        let torque_noise = sample3(self.torque_noise.as_ref(), &mut self.rng);
        // Likewise the torque the probe exerts, about the tip.
        let torque_in_tip = self.rotation.inverse() * -self.contact_torque_n_m;
        let clean = WrenchReading {
            force_n: in_tip + self.config.ft_bias_n + noise,
            torque_n_m: torque_in_tip + torque_noise,
        };
        self.faults.apply_to_wrench(clean, self.config.period_s)
    }
}

fn sample3(distribution: Option<&Normal<f64>>, rng: &mut StdRng) -> Vector3<f64> {
    match distribution {
        Some(d) => Vector3::new(d.sample(rng), d.sample(rng), d.sample(rng)),
        None => Vector3::zeros(),
    }
}

impl RobotDriver for SimRobot {
    fn read(&mut self) -> Result<RobotReading, DriverError> {
        let mut arm = self.arm_sample();
        self.faults.apply_to_joints(&mut arm.joint_positions_rad);
        let wrench = self.sensed_wrench();
        Ok(RobotReading { arm, wrench })
    }

    /// One control period of physics per command: virtual time, for tests. The agent
    /// wraps the simulator to integrate wall-clock time instead (`command_for`).
    fn command(&mut self, command: &CartesianCommand) -> Result<(), DriverError> {
        self.command_for(command, self.config.period_s)
    }
}
