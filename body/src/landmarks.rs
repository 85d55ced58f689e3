//! Anatomical landmarks of a MakeHuman-topology body, and the chest / belly regions built
//! from them.
//!
//! Each landmark is a fixed skin vertex (or the mean of a few) of MakeHuman's `base.obj`,
//! named here by its original 0-based index, so it follows the body through every shape:
//!
//! | landmark | base.obj vertices | how it was chosen |
//! |---|---|---|
//! | sternal notch | 815 | anterior midline vertex where the front of the neck is deepest, at its base (the jugular notch on top of the manubrium) |
//! | xiphoid | 1893 | anterior midline vertex at the lower end of the sternum: about halfway from the notch to the navel on every body, just below the under-bust line |
//! | navel | 4116-4121, 10762-10764 | mean of the nine floor vertices of the umbilicus (the ones MakeHuman's `stomach-navel-in/out` targets move) |
//! | pubic symphysis | 4329 | anterior midline vertex over the pubic crest, level with the hip joints |
//! | shoulders | 8047 (left), 1355 (right) | tips of the shoulders over the acromia (the vertices MakeHuman's `measure-shoulder-dist` target moves outwards) |
//! | chest sides | 10589 (left), 3924 (right) | widest points of the rib cage at the xiphoid level (mid-axillary line; MakeHuman's torso x extremes) |
//! | waist sides | 10808 (left), 4167 (right) | sides of the trunk at the navel level |
//! | hips | 10926 (left), 4296 (right) | lateral points over the greater trochanters, at the pubic level |
//!
//! "Left" is the patient's left (+x in the bed frame when unposed).
//!
//! Regions use the *torso frame*: origin at the torso centre (the mean of the shoulders and
//! hips in the bed's xy plane), `longitudinal` towards the head (from the hips' midpoint to
//! the shoulders' midpoint), `lateral` towards the patient's left. Everything is computed
//! from the landmark points, so landmarks computed on a posed mesh and landmarks posed with
//! [`Landmarks::posed`] agree.

use nalgebra::{Point2, Point3, Vector2};

use super::data::{self, Model};
use super::{BodyError, BodyMesh, PatientPose};

const STERNAL_NOTCH: &[u32] = &[815];
const XIPHOID: &[u32] = &[1893];
const NAVEL: &[u32] = &[4116, 4117, 4118, 4119, 4120, 4121, 10762, 10763, 10764];
const PUBIC_SYMPHYSIS: &[u32] = &[4329];
const SHOULDER_LEFT: &[u32] = &[8047];
const SHOULDER_RIGHT: &[u32] = &[1355];
const CHEST_LEFT: &[u32] = &[10589];
const CHEST_RIGHT: &[u32] = &[3924];
const WAIST_LEFT: &[u32] = &[10808];
const WAIST_RIGHT: &[u32] = &[4167];
const HIP_LEFT: &[u32] = &[10926];
const HIP_RIGHT: &[u32] = &[4296];

/// The costal margin descends from the xiphoid by at most this share of the
/// xiphoid-to-navel distance (reached at the flanks, near the 10th rib).
const COSTAL_DROP_SHARE: f64 = 0.6;
/// The costal margin's lateral scale as a share of the chest half-width: it has dropped by
/// 63 % of its full drop at this lateral distance.
const COSTAL_WIDTH_SHARE: f64 = 0.7;

/// Where on the body a bed-frame `(x, y)` lies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TissueRegion {
    /// Over the rib cage: from the sternal notch down to the xiphoid and the costal
    /// margins, within the torso's width.
    Chest,
    /// Over the abdomen: from the costal margins down to the pubic symphysis, within the
    /// torso's width.
    Belly,
    /// Anywhere else (neck, head, pelvis and legs, arms, flanks, bare bed).
    Other,
}

