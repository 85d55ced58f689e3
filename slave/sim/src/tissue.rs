//! Tissue contact: a nonlinear spring-damper along the skin's normal with tangential
//! friction. The skin moves (breathing), and its stiffness depends on the body region.
//!
//! Normal force for an indentation `d` (metres) and indentation rate `d'`:
//! `F = k d^2 / (d + d_knee) + c d'` (never negative). The spring hardens from zero at first
//! touch towards the body-region constant `k` once `d` exceeds the knee; ISO/TS 15066
//! (Annex A, table A.2) gives effective spring constants of 25 N/mm for the chest and
//! 10 N/mm for the belly, used here as `k`. Friction is Coulomb's, smoothed near zero
//! sliding speed so the integration stays stable.

use nalgebra::Vector3;

/// Where the skin is at one (x, y) of the bed, at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkinPoint {
    /// Skin height above the bed top, metres (bed frame z).
    pub height_m: f64,
    /// Outward (upward-ish) unit normal in the bed frame.
    pub normal: Vector3<f64>,
    /// Region spring constant `k`, N/m.
    pub stiffness_n_per_m: f64,
}

/// A skin surface the probe can press on.
pub trait Skin: Send + Sync {
    /// The skin at bed-frame `(x_m, y_m)` at simulation time `t_s`; `None` where there is
    /// no patient (bare bed or floor).
    fn skin_at(&self, x_m: f64, y_m: f64, t_s: f64) -> Option<SkinPoint>;
}

/// Tissue constants other than the region stiffness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TissueModel {
    /// Indentation at which the spring reaches half its asymptotic slope, metres.
    pub knee_m: f64,
    /// Damping along the normal, N s/m.
    pub damping_n_s_per_m: f64,
    /// Coulomb friction coefficient between gel-covered skin and probe.
    pub friction: f64,
    /// Sliding speed below which friction is smoothed, m/s.
    pub friction_smoothing_m_per_s: f64,
}

impl Default for TissueModel {
    fn default() -> Self {
        TissueModel {
            knee_m: 0.010,
            damping_n_s_per_m: 40.0,
            friction: 0.2,
            friction_smoothing_m_per_s: 0.002,
        }
    }
}

/// ISO/TS 15066 effective spring constant for the chest, N/m.
pub const CHEST_STIFFNESS_N_PER_M: f64 = 25_000.0;
/// ISO/TS 15066 effective spring constant for the belly, N/m.
pub const BELLY_STIFFNESS_N_PER_M: f64 = 10_000.0;
/// Elsewhere on the body (flanks, neck, pelvis), N/m: between the two.
pub const OTHER_STIFFNESS_N_PER_M: f64 = 15_000.0;

impl TissueModel {
    /// The force the skin exerts on a probe tip at `tip_in_bed` moving at
    /// `velocity_in_bed`, where the skin is `skin` now and was `skin_before` one `dt_s`
    /// earlier (for the skin's own speed). Zero out of contact.
    pub fn force_on_probe(
        &self,
        skin: &SkinPoint,
        skin_before: &SkinPoint,
        tip_in_bed: &Vector3<f64>,
        velocity_in_bed: &Vector3<f64>,
        dt_s: f64,
    ) -> Vector3<f64> {
        let normal = skin.normal;
        // Indentation along the normal: how far the tip sits below the skin.
        let depth_m = (skin.height_m - tip_in_bed.z) * normal.z;
        if depth_m <= 0.0 {
            return Vector3::zeros();
        }
        let skin_speed_m_per_s = if dt_s > 0.0 {
            (skin.height_m - skin_before.height_m) / dt_s * normal.z
        } else {
            0.0
        };
        let depth_rate_m_per_s = skin_speed_m_per_s - velocity_in_bed.dot(&normal);
        let spring_n = skin.stiffness_n_per_m * depth_m * depth_m / (depth_m + self.knee_m);
        let normal_n = (spring_n + self.damping_n_s_per_m * depth_rate_m_per_s).max(0.0);
        let sliding = velocity_in_bed - normal * velocity_in_bed.dot(&normal);
        let sliding_speed = sliding.norm();
        let friction = match sliding.try_normalize(1e-12) {
            Some(direction) => {
                -direction
                    * self.friction
                    * normal_n
                    * (sliding_speed / self.friction_smoothing_m_per_s).tanh()
            }
            None => Vector3::zeros(),
        };
        normal * normal_n + friction
    }
}

