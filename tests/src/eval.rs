//! Evaluating the console's fit against the bodies' truth, shared by the fit and accuracy
//! benchmarks and the end-to-end fitting test: a torso model over a synthesised MakeHuman
//! population (or the shipped model), and the fit's errors against the true skin.

use nalgebra::{Isometry3, Point2, Point3, Vector3};
use teleecho_body::{
    BodyMesh, BodyParams, Landmarks, TissueRegion, original_vertex_indices, synthesize,
};
use teleecho_geometry::closest_on_triangle;
use teleecho_master_core::fit::{Fit, FitOptions, vertex_normals};
use teleecho_master_core::shape::{BuildOptions, ShapeModel, build_model, decode, shipped_model};
use teleecho_testkit::bodies::params;

/// A model and, for each model point, the body vertex it corresponds to.
pub struct EvalModel {
    /// The shape model.
    pub model: ShapeModel,
    /// Body vertex index of each model point.
    pub body_index: Vec<u32>,
    /// Where it came from.
    pub source: String,
}

/// A torso crop of a MakeHuman-topology body: the vertices its landmarks place in a torso
/// region (neck to pubis, arms off) and the triangles among them.
pub struct TorsoCrop {
    /// Body vertex index of each kept vertex, in order.
    pub body_index: Vec<u32>,
    /// The triangles whose corners are all kept, renumbered into `body_index`.
    pub triangles: Vec<[u32; 3]>,
}

/// The torso crop of `body` (the models here are cropped on the average body).
pub fn torso_crop(body: &BodyMesh) -> TorsoCrop {
    let landmarks = Landmarks::from_mesh(body).unwrap();
    let keep: Vec<bool> = body
        .vertices_m
        .iter()
        .map(|v| landmarks.region(v.x, v.y) != TissueRegion::Other)
        .collect();
    let body_index: Vec<u32> = (0..keep.len() as u32)
        .filter(|&i| keep[i as usize])
        .collect();
    let mut new_index = vec![u32::MAX; keep.len()];
    for (k, &i) in body_index.iter().enumerate() {
        new_index[i as usize] = k as u32;
    }
    let triangles = body
        .triangles
        .iter()
        .filter(|t| t.iter().all(|&i| keep[i as usize]))
        .map(|t| t.map(|i| new_index[i as usize]))
        .collect();
    TorsoCrop {
        body_index,
        triangles,
    }
}

/// The shipped model if it decodes, else one built here over 72 synthesised bodies
/// (gender 0/1, age 15/25/60 years, weight 0.2/0.5/0.9, muscle 0.2/0.8, height 0.3/0.7),
/// cropped to the torso (neck to pubis, arms off) on the average body, the default share of the
/// variance. `TELEECHO_MODEL=FILE` evaluates that model file instead of the shipped one.
pub fn eval_model() -> EvalModel {
    let (chosen, source) = match std::env::var_os("TELEECHO_MODEL") {
        Some(path) => (
            decode(&std::fs::read(&path).unwrap()).map_err(|e| e.to_string()),
            path.to_string_lossy().into_owned(),
        ),
        None => (
            shipped_model().map_err(|e| e.to_string()),
            "shipped".to_owned(),
        ),
    };
    if let Ok(shipped) = chosen {
        let originals = original_vertex_indices().unwrap();
        let mut body_of_original = std::collections::HashMap::new();
        for (k, &o) in originals.iter().enumerate() {
            body_of_original.insert(o, k as u32);
        }
        let body_index: Option<Vec<u32>> = shipped
            .original_index
            .iter()
            .map(|o| body_of_original.get(o).copied())
            .collect();
        if let Some(body_index) = body_index {
            return EvalModel {
                model: shipped.model,
                body_index,
                source,
            };
        }
    }
    let TorsoCrop {
        body_index,
        triangles,
    } = torso_crop(&synthesize(&BodyParams::default()).unwrap());
    let mut shapes = Vec::new();
    for gender in [0.0, 1.0] {
        for age in [0.277, 0.5, 0.75] {
            for weight in [0.2, 0.5, 0.9] {
                for muscle in [0.2, 0.8] {
                    for height in [0.3, 0.7] {
                        let body =
                            synthesize(&params(gender, age, muscle, weight, height, 0.5)).unwrap();
                        shapes.push(
                            body_index
                                .iter()
                                .map(|&i| body.vertices_m[i as usize])
                                .collect(),
                        );
                    }
                }
            }
        }
    }
    let built = build_model(&shapes, &triangles, &BuildOptions::default(), &mut |_| {}).unwrap();
    EvalModel {
        model: built.model,
        body_index,
        source: format!("built here from {} bodies", shapes.len()),
    }
}

