//! The patient's breathing: the simulator's ground truth for how the skin moves.
//!
//! The skin over the torso moves ventrally (bed `+z`) by
//! `phase(t) * amplitude(x, y) * lateral(x, y) * ends(y) * height(z)`:
//!
//! - `phase(t)` in `[0, 1]`: 0 at end of exhalation, 1 at end of inhalation. Inhalation
//!   takes 40 % of the cycle, exhalation 60 %, each a half cosine, so the motion is C1
//!   (velocity zero at both turning points).
//! - `amplitude`: [`Breathing::chest_amplitude_m`] over the rib cage,
//!   [`Breathing::belly_amplitude_m`] over the abdomen, blended with a smoothstep across
//!   the costal margin (3 cm either side, see [`Landmarks::costal_margin_m`]).
//! - `lateral`: 1 over the middle of the torso, smoothly to 0 at the flanks (from 55 % to
//!   100 % of [`Landmarks::torso_half_width_m`]).
//! - `ends`: smoothly from 0 at the sternal notch to 1 a quarter of the way down to the
//!   xiphoid, and from 1 at 30 % of the way from pubis to navel to 0 at the pubis.
//! - `height`: 0 for points within 20 % of the trunk's front height (mean of xiphoid and
//!   navel above the bed) of the bed, 1 above 50 %, smooth between, so the back does not
//!   move.
//!
//! Points outside the torso (beyond the flanks, above the notch, below the pubis) do not
//! move. Every factor is C1, so the field is C1 in space and time. Regions are in the
//! torso frame of the [`Landmarks`], so a posed body breathes the same way.

use nalgebra::{Point3, Vector3};
use thiserror::Error;

use crate::{BodyMesh, Landmarks, TorsoGeometry, smoothstep};

/// Share of the breathing cycle spent inhaling.
const INHALE_SHARE: f64 = 0.4;
/// Half-width of the chest-to-belly blend across the costal margin, metres.
const COSTAL_BLEND_M: f64 = 0.03;
/// Lateral position, as a share of the torso half-width, where the fade to the flank
/// starts and where it reaches zero.
const FLANK_FADE: (f64, f64) = (0.55, 1.0);
/// Fade in below the sternal notch, as a share of the notch-to-xiphoid distance.
const NOTCH_FADE_SHARE: f64 = 0.25;
/// Fade out above the pubis, as a share of the pubis-to-navel distance.
const PUBIS_FADE_SHARE: f64 = 0.3;
/// Height fade, as shares of the trunk's front height above the bed.
const HEIGHT_FADE: (f64, f64) = (0.2, 0.5);

/// Breathing rates accepted, breaths per minute (12-16 is typical at rest).
pub const RATE_RANGE_PER_MIN: (f64, f64) = (4.0, 40.0);
/// Largest amplitude accepted, metres.
pub const MAX_AMPLITUDE_M: f64 = 0.05;

/// Why breathing parameters were refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BreathingError {
    /// The rate is outside [`RATE_RANGE_PER_MIN`] or not a number.
    #[error("breathing rate {0} per minute is outside 4-40")]
    Rate(f64),
    /// An amplitude is negative, above [`MAX_AMPLITUDE_M`] or not a number.
    #[error("breathing amplitude {0} m is outside 0-0.05 m")]
    Amplitude(f64),
    /// The phase is not finite.
    #[error("breathing phase {0} rad is not finite")]
    Phase(f64),
}

/// A breathing pattern (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Breathing {
    /// Breaths per minute, 4-40 (12-16 typical at rest).
    pub rate_per_min: f64,
    /// Peak ventral skin displacement over the rib cage, metres.
    pub chest_amplitude_m: f64,
    /// Peak ventral skin displacement over the abdomen, metres.
    pub belly_amplitude_m: f64,
    /// Phase offset of the cycle, radians (`2 pi` is one breath).
    pub phase_rad: f64,
}

