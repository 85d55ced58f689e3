//! Bodies kept out of the shape model's training: ten "unseen" ones the accuracy and fit
//! figures are reported on, and ten "validation" ones settings are chosen on, so the
//! reported figures are not tuned on the bodies they are reported for.

use teleecho_body::{BodyMesh, BodyParams, LocalTargets, RaceMix, synthesize_with_local};

/// MakeHuman macro parameters in the order the tables below list them.
pub fn params(
    gender: f64,
    age: f64,
    muscle: f64,
    weight: f64,
    height: f64,
    proportions: f64,
) -> BodyParams {
    BodyParams {
        gender,
        age,
        muscle,
        weight,
        height,
        proportions,
    }
}

/// Ten bodies outside the training grid: other parameter values, race mixes and local
/// torso targets (waist, bust, belly, ...).
pub fn unseen_bodies() -> Vec<(String, BodyMesh)> {
    let specs: [(BodyParams, &str); 10] = [
        (params(0.3, 0.65, 0.45, 0.65, 0.55, 0.4), ""),
        (params(0.9, 0.4, 0.6, 0.35, 0.45, 0.7), "waist=0.4"),
        (params(0.1, 0.55, 0.35, 0.7, 0.4, 0.6), "bust=0.5"),
        (params(0.6, 0.9, 0.3, 0.8, 0.5, 0.3), "belly=0.6"),
        (params(0.0, 0.35, 0.5, 0.4, 0.6, 0.5), "breast_size=0.5"),
        (params(1.0, 0.6, 0.9, 0.6, 0.65, 0.8), "shoulders=0.3"),
        (params(0.45, 0.3, 0.4, 0.25, 0.35, 0.5), "torso_depth=-0.3"),
        (
            params(0.75, 0.7, 0.55, 0.95, 0.55, 0.4),
            "belly=0.3,waist=0.3",
        ),
        (params(0.2, 0.45, 0.65, 0.5, 0.5, 0.9), "hips=0.5"),
        (params(0.85, 0.5, 0.2, 0.55, 0.7, 0.2), "torso_width=0.3"),
    ];
    synthesize_all("body", &specs, |i| RaceMix {
        african: (i % 3) as f64,
        asian: ((i + 1) % 3) as f64,
        caucasian: 1.0,
    })
}

/// The bodies of `specs` (macro parameters, local targets as `name=value,...`), the i-th
/// of race mix `race(i)`, labelled `{prefix}{i} {parameters} {local targets}`.
fn synthesize_all(
    prefix: &str,
    specs: &[(BodyParams, &str)],
    race: impl Fn(usize) -> RaceMix,
) -> Vec<(String, BodyMesh)> {
    specs
        .iter()
        .enumerate()
        .map(|(i, (p, l))| {
            let local = l.parse::<LocalTargets>().unwrap();
            let body = synthesize_with_local(p, &race(i), &local).unwrap();
            (format!("{prefix}{i} {p:?} {l}"), body)
        })
        .collect()
}

/// Ten more bodies outside the training grid, kept apart from [`unseen_bodies`] to choose
/// settings on (`TELEECHO_BODIES=validation`), so the figures reported on the unseen
/// bodies are not tuned on them.
pub fn validation_bodies() -> Vec<(String, BodyMesh)> {
    let specs: [(BodyParams, &str); 10] = [
        (params(0.15, 0.5, 0.55, 0.45, 0.6, 0.55), "underbust=0.4"),
        (params(0.7, 0.8, 0.4, 0.7, 0.4, 0.35), "nape_to_waist=0.4"),
        (params(0.35, 0.25, 0.3, 0.3, 0.5, 0.65), "torso_height=0.3"),
        (params(0.95, 0.45, 0.75, 0.45, 0.6, 0.6), "pectoral=0.5"),
        (
            params(0.05, 0.7, 0.45, 0.85, 0.45, 0.4),
            "stomach_tone=-0.4",
        ),
        (params(0.55, 0.55, 0.6, 0.55, 0.75, 0.5), "vshape=0.4"),
        (params(0.25, 0.4, 0.5, 0.6, 0.3, 0.7), "breast_distance=0.4"),
        (params(0.8, 0.35, 0.5, 0.3, 0.55, 0.45), "waist_to_hip=-0.3"),
        (params(0.4, 0.6, 0.65, 0.75, 0.5, 0.3), "hip_width=0.4"),
        (params(0.65, 0.75, 0.35, 0.5, 0.65, 0.8), "dorsi=0.4"),
    ];
    synthesize_all("val", &specs, |i| RaceMix {
        african: ((i + 2) % 3) as f64,
        asian: 1.0,
        caucasian: (i % 3) as f64,
    })
}
