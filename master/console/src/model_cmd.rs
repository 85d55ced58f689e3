//! `teleecho-master model ...`: build the torso shape model from a synthesised MakeHuman
//! population or from anyone's corresponded OBJ meshes, print a model file's contents, and
//! draw its mean with the exam targets (docs/shape-model.md).
//!
//! A build is reproducible: the same command and inputs give byte-identical files (no time
//! stamp unless `--date` gives one; one thread; a fixed sampling sequence).

mod population;
mod svg;

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, ensure};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::{Isometry3, Point3};
use teleecho_body::{BodyMesh, Landmarks, load_obj, synthesize_with_local};
use teleecho_master_core::shape::{
    BuildOptions, BuildProgress, Provenance, TorsoModel, build_model, decode, encode,
    place_exam_targets,
};

pub use population::{BodySample, CROP_RULE, TorsoCrop, sample_population, torso_crop};

/// Where `model build` writes by default: the shipped model in the source tree.
pub const SHIPPED_MODEL_PATH: &str =
    concat!(env!("CARGO_MANIFEST_DIR"), "/../core/data/torso-model.bin");

/// `model` subcommands.
#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Build a torso shape model (Procrustes, PCA, exam targets) and write its file.
    Build(ModelBuildArgs),
    /// Print a model file's version, provenance, sizes, variance table and targets.
    Info(ModelInfoArgs),
    /// Draw a model's mean torso and its targets as an SVG (three orthographic views).
    Render(ModelRenderArgs),
}

/// `model build` options.
#[derive(Debug, Args)]
pub struct ModelBuildArgs {
    /// Bodies to synthesise (MakeHuman population).
    #[arg(long, default_value_t = 200)]
    pub bodies: usize,
    /// Seed of the population's sampling sequence.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Half-range of MakeHuman's local torso modifiers (bust, waist, belly, torso width,
    /// ...) drawn for each body; 0 trains on the macro parameters alone.
    #[arg(long, default_value_t = population::DEFAULT_LOCAL_RANGE)]
    pub local_range: f64,
    /// Keep the fewest modes explaining at least this share of the variance (the shipped
    /// model's 0.98; Zhang et al. used 0.95).
    #[arg(long, default_value_t = teleecho_master_core::shape::DEFAULT_VARIANCE_SHARE)]
    pub variance_share: f64,
    /// Train on the OBJ meshes in this directory instead (all in full correspondence:
    /// same vertex count and triangles; MakeHuman-topology meshes are cropped to the torso
    /// and get the exam targets, others are used whole without targets).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["bodies", "seed"])]
    pub meshes: Option<PathBuf>,
    /// The file to write [default: the shipped model, master/core/data/torso-model.bin].
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// A date to record in the provenance (none by default, so rebuilds are identical).
    #[arg(long, value_name = "TEXT")]
    pub date: Option<String>,
}

/// `model info` options.
#[derive(Debug, Args)]
pub struct ModelInfoArgs {
    /// The model file.
    pub file: PathBuf,
    /// Print the whole provenance (every training body) as JSON.
    #[arg(long)]
    pub json: bool,
}

/// `model render` options.
#[derive(Debug, Args)]
pub struct ModelRenderArgs {
    /// The model file.
    pub file: PathBuf,
    /// The SVG to write.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

/// Runs a `model` subcommand, reporting on `out`.
pub fn run(command: &ModelCommand, out: &mut dyn Write) -> anyhow::Result<()> {
    match command {
        ModelCommand::Build(args) => build(args, out),
        ModelCommand::Info(args) => info(args, out),
        ModelCommand::Render(args) => {
            let model = read_model(&args.file)?;
            std::fs::write(&args.out, svg::render(&model)?)
                .with_context(|| format!("cannot write {}", args.out.display()))?;
            writeln!(out, "wrote {}", args.out.display())?;
            Ok(())
        }
    }
}

/// Reads and checks a model file.
pub fn read_model(path: &Path) -> anyhow::Result<TorsoModel> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    decode(&bytes).with_context(|| format!("{} is not a valid model file", path.display()))
}