/// A flat slab of tissue at a fixed height, for tests that need no body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatSkin {
    /// Height above the bed, metres.
    pub height_m: f64,
    /// Spring constant, N/m.
    pub stiffness_n_per_m: f64,
}

impl Skin for FlatSkin {
    fn skin_at(&self, _x_m: f64, _y_m: f64, _t_s: f64) -> Option<SkinPoint> {
        Some(SkinPoint {
            height_m: self.height_m,
            normal: Vector3::z(),
            stiffness_n_per_m: self.stiffness_n_per_m,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(height_m: f64, k: f64) -> SkinPoint {
        SkinPoint {
            height_m,
            normal: Vector3::z(),
            stiffness_n_per_m: k,
        }
    }

    #[test]
    fn no_force_above_the_skin_and_a_hardening_spring_below() {
        let model = TissueModel::default();
        let skin = flat(0.2, CHEST_STIFFNESS_N_PER_M);
        let above = model.force_on_probe(
            &skin,
            &skin,
            &Vector3::new(0.0, 0.0, 0.21),
            &Vector3::zeros(),
            0.001,
        );
        assert_eq!(above, Vector3::zeros());
        let f1 = model
            .force_on_probe(
                &skin,
                &skin,
                &Vector3::new(0.0, 0.0, 0.199),
                &Vector3::zeros(),
                0.001,
            )
            .z;
        let f2 = model
            .force_on_probe(
                &skin,
                &skin,
                &Vector3::new(0.0, 0.0, 0.198),
                &Vector3::zeros(),
                0.001,
            )
            .z;
        assert!(f1 > 0.0 && f2 > 2.0 * f1, "hardening: {f1} then {f2}");
        // Deep in, the slope approaches the ISO constant.
        let deep = |d: f64| {
            model
                .force_on_probe(
                    &skin,
                    &skin,
                    &Vector3::new(0.0, 0.0, 0.2 - d),
                    &Vector3::zeros(),
                    0.001,
                )
                .z
        };
        let slope = (deep(0.101) - deep(0.100)) / 0.001;
        assert!(slope > 0.95 * CHEST_STIFFNESS_N_PER_M && slope < CHEST_STIFFNESS_N_PER_M);
    }

    #[test]
    fn the_chest_is_stiffer_than_the_belly_and_friction_opposes_sliding() {
        let model = TissueModel::default();
        let tip = Vector3::new(0.0, 0.0, 0.198);
        let chest = model.force_on_probe(
            &flat(0.2, CHEST_STIFFNESS_N_PER_M),
            &flat(0.2, CHEST_STIFFNESS_N_PER_M),
            &tip,
            &Vector3::zeros(),
            0.001,
        );
        let belly = model.force_on_probe(
            &flat(0.2, BELLY_STIFFNESS_N_PER_M),
            &flat(0.2, BELLY_STIFFNESS_N_PER_M),
            &tip,
            &Vector3::zeros(),
            0.001,
        );
        assert!(chest.z > 2.0 * belly.z);
        let sliding = model.force_on_probe(
            &flat(0.2, BELLY_STIFFNESS_N_PER_M),
            &flat(0.2, BELLY_STIFFNESS_N_PER_M),
            &tip,
            &Vector3::new(0.01, 0.0, 0.0),
            0.001,
        );
        assert!(sliding.x < 0.0);
        assert!(sliding.x.abs() <= model.friction * sliding.z + 1e-12);
    }
}
