//! From an operator's choice to a plan: a named exam target on the fitted torso, or a
//! picked surface point, becomes a landing on the live surface and a clear arc to it.
//!
//! The model gives *where* (the landmark on the fitted surface, local offsets included)
//! and a first guess of the outward normal; the live cloud gives the surface point and
//! the patch normal ([`landing_pose`]); the protocol gives the probe's rotation about its
//! axis ([`orientation_for`]). When the arm cannot reach the first rotation, the next
//! ones in [`IN_PLANE_TRIES_DEG`] are tried (the image plane turns, the contact does not
//! move).

use nalgebra::{Point3, Vector3};
use teleecho_protocol::PlanId;

use super::landing::{Landing, LandingConfig, SurfaceCloud, landing_pose};
use super::orientation::{BodyFrame, EulerPrior, ProbeOrientation};
use super::planner::{PlannedLanding, PlannerConfig, plan_landing};
use super::reach::ReachModel;
use super::refusal::PlanRefusal;
use crate::fit::Fit;
use crate::plan::ObstacleSet;
use crate::shape::{ModelLandmark, TorsoModel};

/// In-plane probe rotations tried, nearest the protocol's choice first, degrees.
pub const IN_PLANE_TRIES_DEG: [f64; 11] = [
    0.0, 15.0, -15.0, 30.0, -30.0, 45.0, -45.0, 60.0, -60.0, 90.0, -90.0,
];

/// What the operator asked for, placed on the fitted patient (robot base frame).
#[derive(Debug, Clone, PartialEq)]
pub struct TargetGoal {
    /// The target's name (a landmark's, or "picked point").
    pub name: String,
    /// Where on the fitted surface, metres.
    pub point_m: Point3<f64>,
    /// The fitted surface's outward normal there: the guess the live patch starts from.
    pub outward_guess: Vector3<f64>,
    /// The patient's axes, from the fitted model's frame.
    pub body: BodyFrame,
    /// The probe's rotation about its axis, before any in-plane retry.
    pub orientation: ProbeOrientation,
}

impl TargetGoal {
    /// The landmark `landmark` of `model` on `fit`.
    pub fn landmark(
        fit: &Fit,
        model: &TorsoModel,
        landmark: &ModelLandmark,
    ) -> Result<TargetGoal, PlanRefusal> {
        let fitted = fit
            .shape_in_robot_base(&model.model)
            .map_err(|_| PlanRefusal::InvalidInput("the fit does not match the model"))?;
        let resolved = landmark
            .resolve(&model.original_index)
            .map_err(|_| PlanRefusal::InvalidInput("the landmark is not on the model"))?;
        let point_m = resolved.position(&fitted).ok_or(PlanRefusal::InvalidInput(
            "the landmark is not finite on the fitted shape",
        ))?;
        let outward_guess = resolved
            .triangle_normal(&fitted)
            .ok_or(PlanRefusal::InvalidInput(
                "the landmark's triangle is degenerate on the fitted shape",
            ))?;
        Ok(TargetGoal {
            name: landmark.name.clone(),
            point_m,
            outward_guess,
            body: body_frame(fit)?,
            orientation: orientation_for(landmark, 0.0),
        })
    }

    /// A surface point the operator picked (e.g. with the haptic cursor), with the outward
    /// normal guess there; the probe lies across the body.
    pub fn picked(
        fit: &Fit,
        point_m: Point3<f64>,
        outward_guess: Vector3<f64>,
    ) -> Result<TargetGoal, PlanRefusal> {
        Ok(TargetGoal {
            name: "picked point".into(),
            point_m,
            outward_guess,
            body: body_frame(fit)?,
            orientation: ProbeOrientation::Across { in_plane_rad: 0.0 },
        })
    }

    /// The landing on the live surface with the probe turned `extra_rad` further about its
    /// axis.
    pub fn landing(
        &self,
        surface: &SurfaceCloud,
        extra_rad: f64,
        config: &LandingConfig,
    ) -> Result<Landing, PlanRefusal> {
        landing_pose(
            surface,
            &self.point_m,
            &self.outward_guess,
            &self.body,
            &turned(&self.orientation, extra_rad),
            config,
        )
    }

    /// The plan to this goal from `start`: the landing at each in-plane rotation of
    /// [`IN_PLANE_TRIES_DEG`] in turn until the arm reaches one (`reach` is restarted per
    /// try); any refusal other than reach ends the search.
    #[allow(
        clippy::too_many_arguments,
        reason = "the planner's whole input, named"
    )]
    pub fn plan(
        &self,
        plan_id: PlanId,
        label: &str,
        start: &nalgebra::Isometry3<f64>,
        surface: &SurfaceCloud,
        obstacles: &ObstacleSet,
        reach: &mut dyn ReachModel,
        landing: &LandingConfig,
        config: &PlannerConfig,
    ) -> Result<PlannedLanding, PlanRefusal> {
        let mut last = Err(PlanRefusal::InvalidInput("no in-plane rotation tried"));
        for degrees in IN_PLANE_TRIES_DEG {
            let touch = self.landing(surface, degrees.to_radians(), landing)?;
            reach.restart();
            last = plan_landing(plan_id, label, start, &touch, obstacles, reach, config);
            if !matches!(last, Err(PlanRefusal::Unreachable { .. })) {
                break;
            }
        }
        last
    }
}

/// The probe rotation at a landmark: a cardiac window's Hao et al. prior (its yaw; the axis
/// stays on the normal), else the protocol default across the body; turned by
/// `extra_rad` about the axis.
pub fn orientation_for(landmark: &ModelLandmark, extra_rad: f64) -> ProbeOrientation {
    let base = match landmark.orientation_prior {
        Some(prior) => ProbeOrientation::Prior {
            prior: EulerPrior {
                roll_rad: prior.roll_mean_rad,
                pitch_rad: prior.pitch_mean_rad,
                yaw_rad: prior.yaw_mean_rad,
            },
            tilt: false,
        },
        None => ProbeOrientation::Across { in_plane_rad: 0.0 },
    };
    turned(&base, extra_rad)
}

/// `orientation` turned `extra_rad` further about the probe axis.
fn turned(orientation: &ProbeOrientation, extra_rad: f64) -> ProbeOrientation {
    match *orientation {
        ProbeOrientation::Prior { prior, tilt } => ProbeOrientation::Prior {
            prior: EulerPrior {
                yaw_rad: prior.yaw_rad + extra_rad,
                ..prior
            },
            tilt,
        },
        ProbeOrientation::Across { in_plane_rad } => ProbeOrientation::Across {
            in_plane_rad: in_plane_rad + extra_rad,
        },
    }
}

/// The patient's axes from the fitted model frame (model x: patient's left, y: head).
fn body_frame(fit: &Fit) -> Result<BodyFrame, PlanRefusal> {
    let rotation = fit.robot_base_from_model.rotation;
    BodyFrame::from_axes(&(rotation * Vector3::x()), &(rotation * Vector3::y())).ok_or(
        PlanRefusal::InvalidInput("the fitted model's axes are degenerate"),
    )
}