impl Default for Breathing {
    /// Quiet breathing: 14 per minute, 4 mm at the chest, 15 mm at the belly, phase 0.
    fn default() -> Self {
        Breathing {
            rate_per_min: 14.0,
            chest_amplitude_m: 0.004,
            belly_amplitude_m: 0.015,
            phase_rad: 0.0,
        }
    }
}

impl Breathing {
    /// A validated breathing pattern.
    pub fn new(
        rate_per_min: f64,
        chest_amplitude_m: f64,
        belly_amplitude_m: f64,
        phase_rad: f64,
    ) -> Result<Breathing, BreathingError> {
        let b = Breathing {
            rate_per_min,
            chest_amplitude_m,
            belly_amplitude_m,
            phase_rad,
        };
        b.validate()?;
        Ok(b)
    }

    /// No breathing (a held breath, or a rigid phantom): zero amplitudes.
    pub fn off() -> Breathing {
        Breathing {
            chest_amplitude_m: 0.0,
            belly_amplitude_m: 0.0,
            ..Breathing::default()
        }
    }

    /// Checks the fields are in range.
    pub fn validate(&self) -> Result<(), BreathingError> {
        let (lo, hi) = RATE_RANGE_PER_MIN;
        if !(lo..=hi).contains(&self.rate_per_min) {
            return Err(BreathingError::Rate(self.rate_per_min));
        }
        for a in [self.chest_amplitude_m, self.belly_amplitude_m] {
            if !(0.0..=MAX_AMPLITUDE_M).contains(&a) {
                return Err(BreathingError::Amplitude(a));
            }
        }
        if !self.phase_rad.is_finite() {
            return Err(BreathingError::Phase(self.phase_rad));
        }
        Ok(())
    }

    /// One breath, seconds.
    pub fn period_s(&self) -> f64 {
        60.0 / self.rate_per_min
    }

    /// The first time at or after 0 at which the patient is fully inhaled (phase 1),
    /// seconds.
    pub fn full_inhale_s(&self) -> f64 {
        let cycles = INHALE_SHARE - self.phase_rad / std::f64::consts::TAU;
        if !cycles.is_finite() {
            return 0.0;
        }
        (cycles - cycles.floor()) * self.period_s()
    }

    /// The displacement at full inhalation, the largest the point ever moves (for
    /// conservative views of the patient).
    pub fn peak_displacement_m(
        &self,
        landmarks: &Landmarks,
        point_in_bed: &Point3<f64>,
    ) -> Vector3<f64> {
        if self.chest_amplitude_m == 0.0 && self.belly_amplitude_m == 0.0 {
            return Vector3::zeros();
        }
        Vector3::new(
            0.0,
            0.0,
            self.spatial_m(&landmarks.geometry(), point_in_bed),
        )
    }

    /// Where in the cycle the patient is at `t_s`: 0 fully exhaled, 1 fully inhaled. C1 in
    /// time; 0 at `t_s = 0` with zero phase. Non-finite input gives 0.
    pub fn phase(&self, t_s: f64) -> f64 {
        let cycles = t_s * self.rate_per_min / 60.0 + self.phase_rad / std::f64::consts::TAU;
        if !cycles.is_finite() {
            return 0.0;
        }
        let u = cycles - cycles.floor();
        if u < INHALE_SHARE {
            (1.0 - (std::f64::consts::PI * u / INHALE_SHARE).cos()) / 2.0
        } else {
            (1.0 + (std::f64::consts::PI * (u - INHALE_SHARE) / (1.0 - INHALE_SHARE)).cos()) / 2.0
        }
    }

    /// The skin displacement at a point of the body's surface (bed frame) at `t_s`:
    /// ventral (`+z`), zero outside the torso. `landmarks` are those of the body at rest,
    /// posed like it.
    pub fn displacement_m(
        &self,
        landmarks: &Landmarks,
        point_in_bed: &Point3<f64>,
        t_s: f64,
    ) -> Vector3<f64> {
        let phase = self.phase(t_s);
        if phase == 0.0 || (self.chest_amplitude_m == 0.0 && self.belly_amplitude_m == 0.0) {
            return Vector3::zeros();
        }
        let g = landmarks.geometry();
        Vector3::new(0.0, 0.0, phase * self.spatial_m(&g, point_in_bed))
    }

