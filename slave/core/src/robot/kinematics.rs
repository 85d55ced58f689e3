//! Kinematics of the KUKA LBR iiwa 7 R800: forward kinematics of the flange and of the probe
//! tip, the probe tip's geometric Jacobian, and an inverse kinematics for the probe tip that
//! keeps every joint inside its limits.
//!
//! Pure `nalgebra` in `f64`, with no allocation, no I/O and no clock: the 1 kHz robot loop
//! and the simulator call it every tick. Frames and names follow `docs/frames.md`
//! (`robot_base_from_probe_tip = robot_base_from_flange * flange_from_probe_tip`); lengths
//! are metres and angles radians.
//!
//! # Model
//!
//! Standard Denavit–Hartenberg parameters, `T_i = Rz(q_i) · Tz(d_i) · Tx(a_i) · Rx(alpha_i)`,
//! with every `a_i = 0` and `z0` pointing up out of the robot's base:
//!
//! | joint | `d_i` (m)          | `alpha_i` |
//! |-------|--------------------|-----------|
//! | A1    | `d_bs` = 0.340     | −π/2      |
//! | A2    | 0                  | +π/2      |
//! | A3    | `d_se` = 0.400     | +π/2      |
//! | A4    | 0                  | −π/2      |
//! | A5    | `d_ew` = 0.400     | −π/2      |
//! | A6    | 0                  | +π/2      |
//! | A7    | `d_wf` = 0.126     | 0         |
//!
//! The `alpha` signs are the ones that reproduce the robot's own joint directions (at the zero
//! pose A1, A3, A5 and A7 turn about the base's +z, A2 and A6 about +y and A4 about −y), so
//! the angles here are the angles the robot controller reports. At `q = 0` the arm stands
//! straight up, the flange at `(0, 0, 1.266)` with its axes aligned with the base's.
//!
//! # Inverse kinematics
//!
//! [`Arm::solve_probe_tip`] is a damped least-squares (Levenberg–Marquardt) solver: the
//! damping follows the remaining error (large far from the target, small near it, so the last
//! steps are Gauss–Newton steps) and grows whenever a step fails to reduce the error. Each
//! iterate is clamped to the joint limits minus [`Arm::joint_margin_rad`]; a joint pinned at
//! its limit and pushed further out is taken out of the step so the remaining six carry the
//! task, and the arm's redundancy pulls the joints toward the middle of their ranges through
//! the Jacobian's null space. Warm-started from the previous tick's solution it converges in
//! one or two iterations.

use nalgebra::{
    Isometry3, Matrix3, Matrix6, Rotation3, SMatrix, SVector, Translation3, UnitQuaternion,
    Vector3, Vector6,
};

use super::driver::JOINTS;

/// Degrees to radians, usable in constants.
const DEG: f64 = std::f64::consts::PI / 180.0;

/// Base to shoulder (A1 foot to the A2 axis) of the KUKA LBR iiwa 7 R800, metres.
///
/// Source: KUKA LBR iiwa 7 R800 data sheet (dimensions drawing).
pub const D_BS_M: f64 = 0.340;
/// Shoulder (A2 axis) to elbow (A4 axis) of the KUKA LBR iiwa 7 R800, metres.
///
/// Source: KUKA LBR iiwa 7 R800 data sheet (dimensions drawing).
pub const D_SE_M: f64 = 0.400;
/// Elbow (A4 axis) to wrist (A6 axis) of the KUKA LBR iiwa 7 R800, metres.
///
/// Source: KUKA LBR iiwa 7 R800 data sheet (dimensions drawing).
pub const D_EW_M: f64 = 0.400;
/// Wrist (A6 axis) to the media flange face of the KUKA LBR iiwa 7 R800, metres.
///
/// Source: KUKA LBR iiwa 7 R800 data sheet (dimensions drawing).
pub const D_WF_M: f64 = 0.126;

/// Joint position limits of the KUKA LBR iiwa 7 R800, radians: joint `i` may move within
/// `±JOINT_LIMITS_RAD[i]` (±170°, ±120°, ±170°, ±120°, ±170°, ±120°, ±175°, A1 to A7).
///
/// Source: KUKA LBR iiwa 7 R800 data sheet / specification, "range of motion". The ranges
/// are symmetric, so the middle of every range is 0.
pub const JOINT_LIMITS_RAD: [f64; JOINTS] = [
    170.0 * DEG,
    120.0 * DEG,
    170.0 * DEG,
    120.0 * DEG,
    170.0 * DEG,
    120.0 * DEG,
    175.0 * DEG,
];

/// Maximum joint speeds of the KUKA LBR iiwa 7 R800, rad/s (98, 98, 100, 130, 140, 180,
/// 180 °/s, A1 to A7).
///
/// Source: KUKA LBR iiwa 7 R800 data sheet / specification, "speed with rated payload".
pub const MAX_JOINT_VELOCITIES_RAD_PER_S: [f64; JOINTS] = [
    98.0 * DEG,
    98.0 * DEG,
    100.0 * DEG,
    130.0 * DEG,
    140.0 * DEG,
    180.0 * DEG,
    180.0 * DEG,
];

/// Default distance kept from every joint limit by [`Arm::iiwa7`] (5°), radians: the
/// solver never plans into this band, so the arm's own software limits and reflexes (which
/// sit just inside the mechanical range) are not hit by a planned motion.
pub const DEFAULT_JOINT_MARGIN_RAD: f64 = 5.0 * DEG;

