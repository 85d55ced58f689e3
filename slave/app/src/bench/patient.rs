//! The patient of the simulated benches (`bench cloud`, `bench camera`, `bench budget`),
//! one `--body` grammar for all: nothing for the default adult, `N` for held-out body N of
//! the test bodies (teleecho_testkit::bodies::unseen_bodies), or a MakeHuman spec
//! `name=value,...`.

use anyhow::Context;
use teleecho_body::{BodyMesh, BodyParams, LocalTargets, RaceMix, synthesize_with_local};
use teleecho_slave_sim::{PatientSource, WorldOptions};

/// The world with the patient `body` names (see the module docs), and a name for it.
pub fn world_options(body: Option<&str>) -> anyhow::Result<(WorldOptions, String)> {
    let Some(body) = body.map(str::trim) else {
        return Ok((WorldOptions::default(), "the default adult".into()));
    };
    let (mesh, label) = match body.parse::<usize>() {
        Ok(n) => {
            let bodies = teleecho_testkit::bodies::unseen_bodies();
            let count = bodies.len();
            let (label, mesh) = bodies
                .into_iter()
                .nth(n)
                .with_context(|| format!("--body {n}: there are {count} held-out bodies"))?;
            (mesh, format!("held-out {label}"))
        }
        Err(_) => (synthesised(body)?, format!("synthesised {body}")),
    };
    Ok((
        WorldOptions {
            patient: PatientSource::Mesh(mesh),
            ..WorldOptions::default()
        },
        label,
    ))
}

/// A patient synthesised from `spec` (`name=value,...`: the six MakeHuman macro
/// parameters, the three race shares, the local modifiers; the rest at their defaults).
fn synthesised(spec: &str) -> anyhow::Result<BodyMesh> {
    let mut params = BodyParams::default();
    let mut race = RaceMix::default();
    let mut local = Vec::new();
    for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (name, value) = item
            .split_once('=')
            .with_context(|| format!("--body item {item:?} is not name=value"))?;
        let parsed = || -> anyhow::Result<f64> {
            value
                .trim()
                .parse()
                .with_context(|| format!("--body {name}: {value:?} is not a number"))
        };
        match name.trim() {
            "gender" => params.gender = parsed()?,
            "age" => params.age = parsed()?,
            "muscle" => params.muscle = parsed()?,
            "weight" => params.weight = parsed()?,
            "height" => params.height = parsed()?,
            "proportions" => params.proportions = parsed()?,
            "african" => race.african = parsed()?,
            "asian" => race.asian = parsed()?,
            "caucasian" => race.caucasian = parsed()?,
            _ => local.push(item),
        }
    }
    let local: LocalTargets = local
        .join(",")
        .parse()
        .map_err(|e| anyhow::anyhow!("--body: {e}"))?;
    synthesize_with_local(&params, &race, &local).map_err(|e| anyhow::anyhow!("--body: {e}"))
}