/// A bed-frame `(x, y)` in the torso frame (see the module documentation), metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorsoCoords {
    /// Towards the patient's left from the midline.
    pub lateral_m: f64,
    /// Towards the head from the torso centre.
    pub longitudinal_m: f64,
}

/// Landmarks of one body, bed frame, metres (see the module documentation for their
/// definitions). Points lie on the skin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Landmarks {
    /// Top of the sternum (jugular notch).
    pub sternal_notch_m: Point3<f64>,
    /// Lower end of the sternum.
    pub xiphoid_m: Point3<f64>,
    /// Umbilicus.
    pub navel_m: Point3<f64>,
    /// Skin over the pubic symphysis.
    pub pubic_symphysis_m: Point3<f64>,
    /// Tip of the left shoulder.
    pub shoulder_left_m: Point3<f64>,
    /// Tip of the right shoulder.
    pub shoulder_right_m: Point3<f64>,
    /// Left side of the rib cage at the xiphoid level (mid-axillary line).
    pub chest_left_m: Point3<f64>,
    /// Right side of the rib cage at the xiphoid level (mid-axillary line).
    pub chest_right_m: Point3<f64>,
    /// Left side of the trunk at the navel level.
    pub waist_left_m: Point3<f64>,
    /// Right side of the trunk at the navel level.
    pub waist_right_m: Point3<f64>,
    /// Left hip (greater trochanter).
    pub hip_left_m: Point3<f64>,
    /// Right hip (greater trochanter).
    pub hip_right_m: Point3<f64>,
}

/// The mean of some original-index vertices of a body.
fn mean(
    model: &Model,
    vertices: &[Point3<f64>],
    originals: &[u32],
) -> Result<Point3<f64>, BodyError> {
    let mut sum = Point3::origin();
    for &o in originals {
        let v = model
            .vendored_of_original(o)
            .and_then(|k| vertices.get(k))
            .ok_or(BodyError::CorruptData("landmark vertex missing"))?;
        sum += v.coords;
    }
    Ok(sum / originals.len() as f64)
}

/// The torso centre (mean of shoulders and hips) of a MakeHuman-topology vertex list.
pub(crate) fn torso_centre(
    model: &Model,
    vertices: &[Point3<f64>],
) -> Result<Point2<f64>, BodyError> {
    let all: Vec<u32> = [SHOULDER_LEFT, SHOULDER_RIGHT, HIP_LEFT, HIP_RIGHT].concat();
    let c = mean(model, vertices, &all)?;
    Ok(Point2::new(c.x, c.y))
}