    /// Peak displacement at a point (the displacement at full inhalation), metres.
    fn spatial_m(&self, g: &TorsoGeometry, p: &Point3<f64>) -> f64 {
        let c = g.coords(p.x, p.y);
        let (s, t) = (c.lateral_m, c.longitudinal_m);
        if t > g.t_notch || t < g.t_pubis {
            return 0.0;
        }
        let half_width = g.half_width(t);
        let lateral = 1.0
            - smoothstep(
                FLANK_FADE.0 * half_width,
                FLANK_FADE.1 * half_width,
                s.abs(),
            );
        let notch_fade = NOTCH_FADE_SHARE * (g.t_notch - g.t_xiphoid).max(0.0);
        let pubis_fade = PUBIS_FADE_SHARE * (g.t_navel - g.t_pubis).max(0.0);
        let ends = smoothstep(g.t_notch, g.t_notch - notch_fade, t)
            * smoothstep(g.t_pubis, g.t_pubis + pubis_fade, t);
        let height = smoothstep(HEIGHT_FADE.0 * g.front_z, HEIGHT_FADE.1 * g.front_z, p.z);
        let margin = g.costal(s);
        let chest_share = smoothstep(margin - COSTAL_BLEND_M, margin + COSTAL_BLEND_M, t);
        let amplitude = self.belly_amplitude_m
            + (self.chest_amplitude_m - self.belly_amplitude_m) * chest_share;
        amplitude * lateral * ends * height
    }

