//! Human bodies: synthesised from the vendored MakeHuman data (CC0, see
//! `data/makehuman/`) or loaded from OBJ files, placed on the bed, with their anatomical
//! landmarks and their breathing motion. The ambulance's simulator lies them on its bed as
//! patients; the console builds its statistical torso model from a population of them;
//! the tests and benchmarks hold fits and landings against their truth.
//!
//! Frames and units: a [`BodyMesh`] is in the `bed` frame (docs/frames.md), metres: z up
//! from the bed top (`z = 0` is the bed top, which the lowest point of the body's back
//! rests on), y towards the head, x to the patient's left. A synthesised body lies supine
//! with its *torso centre* over the bed origin: in y, the midpoint between the shoulders'
//! level (acromia) and the hips' level (greater trochanters); in x, the mean of those four
//! points (the body is left-right symmetric, so this is its midline). [`PatientPose`]
//! moves it on the bed.
//!
//! Synthesis follows MakeHuman's macro scheme: the base mesh plus a weighted sum of
//! morph targets, weighted by gender, age, muscle, weight, height and proportions (and
//! race, by default an even mix), optionally followed by MakeHuman's local torso
//! modifiers ([`LocalTargets`]: waist, bust, belly, hips, breast size, ...). All bodies
//! share the base mesh's vertex order, so any two are in full point correspondence;
//! [`original_vertex_indices`] maps a body's vertices to MakeHuman's `base.obj` (which also
//! has helper geometry this crate drops).
//!
//! The body keeps MakeHuman's rest pose: arms slightly abducted, elbows a little bent with
//! the forearms and hands raised in front of the hips (lying down, up to about 0.4 m above
//! the bed, beside the pelvis, outside the torso).

mod breathing;
mod data;
mod landmarks;
mod local;
mod obj;

use std::path::Path;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use thiserror::Error;

pub use breathing::{Breathing, BreathingError};
pub use landmarks::{Landmarks, TissueRegion, TorsoCoords};

pub(crate) use landmarks::{TorsoGeometry, smoothstep};
pub use local::LocalTargets;
pub use obj::{ObjError, ObjProblem, load_obj, parse_obj};

use data::{Model, TARGET_UNIT_M};

/// MakeHuman's macro parameters, each in `[0, 1]` as in MakeHuman.
///
/// | parameter | 0 | 0.5 | 1 |
/// |---|---|---|---|
/// | `gender` | female | androgynous | male |
/// | `age` | (see below) | 25 years | 90 years |
/// | `muscle` | minimal | average | maximal |
/// | `weight` | minimal | average | maximal |
/// | `height` | shortest | average for gender/age | tallest |
/// | `proportions` | uncommon | neutral | ideal |
///
/// Age anchors are 0.1875 = 11 years (child), 0.5 = 25 years, 1.0 = 90 years, linear in
/// between (so 15 years is about 0.277). MakeHuman's baby targets (age below 0.1875) are
/// not vendored: ages in `[0, 0.1875)` give the 11-year-old body. Height is relative to
/// the gender and age, and MakeHuman's range is wide: young adults measure 1.59 m
/// (women) and 1.73 m (men) at 0.5, about 0.07 m less per 0.1 below 0.5 and 0.14 m more
/// per 0.1 above (women 1.22 m at 0, 1.52 m at 0.4, 1.73 m at 0.6, 2.31 m at 1; men
/// 1.36 m, 1.66 m, 1.88 m, 2.45 m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyParams {
    /// 0 female, 1 male.
    pub gender: f64,
    /// 0.1875 = 11 years, 0.5 = 25 years, 1 = 90 years.
    pub age: f64,
    /// Muscularity.
    pub muscle: f64,
    /// Body weight (fat).
    pub weight: f64,
    /// Stature relative to the average for the gender and age.
    pub height: f64,
    /// Body proportions, uncommon to ideal.
    pub proportions: f64,
}

impl Default for BodyParams {
    /// The average adult: every parameter at 0.5 (androgynous, 25 years).
    fn default() -> Self {
        BodyParams {
            gender: 0.5,
            age: 0.5,
            muscle: 0.5,
            weight: 0.5,
            height: 0.5,
            proportions: 0.5,
        }
    }
}