impl Landmarks {
    /// All twelve points with their names (the console's target rules refer to them by
    /// these names).
    pub fn named(&self) -> [(&'static str, Point3<f64>); 12] {
        [
            ("sternal_notch", self.sternal_notch_m),
            ("xiphoid", self.xiphoid_m),
            ("navel", self.navel_m),
            ("pubic_symphysis", self.pubic_symphysis_m),
            ("shoulder_left", self.shoulder_left_m),
            ("shoulder_right", self.shoulder_right_m),
            ("chest_left", self.chest_left_m),
            ("chest_right", self.chest_right_m),
            ("waist_left", self.waist_left_m),
            ("waist_right", self.waist_right_m),
            ("hip_left", self.hip_left_m),
            ("hip_right", self.hip_right_m),
        ]
    }

    /// The landmarks of a body with the MakeHuman body topology (a synthesised body, or
    /// one loaded from an OBJ written from one), posed or not.
    pub fn from_mesh(mesh: &BodyMesh) -> Result<Landmarks, BodyError> {
        let model = data::model()?;
        let expected = model.original_index.len();
        if mesh.vertices_m.len() != expected {
            return Err(BodyError::TopologyMismatch {
                expected,
                got: mesh.vertices_m.len(),
            });
        }
        let v = &mesh.vertices_m;
        let l = Landmarks {
            sternal_notch_m: mean(model, v, STERNAL_NOTCH)?,
            xiphoid_m: mean(model, v, XIPHOID)?,
            navel_m: mean(model, v, NAVEL)?,
            pubic_symphysis_m: mean(model, v, PUBIC_SYMPHYSIS)?,
            shoulder_left_m: mean(model, v, SHOULDER_LEFT)?,
            shoulder_right_m: mean(model, v, SHOULDER_RIGHT)?,
            chest_left_m: mean(model, v, CHEST_LEFT)?,
            chest_right_m: mean(model, v, CHEST_RIGHT)?,
            waist_left_m: mean(model, v, WAIST_LEFT)?,
            waist_right_m: mean(model, v, WAIST_RIGHT)?,
            hip_left_m: mean(model, v, HIP_LEFT)?,
            hip_right_m: mean(model, v, HIP_RIGHT)?,
        };
        for (name, p) in l.named() {
            if !p.coords.iter().all(|c| c.is_finite()) {
                return Err(BodyError::NonFiniteLandmark(name));
            }
        }
        Ok(l)
    }

    /// These landmarks moved with the body by `pose`.
    pub fn posed(&self, pose: &PatientPose) -> Landmarks {
        let t = pose.bed_from_body();
        let m = |p: &Point3<f64>| t * p;
        Landmarks {
            sternal_notch_m: m(&self.sternal_notch_m),
            xiphoid_m: m(&self.xiphoid_m),
            navel_m: m(&self.navel_m),
            pubic_symphysis_m: m(&self.pubic_symphysis_m),
            shoulder_left_m: m(&self.shoulder_left_m),
            shoulder_right_m: m(&self.shoulder_right_m),
            chest_left_m: m(&self.chest_left_m),
            chest_right_m: m(&self.chest_right_m),
            waist_left_m: m(&self.waist_left_m),
            waist_right_m: m(&self.waist_right_m),
            hip_left_m: m(&self.hip_left_m),
            hip_right_m: m(&self.hip_right_m),
        }
    }

    /// The torso centre in the bed's xy plane: the mean of the shoulders and hips, metres.
    pub fn torso_centre_m(&self) -> Point2<f64> {
        let sum = self.shoulder_left_m.coords
            + self.shoulder_right_m.coords
            + self.hip_left_m.coords
            + self.hip_right_m.coords;
        Point2::new(sum.x / 4.0, sum.y / 4.0)
    }

    /// Unit vector in the bed's xy plane from the hips' midpoint towards the shoulders'
    /// midpoint (the body's head direction); `+y` if degenerate.
    pub fn head_direction(&self) -> Vector2<f64> {
        let d = (self.shoulder_left_m.coords + self.shoulder_right_m.coords
            - self.hip_left_m.coords
            - self.hip_right_m.coords)
            .xy();
        d.try_normalize(1e-9).unwrap_or_else(Vector2::y)
    }

    /// Bed-frame `(x_m, y_m)` in the torso frame.
    pub fn torso_coords(&self, x_m: f64, y_m: f64) -> TorsoCoords {
        self.geometry().coords(x_m, y_m)
    }

    /// The torso's half-width at a longitudinal position (torso frame), metres: through the
    /// hips', waist and chest sides, with smooth (C1) steps in between and constant beyond.
    pub fn torso_half_width_m(&self, longitudinal_m: f64) -> f64 {
        self.geometry().half_width(longitudinal_m)
    }

    /// The longitudinal position (torso frame) of the lower edge of the rib cage at a
    /// lateral offset: the xiphoid on the midline, descending smoothly to the sides by up
    /// to 60 % of the xiphoid-to-navel distance
    /// (`t_xiphoid - D (1 - exp(-(lateral / w)^2))`, `w` = 0.7 chest half-widths).
    pub fn costal_margin_m(&self, lateral_m: f64) -> f64 {
        self.geometry().costal(lateral_m)
    }

    /// The region at bed-frame `(x_m, y_m)`.
    pub fn region(&self, x_m: f64, y_m: f64) -> TissueRegion {
        let g = self.geometry();
        let c = g.coords(x_m, y_m);
        g.region(c.lateral_m, c.longitudinal_m)
    }

    pub(crate) fn geometry(&self) -> TorsoGeometry {
        let centre = self.torso_centre_m();
        let head = self.head_direction();
        let left = Vector2::new(head.y, -head.x);
        let t = |p: &Point3<f64>| (p.xy() - centre).dot(&head);
        let s = |p: &Point3<f64>| (p.xy() - centre).dot(&left);
        let knot =
            |l: &Point3<f64>, r: &Point3<f64>| ((t(l) + t(r)) / 2.0, ((s(l) - s(r)) / 2.0).abs());
        let mut knots = [
            knot(&self.hip_left_m, &self.hip_right_m),
            knot(&self.waist_left_m, &self.waist_right_m),
            knot(&self.chest_left_m, &self.chest_right_m),
        ];
        knots.sort_by(|a, b| a.0.total_cmp(&b.0));
        let chest_half_width = ((s(&self.chest_left_m) - s(&self.chest_right_m)) / 2.0).abs();
        let t_xiphoid = t(&self.xiphoid_m);
        let t_navel = t(&self.navel_m);
        TorsoGeometry {
            centre,
            head,
            left,
            t_notch: t(&self.sternal_notch_m),
            t_xiphoid,
            t_navel,
            t_pubis: t(&self.pubic_symphysis_m),
            knots,
            costal_drop: COSTAL_DROP_SHARE * (t_xiphoid - t_navel).max(0.0),
            costal_width: (COSTAL_WIDTH_SHARE * chest_half_width).max(1e-3),
            front_z: (self.xiphoid_m.z + self.navel_m.z) / 2.0,
        }
    }
}

/// The torso frame and the region boundaries, precomputed from [`Landmarks`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct TorsoGeometry {
    centre: Point2<f64>,
    head: Vector2<f64>,
    left: Vector2<f64>,
    pub(crate) t_notch: f64,
    pub(crate) t_xiphoid: f64,
    pub(crate) t_navel: f64,
    pub(crate) t_pubis: f64,
    /// `(longitudinal, half-width)` at the hips, waist and chest, ascending.
    knots: [(f64, f64); 3],
    costal_drop: f64,
    costal_width: f64,
    /// Height of the front of the trunk above the bed (mean of xiphoid and navel), metres.
    pub(crate) front_z: f64,
}