    /// `mesh` (the body at rest, with its `landmarks`) at `t_s`: every vertex displaced by
    /// [`Breathing::displacement_m`].
    pub fn deform(&self, mesh: &BodyMesh, landmarks: &Landmarks, t_s: f64) -> BodyMesh {
        let phase = self.phase(t_s);
        let g = landmarks.geometry();
        BodyMesh {
            vertices_m: mesh
                .vertices_m
                .iter()
                .map(|v| {
                    if phase == 0.0 {
                        *v
                    } else {
                        v + Vector3::new(0.0, 0.0, phase * self.spatial_m(&g, v))
                    }
                })
                .collect(),
            triangles: mesh.triangles.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(
        clippy::unwrap_used,
        clippy::expect_used,
        reason = "tests fail by panicking"
    )]

    use super::*;
    use crate::{BodyParams, PatientPose, synthesize};

    fn body() -> (BodyMesh, Landmarks) {
        let mesh = synthesize(&BodyParams::default()).unwrap();
        let l = Landmarks::from_mesh(&mesh).unwrap();
        (mesh, l)
    }

    /// Time of full inhalation with zero phase.
    fn peak_s(b: &Breathing) -> f64 {
        INHALE_SHARE * b.period_s()
    }

    #[test]
    fn validation() {
        assert!(Breathing::default().validate().is_ok());
        assert!(Breathing::off().validate().is_ok());
        assert!(Breathing::new(4.0, 0.0, 0.05, 1.0).is_ok());
        assert_eq!(
            Breathing::new(3.0, 0.004, 0.015, 0.0),
            Err(BreathingError::Rate(3.0))
        );
        assert!(matches!(
            Breathing::new(f64::NAN, 0.004, 0.015, 0.0),
            Err(BreathingError::Rate(_))
        ));
        assert_eq!(
            Breathing::new(14.0, -0.001, 0.015, 0.0),
            Err(BreathingError::Amplitude(-0.001))
        );
        assert_eq!(
            Breathing::new(14.0, 0.004, 0.06, 0.0),
            Err(BreathingError::Amplitude(0.06))
        );
        assert!(matches!(
            Breathing::new(14.0, 0.004, 0.015, f64::INFINITY),
            Err(BreathingError::Phase(_))
        ));
    }

    #[test]
    fn phase_is_periodic_smooth_and_asymmetric() {
        let b = Breathing::default();
        let period = b.period_s();
        assert!((period - 60.0 / 14.0).abs() < 1e-12);
        assert_eq!(b.phase(0.0), 0.0);
        assert!((b.phase(peak_s(&b)) - 1.0).abs() < 1e-12);
        assert!(b.phase(period).abs() < 1e-9);
        // Half a cycle in, the patient is exhaling, past the midpoint of inhalation.
        assert!(b.phase(period / 2.0) > 0.9);
        let dt = 1e-4;
        let mut max_step = 0.0_f64;
        let mut max_kink = 0.0_f64;
        let mut t = -period;
        while t < 2.0 * period {
            let (a, m, c) = (b.phase(t - dt), b.phase(t), b.phase(t + dt));
            assert!((0.0..=1.0).contains(&m));
            assert!((b.phase(t + period) - m).abs() < 1e-9);
            max_step = max_step.max((c - m).abs());
            // Second difference stays O(dt^2): no kinks (C1).
            max_kink = max_kink.max((c - 2.0 * m + a).abs());
            t += 0.0137;
        }
        assert!(max_step < 1e-3);
        assert!(max_kink < 1e-6, "{max_kink}");
        let shifted = Breathing {
            phase_rad: std::f64::consts::PI,
            ..b
        };
        assert!((shifted.phase(0.0) - b.phase(period / 2.0)).abs() < 1e-12);
        for phase_rad in [0.0, 1.0, 3.0, -2.0, 40.0] {
            let b = Breathing { phase_rad, ..b };
            let t = b.full_inhale_s();
            assert!((0.0..period).contains(&t));
            assert!((b.phase(t) - 1.0).abs() < 1e-9, "phase {phase_rad}");
        }
    }

    #[test]
    fn off_does_not_move() {
        let (mesh, l) = body();
        let b = Breathing::off();
        for t in [0.0, 0.7, 1.9, 3.3] {
            assert_eq!(b.displacement_m(&l, &l.navel_m, t), Vector3::zeros());
            assert_eq!(b.deform(&mesh, &l, t), mesh);
        }
    }

    #[test]
    fn chest_and_belly_move_by_their_amplitudes() {
        let (mesh, l) = body();
        let b = Breathing::default();
        let t = peak_s(&b);
        let mid_chest = Point3::new(
            0.0,
            (l.sternal_notch_m.y + l.xiphoid_m.y) / 2.0,
            l.xiphoid_m.z,
        );
        let d = b.displacement_m(&l, &mid_chest, t);
        assert!((d.z - 0.004).abs() < 1e-9, "chest {}", d.z);
        assert_eq!((d.x, d.y), (0.0, 0.0));
        let d = b.displacement_m(&l, &l.navel_m, t);
        assert!((d.z - 0.015).abs() < 1e-9, "belly {}", d.z);
        assert!((b.peak_displacement_m(&l, &l.navel_m) - d).norm() < 1e-12);
        // Over the whole deformed mesh: the largest motion is the belly's, and the chest's
        // skin moves by about its amplitude.
        let moved = b.deform(&mesh, &l, t);
        let mut max_chest = 0.0_f64;
        let mut max_all = 0.0_f64;
        for (v, w) in mesh.vertices_m.iter().zip(&moved.vertices_m) {
            let dz = w.z - v.z;
            assert!(dz >= 0.0 && (w.x, w.y) == (v.x, v.y));
            max_all = max_all.max(dz);
            if v.y > l.xiphoid_m.y + COSTAL_BLEND_M && v.y < l.sternal_notch_m.y {
                max_chest = max_chest.max(dz);
            }
        }
        assert!((max_all - 0.015).abs() < 1e-6, "{max_all}");
        assert!((max_chest - 0.004).abs() < 1e-6, "{max_chest}");
    }

    #[test]
    fn flanks_back_and_outside_do_not_move() {
        let (mesh, l) = body();
        let b = Breathing::default();
        let t = peak_s(&b);
        let zero = |p: Point3<f64>| b.displacement_m(&l, &p, t).z;
        // Flanks.
        assert_eq!(zero(l.waist_left_m), 0.0);
        assert_eq!(zero(l.chest_right_m), 0.0);
        assert_eq!(
            zero(Point3::new(l.waist_left_m.x + 0.02, l.navel_m.y, 0.15)),
            0.0
        );
        // The back, on the bed.
        assert_eq!(zero(Point3::new(0.0, l.navel_m.y, 0.01)), 0.0);
        // Neck, pelvis, legs, arms.
        assert_eq!(
            zero(Point3::new(0.0, l.sternal_notch_m.y + 0.01, 0.15)),
            0.0
        );
        assert_eq!(
            zero(Point3::new(0.0, l.pubic_symphysis_m.y - 0.01, 0.15)),
            0.0
        );
        assert_eq!(zero(Point3::new(0.1, -0.5, 0.1)), 0.0);
        assert_eq!(zero(Point3::new(0.45, 0.0, 0.3)), 0.0);
        // The lowest vertices (the back) never move.
        let moved = b.deform(&mesh, &l, t);
        for (v, w) in mesh.vertices_m.iter().zip(&moved.vertices_m) {
            if v.z < 0.03 {
                assert_eq!(v, w);
            }
        }
    }

    #[test]
    fn displacement_is_smooth_in_space_and_follows_the_pose() {
        let (_, l) = body();
        let b = Breathing::default();
        let t = peak_s(&b);
        let f = |p: Point3<f64>| b.displacement_m(&l, &p, t).z;
        // Along lines through every blend (ends, costal margin, flanks, bed): bounded slope
        // (continuous) and second differences of order h^2 (no kinks: C1).
        let h = 1e-4;
        let lines: [(Point3<f64>, Vector3<f64>, f64); 4] = [
            // Midline, pubis to notch.
            (
                Point3::new(0.0, l.pubic_symphysis_m.y - 0.02, 0.2),
                Vector3::y(),
                l.sternal_notch_m.y - l.pubic_symphysis_m.y + 0.04,
            ),
            // Off the midline, across the costal margin.
            (
                Point3::new(0.07, l.navel_m.y, 0.2),
                Vector3::y(),
                l.sternal_notch_m.y - l.navel_m.y,
            ),
            // Across the waist, flank to flank.
            (
                Point3::new(-0.25, l.navel_m.y - 0.02, 0.2),
                Vector3::x(),
                0.5,
            ),
            // Up from the bed at the navel.
            (Point3::new(0.0, l.navel_m.y, 0.0), Vector3::z(), 0.25),
        ];
        for (start, dir, length) in lines {
            let mut max_slope = 0.0_f64;
            let mut s = 0.0;
            while s < length {
                let p = start + dir * s;
                let (a, m, c) = (f(p - dir * h), f(p), f(p + dir * h));
                max_slope = max_slope.max((c - a).abs() / (2.0 * h));
                assert!((c - 2.0 * m + a).abs() < 5e-6, "kink at {p:?}");
                s += 3.7e-4;
            }
            assert!(max_slope < 1.0, "slope {max_slope} along {dir:?}");
        }
        let pose = PatientPose {
            x_m: -0.05,
            y_m: 0.1,
            yaw_rad: -0.25,
        };
        let posed = l.posed(&pose);
        for p in [l.navel_m, l.xiphoid_m, Point3::new(0.05, 0.1, 0.2)] {
            let a = b.displacement_m(&l, &p, t);
            let q = pose.apply_to_point(&p);
            assert!((b.displacement_m(&posed, &q, t) - a).norm() < 1e-12);
        }
    }
}
