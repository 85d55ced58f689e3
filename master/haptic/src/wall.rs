//! The virtual wall: devices with force output feel the patient surface.

use nalgebra::{Point3, Vector3};

use crate::TriangleSurface;

/// Virtual wall: when the cursor is below the surface (signed distance < 0), a spring
/// force along the outward normal, `stiffness_n_per_m * depth`, capped at `max_force_n`;
/// zero outside.
///
/// The force is in the scene frame; the caller rotates it into the device frame (and
/// divides by the mapping scale if it wants the spring felt per device metre).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VirtualWall {
    /// Spring stiffness (newtons per metre of penetration).
    pub stiffness_n_per_m: f64,
    /// Largest force commanded (newtons), to stay within the device's safe output.
    pub max_force_n: f64,
}

impl VirtualWall {
    /// The wall force for the cursor at `cursor_m` (scene frame, newtons); zero outside
    /// the surface, for a non-finite cursor or non-positive/non-finite parameters.
    pub fn force_n(&self, surface: &TriangleSurface, cursor_m: &Point3<f64>) -> Vector3<f64> {
        let Some(hit) = surface.closest(cursor_m) else {
            return Vector3::zeros();
        };
        if hit.distance_m >= 0.0 {
            return Vector3::zeros();
        }
        let cap = if self.max_force_n.is_finite() {
            self.max_force_n.max(0.0)
        } else {
            0.0
        };
        let magnitude = (self.stiffness_n_per_m * -hit.distance_m).clamp(0.0, cap);
        if magnitude.is_finite() {
            hit.outward_normal.into_inner() * magnitude
        } else {
            Vector3::zeros()
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    /// The unit square in z = 0 facing +z (two triangles).
    fn floor() -> TriangleSurface {
        TriangleSurface::new(
            vec![
                Point3::new(0.0, 0.0, 0.0),
                Point3::new(1.0, 0.0, 0.0),
                Point3::new(1.0, 1.0, 0.0),
                Point3::new(0.0, 1.0, 0.0),
            ],
            vec![[0, 1, 2], [0, 2, 3]],
        )
        .unwrap()
    }

    const WALL: VirtualWall = VirtualWall {
        stiffness_n_per_m: 500.0,
        max_force_n: 3.0,
    };

    #[test]
    fn zero_outside() {
        assert_eq!(
            WALL.force_n(&floor(), &Point3::new(0.5, 0.5, 0.01)),
            Vector3::zeros()
        );
        assert_eq!(
            WALL.force_n(&floor(), &Point3::new(0.5, f64::NAN, -0.01)),
            Vector3::zeros()
        );
    }

    #[test]
    fn spring_inside_along_the_outward_normal() {
        let f = WALL.force_n(&floor(), &Point3::new(0.3, 0.6, -0.002));
        assert!((f - Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-9);
    }

    #[test]
    fn capped_deep_inside() {
        let f = WALL.force_n(&floor(), &Point3::new(0.3, 0.6, -0.05));
        assert!((f - Vector3::new(0.0, 0.0, 3.0)).norm() < 1e-9);
        let broken = VirtualWall {
            stiffness_n_per_m: f64::NAN,
            max_force_n: 3.0,
        };
        assert_eq!(
            broken.force_n(&floor(), &Point3::new(0.3, 0.6, -0.05)),
            Vector3::zeros()
        );
    }
}
