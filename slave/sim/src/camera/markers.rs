//! The three coloured co-registration markers on the bed top (Zhang et al. III.A: "three
//! markers with different colours ... each marker is a cluster of points, its geometric
//! centre is its position").
//!
//! Each marker is a flat disc lying on the bed top. Its position is the geometric centre
//! of its visible top face, which is what the centroid of its depth cluster measures.
//! The default set sits where both default cameras see it past the patient (an average
//! adult) and the arm at home: two at the head end of the bed, beside the head (the head
//! ends about 0.55 m headwards of the torso centre, so the bed top there is bare at the
//! sides), and one in the middle beyond the head. A marker beside the torso is seen by the
//! far camera across the body, which hides part of the disc and pulls its centroid by
//! several millimetres (measured: 3.5 mm noise-free for a marker beside the hip), so all
//! three sit where nothing can cover them. The three span a triangle 0.76 m wide and
//! 0.27 m long.

use nalgebra::Point3;

use super::scene::{Rgb, Scene};

/// Diameter of a default marker, metres.
pub const MARKER_DIAMETER_M: f64 = 0.06;
/// Thickness of a default marker, metres.
pub const MARKER_THICKNESS_M: f64 = 0.003;
/// Sides of a marker disc's polygon.
const MARKER_SEGMENTS: u32 = 32;

/// One co-registration marker: a coloured disc on the bed top.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Name used in reports and scene parts, e.g. `"red"`.
    pub name: String,
    /// Its paint, a saturated colour the marker finder's HSV window selects.
    pub rgb: Rgb,
    /// Geometric centre of its top face, bed frame, metres (`z` = its thickness).
    pub centre_in_bed: Point3<f64>,
    /// Disc diameter, metres.
    pub diameter_m: f64,
    /// Disc thickness, metres.
    pub thickness_m: f64,
}

impl Marker {
    /// A default-sized disc ([`MARKER_DIAMETER_M`], [`MARKER_THICKNESS_M`]) of colour `rgb`
    /// lying on the bed top at `(x_m, y_m)` (bed frame).
    pub fn on_bed(name: &str, rgb: Rgb, x_m: f64, y_m: f64) -> Marker {
        Marker {
            name: name.to_owned(),
            rgb,
            centre_in_bed: Point3::new(x_m, y_m, MARKER_THICKNESS_M),
            diameter_m: MARKER_DIAMETER_M,
            thickness_m: MARKER_THICKNESS_M,
        }
    }
}

/// The default markers: red at the head end on the patient's right, green at the head end
/// on the left, blue at the middle of the head end (see the module docs).
pub fn default_markers() -> [Marker; 3] {
    [
        Marker::on_bed("red", [220, 30, 30], -0.38, 0.68),
        Marker::on_bed("green", [30, 190, 45], 0.38, 0.68),
        Marker::on_bed("blue", [35, 55, 220], 0.0, 0.95),
    ]
}

impl Scene {
    /// Adds each marker as a disc (top face and rim; the bottom lies on the bed) named
    /// after the marker.
    pub fn add_markers(&mut self, markers: &[Marker]) {
        for marker in markers {
            self.add_marker(marker);
        }
    }

    /// Adds one marker disc, named after it.
    pub fn add_marker(&mut self, marker: &Marker) {
        let first = self.triangle_count() as usize;
        let top = marker.centre_in_bed;
        let bottom_z = top.z - marker.thickness_m;
        let radius = 0.5 * marker.diameter_m;
        let centre = self.push_vertex(top);
        let ring = self.vertex_count();
        for k in 0..MARKER_SEGMENTS {
            let angle = std::f64::consts::TAU * f64::from(k) / f64::from(MARKER_SEGMENTS);
            let (x, y) = (top.x + radius * angle.cos(), top.y + radius * angle.sin());
            self.push_vertex(Point3::new(x, y, top.z));
            self.push_vertex(Point3::new(x, y, bottom_z));
        }
        for k in 0..MARKER_SEGMENTS {
            let i = ring + 2 * k;
            let j = ring + 2 * ((k + 1) % MARKER_SEGMENTS);
            self.push_triangle([centre, i, j], marker.rgb);
            self.push_triangle([i, i + 1, j + 1], marker.rgb);
            self.push_triangle([i, j + 1, j], marker.rgb);
        }
        self.close_part(&marker.name, first);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_markers_are_spread_and_not_collinear() {
        let m = default_markers();
        let p: Vec<_> = m.iter().map(|m| m.centre_in_bed).collect();
        let spread = (0..3)
            .map(|i| (p[i] - p[(i + 1) % 3]).norm())
            .fold(0.0, f64::max);
        assert!(spread >= 0.5, "spread {spread}");
        let area = 0.5 * (p[1] - p[0]).cross(&(p[2] - p[0])).norm();
        assert!(area > 0.1, "triangle area {area} m^2");
        // On the bed top, inside the default bed's 0.9 m x 2.0 m.
        for m in &m {
            assert!((m.centre_in_bed.z - m.thickness_m).abs() < 1e-12);
            assert!(m.centre_in_bed.x.abs() + 0.5 * m.diameter_m < 0.45);
            assert!(m.centre_in_bed.y.abs() + 0.5 * m.diameter_m < 1.0);
        }
    }

    #[test]
    fn a_marker_is_a_named_disc() {
        let mut scene = Scene::new();
        let m = &default_markers()[0];
        scene.add_marker(m);
        let part = scene.part("red").cloned();
        assert_eq!(part.map(|p| p.triangles.len()), Some(3 * 32));
        let top_mean = scene
            .vertices_in_bed()
            .iter()
            .filter(|v| (v.z - m.centre_in_bed.z).abs() < 1e-12)
            .fold((nalgebra::Vector3::zeros(), 0.0), |(s, n), v| {
                (s + v.coords, n + 1.0)
            });
        let mean = top_mean.0 / top_mean.1;
        assert!((mean - m.centre_in_bed.coords).norm() < 1e-9);
    }
}