/// Distance from the flange face to the face of the default linear probe, along the flange
/// z axis, metres (probe, F/T sensor and adapter together).
pub const PROBE_TIP_OFFSET_M: f64 = 0.16;

/// Most iterations [`Arm::solve_probe_tip`] runs before it reports
/// [`IkError::Unreachable`]; bounds the solver's time in the 1 kHz loop.
pub const IK_MAX_ITERATIONS: u32 = 100;

/// Position error below which the solver has converged, metres (0.1 mm).
pub const IK_POSITION_TOLERANCE_M: f64 = 1e-4;

/// Rotation error below which the solver has converged, radians (1 mrad).
pub const IK_ROTATION_TOLERANCE_RAD: f64 = 1e-3;

/// Slack on the limit checks, radians: absorbs the rounding of `limit - margin` so a joint the
/// solver clamped exactly onto its soft limit counts as at that limit, not just outside it.
const LIMIT_SLACK_RAD: f64 = 1e-9;

/// The probe tip's geometric Jacobian in the robot base frame: rows 0..3 map joint rates
/// (rad/s) to the tip's linear velocity (m/s), rows 3..6 to its angular velocity (rad/s).
pub type ProbeTipJacobian = SMatrix<f64, 6, JOINTS>;

/// Joint-space vector used inside the solver.
type JointVector = SVector<f64, JOINTS>;

/// One row of the Denavit–Hartenberg table; `alpha` is stored as its cosine and sine so the
/// zero terms are exact.
#[derive(Debug, Clone, Copy)]
struct DhRow {
    d_m: f64,
    cos_alpha: f64,
    sin_alpha: f64,
}

impl DhRow {
    const fn new(d_m: f64, sin_alpha: f64, cos_alpha: f64) -> Self {
        DhRow {
            d_m,
            cos_alpha,
            sin_alpha,
        }
    }
}

/// The iiwa 7 R800's Denavit–Hartenberg table (see the module docs): `d`, `sin alpha`,
/// `cos alpha`.
const IIWA7_DH: [DhRow; JOINTS] = [
    DhRow::new(D_BS_M, -1.0, 0.0), // A1: alpha = -pi/2
    DhRow::new(0.0, 1.0, 0.0),     // A2: alpha = +pi/2
    DhRow::new(D_SE_M, 1.0, 0.0),  // A3: alpha = +pi/2
    DhRow::new(0.0, -1.0, 0.0),    // A4: alpha = -pi/2
    DhRow::new(D_EW_M, -1.0, 0.0), // A5: alpha = -pi/2
    DhRow::new(0.0, 1.0, 0.0),     // A6: alpha = +pi/2
    DhRow::new(D_WF_M, 0.0, 1.0),  // A7: alpha = 0
];

// Solver tuning.
/// Damping floor: keeps the damped system well conditioned at singularities (the arm
/// straight up, or a stretched elbow) without slowing convergence elsewhere.
const DAMPING_FLOOR: f64 = 1e-6;
/// Initial factor between the remaining cost and the damping (damping = factor × cost +
/// floor, so the damping shrinks as the solver closes in).
const DAMPING_SCALE_START: f64 = 1.0;
/// Smallest damping factor.
const DAMPING_SCALE_MIN: f64 = 1e-3;
/// Damping factor beyond which no step can reduce the error: the solve ends.
const DAMPING_SCALE_MAX: f64 = 1e9;
/// Damping factor change after an accepted step.
const DAMPING_SCALE_DOWN: f64 = 0.3;
/// Damping factor change after a rejected step.
const DAMPING_SCALE_UP: f64 = 8.0;
/// Largest change of any joint in one step, radians: keeps far-from-target steps inside the
/// region where the linearisation means something.
const MAX_STEP_RAD: f64 = 0.5;
/// Gain of the null-space pull toward the middle of the joint ranges (per iteration, on the
/// gradient of `sum (q_i / limit_i)^2 / 2`). Deliberately gentle: warm-started at 1 kHz the
/// solver runs about one iteration per tick, so the pull is a self-motion of at most
/// ~0.35 mrad per tick (0.35 rad/s, well below the joint speed limits), and only while the
/// target moves; a larger gain would whip the elbow around and slow convergence.
const NULL_SPACE_GAIN: f64 = 1e-3;
/// Accepted steps that each cut the cost by less than this fraction count as stalled;
/// [`STALL_STEPS`] of them in a row end the solve.
const STALL_RELATIVE_DECREASE: f64 = 1e-2;
/// See [`STALL_RELATIVE_DECREASE`].
const STALL_STEPS: u32 = 5;
/// Smallest usable soft limit, radians, in the null-space gradient's denominator.
const MIN_SOFT_LIMIT_RAD: f64 = 1e-3;

/// The tool transform of the default linear probe: the probe tip [`PROBE_TIP_OFFSET_M`]
/// along the flange z axis, its axes aligned with the flange's (probe z out of the flange,
/// into the patient; probe x along the flange x, the transducer array).
pub fn default_probe_tool() -> Isometry3<f64> {
    Isometry3::translation(0.0, 0.0, PROBE_TIP_OFFSET_M)
}

