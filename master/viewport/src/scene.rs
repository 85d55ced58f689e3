//! What the viewport draws in one frame, and the point cloud's colour maps.
//!
//! Big arrays are `Arc` so the app can hand the same data every frame for the cost of a
//! reference count; their `version` tells the renderer when to upload them again.

use std::sync::Arc;

use eframe::egui;
use nalgebra::{Isometry3, Point3};

/// The point cloud (the RGB-D cameras' merged cloud), drawn as opaque square points.
#[derive(Clone, Debug)]
pub struct PointLayer {
    /// Point positions in the world frame (m). Non-finite points are skipped.
    pub positions_m: Arc<Vec<[f32; 3]>>,
    /// sRGB colour per point; alpha is a mask (below 128 the point is not drawn).
    /// Points beyond the end of this array are drawn grey.
    pub colours: Arc<Vec<[u8; 4]>>,
    /// Changes whenever `positions_m` or `colours` change; the renderer re-uploads the
    /// cloud only when it differs from the last one uploaded.
    pub version: u64,
    /// Point side in egui points (scaled by pixels per point), clamped to [1, 64]; bigger
    /// points cost fill rate on llvmpipe (30k points a frame: 1 px 18.4 ms, 2 px 19.3,
    /// 4 px 22.4).
    pub size_px: f32,
}

impl Default for PointLayer {
    /// An empty cloud with 2 px points, the size the frame times were measured with.
    fn default() -> Self {
        PointLayer {
            positions_m: Arc::default(),
            colours: Arc::default(),
            version: 0,
            size_px: 2.0,
        }
    }
}

/// A triangle mesh (the fitted torso skin), one colour, Lambert-shaded.
#[derive(Clone, Debug, Default)]
pub struct MeshLayer {
    /// Vertex positions in the world frame (m).
    pub positions_m: Arc<Vec<[f32; 3]>>,
    /// Vertex indices, three per triangle; triangles with an index out of range are
    /// dropped.
    pub triangles: Arc<Vec<[u32; 3]>>,
    /// Linear premultiplied colour; alpha < 1 draws the mesh transparent, after
    /// everything else, so it does not hide what is behind it.
    pub colour: egui::Rgba,
    /// Changes whenever `positions_m` or `triangles` change (re-upload trigger).
    pub version: u64,
}

/// A polyline (a planned arc, an approach path), drawn as screen-facing strips a few
/// pixels wide with a colour per point.
#[derive(Clone, Debug, Default)]
pub struct LineLayer {
    /// The polyline's points in the world frame (m); a non-finite point breaks the line.
    pub points_m: Vec<[f32; 3]>,
    /// One colour per point (gamma-space, premultiplied as egui's `Color32`); missing
    /// colours are white.
    pub colours: Vec<egui::Color32>,
}

/// A shaded opaque sphere (the haptic cursor, target markers).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre in the world frame (m).
    pub centre_m: [f32; 3],
    /// Radius (m); non-finite or non-positive radii are not drawn.
    pub radius_m: f32,
    /// Linear colour (alpha ignored: spheres are drawn opaque).
    pub colour: egui::Rgba,
}

/// Everything the viewport draws in one frame.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The point cloud, if any.
    pub points: Option<PointLayer>,
    /// Meshes; opaque ones are drawn with the cloud, transparent ones last, far to near.
    pub meshes: Vec<MeshLayer>,
    /// Polylines.
    pub lines: Vec<LineLayer>,
    /// Spheres.
    pub spheres: Vec<Sphere>,
    /// `world_from_probe_tip`, if known: the probe is drawn as an opaque grey model whose
    /// face is at the tip frame's origin, z out of the face into the patient, x along the
    /// transducer array.
    pub probe: Option<Isometry3<f32>>,
    /// The viewport's background colour.
    pub background: egui::Color32,
}

impl Default for Scene {
    fn default() -> Self {
        Scene {
            points: None,
            meshes: Vec::new(),
            lines: Vec::new(),
            spheres: Vec::new(),
            probe: None,
            background: egui::Color32::from_gray(24),
        }
    }
}

/// The part of the turbo map the height colours use: its ends are near black, which
/// would hide the lowest and highest points on the dark background.
pub const HEIGHT_RAMP: (f32, f32) = (0.1, 0.9);

