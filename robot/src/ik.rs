//! Inverse kinematics of the probe tip: [`Arm::solve_probe_tip`], a damped least-squares
//! (Levenberg–Marquardt) solver. The damping follows the remaining error (large far from
//! the target, small near it, so the last steps are Gauss–Newton steps) and grows whenever
//! a step fails to reduce the error. Each iterate is clamped to the joint limits minus
//! [`Arm::joint_margin_rad`]; a joint pinned at its limit and pushed further out is taken
//! out of the step so the remaining six carry the task, and the arm's redundancy pulls the
//! joints toward the middle of their ranges through the Jacobian's null space.
//! Warm-started from the previous tick's solution it converges in one or two iterations.

use nalgebra::{Isometry3, Matrix3, Matrix6, Rotation3, SVector, UnitQuaternion, Vector3, Vector6};

use crate::JOINTS;
use crate::arm::{Arm, LIMIT_SLACK_RAD};
use crate::chain::{ArmKinematics, Chain, ProbeTipJacobian};

/// Most iterations [`Arm::solve_probe_tip`] runs before it reports
/// [`IkError::Unreachable`]; bounds the solver's time in the 1 kHz loop.
pub const IK_MAX_ITERATIONS: u32 = 100;

/// Position error below which the solver has converged, metres (0.1 mm).
pub const IK_POSITION_TOLERANCE_M: f64 = 1e-4;

/// Rotation error below which the solver has converged, radians (1 mrad).
pub const IK_ROTATION_TOLERANCE_RAD: f64 = 1e-3;

/// Joint-space vector used inside the solver.
type JointVector = SVector<f64, JOINTS>;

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
        let problem = Problem::new(&self.kinematics, target, &self.flange_from_probe_tip)?;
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
}

/// An inverse kinematics target with the tool transform, in matrix form.
struct Problem {
    kinematics: ArmKinematics,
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
    fn new(
        kinematics: &ArmKinematics,
        target: &Isometry3<f64>,
        tool: &Isometry3<f64>,
    ) -> Result<Self, IkError> {
        let (target_position_m, target_rotation) = checked_parts(target)?;
        let (tool_translation_m, tool_rotation) = checked_parts(tool)?;
        Ok(Problem {
            kinematics: *kinematics,
            target_position_m,
            target_rotation,
            tool_translation_m,
            tool_rotation,
        })
    }

    fn evaluate(&self, q: &[f64; JOINTS]) -> Evaluation {
        let chain = Chain::new(&self.kinematics, q);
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
pub(crate) fn rotation_vector(rotation: &Matrix3<f64>) -> Vector3<f64> {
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