/// A KUKA LBR iiwa 7 R800 carrying a probe: the tool transform and how far the solver keeps
/// from the joint limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arm {
    /// The tool transform: the probe tip in the flange frame.
    pub flange_from_probe_tip: Isometry3<f64>,
    /// Distance the inverse kinematics keeps from every joint limit, and the band
    /// [`Arm::near_limit`] reports, radians. Non-finite or negative values count as 0.
    pub joint_margin_rad: f64,
}

impl Default for Arm {
    /// The iiwa 7 R800 with the default linear probe ([`default_probe_tool`]).
    fn default() -> Self {
        Arm::iiwa7(default_probe_tool())
    }
}

/// A converged inverse kinematics solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolution {
    /// Joint angles, radians, A1 to A7; inside the limits minus the arm's margin.
    pub q: [f64; JOINTS],
    /// Distance between the reached and the target probe tip position, metres.
    pub position_error_m: f64,
    /// Angle between the reached and the target probe tip orientation, radians.
    pub rotation_error_rad: f64,
    /// Solver iterations it took (0 when the seed already reached the target).
    pub iterations: u32,
}

/// Why the inverse kinematics found no solution.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum IkError {
    /// The solver did not reach the target within its tolerances and iteration budget:
    /// the pose is out of reach, or only reachable beyond the joint limits (or the seed was
    /// too far off). The errors are those of the best configuration found.
    #[error(
        "probe tip pose not reached: {position_error_m:.6} m and {rotation_error_rad:.6} rad short"
    )]
    Unreachable {
        /// Remaining position error of the best configuration found, metres.
        position_error_m: f64,
        /// Remaining rotation error of the best configuration found, radians.
        rotation_error_rad: f64,
    },
    /// The target, the seed or the tool transform holds a NaN or an infinity, or a rotation
    /// that is not a rotation (a zero quaternion).
    #[error("the target, seed or tool transform is not finite")]
    NonFinite,
}

impl Arm {
    /// The KUKA LBR iiwa 7 R800 with the given tool transform and the default joint margin
    /// ([`DEFAULT_JOINT_MARGIN_RAD`]).
    pub fn iiwa7(flange_from_probe_tip: Isometry3<f64>) -> Self {
        Arm {
            flange_from_probe_tip,
            joint_margin_rad: DEFAULT_JOINT_MARGIN_RAD,
        }
    }

    /// Forward kinematics: the flange pose in the robot base frame for joint angles `q`
    /// (radians). Non-finite angles give a non-finite pose.
    pub fn robot_base_from_flange(&self, q: &[f64; JOINTS]) -> Isometry3<f64> {
        let chain = Chain::new(q);
        isometry(&chain.flange_rotation, &chain.flange_position_m)
    }

    /// Forward kinematics: the probe tip pose in the robot base frame for joint angles `q`
    /// (radians), through the tool transform.
    pub fn robot_base_from_probe_tip(&self, q: &[f64; JOINTS]) -> Isometry3<f64> {
        self.robot_base_from_flange(q) * self.flange_from_probe_tip
    }

    /// The probe tip's geometric Jacobian at `q`, in the robot base frame: linear rows first
    /// (m/s per rad/s), then angular (rad/s per rad/s). Column `i` is joint `i`'s
    /// contribution: `z × (tip − o)` and `z` for its axis `z` through the point `o`.
    pub fn probe_tip_jacobian(&self, q: &[f64; JOINTS]) -> ProbeTipJacobian {
        let chain = Chain::new(q);
        let tip_m = chain.flange_position_m
            + chain.flange_rotation * self.flange_from_probe_tip.translation.vector;
        chain.jacobian(&tip_m)
    }

    /// The limit the solver keeps each joint within: the data-sheet limit minus the margin
    /// (never below 0), radians.
    pub fn soft_limits_rad(&self) -> [f64; JOINTS] {
        let margin = self.margin_rad();
        JOINT_LIMITS_RAD.map(|limit| (limit - margin).max(0.0))
    }

    /// `q` with every joint clamped into its soft limit ([`Arm::soft_limits_rad`]). NaN
    /// angles stay NaN.
    pub fn clamp_to_soft_limits(&self, q: &[f64; JOINTS]) -> [f64; JOINTS] {
        let soft = self.soft_limits_rad();
        let mut clamped = *q;
        for (angle, limit) in clamped.iter_mut().zip(soft) {
            *angle = angle.clamp(-limit, limit);
        }
        clamped
    }

    /// Whether every joint angle is finite and inside its data-sheet limit
    /// ([`JOINT_LIMITS_RAD`]); the margin is not applied (see [`Arm::near_limit`]).
    pub fn within_limits(&self, q: &[f64; JOINTS]) -> bool {
        q.iter()
            .zip(JOINT_LIMITS_RAD)
            .all(|(angle, limit)| angle.is_finite() && angle.abs() <= limit + LIMIT_SLACK_RAD)
    }

    /// The first joint (index 0 = A1) that is within [`Arm::joint_margin_rad`] of its
    /// data-sheet limit, with its distance to that limit in radians (negative past the
    /// limit); `None` when every joint keeps its margin. A non-finite angle is reported with
    /// a distance of NaN. Joints the solver clamped onto their soft limit count as near.
    pub fn near_limit(&self, q: &[f64; JOINTS]) -> Option<(usize, f64)> {
        let margin = self.margin_rad();
        q.iter()
            .zip(JOINT_LIMITS_RAD)
            .enumerate()
            .find_map(|(joint, (angle, limit))| {
                if !angle.is_finite() {
                    return Some((joint, f64::NAN));
                }
                let distance_rad = limit - angle.abs();
                (distance_rad <= margin + LIMIT_SLACK_RAD).then_some((joint, distance_rad))
            })
    }