/// The training set, cropped, with what the provenance says about it.
struct Training {
    shapes: Vec<Vec<Point3<f64>>>,
    crop: TorsoCrop,
    /// Each body's anatomical landmarks (MakeHuman topology only).
    landmarks: Option<Vec<Landmarks>>,
    source: &'static str,
    description: serde_json::Value,
    crop_rule: String,
}

fn bar(len: usize, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    if let Ok(style) = ProgressStyle::with_template("{msg:>22} [{bar:40}] {pos}/{len} {elapsed}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(what.to_owned());
    bar
}

fn population(args: &ModelBuildArgs) -> anyhow::Result<Training> {
    ensure!(args.bodies >= 2, "--bodies must be at least 2");
    ensure!(
        (0.0..=1.0).contains(&args.local_range),
        "--local-range must lie within 0-1"
    );
    let samples = sample_population(args.bodies, args.seed, args.local_range);
    let crop = torso_crop()?;
    let progress = bar(samples.len(), "synthesising bodies");
    let mut shapes = Vec::with_capacity(samples.len());
    let mut landmarks = Vec::with_capacity(samples.len());
    for s in &samples {
        let body = synthesize_with_local(&s.params(), &s.race_mix(), &s.local_targets()?)
            .with_context(|| format!("synthesising {s:?}"))?;
        shapes.push(crop.points_of(&body)?);
        landmarks.push(Landmarks::from_mesh(&body)?);
        progress.inc(1);
    }
    progress.finish();
    Ok(Training {
        shapes,
        crop,
        landmarks: Some(landmarks),
        source: "makehuman",
        description: serde_json::json!({
            "generator": "teleecho_body::synthesize_with_local (vendored MakeHuman, CC0)",
            "sampling": "Halton sequence, bases 2,3,5,7,11,13,17,19 (gender, age, muscle, \
        weight, height, proportions, two race coordinates), index from 1, each dimension shifted by a \
        Cranley-Patterson rotation from SplitMix64 seeded with `seed`",
            "seed": args.seed,
            "count": samples.len(),
            "ranges": {
                "gender": [0.0, 1.0],
                "age_years": "25 % adolescents 13-17, 75 % adults 18-80",
                "muscle": population::MUSCLE_RANGE,
                "weight": population::WEIGHT_RANGE,
                "height": population::HEIGHT_RANGE,
                "proportions": population::PROPORTIONS_RANGE,
                "race": "uniform on the simplex (African, Asian, Caucasian)",
                "local": {
                    "modifiers": population::LOCAL_MODIFIERS,
                    "range": [-args.local_range, args.local_range],
                    "sampling": "uniform, SplitMix64 seeded with seed ^ 0x4C4F43414C000000",
                },
            },
            "bodies": samples,
        }),
        crop_rule: CROP_RULE.to_owned(),
    })
}

fn meshes(dir: &Path) -> anyhow::Result<Training> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot list {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("obj")))
        .collect();
    files.sort();
    ensure!(
        files.len() >= 2,
        "{} holds {} OBJ files; at least 2 are needed",
        dir.display(),
        files.len()
    );
    let progress = bar(files.len(), "reading meshes");
    let mut bodies: Vec<BodyMesh> = Vec::with_capacity(files.len());
    for f in &files {
        let mesh = load_obj(f)?;
        if let Some(first) = bodies.first() {
            ensure!(
                mesh.vertices_m.len() == first.vertices_m.len()
                    && mesh.triangles == first.triangles,
                "{} is not in correspondence with {} (vertex count or triangles differ)",
                f.display(),
                files[0].display()
            );
        }
        bodies.push(mesh);
        progress.inc(1);
    }
    progress.finish();
    let makehuman = teleecho_body::original_vertex_indices()?.len();
    let (crop, landmarks, crop_rule) = if bodies[0].vertices_m.len() == makehuman {
        let landmarks = bodies
            .iter()
            .map(Landmarks::from_mesh)
            .collect::<Result<Vec<_>, _>>()?;
        (torso_crop()?, Some(landmarks), CROP_RULE.to_owned())
    } else {
        let n = u32::try_from(bodies[0].vertices_m.len()).context("too many vertices")?;
        (
            TorsoCrop {
                vertices: (0..n).collect(),
                triangles: bodies[0].triangles.clone(),
            },
            None,
            "none: the meshes are not of MakeHuman's topology, every vertex kept, no exam targets"
                .to_owned(),
        )
    };
    let shapes = bodies
        .iter()
        .map(|b| crop.points_of(b))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let names: Vec<String> = files
        .iter()
        .map(|f| {
            f.file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
        })
        .collect();
    Ok(Training {
        shapes,
        crop,
        landmarks,
        source: "meshes",
        description: serde_json::json!({ "count": names.len(), "files": names }),
        crop_rule,
    })
}

