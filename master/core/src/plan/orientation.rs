//! How the probe is turned at a landing point: its z axis along the inward surface normal
//! (Ma et al. eq. 2) and its in-plane rotation, either the protocol default (the transducer
//! array across the body) or a cardiac-view prior from Hao et al. (Tables 1-2), expressed
//! relative to a body frame.
//!
//! **Body frame** (`body`): x towards the patient's left, y towards the head, z anterior
//! (out of the front of a supine patient), a right-handed frame like the `bed` frame of
//! docs/frames.md for a patient lying straight on the bed; its origin does not matter here.
//!
//! **Reference probe frame** at a landing point with inward normal `n`: z = `n`, x = the
//! body's x axis (patient's left) projected into the tangent plane, y = z × x (towards the
//! feet on a supine patient). This is Hao et al.'s initial probe posture (the probe's axes
//! perpendicular to the body's lateral, anterior and inferior planes) placed on the skin.
//!
//! **Priors**: Hao et al. record the final probe pose relative to that reference as Euler
//! angles in the order XYZ (roll about x, then pitch about the new y, then yaw about the
//! new z; intrinsic). [`CardiacView::prior_mean`] holds Table 1's means and
//! [`CardiacView::prior_sd`] its standard deviations. Mapping Hao et al.'s reference planes
//! onto these axes is this module's reading of the paper (its figures are not in the text).

use nalgebra::{Isometry3, Rotation3, UnitQuaternion, Vector3};

use super::refusal::PlanRefusal;

/// The patient's body axes in the robot base frame. See the module docs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyFrame {
    /// Rotation taking body-frame directions to robot base directions.
    pub robot_base_from_body: UnitQuaternion<f64>,
}

impl BodyFrame {
    /// A body frame from the patient's left and head directions in the robot base frame
    /// (the head direction is made perpendicular to the left one). `None` if they are
    /// parallel, zero or not finite.
    pub fn from_axes(left: &Vector3<f64>, head: &Vector3<f64>) -> Option<BodyFrame> {
        let x = left.try_normalize(1e-12)?;
        let y = (head - x * x.dot(head)).try_normalize(1e-9)?;
        let z = x.cross(&y);
        let rotation = Rotation3::from_basis_unchecked(&[x, y, z]);
        Some(BodyFrame {
            robot_base_from_body: UnitQuaternion::from_rotation_matrix(&rotation),
        })
    }

    /// The body frame of a patient lying straight on the bed: the bed's own axes.
    pub fn from_bed(robot_base_from_bed: &Isometry3<f64>) -> BodyFrame {
        BodyFrame {
            robot_base_from_body: robot_base_from_bed.rotation,
        }
    }

    /// The patient's left, robot base frame (unit).
    pub fn left(&self) -> Vector3<f64> {
        self.robot_base_from_body * Vector3::x()
    }
}

/// Euler angles of a probe pose relative to the reference probe frame, radians (the roll,
/// pitch and yaw of Hao et al., in XYZ order).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EulerPrior {
    /// About the reference x axis (the array direction), radians.
    pub roll_rad: f64,
    /// About the rolled y axis, radians.
    pub pitch_rad: f64,
    /// About the resulting z axis (the probe axis), radians.
    pub yaw_rad: f64,
}

/// The cardiac windows Hao et al. measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CardiacView {
    /// Apical four-chamber.
    ApicalFourChamber,
    /// Parasternal long axis.
    ParasternalLongAxis,
    /// Parasternal short axis.
    ParasternalShortAxis,
}

impl CardiacView {
    /// Hao et al. Table 1 means (A4C −36.2/27.8/167.5°, PLAX 15.8/1.9/45.4°,
    /// PSSA 8.4/−3.6/125.7°, roll/pitch/yaw).
    pub fn prior_mean(self) -> EulerPrior {
        let (r, p, y) = match self {
            CardiacView::ApicalFourChamber => (-36.2, 27.8, 167.5),
            CardiacView::ParasternalLongAxis => (15.8, 1.9, 45.4),
            CardiacView::ParasternalShortAxis => (8.4, -3.6, 125.7),
        };
        degrees(r, p, y)
    }

    /// Hao et al. Table 1 standard deviations (A4C 4.8/5.7/9.4°, PLAX 6.2/4.9/12.1°,
    /// PSSA 5.2/4.3/7.1°).
    pub fn prior_sd(self) -> EulerPrior {
        let (r, p, y) = match self {
            CardiacView::ApicalFourChamber => (4.8, 5.7, 9.4),
            CardiacView::ParasternalLongAxis => (6.2, 4.9, 12.1),
            CardiacView::ParasternalShortAxis => (5.2, 4.3, 7.1),
        };
        degrees(r, p, y)
    }
}

fn degrees(r: f64, p: f64, y: f64) -> EulerPrior {
    EulerPrior {
        roll_rad: r.to_radians(),
        pitch_rad: p.to_radians(),
        yaw_rad: y.to_radians(),
    }
}