    /// Inverse kinematics: joint angles that put the probe tip at `target` (the probe tip
    /// pose in the robot base frame), starting from `seed` (radians; usually the current or
    /// the previous tick's joint angles, which selects among the arm's redundant solutions).
    ///
    /// Converged means within [`IK_POSITION_TOLERANCE_M`] and [`IK_ROTATION_TOLERANCE_RAD`]
    /// in at most [`IK_MAX_ITERATIONS`] iterations; the solution lies inside the soft limits
    /// ([`Arm::soft_limits_rad`]). A seed outside them is clamped into them first.
    pub fn solve_probe_tip(
        &self,
        target: &Isometry3<f64>,
        seed: &[f64; JOINTS],
    ) -> Result<IkSolution, IkError> {
        if !seed.iter().all(|angle| angle.is_finite()) {
            return Err(IkError::NonFinite);
        }
        let problem = Problem::new(target, &self.flange_from_probe_tip)?;
        let soft = self.soft_limits_rad();

        let mut q = self.clamp_to_soft_limits(seed);
        let mut current = problem.evaluate(&q);
        let mut jacobian = current.chain.jacobian(&current.tip_m);
        let mut damping_scale = DAMPING_SCALE_START;
        // The null-space pull is not exactly invisible to the task (the damped pseudo-inverse
        // leaks a little of it), so after a rejected step the next try goes without it.
        let mut pull_gain = NULL_SPACE_GAIN;
        let mut stalled_steps = 0;
        let mut iterations = 0;
        while iterations < IK_MAX_ITERATIONS && !current.converged() {
            iterations += 1;
            let damping = damping_scale * current.cost + DAMPING_FLOOR;
            let step = damped_step(&jacobian, &current.error, &q, &soft, damping, pull_gain);
            let accepted = step.is_some_and(|step| {
                let mut trial_q = q;
                for ((angle, delta), limit) in trial_q.iter_mut().zip(step.iter()).zip(soft) {
                    *angle = (*angle + delta).clamp(-limit, limit);
                }
                let trial = problem.evaluate(&trial_q);
                let better = trial.cost < current.cost;
                if better {
                    if current.cost - trial.cost < STALL_RELATIVE_DECREASE * current.cost {
                        stalled_steps += 1;
                    } else {
                        stalled_steps = 0;
                    }
                    q = trial_q;
                    current = trial;
                }
                better
            });
            if accepted {
                jacobian = current.chain.jacobian(&current.tip_m);
                damping_scale = (damping_scale * DAMPING_SCALE_DOWN).max(DAMPING_SCALE_MIN);
                pull_gain = NULL_SPACE_GAIN;
                if stalled_steps >= STALL_STEPS {
                    // Creeping along a limit or the edge of the workspace: give up early
                    // rather than spend the whole budget.
                    break;
                }
            } else if pull_gain > 0.0 {
                pull_gain = 0.0;
            } else {
                damping_scale *= DAMPING_SCALE_UP;
                if damping_scale > DAMPING_SCALE_MAX {
                    // No step reduces the error any more: a limit or the edge of the
                    // workspace holds the arm in a local minimum.
                    break;
                }
            }
        }

        if current.converged() {
            Ok(IkSolution {
                q,
                position_error_m: current.position_error_m,
                rotation_error_rad: current.rotation_error_rad,
                iterations,
            })
        } else {
            Err(IkError::Unreachable {
                position_error_m: current.position_error_m,
                rotation_error_rad: current.rotation_error_rad,
            })
        }
    }

    /// The margin with nonsense (NaN, negative) read as 0.
    fn margin_rad(&self) -> f64 {
        if self.joint_margin_rad.is_finite() {
            self.joint_margin_rad.max(0.0)
        } else {
            0.0
        }
    }
}

/// The joint frames of one configuration, in the robot base frame.
#[derive(Debug, Clone, Copy)]
struct Chain {
    /// `axes[i]`: the axis of joint `i` (DH `z_{i}` of the frame before it), unit vector.
    axes: [Vector3<f64>; JOINTS],
    /// `origins[i]`: a point on the axis of joint `i`, metres.
    origins: [Vector3<f64>; JOINTS],
    /// Rotation of the flange frame.
    flange_rotation: Matrix3<f64>,
    /// Origin of the flange frame, metres.
    flange_position_m: Vector3<f64>,
}

impl Chain {
    /// Runs the DH chain for `q`.
    fn new(q: &[f64; JOINTS]) -> Self {
        let mut rotation = Matrix3::identity();
        let mut position_m = Vector3::zeros();
        let mut axes = [Vector3::zeros(); JOINTS];
        let mut origins = [Vector3::zeros(); JOINTS];
        for (joint, (row, angle)) in IIWA7_DH.iter().zip(q).enumerate() {
            let z: Vector3<f64> = rotation.column(2).into_owned();
            axes[joint] = z;
            origins[joint] = position_m;
            position_m += z * row.d_m;
            let (s, c) = angle.sin_cos();
            // Rz(q) · Rx(alpha).
            let local = Matrix3::new(
                c,
                -s * row.cos_alpha,
                s * row.sin_alpha,
                s,
                c * row.cos_alpha,
                -c * row.sin_alpha,
                0.0,
                row.sin_alpha,
                row.cos_alpha,
            );
            rotation *= local;
        }
        Chain {
            axes,
            origins,
            flange_rotation: rotation,
            flange_position_m: position_m,
        }
    }