impl BodyParams {
    /// Checks every parameter is a number in `[0, 1]`.
    pub fn validate(&self) -> Result<(), BodyError> {
        for (name, value) in [
            ("gender", self.gender),
            ("age", self.age),
            ("muscle", self.muscle),
            ("weight", self.weight),
            ("height", self.height),
            ("proportions", self.proportions),
        ] {
            if !(0.0..=1.0).contains(&value) {
                return Err(BodyError::ParamOutOfRange { name, value });
            }
        }
        Ok(())
    }
}

/// Shares of MakeHuman's three race targets (normalised to sum 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RaceMix {
    /// African share.
    pub african: f64,
    /// Asian share.
    pub asian: f64,
    /// Caucasian share.
    pub caucasian: f64,
}

impl Default for RaceMix {
    /// An even mix, MakeHuman's default.
    fn default() -> Self {
        RaceMix {
            african: 1.0 / 3.0,
            asian: 1.0 / 3.0,
            caucasian: 1.0 / 3.0,
        }
    }
}

impl RaceMix {
    /// The normalised shares `[african, asian, caucasian]`.
    fn weights(&self) -> Result<[f64; 3], BodyError> {
        let w = [self.african, self.asian, self.caucasian];
        let sum: f64 = w.iter().sum();
        if w.iter().all(|s| s.is_finite() && *s >= 0.0) && sum > 0.0 {
            Ok(w.map(|s| s / sum))
        } else {
            Err(BodyError::InvalidRace)
        }
    }
}