impl TorsoGeometry {
    pub(crate) fn coords(&self, x_m: f64, y_m: f64) -> TorsoCoords {
        let d = Point2::new(x_m, y_m) - self.centre;
        TorsoCoords {
            lateral_m: d.dot(&self.left),
            longitudinal_m: d.dot(&self.head),
        }
    }

    pub(crate) fn half_width(&self, t: f64) -> f64 {
        let k = &self.knots;
        if t <= k[0].0 {
            return k[0].1;
        }
        for pair in k.windows(2) {
            let [(t0, w0), (t1, w1)] = [pair[0], pair[1]];
            if t <= t1 {
                return w0 + (w1 - w0) * smoothstep(t0, t1, t);
            }
        }
        k[2].1
    }

    pub(crate) fn costal(&self, lateral_m: f64) -> f64 {
        let u = lateral_m / self.costal_width;
        self.t_xiphoid - self.costal_drop * (1.0 - (-u * u).exp())
    }

    pub(crate) fn region(&self, s: f64, t: f64) -> TissueRegion {
        let inside = t <= self.t_notch && t >= self.t_pubis && s.abs() <= self.half_width(t);
        if !inside {
            TissueRegion::Other
        } else if t >= self.costal(s) {
            TissueRegion::Chest
        } else {
            TissueRegion::Belly
        }
    }
}