/// How to turn the probe at a landing point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ProbeOrientation {
    /// The protocol default: the probe axis along the inward normal, the array (x) across
    /// the body (towards the patient's left), then turned by `in_plane_rad` about the
    /// probe axis (positive: right-handed about the inward normal).
    Across {
        /// Extra rotation about the probe axis, radians.
        in_plane_rad: f64,
    },
    /// A Hao et al. prior relative to the reference probe frame. With `tilt` false only the
    /// yaw is applied (the axis stays on the normal, as the landing contract and the
    /// ambulance's goal check expect); with `tilt` true roll and pitch tilt the axis off
    /// the normal as the sonographers held it (the ambulance accepts up to 60 degrees).
    Prior {
        /// The Euler angles.
        prior: EulerPrior,
        /// Whether roll and pitch are applied.
        tilt: bool,
    },
}

impl Default for ProbeOrientation {
    fn default() -> Self {
        ProbeOrientation::Across { in_plane_rad: 0.0 }
    }
}

/// The probe's rotation `robot_base_from_probe_tip` at a landing point whose inward unit
/// normal is `inward`. Refuses a non-finite angle, or a normal parallel to the body's
/// left axis (no in-plane reference).
pub fn probe_rotation(
    inward: &Vector3<f64>,
    body: &BodyFrame,
    orientation: &ProbeOrientation,
) -> Result<UnitQuaternion<f64>, PlanRefusal> {
    let z = inward.try_normalize(1e-9).ok_or(PlanRefusal::Orientation(
        "the surface normal is zero or not finite",
    ))?;
    let left = body.left();
    let x = (left - z * z.dot(&left))
        .try_normalize(1e-6)
        .ok_or(PlanRefusal::Orientation(
            "the surface normal is parallel to the body's left axis",
        ))?;
    let y = z.cross(&x);
    let reference =
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_basis_unchecked(&[x, y, z]));
    let local = match orientation {
        ProbeOrientation::Across { in_plane_rad } => {
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), *in_plane_rad)
        }
        ProbeOrientation::Prior { prior, tilt } => {
            let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), prior.yaw_rad);
            if *tilt {
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), prior.roll_rad)
                    * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), prior.pitch_rad)
                    * yaw
            } else {
                yaw
            }
        }
    };
    let rotation = reference * local;
    if rotation.coords.iter().all(|v| v.is_finite()) {
        Ok(rotation)
    } else {
        Err(PlanRefusal::Orientation(
            "an orientation angle is not finite",
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn supine() -> BodyFrame {
        BodyFrame::from_axes(&Vector3::x(), &Vector3::y()).expect("axes")
    }

    #[test]
    fn default_puts_the_axis_on_the_normal_and_the_array_across_the_body() {
        let inward = Vector3::new(0.2, -0.1, -1.0).normalize();
        let q = probe_rotation(&inward, &supine(), &ProbeOrientation::default()).expect("ok");
        assert!((q * Vector3::z() - inward).norm() < 1e-12);
        let x = q * Vector3::x();
        assert!(x.dot(&inward).abs() < 1e-12);
        // Within the tangent plane, the array points as far to the left as it can.
        assert!(x.x > 0.95);
        let turned = probe_rotation(
            &inward,
            &supine(),
            &ProbeOrientation::Across {
                in_plane_rad: std::f64::consts::FRAC_PI_2,
            },
        )
        .expect("ok");
        assert!((turned * Vector3::z() - inward).norm() < 1e-12);
        assert!((turned * Vector3::x()).dot(&x).abs() < 1e-12);
    }

    #[test]
    fn priors_tilt_only_when_asked() {
        let inward = -Vector3::z();
        let prior = CardiacView::ApicalFourChamber.prior_mean();
        let flat = probe_rotation(
            &inward,
            &supine(),
            &ProbeOrientation::Prior { prior, tilt: false },
        )
        .expect("ok");
        assert!((flat * Vector3::z() - inward).norm() < 1e-12);
        let reference =
            probe_rotation(&inward, &supine(), &ProbeOrientation::default()).expect("ok");
        assert!((reference.angle_to(&flat) - 167.5f64.to_radians()).abs() < 1e-9);
        let tilted = probe_rotation(
            &inward,
            &supine(),
            &ProbeOrientation::Prior { prior, tilt: true },
        )
        .expect("ok");
        let tilt = (tilted * Vector3::z()).angle(&inward);
        let expected = (prior.roll_rad.cos() * prior.pitch_rad.cos()).acos();
        assert!((tilt - expected).abs() < 1e-9);
    }

    #[test]
    fn degenerate_normals_are_refused() {
        let body = supine();
        for n in [
            Vector3::zeros(),
            Vector3::x(),
            Vector3::new(f64::NAN, 0.0, 1.0),
        ] {
            assert!(probe_rotation(&n, &body, &ProbeOrientation::default()).is_err());
        }
        let nan = ProbeOrientation::Across {
            in_plane_rad: f64::NAN,
        };
        assert!(probe_rotation(&-Vector3::z(), &body, &nan).is_err());
        assert!(BodyFrame::from_axes(&Vector3::x(), &Vector3::x()).is_none());
    }
}