/// Colours a cloud by height above the bed: `z` in the patient frame mapped through the
/// turbo colour map ([`HEIGHT_RAMP`] of it), `range_m.0` blue to `range_m.1` red, clamped
/// at both ends.
/// Non-finite points get a transparent colour (alpha 0), which the renderer skips.
/// An empty or non-finite range colours every finite point mid-ramp.
pub fn colours_by_height(
    positions_m: &[[f32; 3]],
    world_from_patient: &Isometry3<f32>,
    range_m: (f32, f32),
) -> Vec<[u8; 4]> {
    let patient_from_world = world_from_patient.inverse();
    let (lo, hi) = range_m;
    let span = hi - lo;
    let usable = lo.is_finite() && span.is_finite() && span > 0.0;
    positions_m
        .iter()
        .map(|p| {
            let z = (patient_from_world * Point3::from(*p)).z;
            if !z.is_finite() {
                return [0, 0, 0, 0];
            }
            let t = if usable { (z - lo) / span } else { 0.5 };
            turbo(HEIGHT_RAMP.0 + t.clamp(0.0, 1.0) * (HEIGHT_RAMP.1 - HEIGHT_RAMP.0))
        })
        .collect()
}

/// The turbo colour map (Mikhailov's polynomial approximation), `t` in [0, 1] clamped;
/// NaN gives the low end. Returns opaque sRGB.
pub fn turbo(t: f32) -> [u8; 4] {
    const R4: [f32; 4] = [0.135_721_38, 4.615_392_6, -42.660_324, 132.131_08];
    const G4: [f32; 4] = [0.091_402_61, 2.194_188_4, 4.842_966_6, -14.185_033];
    const B4: [f32; 4] = [0.106_673_3, 12.641_946, -60.582_047, 110.362_77];
    const R2: [f32; 2] = [-152.942_4, 59.286_38];
    const G2: [f32; 2] = [4.277_299, 2.829_566];
    const B2: [f32; 2] = [-89.903_11, 27.348_25];
    let x = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let v4 = [1.0, x, x * x, x * x * x];
    let v2 = [v4[2] * v4[2], v4[3] * v4[2]];
    let ch = |k4: [f32; 4], k2: [f32; 2]| {
        let v = k4.iter().zip(v4).map(|(k, v)| k * v).sum::<f32>() + k2[0] * v2[0] + k2[1] * v2[1];
        (v.clamp(0.0, 1.0) * 255.0).round() as u8
    };
    [ch(R4, R2), ch(G4, G2), ch(B4, B2), 255]
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn height_colours_span_blue_to_red_and_mask_nan() {
        let world_from_patient = Isometry3::translation(0.0, 0.0, -0.1);
        // World z -0.1 is patient z 0; world z 0.2 is patient z 0.3.
        let pts = [
            [0.0, 0.0, -0.1],
            [0.0, 0.0, 0.2],
            [0.0, 0.0, -5.0],
            [0.0, 0.0, 5.0],
            [f32::NAN, 0.0, 0.0],
            [0.0, f32::INFINITY, 0.0],
        ];
        let c = colours_by_height(&pts, &world_from_patient, (0.0, 0.3));
        assert_eq!(c.len(), pts.len());
        assert!(c[0][2] > c[0][0], "low end is blue: {:?}", c[0]);
        assert!(c[1][0] > c[1][2], "high end is red: {:?}", c[1]);
        assert_eq!(c[2], c[0], "clamped below");
        assert_eq!(c[3], c[1], "clamped above");
        assert_eq!(c[0], turbo(HEIGHT_RAMP.0));
        assert_eq!(c[1], turbo(HEIGHT_RAMP.1));
        assert_eq!(c[4][3], 0, "NaN is transparent");
        assert_eq!(c[5][3], 0, "infinite is transparent");
        assert!(c[..4].iter().all(|c| c[3] == 255));
    }

    #[test]
    fn height_uses_the_patient_frame_and_survives_bad_ranges() {
        // Patient tipped on its side: patient z is world x.
        let world_from_patient = Isometry3::rotation(Vector3::y() * std::f32::consts::FRAC_PI_2);
        let c = colours_by_height(&[[0.3, 0.0, 0.0]], &world_from_patient, (0.0, 0.3));
        assert_eq!(c[0], turbo(HEIGHT_RAMP.1));
        for range in [
            (0.3, 0.3),
            (0.3, 0.0),
            (f32::NAN, 1.0),
            (0.0, f32::INFINITY),
        ] {
            let c = colours_by_height(&[[0.0, 0.0, 0.1]], &Isometry3::identity(), range);
            assert_eq!(c[0], turbo(0.5));
        }
        assert!(colours_by_height(&[], &Isometry3::identity(), (0.0, 1.0)).is_empty());
    }

    #[test]
    fn turbo_is_monotone_in_hue_roughly() {
        // The middle of the ramp is green-ish, brighter than both ends.
        let mid = turbo(0.5);
        let lum = |c: [u8; 4]| u32::from(c[0]) + u32::from(c[1]) + u32::from(c[2]);
        assert!(mid[1] > mid[2] && mid[1] > 128);
        assert!(lum(mid) > lum(turbo(0.0)) && lum(mid) > lum(turbo(1.0)));
        assert_eq!(turbo(f32::NAN), turbo(0.0));
    }
}