/// 0 below `edge0`, 1 above `edge1`, `3u^2 - 2u^3` in between (`u` the position between
/// the edges): C1, with zero slope at both edges. `edge0 > edge1` runs it backwards;
/// equal edges give a step.
pub(crate) fn smoothstep(edge0: f64, edge1: f64, x: f64) -> f64 {
    if edge0 == edge1 {
        return if x < edge0 { 0.0 } else { 1.0 };
    }
    let u = ((x - edge0) / (edge1 - edge0)).clamp(0.0, 1.0);
    u * u * (3.0 - 2.0 * u)
}

#[cfg(test)]
mod tests {
    #![allow(
        clippy::unwrap_used,
        clippy::expect_used,
        reason = "tests fail by panicking"
    )]

    use super::super::{BodyParams, synthesize};
    use super::*;

    fn bodies() -> Vec<(&'static str, BodyMesh)> {
        let p = |gender: f64, age: f64, weight: f64, height: f64| BodyParams {
            gender,
            age,
            weight,
            height,
            ..BodyParams::default()
        };
        [
            ("average", BodyParams::default()),
            ("female", p(0.0, 0.5, 0.5, 0.5)),
            ("heavy male", p(1.0, 0.5, 1.0, 0.6)),
            ("thin female", p(0.0, 0.5, 0.0, 0.4)),
            ("child", p(0.5, 0.19, 0.5, 0.5)),
            ("old", p(1.0, 1.0, 0.5, 0.5)),
        ]
        .into_iter()
        .map(|(n, p)| (n, synthesize(&p).unwrap()))
        .collect()
    }

    #[test]
    fn landmarks_are_ordered_head_to_feet_and_symmetric() {
        for (name, mesh) in bodies() {
            let l = Landmarks::from_mesh(&mesh).unwrap();
            assert!(l.sternal_notch_m.y > l.xiphoid_m.y, "{name}");
            assert!(l.xiphoid_m.y > l.navel_m.y, "{name}");
            assert!(l.navel_m.y > l.pubic_symphysis_m.y, "{name}");
            // Sternum 0.1-0.25 m, navel to pubis 0.07-0.2 m.
            let sternum = l.sternal_notch_m.y - l.xiphoid_m.y;
            assert!(
                (0.1..0.25).contains(&sternum),
                "{name}: sternum {sternum:.3}"
            );
            let lower = l.navel_m.y - l.pubic_symphysis_m.y;
            assert!(
                (0.07..0.2).contains(&lower),
                "{name}: navel-pubis {lower:.3}"
            );
            for p in [
                l.sternal_notch_m,
                l.xiphoid_m,
                l.navel_m,
                l.pubic_symphysis_m,
            ] {
                assert!(p.x.abs() < 1e-9, "{name}: midline");
                assert!(p.z > 0.05, "{name}: front of the body");
            }
            assert!(
                l.shoulder_left_m.x > 0.12 && l.shoulder_right_m.x < -0.12,
                "{name}"
            );
            assert!((l.shoulder_left_m.x + l.shoulder_right_m.x).abs() < 1e-9);
            assert!(l.hip_left_m.x > 0.1 && l.chest_left_m.x > 0.08, "{name}");
            assert!(l.shoulder_left_m.x > l.chest_left_m.x, "{name}");
            assert!((l.head_direction() - Vector2::y()).norm() < 1e-9);
        }
    }

    #[test]
    fn regions_cover_chest_and_belly_within_the_torso() {
        let mesh = synthesize(&BodyParams::default()).unwrap();
        let l = Landmarks::from_mesh(&mesh).unwrap();
        let mid_chest = (l.sternal_notch_m.y + l.xiphoid_m.y) / 2.0;
        let mid_belly = (l.navel_m.y + l.pubic_symphysis_m.y) / 2.0;
        assert_eq!(l.region(0.0, mid_chest), TissueRegion::Chest);
        assert_eq!(l.region(0.05, mid_chest), TissueRegion::Chest);
        assert_eq!(l.region(0.0, l.navel_m.y), TissueRegion::Belly);
        assert_eq!(l.region(-0.06, mid_belly), TissueRegion::Belly);
        assert_eq!(l.region(0.0, l.xiphoid_m.y - 0.02), TissueRegion::Belly);
        // The costal margin descends to the sides: below the xiphoid, laterally, is ribs.
        let x = 0.8 * l.chest_left_m.x;
        assert!(l.costal_margin_m(x) < l.xiphoid_m.y - 0.04);
        assert_eq!(l.region(x, l.xiphoid_m.y - 0.03), TissueRegion::Chest);
        // Outside the torso.
        assert_eq!(
            l.region(0.0, l.sternal_notch_m.y + 0.03),
            TissueRegion::Other
        );
        assert_eq!(
            l.region(0.0, l.pubic_symphysis_m.y - 0.03),
            TissueRegion::Other
        );
        assert_eq!(
            l.region(l.waist_left_m.x + 0.02, l.navel_m.y),
            TissueRegion::Other
        );
        assert_eq!(l.region(0.45, 0.0), TissueRegion::Other);
        assert_eq!(l.region(0.0, -0.7), TissueRegion::Other);
    }

    #[test]
    fn landmarks_move_with_the_pose() {
        let mesh = synthesize(&BodyParams::default()).unwrap();
        let l = Landmarks::from_mesh(&mesh).unwrap();
        let pose = PatientPose {
            x_m: 0.08,
            y_m: -0.12,
            yaw_rad: 0.4,
        };
        let moved = Landmarks::from_mesh(&mesh.posed(&pose)).unwrap();
        let posed = l.posed(&pose);
        for ((_, a), (_, b)) in moved.named().iter().zip(posed.named().iter()) {
            assert!((a - b).norm() < 1e-9);
        }
        let c = moved.torso_centre_m();
        assert!((c - Point2::new(0.08, -0.12)).norm() < 1e-9);
        // A region sampled on the unposed body is the same region at the posed point.
        for &(x, y) in &[
            (0.0, 0.15),
            (0.05, -0.05),
            (0.3, 0.0),
            (0.0, -0.2),
            (-0.1, 0.2),
        ] {
            let q = pose.apply_to_point(&Point3::new(x, y, 0.0));
            assert_eq!(l.region(x, y), moved.region(q.x, q.y), "at ({x}, {y})");
        }
        let tc = moved.torso_coords(c.x, c.y);
        assert!(tc.lateral_m.abs() < 1e-12 && tc.longitudinal_m.abs() < 1e-12);
    }

    #[test]
    fn other_topologies_are_refused() {
        let mesh = BodyMesh {
            vertices_m: vec![Point3::origin(); 3],
            triangles: vec![[0, 1, 2]],
        };
        assert!(matches!(
            Landmarks::from_mesh(&mesh),
            Err(BodyError::TopologyMismatch { got: 3, .. })
        ));
        let mut body = synthesize(&BodyParams::default()).unwrap();
        body.vertices_m[815].z = f64::NAN;
        assert_eq!(
            Landmarks::from_mesh(&body),
            Err(BodyError::NonFiniteLandmark("sternal_notch"))
        );
    }

    #[test]
    fn smoothstep_is_c1() {
        assert_eq!(smoothstep(0.0, 1.0, -1.0), 0.0);
        assert_eq!(smoothstep(0.0, 1.0, 2.0), 1.0);
        assert_eq!(smoothstep(0.0, 1.0, 0.5), 0.5);
        assert_eq!(smoothstep(1.0, 0.0, 0.0), 1.0);
        let h = 1e-6;
        for e in [0.0, 1.0] {
            let slope = (smoothstep(0.0, 1.0, e + h) - smoothstep(0.0, 1.0, e - h)) / (2.0 * h);
            assert!(slope.abs() < 1e-5);
        }
    }
}