    /// The geometric Jacobian of the point `tip_m` (base frame) rigidly attached to the
    /// flange.
    fn jacobian(&self, tip_m: &Vector3<f64>) -> ProbeTipJacobian {
        let mut jacobian = ProbeTipJacobian::zeros();
        for (joint, (axis, origin)) in self.axes.iter().zip(&self.origins).enumerate() {
            let linear = axis.cross(&(tip_m - origin));
            jacobian.fixed_view_mut::<3, 1>(0, joint).copy_from(&linear);
            jacobian.fixed_view_mut::<3, 1>(3, joint).copy_from(axis);
        }
        jacobian
    }
}

/// An inverse kinematics target with the tool transform, in matrix form.
struct Problem {
    target_position_m: Vector3<f64>,
    target_rotation: Matrix3<f64>,
    tool_translation_m: Vector3<f64>,
    tool_rotation: Matrix3<f64>,
}

/// Where a configuration puts the probe tip relative to the target.
#[derive(Debug, Clone, Copy)]
struct Evaluation {
    chain: Chain,
    /// The probe tip position, base frame, metres.
    tip_m: Vector3<f64>,
    /// Position error (target − tip, metres) over rotation error (rotation vector taking the
    /// tip's orientation to the target's, base frame, radians).
    error: Vector6<f64>,
    position_error_m: f64,
    rotation_error_rad: f64,
    /// `|error|² / 2`, what the solver minimises; NaN never compares smaller.
    cost: f64,
}

impl Evaluation {
    fn converged(&self) -> bool {
        self.position_error_m < IK_POSITION_TOLERANCE_M
            && self.rotation_error_rad < IK_ROTATION_TOLERANCE_RAD
    }
}

impl Problem {
    /// Checks and unpacks the target and the tool transform.
    fn new(target: &Isometry3<f64>, tool: &Isometry3<f64>) -> Result<Self, IkError> {
        let (target_position_m, target_rotation) = checked_parts(target)?;
        let (tool_translation_m, tool_rotation) = checked_parts(tool)?;
        Ok(Problem {
            target_position_m,
            target_rotation,
            tool_translation_m,
            tool_rotation,
        })
    }

    fn evaluate(&self, q: &[f64; JOINTS]) -> Evaluation {
        let chain = Chain::new(q);
        let tip_m = chain.flange_position_m + chain.flange_rotation * self.tool_translation_m;
        let tip_rotation = chain.flange_rotation * self.tool_rotation;
        let position_error = self.target_position_m - tip_m;
        let rotation_error = rotation_vector(&(self.target_rotation * tip_rotation.transpose()));
        let mut error = Vector6::zeros();
        error.fixed_rows_mut::<3>(0).copy_from(&position_error);
        error.fixed_rows_mut::<3>(3).copy_from(&rotation_error);
        Evaluation {
            chain,
            tip_m,
            error,
            position_error_m: position_error.norm(),
            rotation_error_rad: rotation_error.norm(),
            cost: 0.5 * error.norm_squared(),
        }
    }
}

/// The translation and rotation matrix of a pose, or [`IkError::NonFinite`] when it holds a
/// non-finite number or a zero quaternion. The quaternion is renormalised.
fn checked_parts(pose: &Isometry3<f64>) -> Result<(Vector3<f64>, Matrix3<f64>), IkError> {
    let translation = pose.translation.vector;
    let quaternion = pose.rotation.into_inner();
    if !translation
        .iter()
        .chain(quaternion.coords.iter())
        .all(|v| v.is_finite())
    {
        return Err(IkError::NonFinite);
    }
    let rotation = UnitQuaternion::try_new(quaternion, 1e-9).ok_or(IkError::NonFinite)?;
    Ok((translation, rotation.to_rotation_matrix().into_inner()))
}

