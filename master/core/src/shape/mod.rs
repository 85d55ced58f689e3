//! The statistical torso shape model (Zhang et al. section III.B): building it from
//! training shapes in correspondence (Procrustes alignment, PCA), its file format, the
//! model that ships with the source, and the exam targets on it.
//!
//! - [`build_model`]: generalized Procrustes alignment ([`generalized_procrustes`]), PCA,
//!   the modes for a variance share;
//! - [`TorsoModel`], [`encode`], [`decode`]: the versioned model file with its provenance;
//! - [`shipped_model`]: the committed model (docs/shape-model.md says how it was built);
//! - [`ModelLandmark`], [`place_exam_targets`]: FAST, lung and cardiac targets as triangle +
//!   barycentric coordinates on original MakeHuman vertices.

mod build;
mod file;
mod landmarks;
mod model;
mod procrustes;
mod shipped;
mod targets;

pub use build::{
    BuildError, BuildOptions, BuildProgress, BuildReport, BuiltModel, DEFAULT_VARIANCE_SHARE,
    build_model,
};
pub use file::{
    FORMAT_VERSION, FileError, MAGIC, Provenance, TorsoModel, decode, encode, validate,
};
pub use landmarks::{LandmarkError, ModelLandmark, OrientationPrior, Protocol, ResolvedLandmark};
pub use model::{ShapeError, ShapeModel};
pub use procrustes::{Procrustes, ProcrustesError, ProcrustesOptions, generalized_procrustes};
pub use shipped::{SHIPPED_MODEL_BYTES, shipped_model};
pub use targets::place_exam_targets;
