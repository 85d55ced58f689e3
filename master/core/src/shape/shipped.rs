//! The torso model committed with the source (`master/core/data/torso-model.bin`), built by
//! `teleecho-master model build` from a synthesised MakeHuman population (docs/shape-model.md).

use super::file::{FileError, TorsoModel, decode};

/// The shipped model file's bytes, compiled in.
pub const SHIPPED_MODEL_BYTES: &[u8] = include_bytes!("../../data/torso-model.bin");

/// Decodes and checks the shipped model (a few milliseconds; call once and keep it).
pub fn shipped_model() -> Result<TorsoModel, FileError> {
    decode(SHIPPED_MODEL_BYTES)
}

#[cfg(test)]
mod tests {
    use nalgebra::Point3;
    use teleecho_body::{BodyParams, synthesize};
    use teleecho_geometry::fit_rigid_weighted;

    use super::*;
    use crate::shape::Protocol;

    #[test]
    fn the_shipped_model_loads_and_meets_its_description() {
        let file = shipped_model().unwrap();
        let m = &file.model;
        assert!(
            file.provenance.shapes >= 60,
            "{} shapes",
            file.provenance.shapes
        );
        assert!(m.explained_share() >= file.provenance.variance_share - 1e-12);
        assert!(m.n_points() > 1000 && m.n_modes() >= 2);
        let names: Vec<&str> = file.landmarks.iter().map(|l| l.name.as_str()).collect();
        for name in [
            "fast_ruq",
            "fast_luq",
            "fast_subxiphoid",
            "fast_suprapubic",
            "lung_upper_blue_left",
            "lung_lower_blue_right",
            "lung_plaps_left",
            "cardiac_a4c",
            "cardiac_plax",
            "cardiac_psax",
        ] {
            assert!(names.contains(&name), "{name} missing from {names:?}");
        }
        for l in &file.landmarks {
            assert_eq!(
                l.orientation_prior.is_some(),
                l.protocol == Protocol::Cardiac
            );
        }
    }

    #[test]
    fn landmarks_evaluate_alike_on_the_model_and_on_a_simulated_body() {
        let file = shipped_model().unwrap();
        let body = synthesize(&BodyParams::default()).unwrap();
        for l in &file.landmarks {
            let on_mean = l
                .position_on_model(&file.original_index, &file.model.mean_m)
                .unwrap();
            let on_body = l.position_on_original_mesh(&body.vertices_m).unwrap();
            // The average body is close to the population mean in the bed frame.
            let d = (on_mean - on_body).norm();
            eprintln!(
                "{}: {:.1} mm between the mean and the average body",
                l.name,
                1e3 * d
            );
            assert!(d < 0.03, "{}: {:.1} mm apart", l.name, 1e3 * d);
        }
    }

    #[test]
    fn a_body_outside_the_training_set_is_reproduced_by_the_modes() {
        let file = shipped_model().unwrap();
        let m = &file.model;
        let params = BodyParams {
            gender: 0.3,
            age: 0.62,
            muscle: 0.45,
            weight: 0.7,
            height: 0.55,
            proportions: 0.4,
        };
        let body = synthesize(&params).unwrap();
        let torso: Vec<Point3<f64>> = file
            .original_index
            .iter()
            .map(|&o| body.vertices_m[o as usize])
            .collect();
        let fit = fit_rigid_weighted(&torso, &m.mean_m, None).unwrap();
        let in_model: Vec<Point3<f64>> = torso.iter().map(|p| fit.to_from_from * p).collect();
        let rms = |a: &[Point3<f64>], b: &[Point3<f64>]| {
            (a.iter()
                .zip(b)
                .map(|(p, q)| (p - q).norm_squared())
                .sum::<f64>()
                / a.len() as f64)
                .sqrt()
        };
        let before = rms(&in_model, &m.mean_m);
        let l = m.project(&in_model).unwrap();
        let after = rms(&in_model, &m.synthesize(&l).unwrap());
        eprintln!(
            "unseen body: RMS to the mean {:.1} mm, after projection {:.1} mm",
            1e3 * before,
            1e3 * after
        );
        assert!(after < 0.5 * before && after < 0.006, "{after}");
    }
}