/// The mean of every body's landmarks, each moved into the model frame with its body.
fn mean_anatomy(landmarks: &[Landmarks], model_from_shape: &[Isometry3<f64>]) -> Landmarks {
    let k = landmarks.len().max(1) as f64;
    let avg = |f: &dyn Fn(&Landmarks) -> Point3<f64>| {
        let sum = landmarks
            .iter()
            .zip(model_from_shape)
            .fold(nalgebra::Vector3::zeros(), |acc, (l, t)| {
                acc + (t * f(l)).coords
            });
        Point3::from(sum / k)
    };
    Landmarks {
        sternal_notch_m: avg(&|l| l.sternal_notch_m),
        xiphoid_m: avg(&|l| l.xiphoid_m),
        navel_m: avg(&|l| l.navel_m),
        pubic_symphysis_m: avg(&|l| l.pubic_symphysis_m),
        shoulder_left_m: avg(&|l| l.shoulder_left_m),
        shoulder_right_m: avg(&|l| l.shoulder_right_m),
        chest_left_m: avg(&|l| l.chest_left_m),
        chest_right_m: avg(&|l| l.chest_right_m),
        waist_left_m: avg(&|l| l.waist_left_m),
        waist_right_m: avg(&|l| l.waist_right_m),
        hip_left_m: avg(&|l| l.hip_left_m),
        hip_right_m: avg(&|l| l.hip_right_m),
    }
}

fn build(args: &ModelBuildArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let start = teleecho_link::clock::now();
    ensure!(
        args.variance_share > 0.0 && args.variance_share <= 1.0,
        "--variance-share must be in (0, 1], got {}",
        args.variance_share
    );
    let training = match &args.meshes {
        Some(dir) => meshes(dir)?,
        None => population(args)?,
    };
    let options = BuildOptions {
        variance_share: args.variance_share,
        ..BuildOptions::default()
    };
    let progress = bar(training.shapes.len(), "aligning, PCA");
    let built = build_model(
        &training.shapes,
        &training.crop.triangles,
        &options,
        &mut |p| match p {
            BuildProgress::Gram { done, .. } => progress.set_position(done as u64),
            BuildProgress::Aligned { .. } | BuildProgress::Decomposed { .. } => {}
        },
    )?;
    progress.finish();
    let landmarks = match &training.landmarks {
        Some(per_body) => {
            let anatomy = mean_anatomy(per_body, &built.report.model_from_shape);
            place_exam_targets(
                &built.model.mean_m,
                &built.model.triangles,
                &training.crop.vertices,
                &anatomy,
            )?
        }
        None => Vec::new(),
    };
    let file = TorsoModel {
        provenance: Provenance {
            tool: "teleecho-master model build".into(),
            tool_version: env!("CARGO_PKG_VERSION").into(),
            date: args.date.clone(),
            source: training.source.into(),
            training: training.description,
            crop_rule: training.crop_rule,
            variance_share: args.variance_share,
            shapes: built.report.shapes,
            gpa_iterations: built.report.gpa_iterations,
            gpa_residual_rms_m: built.report.gpa_residual_rms_m,
            explained_share_per_mode: built.report.explained_share_per_mode.clone(),
        },
        model: built.model,
        original_index: training.crop.vertices,
        landmarks,
    };
    let bytes = encode(&file)?;
    let path = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(SHIPPED_MODEL_PATH));
    std::fs::write(&path, &bytes).with_context(|| format!("cannot write {}", path.display()))?;
    let elapsed = teleecho_link::clock::now().saturating_duration_since(start);
    writeln!(
        out,
        "wrote {} ({} bytes): {} shapes, {} points, {} triangles, {} modes for {:.0} % \
         ({:.2} % explained), {} targets; Procrustes {} rounds, residual {:.2} mm; {:.2} s",
        path.display(),
        bytes.len(),
        file.provenance.shapes,
        file.model.n_points(),
        file.model.triangles.len(),
        file.model.n_modes(),
        100.0 * args.variance_share,
        100.0 * file.model.explained_share(),
        file.landmarks.len(),
        file.provenance.gpa_iterations,
        1e3 * file.provenance.gpa_residual_rms_m,
        elapsed.as_secs_f64()
    )?;
    Ok(())
}