/// One damped least-squares step from `q` toward reducing `error`, with a null-space pull of
/// gain `pull_gain` toward the middle of the joint ranges. Joints sitting on their soft limit
/// that the step would push further out are frozen and the step is recomputed without them;
/// the step is then shortened to stay inside the soft limits and below [`MAX_STEP_RAD`].
/// `None` when the damped system cannot be factorised (non-finite input).
fn damped_step(
    jacobian: &ProbeTipJacobian,
    error: &Vector6<f64>,
    q: &[f64; JOINTS],
    soft: &[f64; JOINTS],
    damping: f64,
    pull_gain: f64,
) -> Option<JointVector> {
    let mut frozen = [false; JOINTS];
    let mut step = JointVector::zeros();
    // Each pass freezes at least one more joint or ends the loop.
    for _ in 0..=JOINTS {
        let mut active_jacobian = *jacobian;
        let mut pull = JointVector::zeros();
        for (joint, ((&is_frozen, angle), limit)) in frozen.iter().zip(q).zip(soft).enumerate() {
            if is_frozen {
                active_jacobian.column_mut(joint).fill(0.0);
            } else {
                // Minus the gradient of sum (q_i / limit_i)^2 / 2: toward 0, the middle.
                let limit = limit.max(MIN_SOFT_LIMIT_RAD);
                pull[joint] = -pull_gain * angle / (limit * limit);
            }
        }
        // step = J⁺ e + (I − J⁺ J) pull = pull + Jᵀ (J Jᵀ + λ I)⁻¹ (e − J pull).
        let normal = active_jacobian * active_jacobian.transpose() + Matrix6::identity() * damping;
        let cholesky = normal.cholesky()?;
        let task = cholesky.solve(&(error - active_jacobian * pull));
        step = active_jacobian.transpose() * task + pull;

        let mut froze_another = false;
        for (((is_frozen, angle), limit), delta) in
            frozen.iter_mut().zip(q).zip(soft).zip(step.iter())
        {
            let pushes_out = (*angle >= limit - LIMIT_SLACK_RAD && *delta > 0.0)
                || (*angle <= -limit + LIMIT_SLACK_RAD && *delta < 0.0);
            if !*is_frozen && pushes_out {
                *is_frozen = true;
                froze_another = true;
            }
        }
        if !froze_another {
            break;
        }
    }
    // Shorten the step, keeping its direction (a descent direction, which clamping joint by
    // joint would not keep), so that no joint moves more than MAX_STEP_RAD nor past its
    // soft limit; a joint stopped on its limit is frozen on the next iteration.
    let mut scale: f64 = 1.0;
    for ((angle, limit), delta) in q.iter().zip(soft).zip(step.iter()) {
        let magnitude = delta.abs();
        if magnitude > MAX_STEP_RAD {
            scale = scale.min(MAX_STEP_RAD / magnitude);
        }
        let room = if *delta > 0.0 {
            limit - angle
        } else {
            limit + angle
        };
        if magnitude * scale > room {
            scale = scale.min(room.max(0.0) / magnitude);
        }
    }
    Some(step * scale)
}

/// The rotation vector (axis times angle, angle in `[0, π]`) of a rotation matrix; accurate
/// for small angles too (it uses `atan2`, not `acos`).
fn rotation_vector(rotation: &Matrix3<f64>) -> Vector3<f64> {
    let quaternion =
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*rotation));
    let (w, v) = (quaternion.w, quaternion.imag());
    // q and −q are the same rotation; take the one with w ≥ 0 for an angle in [0, π].
    let (w, v) = if w < 0.0 { (-w, -v) } else { (w, v) };
    let sin_half = v.norm();
    if sin_half < 1e-12 {
        // sin(θ/2) ≈ θ/2 with |q| ≈ 1.
        return v * 2.0;
    }
    v * (2.0 * sin_half.atan2(w) / sin_half)
}

/// A pose from a rotation matrix and a translation; the quaternion is renormalised so
/// rounding in the chain does not accumulate.
fn isometry(rotation: &Matrix3<f64>, position_m: &Vector3<f64>) -> Isometry3<f64> {
    let quaternion =
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*rotation));
    Isometry3::from_parts(
        Translation3::from(*position_m),
        UnitQuaternion::new_normalize(quaternion.into_inner()),
    )
}

#[cfg(test)]
#[allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "tests fail by panicking"
)]
mod tests {
    use super::*;

    /// xorshift64*: a tiny deterministic generator (slave-core has no `rand`).
    struct XorShift(u64);

    impl XorShift {
        fn next_u64(&mut self) -> u64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
        }

        /// Uniform in [-1, 1).
        fn symmetric(&mut self) -> f64 {
            let unit = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
            2.0 * unit - 1.0
        }

