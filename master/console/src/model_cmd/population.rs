//! The training population: MakeHuman bodies sampled deterministically over gender, age
//! (adolescents and adults), muscle, weight, height, proportions and race, and the torso
//! crop every body is cut with.
//!
//! Sampling: a Halton sequence (bases 2, 3, 5, 7, 11, 13, 17, 19, one per dimension),
//! shifted per dimension by a Cranley-Patterson rotation drawn from the seed with
//! SplitMix64: low-discrepancy (the population covers the ranges evenly) and reproducible.
//!
//! On top of the macro parameters every body gets MakeHuman's local torso modifiers
//! ([`LOCAL_MODIFIERS`]: bust, waist, hips, belly, torso width and depth, ...) drawn
//! uniformly from `[-range, range]` by SplitMix64 (independent per body: Halton's high
//! bases would correlate them over a population this small). Without them the model
//! only spans what the macro parameters do, and a body with a broader torso or a rounder
//! belly than that makes the fit slide along the body by centimetres.

use std::collections::VecDeque;

use anyhow::Context;
use nalgebra::Point3;
use serde::Serialize;
use teleecho_body::{BodyMesh, BodyParams, Landmarks, LocalTargets, RaceMix, synthesize};

/// Share of the population that is adolescent (13-17 years); the rest are 18-80.
pub const ADOLESCENT_SHARE: f64 = 0.25;
/// Parameter ranges (MakeHuman units, see `BodyParams`).
pub const MUSCLE_RANGE: (f64, f64) = (0.1, 0.9);
/// Weight (fat) range.
pub const WEIGHT_RANGE: (f64, f64) = (0.05, 0.95);
/// Height range: about 1.49-1.80 m for young women, 1.63-1.94 m for young men.
pub const HEIGHT_RANGE: (f64, f64) = (0.35, 0.65);
/// Proportions range.
pub const PROPORTIONS_RANGE: (f64, f64) = (0.0, 1.0);
/// The local torso modifiers varied over the population (symmetric shape modifiers of
/// the torso, stomach and hips; the translations are left out).
pub const LOCAL_MODIFIERS: [&str; 14] = [
    "bust",
    "underbust",
    "waist",
    "hips",
    "front_chest",
    "shoulders",
    "torso_depth",
    "torso_width",
    "vshape",
    "belly",
    "stomach_tone",
    "hip_width",
    "hip_depth",
    "breast_size",
];
/// Default half-range of the local modifiers (MakeHuman weights, `[-1, 1]` at most).
pub const DEFAULT_LOCAL_RANGE: f64 = 0.7;

/// One training body's parameters, as recorded in the provenance.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BodySample {
    /// 0 female, 1 male.
    pub gender: f64,
    /// Age in years.
    pub age_years: f64,
    /// MakeHuman's age parameter for it.
    pub age: f64,
    /// Muscle.
    pub muscle: f64,
    /// Weight.
    pub weight: f64,
    /// Height relative to gender and age.
    pub height: f64,
    /// Proportions.
    pub proportions: f64,
    /// African, Asian, Caucasian shares.
    pub race: [f64; 3],
    /// The local modifiers' weights, in [`LOCAL_MODIFIERS`] order (empty: none).
    pub local: Vec<f64>,
}

impl BodySample {
    /// The MakeHuman parameters.
    pub fn params(&self) -> BodyParams {
        BodyParams {
            gender: self.gender,
            age: self.age,
            muscle: self.muscle,
            weight: self.weight,
            height: self.height,
            proportions: self.proportions,
        }
    }

    /// The local modifiers.
    pub fn local_targets(&self) -> anyhow::Result<LocalTargets> {
        let mut local = LocalTargets::default();
        for (name, value) in LOCAL_MODIFIERS.iter().zip(&self.local) {
            local
                .set(name, *value)
                .with_context(|| format!("local modifier {name}"))?;
        }
        Ok(local)
    }

    /// The race mix.
    pub fn race_mix(&self) -> RaceMix {
        RaceMix {
            african: self.race[0],
            asian: self.race[1],
            caucasian: self.race[2],
        }
    }
}

/// MakeHuman's age parameter for an age in years (11 y = 0.1875, 25 y = 0.5, 90 y = 1).
pub fn age_param(years: f64) -> f64 {
    if years < 25.0 {
        0.1875 + (years - 11.0) / 14.0 * 0.3125
    } else {
        0.5 + (years - 25.0) / 65.0 * 0.5
    }
}

/// The radical inverse of `i` in `base` (the Halton sequence's `i`-th value).
fn radical_inverse(mut i: u64, base: u64) -> f64 {
    let inv = 1.0 / base as f64;
    let mut f = inv;
    let mut r = 0.0;
    while i > 0 {
        r += f * (i % base) as f64;
        i /= base;
        f *= inv;
    }
    r
}

