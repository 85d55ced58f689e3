//! MakeHuman's local torso modifiers (torso, stomach, hip and breast targets), applied on
//! top of the macro shape to make bodies outside the macro parameters' span.
//!
//! MakeHuman adds a modifier's target to the body with the modifier's weight, after the
//! macro targets, and so does [`super::synthesize_with_local`]: a value `v` of a
//! `decr`/`incr` pair adds the `incr` target with weight `v` when `v > 0` and the `decr`
//! target with weight `-v` when `v < 0`. The two breast macro modifiers (cup size and
//! firmness) are MakeHuman's `BreastSize` and `BreastFirmness`: their targets are weighted
//! by the female share, age, muscle and weight like the macro targets, times the cup and
//! firmness weights, so they shape female bodies only (in proportion to `1 - gender`).

use std::str::FromStr;

use super::data::{self, AGES, MUSCLES, WEIGHTS};
use super::{BodyError, BodyParams, age_weights, three_anchor_weights};

/// How a [`LocalTargets`] value picks its targets.
#[derive(Debug, Clone, Copy)]
enum Kind {
    /// A MakeHuman `decr`/`incr` (or `down`/`up`, `in`/`out`, ...) pair of local targets:
    /// (negative, positive).
    Pair(&'static str, &'static str),
    /// MakeHuman's `BreastSize` macro modifier (cup: min, average, max).
    BreastCup,
    /// MakeHuman's `BreastFirmness` macro modifier (min, average, max).
    BreastFirmness,
}