/// Errors of a fit against the true body.
#[derive(Debug, Clone, Copy)]
pub struct FitErrors {
    /// RMS distance of the fitted anterior vertices (normal within 60° of up) to the true
    /// skin, metres.
    pub anterior_rms_m: f64,
    /// Their largest distance, metres.
    pub anterior_max_m: f64,
    /// Pose error against the Procrustes fit of the model's mean onto the true torso:
    /// translation, metres...
    pub translation_m: f64,
    /// ...and rotation, radians...
    pub rotation_rad: f64,
    /// ...about this axis (model frame).
    pub rotation_axis: Vector3<f64>,
    /// The reference pose (`robot_base_from_model` of the mean's Procrustes fit).
    pub reference: Isometry3<f64>,
}

/// Errors of `fit` against `surface_in_bed` (the true skin when the cloud was taken).
pub fn fit_errors(
    eval: &EvalModel,
    fit: &Fit,
    surface_in_bed: &BodyMesh,
    robot_base_from_bed: &Isometry3<f64>,
) -> FitErrors {
    let fitted = fit.shape_in_robot_base(&eval.model).unwrap();
    let normals = vertex_normals(&fitted, &eval.model.triangles);
    let bed_from_robot_base = robot_base_from_bed.inverse();
    let front: Vec<Point3<f64>> = fitted
        .iter()
        .zip(&normals)
        .filter(|(_, n)| n.z > 0.5)
        .map(|(p, _)| bed_from_robot_base * p)
        .collect();
    let d = surface_distances(&front, surface_in_bed);
    let rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len().max(1) as f64).sqrt();
    let truth: Vec<Point3<f64>> = eval
        .body_index
        .iter()
        .map(|&i| robot_base_from_bed * surface_in_bed.vertices_m[i as usize])
        .collect();
    let reference = kabsch(&eval.model.mean_m, &truth);
    let diff = reference.inverse() * fit.robot_base_from_model;
    FitErrors {
        anterior_rms_m: rms,
        anterior_max_m: d.iter().copied().fold(0.0, f64::max),
        translation_m: diff.translation.vector.norm(),
        rotation_rad: diff.rotation.angle(),
        rotation_axis: diff
            .rotation
            .axis()
            .map_or(Vector3::zeros(), |a| a.into_inner()),
        reference,
    }
}

/// The rigid transform taking `from` onto `to` in the least-squares sense (the fitter's
/// own Kabsch, unweighted).
pub fn kabsch(from: &[Point3<f64>], to: &[Point3<f64>]) -> Isometry3<f64> {
    teleecho_geometry::fit_rigid_weighted(from, to, None)
        .unwrap()
        .to_from_from
}

/// Exact distance from each query to the mesh (brute force over triangles near each
/// query via a coarse bucket grid over triangle centroids).
pub fn surface_distances(queries: &[Point3<f64>], mesh: &BodyMesh) -> Vec<f64> {
    let cell = 0.05;
    let mut buckets: std::collections::HashMap<(i64, i64, i64), Vec<usize>> = Default::default();
    let key = |p: &Point3<f64>| {
        (
            (p.x / cell).floor() as i64,
            (p.y / cell).floor() as i64,
            (p.z / cell).floor() as i64,
        )
    };
    for (k, t) in mesh.triangles.iter().enumerate() {
        let [a, b, c] = t.map(|i| mesh.vertices_m[i as usize]);
        let centroid = Point3::from((a.coords + b.coords + c.coords) / 3.0);
        buckets.entry(key(&centroid)).or_default().push(k);
    }
    queries
        .iter()
        .map(|q| {
            let (x, y, z) = key(q);
            let mut best = f64::INFINITY;
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        for &k in buckets.get(&(x + dx, y + dy, z + dz)).into_iter().flatten() {
                            let [a, b, c] = mesh.triangles[k].map(|i| mesh.vertices_m[i as usize]);
                            best = best.min((closest_on_triangle(q, &a, &b, &c) - q).norm());
                        }
                    }
                }
            }
            best
        })
        .collect()
}