/// SplitMix64: the next state and a uniform value in `[0, 1)`.
fn splitmix(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// `count` bodies for `seed`, local modifiers within `±local_range` (0: none; see the
/// module documentation).
pub fn sample_population(count: usize, seed: u64, local_range: f64) -> Vec<BodySample> {
    const BASES: [u64; 8] = [2, 3, 5, 7, 11, 13, 17, 19];
    let mut state = seed;
    let shift: Vec<f64> = BASES.iter().map(|_| splitmix(&mut state)).collect();
    // A separate stream for the local modifiers, so the macro sampling stays as it was.
    let mut local_state = seed ^ 0x4C4F_4341_4C00_0000;
    let lerp = |(lo, hi): (f64, f64), u: f64| lo + (hi - lo) * u;
    (0..count)
        .map(|i| {
            let u: Vec<f64> = BASES
                .iter()
                .zip(&shift)
                .map(|(&b, s)| (radical_inverse(i as u64 + 1, b) + s).fract())
                .collect();
            let age_years = if u[1] < ADOLESCENT_SHARE {
                13.0 + 4.0 * u[1] / ADOLESCENT_SHARE
            } else {
                18.0 + 62.0 * (u[1] - ADOLESCENT_SHARE) / (1.0 - ADOLESCENT_SHARE)
            };
            let (a, b) = if u[6] < u[7] {
                (u[6], u[7])
            } else {
                (u[7], u[6])
            };
            BodySample {
                gender: u[0],
                age_years,
                age: age_param(age_years),
                muscle: lerp(MUSCLE_RANGE, u[2]),
                weight: lerp(WEIGHT_RANGE, u[3]),
                height: lerp(HEIGHT_RANGE, u[4]),
                proportions: lerp(PROPORTIONS_RANGE, u[5]),
                race: [a, b - a, 1.0 - b],
                local: if local_range > 0.0 {
                    LOCAL_MODIFIERS
                        .iter()
                        .map(|_| local_range * (2.0 * splitmix(&mut local_state) - 1.0))
                        .collect()
                } else {
                    Vec::new()
                },
            }
        })
        .collect()
}

/// The torso crop, in words, as recorded in the provenance.
pub const CROP_RULE: &str = "Vertices of MakeHuman's body chosen once on the average body \
(every BodyParams at 0.5, even race mix), unposed in the bed frame: between 90 mm below the \
pubic symphysis' level (the groin) and 50 mm above the sternal notch's level (the base of the \
neck) along y, inside the torso half-width at that \
level (teleecho_body Landmarks::torso_half_width_m: through the hips', waist and chest \
sides, constant above the chest and below the hips), exactly above the chest sides' level \
(this cuts the arms off at the mid-axillary lines) and 12 % wider below it (the flanks bulge \
past the interpolated width), then the connected component (over the mesh's edges) that holds the \
xiphoid vertex (base.obj 1893). Triangles with all three vertices kept. Points in ascending \
original-index order.";

/// The cropped torso: which original vertices, and the triangles over them.
#[derive(Debug, Clone, PartialEq)]
pub struct TorsoCrop {
    /// Indices into a MakeHuman body's vertices (= original `base.obj` indices), ascending.
    pub vertices: Vec<u32>,
    /// Triangles over the crop's points (indices into `vertices`).
    pub triangles: Vec<[u32; 3]>,
}

impl TorsoCrop {
    /// The crop of a body: its kept vertices, in order.
    pub fn points_of(&self, body: &BodyMesh) -> anyhow::Result<Vec<Point3<f64>>> {
        self.vertices
            .iter()
            .map(|&v| {
                body.vertices_m
                    .get(v as usize)
                    .copied()
                    .with_context(|| format!("the mesh has no vertex {v}"))
            })
            .collect()
    }
}

/// Below the chest sides' level the flanks bulge past the half-width the landmarks
/// interpolate: this share more is kept there (the arms are off by then).
pub const LATERAL_MARGIN: f64 = 0.12;

/// How far above the sternal notch's level the crop reaches, metres: the base of the neck.
/// The notch, the clavicles and the neck's rise above them, and at the other end the groin
/// (below), are the supine torso's sharpest features along its length; a model cut at the
/// notch and the pubis lies on a nearly cylindrical body and slides along it
/// (docs/shape-model.md, "Why the crop reaches past the notch and the pubis").
pub const NECK_MARGIN_M: f64 = 0.05;

/// How far below the pubic symphysis' level the crop reaches, metres: the groin, where
/// the thighs leave the trunk (the ambulance's region of interest takes the cloud that
/// far, slave/agent sim_cameras.rs).
pub const GROIN_MARGIN_M: f64 = 0.09;

/// The xiphoid's vertex (the crop's seed), see body/src/landmarks.rs.
const XIPHOID_VERTEX: usize = 1893;

/// The crop (see [`CROP_RULE`]), computed on the synthesised average body.
pub fn torso_crop() -> anyhow::Result<TorsoCrop> {
    let body = synthesize(&BodyParams::default()).context("synthesising the average body")?;
    let landmarks = Landmarks::from_mesh(&body)?;
    let n = body.vertices_m.len();
    let chest_y = (landmarks.chest_left_m.y + landmarks.chest_right_m.y) / 2.0;
    let geometric: Vec<bool> = body
        .vertices_m
        .iter()
        .map(|v| {
            let c = landmarks.torso_coords(v.x, v.y);
            let margin = if v.y < chest_y {
                1.0 + LATERAL_MARGIN
            } else {
                1.0
            };
            v.y >= landmarks.pubic_symphysis_m.y - GROIN_MARGIN_M
                && v.y <= landmarks.sternal_notch_m.y + NECK_MARGIN_M
                && c.lateral_m.abs() <= margin * landmarks.torso_half_width_m(c.longitudinal_m)
        })
        .collect();
    let mut neighbours: Vec<Vec<u32>> = vec![Vec::new(); n];
    for t in &body.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if geometric[a as usize] && geometric[b as usize] {
                neighbours[a as usize].push(b);
                neighbours[b as usize].push(a);
            }
        }
    }
    anyhow::ensure!(
        geometric.get(XIPHOID_VERTEX) == Some(&true),
        "the xiphoid vertex is outside the geometric crop"
    );
    let mut kept = vec![false; n];
    kept[XIPHOID_VERTEX] = true;
    let mut queue = VecDeque::from([XIPHOID_VERTEX]);
    while let Some(v) = queue.pop_front() {
        for &w in &neighbours[v] {
            if !kept[w as usize] {
                kept[w as usize] = true;
                queue.push_back(w as usize);
            }
        }
    }
    let mut new_index = vec![u32::MAX; n];
    let mut vertices = Vec::new();
    for (v, k) in kept.iter().enumerate() {
        if *k {
            new_index[v] = vertices.len() as u32;
            vertices.push(v as u32);
        }
    }
    let triangles = body
        .triangles
        .iter()
        .filter(|t| t.iter().all(|&v| kept[v as usize]))
        .map(|t| t.map(|v| new_index[v as usize]))
        .collect();
    Ok(TorsoCrop {
        vertices,
        triangles,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, reason = "tests fail by panicking")]

    use super::*;

    #[test]
    fn population_spans_the_ranges_and_is_reproducible() {
        let a = sample_population(80, 7, DEFAULT_LOCAL_RANGE);
        assert_eq!(a, sample_population(80, 7, DEFAULT_LOCAL_RANGE));
        assert_ne!(a, sample_population(80, 8, DEFAULT_LOCAL_RANGE));
        // The local modifiers do not change the macro sampling.
        let macro_only = sample_population(80, 7, 0.0);
        assert!(
            a.iter()
                .zip(&macro_only)
                .all(|(x, y)| x.params() == y.params())
        );
        assert!(macro_only.iter().all(|b| b.local.is_empty()));
        let adolescents = a.iter().filter(|b| b.age_years < 18.0).count();
        assert!((14..=26).contains(&adolescents), "{adolescents}");
        assert!(a.iter().any(|b| b.gender < 0.1) && a.iter().any(|b| b.gender > 0.9));
        assert!(a.iter().any(|b| b.age_years > 70.0) && a.iter().any(|b| b.age_years < 14.0));
        for b in &a {
            assert!(b.params().validate().is_ok());
            assert!((b.race.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            assert!(b.race.iter().all(|r| *r >= 0.0));
            assert_eq!(b.local.len(), LOCAL_MODIFIERS.len());
            assert!(b.local.iter().all(|v| v.abs() <= DEFAULT_LOCAL_RANGE));
            assert!(b.local_targets().unwrap().validate().is_ok());
        }
        for k in 0..LOCAL_MODIFIERS.len() {
            assert!(a.iter().any(|b| b.local[k] > 0.4) && a.iter().any(|b| b.local[k] < -0.4));
        }
        assert!((age_param(11.0) - 0.1875).abs() < 1e-12);
        assert!((age_param(25.0) - 0.5).abs() < 1e-12);
        assert!((age_param(90.0) - 1.0).abs() < 1e-12);
    }
}