macro_rules! local_targets {
    ($( $(#[doc = $doc:literal])* $field:ident => $kind:expr, )*) => {
        /// Weights of MakeHuman's local torso modifiers, each in `[-1, 1]`, 0 (the
        /// [`Default`]) leaving the body as the macro parameters make it. Negative values
        /// apply the modifier's opposite target (`decr`, `down`, `in`, `backward`).
        ///
        /// Directions are the body's (standing: up is towards the head, forward is
        /// anterior, left is the patient's left). Every target is left-right symmetric
        /// except `torso_left` and `hip_left`, which shift the trunk or pelvis sideways.
        /// Parse a list with [`str::parse`]: `"waist=0.5,belly=0.8"`.
        #[derive(Debug, Clone, Copy, PartialEq, Default)]
        pub struct LocalTargets {
            $( $(#[doc = $doc])* pub $field: f64, )*
        }

        /// Every modifier: its field name and how it picks targets.
        const TABLE: &[(&str, Kind)] = &[ $( (stringify!($field), $kind), )* ];

        impl LocalTargets {
            /// The values in [`TABLE`] order.
            fn values(&self) -> Vec<f64> {
                vec![ $( self.$field, )* ]
            }

            /// The value called `name`, to set.
            fn value_mut(&mut self, name: &str) -> Option<&mut f64> {
                match name {
                    $( stringify!($field) => Some(&mut self.$field), )*
                    _ => None,
                }
            }
        }
    };
}

local_targets! {
    /// Bust circumference (`torso/measure-bust-circ-decr|incr`).
    bust => Kind::Pair("torso/measure-bust-circ-decr", "torso/measure-bust-circ-incr"),
    /// Under-bust circumference (`torso/measure-underbust-circ-decr|incr`).
    underbust => Kind::Pair(
        "torso/measure-underbust-circ-decr",
        "torso/measure-underbust-circ-incr",
    ),
    /// Waist circumference (`torso/measure-waist-circ-decr|incr`).
    waist => Kind::Pair("torso/measure-waist-circ-decr", "torso/measure-waist-circ-incr"),
    /// Hip circumference (`torso/measure-hips-circ-decr|incr`).
    hips => Kind::Pair("torso/measure-hips-circ-decr", "torso/measure-hips-circ-incr"),
    /// Front chest width (`torso/measure-frontchest-dist-decr|incr`).
    front_chest => Kind::Pair(
        "torso/measure-frontchest-dist-decr",
        "torso/measure-frontchest-dist-incr",
    ),
    /// Nape-to-waist length (`torso/measure-napetowaist-dist-decr|incr`).
    nape_to_waist => Kind::Pair(
        "torso/measure-napetowaist-dist-decr",
        "torso/measure-napetowaist-dist-incr",
    ),
    /// Waist-to-hip length (`torso/measure-waisttohip-dist-decr|incr`).
    waist_to_hip => Kind::Pair(
        "torso/measure-waisttohip-dist-decr",
        "torso/measure-waisttohip-dist-incr",
    ),
    /// Shoulder width (`torso/measure-shoulder-dist-decr|incr`).
    shoulders => Kind::Pair("torso/measure-shoulder-dist-decr", "torso/measure-shoulder-dist-incr"),
    /// Torso depth, front to back (`torso/torso-scale-depth-decr|incr`).
    torso_depth => Kind::Pair("torso/torso-scale-depth-decr", "torso/torso-scale-depth-incr"),
    /// Torso width (`torso/torso-scale-horiz-decr|incr`).
    torso_width => Kind::Pair("torso/torso-scale-horiz-decr", "torso/torso-scale-horiz-incr"),
    /// Torso height (`torso/torso-scale-vert-decr|incr`).
    torso_height => Kind::Pair("torso/torso-scale-vert-decr", "torso/torso-scale-vert-incr"),
    /// Torso shifted forward, up to 50 mm (`torso/torso-trans-backward|forward`).
    torso_forward => Kind::Pair("torso/torso-trans-backward", "torso/torso-trans-forward"),
    /// Torso shifted up, up to 100 mm (`torso/torso-trans-down|up`).
    torso_up => Kind::Pair("torso/torso-trans-down", "torso/torso-trans-up"),
    /// Torso shifted to the patient's left, up to 50 mm (`torso/torso-trans-in|out`;
    /// asymmetric).
    torso_left => Kind::Pair("torso/torso-trans-in", "torso/torso-trans-out"),
    /// V-shaped (broad shoulders, narrow waist) torso (`torso/torso-vshape-decr|incr`).
    vshape => Kind::Pair("torso/torso-vshape-decr", "torso/torso-vshape-incr"),
    /// Pectoral muscles (`torso/torso-muscle-pectoral-decr|incr`).
    pectoral => Kind::Pair("torso/torso-muscle-pectoral-decr", "torso/torso-muscle-pectoral-incr"),
    /// Latissimus dorsi muscles (`torso/torso-muscle-dorsi-decr|incr`).
    dorsi => Kind::Pair("torso/torso-muscle-dorsi-decr", "torso/torso-muscle-dorsi-incr"),
    /// Belly: positive is MakeHuman's pregnant belly (the navel up to 91 mm forward),
    /// negative a flatter one (`stomach/stomach-pregnant-decr|incr`).
    belly => Kind::Pair("stomach/stomach-pregnant-decr", "stomach/stomach-pregnant-incr"),
    /// Navel depth, positive protruding (`stomach/stomach-navel-in|out`).
    navel_out => Kind::Pair("stomach/stomach-navel-in", "stomach/stomach-navel-out"),
    /// Navel height (`stomach/stomach-navel-down|up`).
    navel_up => Kind::Pair("stomach/stomach-navel-down", "stomach/stomach-navel-up"),
    /// Abdominal tone (`stomach/stomach-tone-decr|incr`).
    stomach_tone => Kind::Pair("stomach/stomach-tone-decr", "stomach/stomach-tone-incr"),
    /// Hip width (`hip/hip-scale-horiz-decr|incr`).
    hip_width => Kind::Pair("hip/hip-scale-horiz-decr", "hip/hip-scale-horiz-incr"),
    /// Hip depth (`hip/hip-scale-depth-decr|incr`).
    hip_depth => Kind::Pair("hip/hip-scale-depth-decr", "hip/hip-scale-depth-incr"),
    /// Hip height (`hip/hip-scale-vert-decr|incr`).
    hip_height => Kind::Pair("hip/hip-scale-vert-decr", "hip/hip-scale-vert-incr"),
    /// Hips shifted forward (`hip/hip-trans-backward|forward`).
    hip_forward => Kind::Pair("hip/hip-trans-backward", "hip/hip-trans-forward"),
    /// Hips shifted up (`hip/hip-trans-down|up`).
    hip_up => Kind::Pair("hip/hip-trans-down", "hip/hip-trans-up"),
    /// Hips shifted to the patient's left, up to 30 mm (`hip/hip-trans-in|out`;
    /// asymmetric).
    hip_left => Kind::Pair("hip/hip-trans-in", "hip/hip-trans-out"),
    /// Waist line of the hips moved up (`hip/hip-waist-down|up`).
    hip_waist_up => Kind::Pair("hip/hip-waist-down", "hip/hip-waist-up"),
    /// Breast (cup) size: -1 MakeHuman's smallest cup, 0 its average, 1 the largest
    /// (`BreastSize` 0, 0.5, 1; female bodies only).
    breast_size => Kind::BreastCup,
    /// Breast firmness: -1 least firm, 1 firmest (`BreastFirmness` 0 to 1; female bodies
    /// only).
    breast_firmness => Kind::BreastFirmness,
    /// Distance between the breasts (`breast/breast-dist-decr|incr`).
    breast_distance => Kind::Pair("breast/breast-dist-decr", "breast/breast-dist-incr"),
    /// Breast pointedness (`breast/breast-point-decr|incr`).
    breast_point => Kind::Pair("breast/breast-point-decr", "breast/breast-point-incr"),
    /// Breasts shifted up (`breast/breast-trans-down|up`).
    breast_up => Kind::Pair("breast/breast-trans-down", "breast/breast-trans-up"),
    /// Breast volume moved up (`breast/breast-volume-vert-down|up`).
    breast_volume_up => Kind::Pair(
        "breast/breast-volume-vert-down",
        "breast/breast-volume-vert-up",
    ),
    /// Nipple pointedness (`breast/nipple-point-decr|incr`).
    nipple_point => Kind::Pair("breast/nipple-point-decr", "breast/nipple-point-incr"),
    /// Nipple size (`breast/nipple-size-decr|incr`).
    nipple_size => Kind::Pair("breast/nipple-size-decr", "breast/nipple-size-incr"),
}

/// Cup anchors of the breast targets (MakeHuman `BreastSize` 0, 0.5, 1).
const CUPS: [&str; 3] = ["mincup", "averagecup", "maxcup"];
/// Firmness anchors of the breast targets (MakeHuman `BreastFirmness` 0, 0.5, 1).
const FIRMNESSES: [&str; 3] = ["minfirmness", "averagefirmness", "maxfirmness"];

impl LocalTargets {
    /// The modifiers' names (the field names), as [`LocalTargets::set`] and parsing take
    /// them.
    pub fn names() -> impl Iterator<Item = &'static str> {
        TABLE.iter().map(|(name, _)| *name)
    }

    /// The value of the modifier called `name`, `None` for an unknown name.
    pub fn get(&self, name: &str) -> Option<f64> {
        let k = TABLE.iter().position(|(n, _)| *n == name)?;
        self.values().get(k).copied()
    }

    /// Sets the modifier called `name` to `value` (checked to be in `[-1, 1]`).
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), BodyError> {
        let Some(&(name, _)) = TABLE.iter().find(|(n, _)| *n == name) else {
            return Err(BodyError::UnknownLocalTarget(name.to_owned()));
        };
        check(name, value)?;
        if let Some(slot) = self.value_mut(name) {
            *slot = value;
        }
        Ok(())
    }

    /// Checks every value is a number in `[-1, 1]`.
    pub fn validate(&self) -> Result<(), BodyError> {
        TABLE
            .iter()
            .zip(self.values())
            .try_for_each(|(&(name, _), value)| check(name, value))
    }

    /// Whether every value is zero (the body is the macro one).
    pub fn is_zero(&self) -> bool {
        self.values().iter().all(|&v| v == 0.0)
    }
}

fn check(name: &'static str, value: f64) -> Result<(), BodyError> {
    if (-1.0..=1.0).contains(&value) {
        Ok(())
    } else {
        Err(BodyError::LocalOutOfRange { name, value })
    }
}

impl FromStr for LocalTargets {
    type Err = BodyError;

    /// Parses `name=value` items separated by commas (`"waist=0.5,belly=0.8"`; spaces
    /// around items are allowed, an empty string is all zero). Unnamed modifiers are zero.
    fn from_str(text: &str) -> Result<Self, BodyError> {
        let mut out = LocalTargets::default();
        for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let bad = || BodyError::BadLocalSpec(item.to_owned());
            let (name, value) = item.split_once('=').ok_or_else(bad)?;
            let value: f64 = value.trim().parse().map_err(|_| bad())?;
            out.set(name.trim(), value)?;
        }
        Ok(out)
    }
}

/// The local targets with non-zero weight for `local` on a body of macro `params`
/// (validated by the caller), as `(target, weight)`.
pub(super) fn weighted_local_targets(
    params: &BodyParams,
    local: &LocalTargets,
) -> Result<Vec<(&'static data::Target, f64)>, BodyError> {
    local.validate()?;
    let mut out = Vec::new();
    if local.is_zero() {
        return Ok(out);
    }
    let set = data::local_targets()?;
    let mut push = |name: &str, w: f64| -> Result<(), BodyError> {
        if w > 0.0 {
            let k = set
                .find(name)
                .ok_or(BodyError::CorruptData("a local target is missing"))?;
            let t = set.target(k)?;
            if !t.vertices.is_empty() {
                out.push((t, w));
            }
        }
        Ok(())
    };
    let (mut cup, mut firmness) = (0.0, 0.0);
    for (&(_, kind), value) in TABLE.iter().zip(local.values()) {
        match kind {
            Kind::Pair(negative, positive) => {
                push(negative, -value)?;
                push(positive, value)?;
            }
            Kind::BreastCup => cup = value,
            Kind::BreastFirmness => firmness = value,
        }
    }
    if cup != 0.0 || firmness != 0.0 {
        for (name, w) in breast_weights(params, cup, firmness) {
            push(&name, w)?;
        }
    }
    Ok(out)
}

/// MakeHuman's breast macro targets and weights: female share x age x muscle x weight x
/// cup x firmness, without the (absent, identity) average-cup, average-firmness ones.
fn breast_weights(params: &BodyParams, cup: f64, firmness: f64) -> Vec<(String, f64)> {
    let female = 1.0 - params.gender;
    let age = age_weights(params.age);
    let muscle = three_anchor_weights(params.muscle);
    let weight = three_anchor_weights(params.weight);
    let cup = three_anchor_weights((cup + 1.0) / 2.0);
    let firmness = three_anchor_weights((firmness + 1.0) / 2.0);
    let mut out = Vec::new();
    for (a, &wa) in age.iter().enumerate() {
        for (m, &wm) in muscle.iter().enumerate() {
            for (w, &ww) in weight.iter().enumerate() {
                for (c, &wc) in cup.iter().enumerate() {
                    for (f, &wf) in firmness.iter().enumerate() {
                        let product = female * wa * wm * ww * wc * wf;
                        if (c, f) != (1, 1) && product > 0.0 {
                            out.push((
                                format!(
                                    "breast/female-{}-{}-{}-{}-{}",
                                    AGES[a], MUSCLES[m], WEIGHTS[w], CUPS[c], FIRMNESSES[f]
                                ),
                                product,
                            ));
                        }
                    }
                }
            }
        }
    }
    out
}

/// Every local target name the modifiers use, for the decoder's test.
#[cfg(test)]
pub(super) fn all_target_names() -> Vec<String> {
    let mut names = Vec::new();
    for &(_, kind) in TABLE {
        if let Kind::Pair(a, b) = kind {
            names.push(a.to_owned());
            names.push(b.to_owned());
        }
    }
    for a in AGES {
        for m in MUSCLES {
            for w in WEIGHTS {
                for c in CUPS {
                    for f in FIRMNESSES {
                        if (c, f) != ("averagecup", "averagefirmness") {
                            names.push(format!("breast/female-{a}-{m}-{w}-{c}-{f}"));
                        }
                    }
                }
            }
        }
    }
    names
}

/// The decoded local targets (for tests).
#[cfg(test)]
pub(super) fn target_set() -> &'static data::TargetSet {
    #[allow(clippy::expect_used, reason = "test helper")]
    data::local_targets().expect("local targets decode")
}