/// Why a body could not be synthesised or its landmarks found.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BodyError {
    /// A [`BodyParams`] value is NaN or outside `[0, 1]`.
    #[error("body parameter `{name}` = {value} must be a number in [0, 1]")]
    ParamOutOfRange {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The [`RaceMix`] shares are negative, not finite, or all zero.
    #[error("race shares must be finite, non-negative and not all zero")]
    InvalidRace,
    /// A [`LocalTargets`] value is NaN or outside `[-1, 1]`.
    #[error("local target `{name}` = {value} must be a number in [-1, 1]")]
    LocalOutOfRange {
        /// The modifier.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// No [`LocalTargets`] modifier has this name.
    #[error("no local target is called `{0}`")]
    UnknownLocalTarget(String),
    /// An item of a [`LocalTargets`] list is not `name=number`.
    #[error("local target item `{0}` is not name=number")]
    BadLocalSpec(String),
    /// The vendored MakeHuman data did not decode (a bad regeneration).
    #[error("the vendored MakeHuman data is corrupt: {0}")]
    CorruptData(&'static str),
    /// Landmarks need a mesh with the MakeHuman body's vertices.
    #[error("mesh has {got} vertices; landmarks need the MakeHuman body topology ({expected})")]
    TopologyMismatch {
        /// Vertices of the MakeHuman body.
        expected: usize,
        /// Vertices of the mesh.
        got: usize,
    },
    /// A landmark came out NaN or infinite (the mesh has non-finite vertices).
    #[error("landmark `{0}` is not finite")]
    NonFiniteLandmark(&'static str),
}

/// A triangle mesh of a body surface in the bed frame (metres), outward-facing
/// (counter-clockwise seen from outside).
#[derive(Debug, Clone, PartialEq)]
pub struct BodyMesh {
    /// Vertex positions, bed frame, metres.
    pub vertices_m: Vec<Point3<f64>>,
    /// Triangles as indices into `vertices_m`.
    pub triangles: Vec<[u32; 3]>,
}

impl BodyMesh {
    /// The axis-aligned bounding box `(min, max)` of the vertices, bed frame; `None` for
    /// a mesh without vertices.
    pub fn bounding_box_m(&self) -> Option<(Point3<f64>, Point3<f64>)> {
        let first = *self.vertices_m.first()?;
        Some(
            self.vertices_m
                .iter()
                .fold((first, first), |(lo, hi), v| (lo.inf(v), hi.sup(v))),
        )
    }

    /// The skin's outward unit normal at the scale of a probe face: the area-weighted
    /// mean normal of the triangles whose centroid lies within `radius_m` of `point_m` and
    /// that face the same side as `reference` (so a nearby arm or the back does not count).
    /// Triangles are counter-clockwise seen from outside. `None` if no triangle qualifies.
    /// This is the ground truth a landing's probe axis is judged against.
    pub fn outward_normal_near(
        &self,
        point_m: &Point3<f64>,
        reference: &Vector3<f64>,
        radius_m: f64,
    ) -> Option<Vector3<f64>> {
        let mut sum = Vector3::zeros();
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| self.vertices_m.get(i as usize));
            let (Some(a), Some(b), Some(c)) = (a, b, c) else {
                continue;
            };
            let centroid = Point3::from((a.coords + b.coords + c.coords) / 3.0);
            if (centroid - point_m).norm() > radius_m {
                continue;
            }
            let n = (b - a).cross(&(c - a));
            if n.dot(reference) > 0.0 {
                sum += n;
            }
        }
        sum.try_normalize(1e-15)
    }

    /// This mesh moved by `pose` (see [`PatientPose`]).
    pub fn posed(&self, pose: &PatientPose) -> BodyMesh {
        pose.apply_to_mesh(self)
    }

    /// The mesh as OBJ text (`v` and `f` lines, 1-based indices), which [`parse_obj`]
    /// reads back exactly.
    pub fn to_obj_string(&self) -> String {
        use std::fmt::Write;
        let mut s = String::with_capacity(self.vertices_m.len() * 64 + self.triangles.len() * 24);
        s.push_str("# TeleEcho body mesh, bed frame, metres\n");
        for v in &self.vertices_m {
            let _ = writeln!(s, "v {} {} {}", v.x, v.y, v.z);
        }
        for t in &self.triangles {
            let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        s
    }

    /// Writes [`BodyMesh::to_obj_string`] to `path`.
    pub fn write_obj(&self, path: impl AsRef<Path>) -> std::io::Result<()> {
        std::fs::write(path, self.to_obj_string())
    }
}

/// Where the patient lies on the bed: the body (as synthesised, torso centre at the
/// origin) is turned by `yaw_rad` about the bed's z axis, then moved by `(x_m, y_m)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PatientPose {
    /// Shift along the bed's x axis (towards the patient's left when unturned), metres.
    pub x_m: f64,
    /// Shift along the bed's y axis (towards the head end), metres.
    pub y_m: f64,
    /// Turn about the bed's z axis, radians, counter-clockwise seen from above.
    pub yaw_rad: f64,
}

impl PatientPose {
    /// The pose as a transform from the unposed body's coordinates to the bed frame.
    pub fn bed_from_body(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(self.x_m, self.y_m, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.yaw_rad),
        )
    }

    /// One point moved by the pose.
    pub fn apply_to_point(&self, point: &Point3<f64>) -> Point3<f64> {
        self.bed_from_body() * point
    }

    /// A mesh moved by the pose (triangles unchanged).
    pub fn apply_to_mesh(&self, mesh: &BodyMesh) -> BodyMesh {
        let t = self.bed_from_body();
        BodyMesh {
            vertices_m: mesh.vertices_m.iter().map(|v| t * v).collect(),
            triangles: mesh.triangles.clone(),
        }
    }
}

/// For each vertex of a synthesised body, its 0-based index in MakeHuman's `base.obj`
/// (the body group is kept, helper and joint geometry dropped), for full correspondence
/// with other MakeHuman data.
pub fn original_vertex_indices() -> Result<&'static [u32], BodyError> {
    Ok(&data::model()?.original_index)
}

/// A body for `params`, with an even race mix, lying supine in the bed frame (see the
/// module documentation). The first call decodes the vendored data (a few hundred
/// milliseconds unoptimised); later calls take a few milliseconds.
pub fn synthesize(params: &BodyParams) -> Result<BodyMesh, BodyError> {
    synthesize_with_race(params, &RaceMix::default())
}

/// [`synthesize`] with a chosen race mix.
pub fn synthesize_with_race(params: &BodyParams, race: &RaceMix) -> Result<BodyMesh, BodyError> {
    synthesize_with_local(params, race, &LocalTargets::default())
}