/// The height (bed frame z) of the mesh's highest surface above `xy` (bed frame), if any
/// triangle covers it.
pub fn height_above(
    vertices_in_bed: &[Point3<f64>],
    triangles: &[[u32; 3]],
    xy: Point2<f64>,
) -> Option<f64> {
    let mut best: Option<f64> = None;
    for t in triangles {
        let [a, b, c] = t.map(|i| vertices_in_bed[i as usize]);
        let det = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
        if det.abs() < 1e-12 {
            continue;
        }
        let u = ((xy.x - a.x) * (c.y - a.y) - (c.x - a.x) * (xy.y - a.y)) / det;
        let v = ((b.x - a.x) * (xy.y - a.y) - (xy.x - a.x) * (b.y - a.y)) / det;
        if u >= 0.0 && v >= 0.0 && u + v <= 1.0 {
            let z = a.z + u * (b.z - a.z) + v * (c.z - a.z);
            best = Some(best.map_or(z, |h: f64| h.max(z)));
        }
    }
    best
}

/// The fitted model's skin height above `xy` (bed frame).
pub fn fitted_height(
    eval: &EvalModel,
    fit: &Fit,
    robot_base_from_bed: &Isometry3<f64>,
    xy: Point2<f64>,
) -> Option<f64> {
    let bed_from_robot_base = robot_base_from_bed.inverse();
    let shape: Vec<Point3<f64>> = fit
        .shape_in_robot_base(&eval.model)
        .unwrap()
        .iter()
        .map(|p| bed_from_robot_base * p)
        .collect();
    height_above(&shape, &eval.model.triangles, xy)
}

/// Where breathing is measured, bed frame xy: the chest at the xiphoid, the belly midway
/// from the xiphoid to the navel.
pub fn breathing_points(surface_in_bed: &BodyMesh) -> [(String, Point2<f64>); 2] {
    let l = Landmarks::from_mesh(surface_in_bed).unwrap();
    let belly = Point2::new(l.navel_m.x, 0.5 * (l.navel_m.y + l.xiphoid_m.y));
    [
        ("chest (xiphoid)".to_string(), l.xiphoid_m.xy()),
        ("belly (above the navel)".to_string(), belly),
    ]
}

/// `FitOptions::default()` with `--set name=value` overrides (for tuning runs).
pub fn fit_options() -> FitOptions {
    let mut o = FitOptions::default();
    let args: Vec<String> = std::env::args().collect();
    for w in args.windows(2).filter(|w| w[0] == "--set") {
        let Some((name, value)) = w[1].split_once('=') else {
            continue;
        };
        let v: f64 = value.parse().unwrap();
        match name {
            "prior_sigma_m" => o.shape.prior_sigma_m = v,
            "max_shoot_m" => o.shape.max_shoot_m = v,
            "shape_iterations" => o.acquire_shape_iterations = v as usize,
            "refine_gate_m" => o.refine_gate_m = v,
            "min_up_normal" => o.icp.min_up_normal = v,
            "track_rigid" => o.track_rigid_iterations = v as usize,
            "track_shape" => o.track_shape_iterations = v as usize,
            "stride" => o.icp.stride = v as usize,
            "offsets" => o.offsets.enabled = v != 0.0,
            "smoothing" => o.offsets.smoothing = v,
            // 0: acquire from the mean's length only (no length hypotheses).
            "length_hypotheses" => {
                if v == 0.0 {
                    o.acquire_length_sd.clear();
                }
            }
            _ => panic!("unknown option {name}"),
        }
    }
    o
}