        /// A configuration uniformly inside `fraction` of the soft limits.
        fn configuration(&mut self, arm: &Arm, fraction: f64) -> [f64; JOINTS] {
            let soft = arm.soft_limits_rad();
            std::array::from_fn(|joint| self.symmetric() * soft[joint] * fraction)
        }
    }

    fn pose_errors(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
        let position = (a.translation.vector - b.translation.vector).norm();
        let rotation = a.rotation.angle_to(&b.rotation);
        (position, rotation)
    }

    fn assert_within_soft_limits(arm: &Arm, q: &[f64; JOINTS]) {
        let soft = arm.soft_limits_rad();
        for (joint, (angle, limit)) in q.iter().zip(soft).enumerate() {
            assert!(
                angle.abs() <= limit + 1e-12,
                "joint {joint} at {angle} beyond {limit}"
            );
        }
        assert!(arm.within_limits(q));
    }

    /// The probe pointing straight down (probe z along base −z) at `(x, y, z)`.
    fn pointing_down(x: f64, y: f64, z: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        )
    }

    /// A bent-elbow configuration with the probe roughly pointing down in front of the robot.
    const BENT_RAD: [f64; JOINTS] = [0.0, 0.6, 0.0, -1.5, 0.0, 1.0, 0.0];

    #[test]
    fn zero_pose_points_straight_up() {
        let arm = Arm::default();
        let flange = arm.robot_base_from_flange(&[0.0; JOINTS]);
        let expected = Vector3::new(0.0, 0.0, D_BS_M + D_SE_M + D_EW_M + D_WF_M);
        assert!(
            (flange.translation.vector - expected).norm() < 1e-12,
            "{flange}"
        );
        assert!((flange.translation.vector.z - 1.266).abs() < 1e-12);
        assert!(flange.rotation.angle() < 1e-12);
        let tip = arm.robot_base_from_probe_tip(&[0.0; JOINTS]);
        assert!((tip.translation.vector.z - (1.266 + PROBE_TIP_OFFSET_M)).abs() < 1e-12);
    }

    #[test]
    fn joint_directions_match_the_robot() {
        // A2 leans the arm toward +x; A4 about −y bends the forearm back toward −x.
        let arm = Arm::iiwa7(Isometry3::identity());
        let mut q = [0.0; JOINTS];
        q[1] = 0.1;
        assert!(arm.robot_base_from_flange(&q).translation.vector.x > 0.0);
        let mut q = [0.0; JOINTS];
        q[3] = 0.1;
        assert!(arm.robot_base_from_flange(&q).translation.vector.x < 0.0);
        // A1 turns about +z: the leaning arm swings toward +y.
        let q = [0.5, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert!(arm.robot_base_from_flange(&q).translation.vector.y > 0.0);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let arm = Arm::default();
        let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
        let h = 1e-6;
        for _ in 0..10 {
            let q = rng.configuration(&arm, 1.0);
            let jacobian = arm.probe_tip_jacobian(&q);
            for joint in 0..JOINTS {
                let mut plus = q;
                let mut minus = q;
                plus[joint] += h;
                minus[joint] -= h;
                let tip_plus = arm.robot_base_from_probe_tip(&plus);
                let tip_minus = arm.robot_base_from_probe_tip(&minus);
                let linear =
                    (tip_plus.translation.vector - tip_minus.translation.vector) / (2.0 * h);
                let delta = tip_plus.rotation * tip_minus.rotation.inverse();
                let angular = rotation_vector(&delta.to_rotation_matrix().into_inner()) / (2.0 * h);
                let column = jacobian.column(joint);
                for row in 0..3 {
                    assert!(
                        (column[row] - linear[row]).abs() < 1e-6,
                        "q {q:?} joint {joint}"
                    );
                    assert!(
                        (column[row + 3] - angular[row]).abs() < 1e-6,
                        "q {q:?} joint {joint}"
                    );
                }
            }
        }
    }

    #[test]
    fn ik_round_trips_random_configurations() {
        let arm = Arm::default();
        let mut rng = XorShift(0x0123_4567_89AB_CDEF);
        let mut worst_iterations = 0;
        let mut total_iterations = 0;
        let count = 200;
        for _ in 0..count {
            let q = rng.configuration(&arm, 1.0);
            let target = arm.robot_base_from_probe_tip(&q);
            let seed = arm.clamp_to_soft_limits(&std::array::from_fn(|joint| {
                q[joint] + 0.1 * rng.symmetric()
            }));
            let solution = arm
                .solve_probe_tip(&target, &seed)
                .unwrap_or_else(|error| panic!("q {q:?} seed {seed:?}: {error}"));
            let (position, rotation) =
                pose_errors(&arm.robot_base_from_probe_tip(&solution.q), &target);
            assert!(position < IK_POSITION_TOLERANCE_M, "{position} m");
            assert!(rotation < IK_ROTATION_TOLERANCE_RAD, "{rotation} rad");
            assert!((position - solution.position_error_m).abs() < 1e-9);
            assert_within_soft_limits(&arm, &solution.q);
            worst_iterations = worst_iterations.max(solution.iterations);
            total_iterations += solution.iterations;
        }
        println!(
            "cold IK: mean {} worst {worst_iterations} iterations",
            f64::from(total_iterations) / f64::from(count)
        );
    }

    /// Follows a scanning-like path (sweeping in x, drifting in y and z, rolling and
    /// yawing), `ds` of path parameter per 1 ms tick, each solve seeded with the previous
    /// solution. Returns the most iterations and the largest joint change of any tick.
    fn follow_path(arm: &Arm, ds: f64, ticks: u32) -> (u32, f64) {
        let path = |s: f64| {
            Isometry3::from_parts(
                Translation3::new(0.5 + 0.1 * (5.0 * s).sin(), 0.2 * s, 0.25 - 0.05 * s),
                UnitQuaternion::from_euler_angles(std::f64::consts::PI + 0.3 * s, 0.2 * s, s),
            )
        };
        let mut q = arm.solve_probe_tip(&path(0.0), &BENT_RAD).unwrap().q;
        let mut worst_iterations = 0;
        let mut largest_step_rad: f64 = 0.0;
        for tick in 1..=ticks {
            let target = path(f64::from(tick) * ds);
            let solution = arm.solve_probe_tip(&target, &q).unwrap();
            assert_within_soft_limits(arm, &solution.q);
            worst_iterations = worst_iterations.max(solution.iterations);
            for (new, old) in solution.q.iter().zip(&q) {
                largest_step_rad = largest_step_rad.max((new - old).abs());
            }
            q = solution.q;
        }
        (worst_iterations, largest_step_rad)
    }

    #[test]
    fn warm_started_ik_converges_in_a_few_iterations() {
        // Up to 0.5 mm and 1 mrad per tick: 0.5 m/s at 1 kHz, well above scanning speeds.
        let (worst_iterations, _) = follow_path(&Arm::default(), 1e-3, 1000);
        println!("warm IK: worst {worst_iterations} iterations");
        assert!(worst_iterations <= 5, "{worst_iterations} iterations");
    }

    #[test]
    fn warm_started_ik_moves_the_joints_smoothly() {
        // At scanning speed (up to 5 cm/s, 0.1 rad/s) no joint may jump, and the null-space
        // pull must not add a fast self-motion: every joint stays below its rated speed.
        let (_, largest_step_rad) = follow_path(&Arm::default(), 1e-4, 2000);
        let slowest_rad_per_tick = MAX_JOINT_VELOCITIES_RAD_PER_S[0] * 1e-3;
        println!("warm IK: largest joint step {largest_step_rad:e} rad per tick");
        assert!(
            largest_step_rad < slowest_rad_per_tick,
            "{largest_step_rad} rad per tick"
        );
    }

    #[test]
    fn a_converged_seed_takes_no_iterations() {
        let arm = Arm::default();
        let target = arm.robot_base_from_probe_tip(&BENT_RAD);
        let solution = arm.solve_probe_tip(&target, &BENT_RAD).unwrap();
        assert_eq!(solution.iterations, 0);
        assert_eq!(solution.q, BENT_RAD);
    }

    #[test]
    fn unreachable_target_is_reported() {
        let arm = Arm::default();
        let target = pointing_down(2.0, 0.0, 0.3);
        match arm.solve_probe_tip(&target, &BENT_RAD) {
            Err(IkError::Unreachable {
                position_error_m, ..
            }) => {
                assert!(position_error_m > 0.5, "{position_error_m}");
            }
            other => panic!("expected Unreachable, got {other:?}"),
        }
    }

    #[test]
    fn non_finite_inputs_are_rejected() {
        let arm = Arm::default();
        let nan_target = pointing_down(f64::NAN, 0.0, 0.3);
        assert_eq!(
            arm.solve_probe_tip(&nan_target, &BENT_RAD),
            Err(IkError::NonFinite)
        );
        let infinite_target = pointing_down(0.5, f64::INFINITY, 0.3);
        assert_eq!(
            arm.solve_probe_tip(&infinite_target, &BENT_RAD),
            Err(IkError::NonFinite)
        );
        let mut nan_seed = BENT_RAD;
        nan_seed[4] = f64::NAN;
        let target = pointing_down(0.5, 0.0, 0.3);
        assert_eq!(
            arm.solve_probe_tip(&target, &nan_seed),
            Err(IkError::NonFinite)
        );
        let broken_tool = Arm::iiwa7(Isometry3::translation(0.0, 0.0, f64::NAN));
        assert_eq!(
            broken_tool.solve_probe_tip(&target, &BENT_RAD),
            Err(IkError::NonFinite)
        );
    }

    #[test]
    fn ultrasound_poses_are_reachable() {
        let arm = Arm::default();
        for target in [
            pointing_down(0.5, 0.0, 0.25),
            pointing_down(0.65, 0.2, 0.15),
        ] {
            for seed in [BENT_RAD, [0.0; JOINTS]] {
                let solution = arm
                    .solve_probe_tip(&target, &seed)
                    .unwrap_or_else(|error| panic!("{target} from {seed:?}: {error}"));
                let (position, rotation) =
                    pose_errors(&arm.robot_base_from_probe_tip(&solution.q), &target);
                assert!(position < IK_POSITION_TOLERANCE_M, "{position} m");
                assert!(rotation < IK_ROTATION_TOLERANCE_RAD, "{rotation} rad");
                assert_within_soft_limits(&arm, &solution.q);
                println!(
                    "tip at {:?} from {seed:?}: {:?} in {} iterations",
                    target.translation.vector.as_slice(),
                    solution.q,
                    solution.iterations
                );
            }
        }
    }

    #[test]
    fn limits_and_margin() {
        let arm = Arm::default();
        assert!(arm.within_limits(&[0.0; JOINTS]));
        assert_eq!(arm.near_limit(&[0.0; JOINTS]), None);
        let mut q = [0.0; JOINTS];
        q[3] = -(JOINT_LIMITS_RAD[3] - 0.01);
        q[5] = JOINT_LIMITS_RAD[5] - 0.02;
        let (joint, distance) = arm.near_limit(&q).unwrap();
        assert_eq!(joint, 3);
        assert!((distance - 0.01).abs() < 1e-12);
        assert!(arm.within_limits(&q));
        q[6] = JOINT_LIMITS_RAD[6] + 0.01;
        assert!(!arm.within_limits(&q));
        let mut q = [0.0; JOINTS];
        q[2] = f64::NAN;
        assert!(!arm.within_limits(&q));
        assert_eq!(arm.near_limit(&q).map(|(joint, _)| joint), Some(2));
        // A joint clamped onto its soft limit counts as near.
        let clamped = arm.clamp_to_soft_limits(&[10.0; JOINTS]);
        assert_eq!(arm.near_limit(&clamped).map(|(joint, _)| joint), Some(0));
        assert!(arm.within_limits(&clamped));
        assert!((JOINT_LIMITS_RAD[6] - 175f64.to_radians()).abs() < 1e-15);
        assert!((MAX_JOINT_VELOCITIES_RAD_PER_S[3] - 130f64.to_radians()).abs() < 1e-15);
    }

    #[test]
    fn targets_beyond_the_limits_are_solved_with_the_other_joints() {
        // The probe pointing down with its x along the base's +x needs A7 at 180° in the
        // planar elbow-up pose; the solver has to use the redundancy instead.
        let arm = Arm::default();
        let target = pointing_down(0.55, -0.1, 0.2);
        let seed = [0.0, 0.6, 0.0, -1.5, 0.0, 1.0, JOINT_LIMITS_RAD[6]];
        let solution = arm.solve_probe_tip(&target, &seed).unwrap();
        assert_within_soft_limits(&arm, &solution.q);
    }
}