/// [`synthesize_with_race`] followed by MakeHuman's local torso modifiers `local`, added
/// after the macro targets as MakeHuman adds modifier targets (a linear blend; see
/// [`LocalTargets`]). All zero gives exactly [`synthesize_with_race`]'s body.
pub fn synthesize_with_local(
    params: &BodyParams,
    race: &RaceMix,
    local: &LocalTargets,
) -> Result<BodyMesh, BodyError> {
    params.validate()?;
    let race = race.weights()?;
    let model = data::model()?;
    let mut targets = weighted_targets(model, params, race)?;
    targets.extend(local::weighted_local_targets(params, local)?);
    let mut p = model.base_m.clone();
    for (target, w) in targets {
        let k = w * TARGET_UNIT_M;
        for (&v, d) in target.vertices.iter().zip(&target.offsets) {
            let q = &mut p[v as usize];
            q[0] += k * f64::from(d[0]);
            q[1] += k * f64::from(d[1]);
            q[2] += k * f64::from(d[2]);
        }
    }
    let vertices: Vec<Point3<f64>> = p.iter().map(|q| Point3::new(q[0], q[1], q[2])).collect();
    // Onto the bed: torso centre over the origin, back on the bed top.
    let centre = landmarks::torso_centre(model, &vertices)?;
    let min_z = vertices.iter().map(|v| v.z).fold(f64::INFINITY, f64::min);
    let shift = Vector3::new(-centre.x, -centre.y, -min_z);
    Ok(BodyMesh {
        vertices_m: vertices.iter().map(|v| v + shift).collect(),
        triangles: model.triangles.clone(),
    })
}

/// The macro targets with non-zero weight for `params` and race shares `race`.
fn weighted_targets<'m>(
    model: &'m Model,
    params: &BodyParams,
    race: [f64; 3],
) -> Result<Vec<(&'m data::Target, f64)>, BodyError> {
    let gender = [1.0 - params.gender, params.gender];
    let age = age_weights(params.age);
    let muscle = three_anchor_weights(params.muscle);
    let weight = three_anchor_weights(params.weight);
    // [min, max] heights and [uncommon, ideal] proportions, MakeHuman's one-sided scheme.
    let one_sided = |v: f64| [((0.5 - v) * 2.0).max(0.0), ((v - 0.5) * 2.0).max(0.0)];
    let height = one_sided(params.height);
    let proportions = one_sided(params.proportions);
    let s = &model.slots;
    let mut wanted = Vec::new();
    let mut push = |slot: Option<usize>, w: f64| {
        if let Some(k) = slot.filter(|_| w > 0.0) {
            wanted.push((k, w));
        }
    };
    for (r, &wr) in race.iter().enumerate() {
        for (g, &wg) in gender.iter().enumerate() {
            for (a, &wa) in age.iter().enumerate() {
                push(s.race[r][g][a], wr * wg * wa);
            }
        }
    }
    for (g, &wg) in gender.iter().enumerate() {
        for (a, &wa) in age.iter().enumerate() {
            for (m, &wm) in muscle.iter().enumerate() {
                for (w, &ww) in weight.iter().enumerate() {
                    let base = wg * wa * wm * ww;
                    if base <= 0.0 {
                        continue;
                    }
                    push(s.universal[g][a][m][w], base);
                    for x in 0..2 {
                        push(s.height[g][a][m][w][x], base * height[x]);
                        push(s.proportions[g][a][m][w][x], base * proportions[x]);
                    }
                }
            }
        }
    }
    let mut out = Vec::with_capacity(wanted.len());
    for (k, w) in wanted {
        let t = model.target(k)?;
        if !t.vertices.is_empty() {
            out.push((t, w));
        }
    }
    Ok(out)
}

/// Weights of the child, young and old anchors (no baby: younger is the child).
fn age_weights(age: f64) -> [f64; 3] {
    const CHILD: f64 = 0.1875;
    const YOUNG: f64 = 0.5;
    if age < YOUNG {
        let t = ((age - CHILD) / (YOUNG - CHILD)).clamp(0.0, 1.0);
        [1.0 - t, t, 0.0]
    } else {
        let t = ((age - YOUNG) / (1.0 - YOUNG)).clamp(0.0, 1.0);
        [0.0, 1.0 - t, t]
    }
}