fn info(args: &ModelInfoArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let file = read_model(&args.file)?;
    let p = &file.provenance;
    if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(p)?)?;
        return Ok(());
    }
    let m = &file.model;
    writeln!(
        out,
        "format version {}",
        teleecho_master_core::shape::FORMAT_VERSION
    )?;
    writeln!(
        out,
        "built by {} {} (date: {})",
        p.tool,
        p.tool_version,
        p.date.as_deref().unwrap_or("not recorded")
    )?;
    let mut training = p.training.clone();
    if let Some(obj) = training.as_object_mut()
        && obj.remove("bodies").is_some()
    {
        obj.insert("bodies".into(), "(per-body parameters: --json)".into());
    }
    writeln!(
        out,
        "source {}: {}",
        p.source,
        serde_json::to_string_pretty(&training)?
    )?;
    writeln!(out, "crop: {}", p.crop_rule)?;
    writeln!(
        out,
        "{} points, {} triangles, {} training shapes; Procrustes {} rounds, residual {:.2} mm",
        m.n_points(),
        m.triangles.len(),
        p.shapes,
        p.gpa_iterations,
        1e3 * p.gpa_residual_rms_m
    )?;
    writeln!(
        out,
        "{} modes for a variance share of {:.0} %: {:.2} % explained; total variance {:.3e} m^2",
        m.n_modes(),
        100.0 * p.variance_share,
        100.0 * m.explained_share(),
        m.total_variance_m2
    )?;
    writeln!(
        out,
        "mode  b_i/V_T  cumulative  sd per point sqrt(b_i/n) [mm]"
    )?;
    let mut cumulative = 0.0;
    for (i, share) in p.explained_share_per_mode.iter().enumerate() {
        cumulative += share;
        let sd = m.variances_m2.get(i).map_or_else(
            || "(dropped)".to_owned(),
            |b| format!("{:.1}", 1e3 * (b / m.n_points().max(1) as f64).sqrt()),
        );
        writeln!(
            out,
            "{:>4}  {:>6.2} %  {:>8.2} %  {sd}",
            i + 1,
            100.0 * share,
            100.0 * cumulative
        )?;
        if i + 1 >= m.n_modes() + 5 {
            writeln!(
                out,
                "  ... {} more modes",
                p.explained_share_per_mode.len() - i - 1
            )?;
            break;
        }
    }
    writeln!(
        out,
        "{} landmarks (position on the mean, model frame, mm):",
        file.landmarks.len()
    )?;
    for l in &file.landmarks {
        let at = l.position_on_model(&file.original_index, &m.mean_m)?;
        let prior = l.orientation_prior.map_or_else(String::new, |o| {
            format!(
                "  prior roll {:.1}±{:.1} pitch {:.1}±{:.1} yaw {:.1}±{:.1} deg",
                o.roll_mean_rad.to_degrees(),
                o.roll_sd_rad.to_degrees(),
                o.pitch_mean_rad.to_degrees(),
                o.pitch_sd_rad.to_degrees(),
                o.yaw_mean_rad.to_degrees(),
                o.yaw_sd_rad.to_degrees()
            )
        });
        writeln!(
            out,
            "  {:<24} {:<8} ({:7.1}, {:7.1}, {:6.1}) on vertices {:?}{prior}",
            l.name,
            l.protocol.as_str(),
            1e3 * at.x,
            1e3 * at.y,
            1e3 * at.z,
            l.triangle_original
        )?;
    }
    Ok(())
}