#[cfg(test)]
mod tests {
    #![allow(
        clippy::unwrap_used,
        clippy::expect_used,
        reason = "tests fail by panicking"
    )]

    use std::collections::HashMap;

    use nalgebra::Point3;

    use super::super::{BodyMesh, Landmarks, RaceMix, synthesize_with_local, synthesize_with_race};
    use super::*;

    fn female() -> BodyParams {
        BodyParams {
            gender: 0.0,
            ..BodyParams::default()
        }
    }

    fn with(name: &str, value: f64) -> LocalTargets {
        let mut l = LocalTargets::default();
        l.set(name, value).unwrap();
        l
    }

    fn body(params: &BodyParams, local: &LocalTargets) -> BodyMesh {
        synthesize_with_local(params, &RaceMix::default(), local).unwrap()
    }

    /// Perimeter of the convex hull of the mesh's cross-section at height `y_m` (a tape
    /// measure around the trunk), keeping section points within `half_width_m` of the
    /// midline (the arms lie further out).
    fn girth_m(mesh: &BodyMesh, y_m: f64, half_width_m: f64) -> f64 {
        let v = &mesh.vertices_m;
        let mut pts: Vec<(f64, f64)> = Vec::new();
        for t in &mesh.triangles {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                let (p, q) = (v[a as usize], v[b as usize]);
                if (p.y - y_m) * (q.y - y_m) < 0.0 {
                    let s = (y_m - p.y) / (q.y - p.y);
                    let x = p.x + s * (q.x - p.x);
                    let z = p.z + s * (q.z - p.z);
                    if x.abs() <= half_width_m {
                        pts.push((x, z));
                    }
                }
            }
        }
        // Andrew's monotone chain.
        pts.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
            (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
        };
        let mut hull: Vec<(f64, f64)> = Vec::new();
        for pass in 0..2 {
            let start = hull.len();
            let iter: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
                Box::new(pts.iter())
            } else {
                Box::new(pts.iter().rev())
            };
            for &p in iter {
                while hull.len() >= start + 2
                    && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
                {
                    hull.pop();
                }
                hull.push(p);
            }
            hull.pop();
        }
        (0..hull.len())
            .map(|i| {
                let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
                ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
            })
            .sum()
    }

    /// Waist girth at the navel level, within the waist sides.
    fn waist_girth_m(mesh: &BodyMesh) -> f64 {
        let l = Landmarks::from_mesh(mesh).unwrap();
        let half = l.waist_left_m.x.max(-l.waist_right_m.x) + 0.005;
        girth_m(mesh, l.navel_m.y, half)
    }

    /// For each vertex, its mirror image across the base mesh's midplane (the base mesh is
    /// exactly symmetric).
    fn mirror_map() -> Vec<usize> {
        let base = &data::model().unwrap().base_m;
        let key = |p: &[f64; 3]| p.map(|c| (c * 1e5).round() as i64);
        let index: HashMap<[i64; 3], usize> =
            base.iter().enumerate().map(|(i, p)| (key(p), i)).collect();
        base.iter()
            .map(|p| index[&key(&[-p[0], p[1], p[2]])])
            .collect()
    }

    #[test]
    fn every_modifier_target_is_vendored_and_decodes() {
        let set = target_set();
        assert_eq!(set.len(), 284);
        let wanted = all_target_names();
        assert_eq!(wanted.len(), 2 * (TABLE.len() - 2) + 216);
        for name in &wanted {
            let k = set.find(name).unwrap_or_else(|| panic!("{name} missing"));
            let t = set.target(k).unwrap();
            assert!(!t.vertices.is_empty(), "{name} is empty");
            assert!(t.vertices.windows(2).all(|w| w[0] < w[1]));
        }
        // The rest (none today) are the breast targets' names too.
        for (k, name) in set.names().iter().enumerate() {
            set.target(k).unwrap();
            assert!(wanted.contains(name), "{name} unused");
        }
    }

    #[test]
    fn values_are_validated_and_parsed() {
        for bad in [f64::NAN, 1.01, -1.5, f64::INFINITY] {
            let l = LocalTargets {
                waist: bad,
                ..LocalTargets::default()
            };
            assert!(matches!(
                l.validate(),
                Err(BodyError::LocalOutOfRange { name: "waist", .. })
            ));
            assert!(matches!(
                synthesize_with_local(&female(), &RaceMix::default(), &l),
                Err(BodyError::LocalOutOfRange { .. })
            ));
        }
        let l: LocalTargets = " waist=0.5, belly = -0.8 ,breast_size=1".parse().unwrap();
        assert_eq!(
            l,
            LocalTargets {
                waist: 0.5,
                belly: -0.8,
                breast_size: 1.0,
                ..LocalTargets::default()
            }
        );
        assert_eq!(l.get("belly"), Some(-0.8));
        assert_eq!(l.get("nope"), None);
        assert!("".parse::<LocalTargets>().unwrap().is_zero());
        assert_eq!(
            "tummy=1".parse::<LocalTargets>(),
            Err(BodyError::UnknownLocalTarget("tummy".into()))
        );
        assert_eq!(
            "waist".parse::<LocalTargets>(),
            Err(BodyError::BadLocalSpec("waist".into()))
        );
        assert_eq!(
            "waist=big".parse::<LocalTargets>(),
            Err(BodyError::BadLocalSpec("waist=big".into()))
        );
        assert!(matches!(
            "waist=2".parse::<LocalTargets>(),
            Err(BodyError::LocalOutOfRange { name: "waist", .. })
        ));
        assert_eq!(LocalTargets::names().count(), TABLE.len());
        let mut all = LocalTargets::default();
        for name in LocalTargets::names() {
            all.set(name, -1.0).unwrap();
            assert_eq!(all.get(name), Some(-1.0), "{name} is not its own field");
        }
        assert!(all.validate().is_ok());
    }

    #[test]
    fn zero_weights_leave_the_body_unchanged() {
        for p in [
            female(),
            BodyParams::default(),
            BodyParams {
                gender: 1.0,
                weight: 0.8,
                ..BodyParams::default()
            },
        ] {
            let race = RaceMix::default();
            assert_eq!(
                synthesize_with_local(&p, &race, &LocalTargets::default()).unwrap(),
                synthesize_with_race(&p, &race).unwrap()
            );
        }
    }

    #[test]
    fn waist_grows_and_shrinks_the_waist_girth() {
        let p = female();
        let base = waist_girth_m(&body(&p, &LocalTargets::default()));
        let wide = waist_girth_m(&body(&p, &with("waist", 1.0)));
        let narrow = waist_girth_m(&body(&p, &with("waist", -1.0)));
        let half = waist_girth_m(&body(&p, &with("waist", 0.5)));
        eprintln!("waist girth: {narrow:.4} < {base:.4} < {half:.4} < {wide:.4} m");
        assert!((0.5..1.2).contains(&base), "girth {base}");
        assert!(wide > base + 0.03, "{wide} vs {base}");
        assert!(narrow < base - 0.03, "{narrow} vs {base}");
        assert!(half > base && half < wide);
    }

    #[test]
    fn measure_and_stomach_targets_move_only_the_trunk() {
        let model = data::model().unwrap();
        let set = target_set();
        // The trunk of the base mesh (standing, metres): from 0.25 m below the pubic
        // symphysis (upper thighs) to 0.08 m above the sternal notch (base of the neck),
        // within the shoulder tips (the arms lie further out).
        let y_of = |original: u32| model.base_m[model.vendored_of_original(original).unwrap()][1];
        let (notch_y, pubic_y) = (y_of(815), y_of(4329));
        let shoulder_x = model.base_m[model.vendored_of_original(8047).unwrap()][0];
        for name in [
            "torso/measure-bust-circ-incr",
            "torso/measure-underbust-circ-incr",
            "torso/measure-waist-circ-incr",
            "torso/measure-hips-circ-incr",
            "stomach/stomach-pregnant-incr",
            "stomach/stomach-navel-out",
        ] {
            let t = set.target(set.find(name).unwrap()).unwrap();
            let (lo, hi) = t
                .vertices
                .iter()
                .fold((f64::MAX, f64::MIN), |(lo, hi), &v| {
                    let y = model.base_m[v as usize][1];
                    (lo.min(y), hi.max(y))
                });
            let x_max = t
                .vertices
                .iter()
                .map(|&v| model.base_m[v as usize][0].abs())
                .fold(0.0, f64::max);
            assert!(
                lo > pubic_y - 0.25 && hi < notch_y + 0.08 && x_max < shoulder_x,
                "{name}: y {lo}..{hi}, |x| up to {x_max}"
            );
        }
    }

    #[test]
    fn belly_raises_the_navel() {
        let p = female();
        let n0 = Landmarks::from_mesh(&body(&p, &LocalTargets::default())).unwrap();
        let n1 = Landmarks::from_mesh(&body(&p, &with("belly", 1.0))).unwrap();
        let n2 = Landmarks::from_mesh(&body(&p, &with("belly", -1.0))).unwrap();
        let rise = n1.navel_m.z - n0.navel_m.z;
        eprintln!(
            "navel height: belly -1: {:.4}, 0: {:.4}, 1: {:.4} m",
            n2.navel_m.z, n0.navel_m.z, n1.navel_m.z
        );
        assert!((0.05..0.1).contains(&rise), "navel rises {rise} m");
        assert!(n2.navel_m.z < n0.navel_m.z);
        // The chest is not pregnant.
        assert!((n1.sternal_notch_m - n0.sternal_notch_m).norm() < 1e-3);
    }

    #[test]
    fn breast_size_shapes_female_bodies_only() {
        let chest = |p: &BodyParams, size: f64| {
            let m = body(p, &with("breast_size", size));
            let l = Landmarks::from_mesh(&m).unwrap();
            m.vertices_m
                .iter()
                .filter(|v| v.y < l.sternal_notch_m.y && v.y > l.xiphoid_m.y - 0.05)
                .map(|v| v.z)
                .fold(0.0, f64::max)
        };
        let f = female();
        let (small, average, large) = (chest(&f, -1.0), chest(&f, 0.0), chest(&f, 1.0));
        eprintln!("female chest height: cup -1 {small:.4}, 0 {average:.4}, 1 {large:.4} m");
        assert!(large > average + 0.01 && small < average);
        let male = BodyParams {
            gender: 1.0,
            ..BodyParams::default()
        };
        assert_eq!(
            body(&male, &with("breast_size", 1.0)),
            body(&male, &LocalTargets::default())
        );
    }

    #[test]
    fn symmetric_modifiers_keep_the_body_symmetric() {
        let mirror = mirror_map();
        let asymmetry = |m: &BodyMesh| {
            // Recentred on the torso centre, which lies on the midline.
            m.vertices_m
                .iter()
                .zip(&mirror)
                .map(|(p, &j)| {
                    let q = m.vertices_m[j];
                    (Point3::new(-q.x, q.y, q.z) - p).norm()
                })
                .fold(0.0, f64::max)
        };
        let p = female();
        let before = asymmetry(&body(&p, &LocalTargets::default()));
        eprintln!("macro body asymmetry {before:.2e} m");
        assert!(before < 1e-6);
        let mut worst = 0.0_f64;
        for name in LocalTargets::names() {
            for value in [-1.0, 1.0] {
                let a = asymmetry(&body(&p, &with(name, value)));
                if name == "torso_left" || name == "hip_left" {
                    assert!(a > 0.01, "{name}={value}: asymmetry {a}");
                } else {
                    worst = worst.max(a);
                    assert!(a < 5e-4, "{name}={value}: asymmetry {a} m");
                }
            }
        }
        eprintln!("worst asymmetry of the symmetric modifiers {worst:.2e} m");
    }
}