/// Weights of the min, average and max anchors at 0, 0.5 and 1.
fn three_anchor_weights(v: f64) -> [f64; 3] {
    if v < 0.5 {
        [1.0 - 2.0 * v, 2.0 * v, 0.0]
    } else {
        [0.0, 2.0 - 2.0 * v, 2.0 * v - 1.0]
    }
}

#[cfg(test)]
mod tests {
    #![allow(
        clippy::unwrap_used,
        clippy::expect_used,
        reason = "tests fail by panicking"
    )]
    #![allow(clippy::disallowed_methods, reason = "timings in tests read the clock")]

    use super::*;

    fn params(gender: f64, age: f64, weight: f64, height: f64) -> BodyParams {
        BodyParams {
            gender,
            age,
            weight,
            height,
            ..BodyParams::default()
        }
    }

    /// Head-to-heel length of an unposed body.
    fn stature_m(mesh: &BodyMesh) -> f64 {
        let (lo, hi) = mesh.bounding_box_m().unwrap();
        hi.y - lo.y
    }

    /// Highest point of the front of the chest (midline band, between the landmarks).
    fn chest_height_m(mesh: &BodyMesh, l: &Landmarks) -> f64 {
        mesh.vertices_m
            .iter()
            .filter(|v| v.x.abs() < 0.05 && v.y < l.sternal_notch_m.y && v.y > l.xiphoid_m.y)
            .map(|v| v.z)
            .fold(0.0, f64::max)
    }

    #[test]
    fn parameters_are_validated() {
        assert!(BodyParams::default().validate().is_ok());
        for bad in [-0.01, 1.01, f64::NAN, f64::INFINITY] {
            let p = BodyParams {
                weight: bad,
                ..BodyParams::default()
            };
            assert!(matches!(
                synthesize(&p),
                Err(BodyError::ParamOutOfRange { name: "weight", .. })
            ));
        }
        let bad_race = RaceMix {
            african: 0.0,
            asian: 0.0,
            caucasian: 0.0,
        };
        assert_eq!(
            synthesize_with_race(&BodyParams::default(), &bad_race),
            Err(BodyError::InvalidRace)
        );
    }

    #[test]
    fn weights_follow_the_macro_scheme() {
        assert_eq!(age_weights(0.0), [1.0, 0.0, 0.0]);
        assert_eq!(age_weights(0.1875), [1.0, 0.0, 0.0]);
        assert_eq!(age_weights(0.5), [0.0, 1.0, 0.0]);
        assert_eq!(age_weights(0.75), [0.0, 0.5, 0.5]);
        assert_eq!(three_anchor_weights(0.25), [0.5, 0.5, 0.0]);
        assert_eq!(three_anchor_weights(1.0), [0.0, 0.0, 1.0]);
        for v in [0.0, 0.1, 0.3, 0.5, 0.8, 1.0] {
            assert!((age_weights(v).iter().sum::<f64>() - 1.0).abs() < 1e-12);
            assert!((three_anchor_weights(v).iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn adult_bodies_have_plausible_sizes_and_differ() {
        let cases = [
            ("average", BodyParams::default()),
            ("female", params(0.0, 0.5, 0.5, 0.5)),
            ("male", params(1.0, 0.5, 0.5, 0.5)),
            ("short thin female", params(0.0, 0.5, 0.1, 0.4)),
            ("tall heavy male", params(1.0, 0.5, 0.9, 0.6)),
            ("heavy female", params(0.0, 0.6, 1.0, 0.5)),
            (
                "thin muscular male",
                BodyParams {
                    muscle: 1.0,
                    ..params(1.0, 0.4, 0.0, 0.5)
                },
            ),
            (
                "old ideal",
                BodyParams {
                    proportions: 1.0,
                    ..params(0.7, 0.9, 0.5, 0.5)
                },
            ),
        ];
        let mut meshes = Vec::new();
        for (name, p) in cases {
            let mesh = synthesize(&p).unwrap();
            assert_eq!(mesh.vertices_m.len(), 13_380);
            assert_eq!(mesh.triangles.len(), 26_756);
            assert!(
                mesh.vertices_m
                    .iter()
                    .all(|v| v.coords.iter().all(|c| c.is_finite()))
            );
            let (lo, hi) = mesh.bounding_box_m().unwrap();
            let stature = stature_m(&mesh);
            assert!(
                (1.5..1.95).contains(&stature),
                "{name}: stature {stature:.3} m"
            );
            assert!(lo.z.abs() < 1e-12, "{name}: back on the bed");
            assert!(hi.x - lo.x < 1.4, "{name}: width {:.3}", hi.x - lo.x);
            let l = Landmarks::from_mesh(&mesh).unwrap();
            let chest = chest_height_m(&mesh, &l);
            assert!((0.15..0.30).contains(&chest), "{name}: chest {chest:.3} m");
            // Torso centred over the bed origin.
            let c = l.torso_centre_m();
            assert!(c.x.abs() < 1e-9 && c.y.abs() < 1e-9, "{name}: centre {c:?}");
            meshes.push((name, stature, mesh));
        }
        for i in 0..meshes.len() {
            for j in i + 1..meshes.len() {
                let (a, b) = (&meshes[i].2, &meshes[j].2);
                let diff = a
                    .vertices_m
                    .iter()
                    .zip(&b.vertices_m)
                    .map(|(p, q)| (p - q).norm())
                    .fold(0.0, f64::max);
                assert!(diff > 0.01, "{} vs {}", meshes[i].0, meshes[j].0);
            }
        }
        let stature = |n: &str| meshes.iter().find(|m| m.0 == n).unwrap().1;
        assert!(stature("male") > stature("female") + 0.1);
        assert!(stature("tall heavy male") > stature("male"));
        assert!(stature("short thin female") < stature("female"));
    }

    #[test]
    fn weight_widens_and_deepens_the_torso() {
        let thin = synthesize(&params(0.0, 0.5, 0.0, 0.5)).unwrap();
        let heavy = synthesize(&params(0.0, 0.5, 1.0, 0.5)).unwrap();
        let (lt, lh) = (
            Landmarks::from_mesh(&thin).unwrap(),
            Landmarks::from_mesh(&heavy).unwrap(),
        );
        assert!(
            lh.navel_m.z > lt.navel_m.z + 0.02,
            "{} vs {}",
            lh.navel_m.z,
            lt.navel_m.z
        );
        assert!(lh.waist_left_m.x > lt.waist_left_m.x + 0.01);
    }

    #[test]
    fn adolescents_are_smaller_than_adults() {
        for gender in [0.0, 1.0] {
            let adult = synthesize(&params(gender, 0.5, 0.5, 0.5)).unwrap();
            for age in [0.15, 0.19] {
                let young = synthesize(&params(gender, age, 0.5, 0.5)).unwrap();
                let (sa, sy) = (stature_m(&adult), stature_m(&young));
                assert!((1.2..1.5).contains(&sy), "age {age}: stature {sy:.3}");
                assert!(sy < sa - 0.2);
                let l = Landmarks::from_mesh(&young).unwrap();
                let chest = chest_height_m(&young, &l);
                assert!((0.12..0.25).contains(&chest), "age {age}: chest {chest:.3}");
            }
        }
    }

    #[test]
    fn pose_turns_then_shifts() {
        let pose = PatientPose {
            x_m: 0.2,
            y_m: 0.1,
            yaw_rad: std::f64::consts::FRAC_PI_2,
        };
        let p = pose.apply_to_point(&Point3::new(0.0, 1.0, 0.3));
        assert!((p - Point3::new(-0.8, 0.1, 0.3)).norm() < 1e-12);
        let mesh = BodyMesh {
            vertices_m: vec![Point3::new(1.0, 0.0, 0.0)],
            triangles: vec![],
        };
        let moved = mesh.posed(&pose);
        assert!((moved.vertices_m[0] - Point3::new(0.2, 1.1, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn correspondence_maps_to_base_obj() {
        let idx = original_vertex_indices().unwrap();
        assert_eq!(idx.len(), 13_380);
        assert_eq!(idx[0], 0);
        assert_eq!(idx[13_379], 13_379);
    }
}
