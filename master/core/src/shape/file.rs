//! The torso model file: a versioned binary format carrying a [`ShapeModel`], the original
//! MakeHuman vertex index of every point, the landmarks, and a JSON provenance header.
//!
//! Layout, version 1 (all integers and floats little-endian; `f64` IEEE 754):
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 8 | magic `TEECHOSM` |
//! | 8 | 4 | `u32` format version (1) |
//! | 12 | rest | one gzip member (RFC 1952) holding the body below; nothing after it |
//!
//! The body, in order:
//!
//! | field | type |
//! |---|---|
//! | provenance length `h` | `u32` |
//! | provenance | `h` bytes of UTF-8 JSON, see [`Provenance`] |
//! | points `n`, modes `t`, triangles `m`, landmarks `q` | 4 × `u32` |
//! | total variance `V_T`, m² | `f64` |
//! | mean shape, model frame, metres | `n` × (x, y, z) `f64` |
//! | mode variances `b_i`, m², decreasing | `t` × `f64` |
//! | modes `P`, column by column, each `3n` interleaved xyz | `t` × `3n` × `f64` |
//! | original MakeHuman vertex index of each point | `n` × `u32` |
//! | triangles, counter-clockwise seen from outside | `m` × 3 × `u32` |
//! | landmarks | `q` records: name length `u16`, name UTF-8, protocol `u8` (0 FAST, 1 lung, 2 cardiac), triangle 3 × `u32` original indices, barycentric 3 × `f64`, prior flag `u8` (0 or 1), then if 1: roll, pitch, yaw means and roll, pitch, yaw sds, 6 × `f64` radians |
//!
//! The reader checks the magic, the version, the gzip checksum, every count against the
//! bytes present (before allocating), that nothing trails, and the content: the model's
//! consistency and orthonormal modes, unique original indices, landmarks on model points
//! with valid barycentric coordinates and unique names, and the provenance's fields.

use std::io::{Read, Write};

use nalgebra::{DMatrix, Point3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::landmarks::{ModelLandmark, OrientationPrior, Protocol};
use super::model::{ShapeError, ShapeModel};

/// The file's first eight bytes.
pub const MAGIC: [u8; 8] = *b"TEECHOSM";
/// The format version this crate writes and reads.
pub const FORMAT_VERSION: u32 = 1;
/// The largest body a reader inflates (a hostile file cannot make it allocate more).
const MAX_BODY_BYTES: u64 = 256 << 20;

/// Where a model came from, stored as the file's JSON header.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The tool that built it, e.g. `teleecho-master model build`.
    pub tool: String,
    /// The tool's version.
    pub tool_version: String,
    /// The build date as the caller gave it (none: not recorded, so rebuilds are
    /// byte-identical).
    pub date: Option<String>,
    /// `makehuman` (a synthesised population) or `meshes` (corresponded OBJ meshes).
    pub source: String,
    /// The training set: for a population its sampling rule, seed, count and the
    /// parameters of every body; for meshes their file names.
    pub training: serde_json::Value,
    /// How the torso was cut out of each body, in words and numbers.
    pub crop_rule: String,
    /// The variance share the modes were chosen for.
    pub variance_share: f64,
    /// Training shapes.
    pub shapes: usize,
    /// Procrustes rounds.
    pub gpa_iterations: usize,
    /// RMS distance of the aligned training points to the mean, metres.
    pub gpa_residual_rms_m: f64,
    /// Each mode's share of the total variance, kept or not (Table I of Zhang et al.).
    pub explained_share_per_mode: Vec<f64>,
}

/// A torso model with everything the file stores.
#[derive(Debug, Clone, PartialEq)]
pub struct TorsoModel {
    /// Mean, modes, variances, triangles.
    pub model: ShapeModel,
    /// For each model point, its 0-based vertex index in MakeHuman's `base.obj` (or in the
    /// training meshes, for a model built from meshes).
    pub original_index: Vec<u32>,
    /// The exam targets on the model.
    pub landmarks: Vec<ModelLandmark>,
    /// Where it came from.
    pub provenance: Provenance,
}

impl TorsoModel {
    /// The landmark called `name`.
    pub fn landmark(&self, name: &str) -> Option<&ModelLandmark> {
        self.landmarks.iter().find(|l| l.name == name)
    }
}

/// Why a model file could not be read or written.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FileError {
    /// The first eight bytes are not the magic (not a TeleEcho model file).
    #[error("not a TeleEcho shape model file (bad magic)")]
    BadMagic,
    /// A format version this reader does not know.
    #[error("unsupported model file version {0} (this reader knows {FORMAT_VERSION})")]
    UnsupportedVersion(u32),
    /// The bytes end before the field named.
    #[error("model file truncated in {0}")]
    Truncated(&'static str),
    /// The compressed body does not inflate (corrupt, or fails its checksum).
    #[error("model file body does not decompress: {0}")]
    Decompress(String),
    /// The body inflates to more than the reader allows.
    #[error("model file body exceeds {MAX_BODY_BYTES} bytes")]
    TooLarge,
    /// Bytes follow the body or the gzip member.
    #[error("trailing bytes after the {0}")]
    TrailingBytes(&'static str),
    /// The provenance header is not valid UTF-8 JSON with the expected fields.
    #[error("bad provenance header: {0}")]
    Provenance(String),
    /// A landmark name is not UTF-8.
    #[error("landmark name is not UTF-8")]
    LandmarkName,
    /// A field holds a value outside its range (e.g. a protocol code).
    #[error("bad value in {0}")]
    BadValue(&'static str),
    /// The model's parts disagree (sizes, non-finite values, variances).
    #[error("inconsistent model: {0}")]
    Model(#[from] ShapeError),
    /// The modes are not orthonormal.
    #[error("the modes are not orthonormal (worst deviation {0:e})")]
    NotOrthonormal(f64),
    /// The original-index list has the wrong length or repeats an index.
    #[error("original vertex indices: {0}")]
    OriginalIndex(&'static str),
    /// A landmark is invalid.
    #[error("landmark `{name}`: {problem}")]
    Landmark {
        /// The landmark.
        name: String,
        /// What is wrong with it.
        problem: &'static str,
    },
    /// Writing failed (a count exceeds the format's `u32`/`u16`, or compression failed).
    #[error("cannot encode the model: {0}")]
    Encode(String),
}

/// Checks a model's content (what [`decode`] checks after parsing, and [`encode`] before
/// writing).
pub fn validate(file: &TorsoModel) -> Result<(), FileError> {
    let model = &file.model;
    model.validate()?;
    let t = model.n_modes();
    let gram = model.modes.tr_mul(&model.modes);
    let worst = (gram - DMatrix::<f64>::identity(t, t)).abs().max();
    // NaN fails the check too.
    if worst.is_nan() || worst > 1e-6 {
        return Err(FileError::NotOrthonormal(worst));
    }
    if file.original_index.len() != model.n_points() {
        return Err(FileError::OriginalIndex("one per point needed"));
    }
    let mut sorted = file.original_index.clone();
    sorted.sort_unstable();
    if sorted.windows(2).any(|w| w[0] == w[1]) {
        return Err(FileError::OriginalIndex("an index repeats"));
    }
    let mut names: Vec<&str> = Vec::with_capacity(file.landmarks.len());
    for l in &file.landmarks {
        let bad = |problem| FileError::Landmark {
            name: l.name.clone(),
            problem,
        };
        if l.name.is_empty() || l.name.len() > usize::from(u16::MAX) {
            return Err(bad("name must be 1 to 65535 bytes"));
        }
        if names.contains(&l.name.as_str()) {
            return Err(bad("name repeats"));
        }
        names.push(&l.name);
        if l.triangle_original
            .iter()
            .any(|o| sorted.binary_search(o).is_err())
        {
            return Err(bad("names a vertex that is not a model point"));
        }
        let w = l.barycentric;
        if !w
            .iter()
            .all(|c| c.is_finite() && (-1e-9..=1.0 + 1e-9).contains(c))
            || (w.iter().sum::<f64>() - 1.0).abs() > 1e-9
        {
            return Err(bad(
                "barycentric coordinates must be in [0, 1] and sum to 1",
            ));
        }
        if let Some(p) = l.orientation_prior {
            let a = p.to_array();
            if !a.iter().all(|v| v.is_finite()) || a[3..].iter().any(|sd| *sd < 0.0) {
                return Err(bad(
                    "orientation prior must be finite with non-negative sds",
                ));
            }
        }
    }
    let p = &file.provenance;
    let numbers_ok = p.variance_share > 0.0
        && p.variance_share <= 1.0
        && p.gpa_residual_rms_m.is_finite()
        && p.explained_share_per_mode.iter().all(|s| s.is_finite());
    if !numbers_ok {
        return Err(FileError::Provenance("numbers out of range".into()));
    }
    Ok(())
}

/// Encodes a model into the file format (see the module documentation). The output is a
/// function of the content only (no time stamps), so equal models give equal bytes.
pub fn encode(file: &TorsoModel) -> Result<Vec<u8>, FileError> {
    validate(file)?;
    let model = &file.model;
    let count = |v: usize, what: &str| {
        u32::try_from(v).map_err(|_| FileError::Encode(format!("too many {what}")))
    };
    let header =
        serde_json::to_vec(&file.provenance).map_err(|e| FileError::Encode(e.to_string()))?;
    let mut body = Vec::with_capacity(64 + model.modes.len() * 8 + model.n_points() * 40);
    put_u32(&mut body, count(header.len(), "header bytes")?);
    body.extend_from_slice(&header);
    put_u32(&mut body, count(model.n_points(), "points")?);
    put_u32(&mut body, count(model.n_modes(), "modes")?);
    put_u32(&mut body, count(model.triangles.len(), "triangles")?);
    put_u32(&mut body, count(file.landmarks.len(), "landmarks")?);
    put_f64(&mut body, model.total_variance_m2);
    for p in &model.mean_m {
        for c in p.coords.iter() {
            put_f64(&mut body, *c);
        }
    }
    for b in &model.variances_m2 {
        put_f64(&mut body, *b);
    }
    // nalgebra stores column-major: this is column by column.
    for v in model.modes.iter() {
        put_f64(&mut body, *v);
    }
    for o in &file.original_index {
        put_u32(&mut body, *o);
    }
    for t in &model.triangles {
        for i in t {
            put_u32(&mut body, *i);
        }
    }
    for l in &file.landmarks {
        let len =
            u16::try_from(l.name.len()).map_err(|_| FileError::Encode("name too long".into()))?;
        body.extend_from_slice(&len.to_le_bytes());
        body.extend_from_slice(l.name.as_bytes());
        body.push(l.protocol.code());
        for o in l.triangle_original {
            put_u32(&mut body, o);
        }
        for w in l.barycentric {
            put_f64(&mut body, w);
        }
        match l.orientation_prior {
            None => body.push(0),
            Some(p) => {
                body.push(1);
                for v in p.to_array() {
                    put_f64(&mut body, v);
                }
            }
        }
    }
    let mut out = Vec::with_capacity(body.len() / 2 + 64);
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    let mut gz = flate2::GzBuilder::new().write(out, flate2::Compression::best());
    gz.write_all(&body)
        .map_err(|e| FileError::Encode(e.to_string()))?;
    gz.finish().map_err(|e| FileError::Encode(e.to_string()))
}

/// Decodes and checks a model file (see the module documentation). Any bytes give a model
/// or a typed error, never a panic.
pub fn decode(bytes: &[u8]) -> Result<TorsoModel, FileError> {
    let magic = bytes.get(..8).ok_or(FileError::Truncated("magic"))?;
    if magic != MAGIC {
        return Err(FileError::BadMagic);
    }
    let version = bytes
        .get(8..12)
        .and_then(|b| <[u8; 4]>::try_from(b).ok())
        .map(u32::from_le_bytes)
        .ok_or(FileError::Truncated("version"))?;
    if version != FORMAT_VERSION {
        return Err(FileError::UnsupportedVersion(version));
    }
    let compressed = bytes.get(12..).unwrap_or_default();
    let mut decoder = flate2::bufread::GzDecoder::new(compressed);
    let mut body = Vec::new();
    (&mut decoder)
        .take(MAX_BODY_BYTES + 1)
        .read_to_end(&mut body)
        .map_err(|e| FileError::Decompress(e.to_string()))?;
    if body.len() as u64 > MAX_BODY_BYTES {
        return Err(FileError::TooLarge);
    }
    if !decoder.into_inner().is_empty() {
        return Err(FileError::TrailingBytes("gzip member"));
    }
    let file = parse_body(&body)?;
    validate(&file)?;
    Ok(file)
}

/// Parses the inflated body (sizes checked; content checked by [`validate`]).
fn parse_body(body: &[u8]) -> Result<TorsoModel, FileError> {
    let mut r = Reader { rest: body };
    let header_len = r.u32("provenance length")? as usize;
    let header = r.take(header_len, "provenance")?;
    let provenance: Provenance =
        serde_json::from_slice(header).map_err(|e| FileError::Provenance(e.to_string()))?;
    let n = r.u32("counts")? as usize;
    let t = r.u32("counts")? as usize;
    let m = r.u32("counts")? as usize;
    let q = r.u32("counts")? as usize;
    // Every count against the bytes left before anything is allocated (u64: no overflow).
    let fixed = 8
        + 24 * n as u64
        + 8 * t as u64
        + 24 * (n as u64) * (t as u64)
        + 4 * n as u64
        + 12 * m as u64;
    let per_landmark_min = 2 + 1 + 12 + 24 + 1;
    if fixed + per_landmark_min * q as u64 > r.rest.len() as u64 {
        return Err(FileError::Truncated("model arrays"));
    }
    let total_variance_m2 = r.f64("total variance")?;
    let mut mean_m = Vec::with_capacity(n);
    for _ in 0..n {
        mean_m.push(Point3::new(r.f64("mean")?, r.f64("mean")?, r.f64("mean")?));
    }
    let mut variances_m2 = Vec::with_capacity(t);
    for _ in 0..t {
        variances_m2.push(r.f64("variances")?);
    }
    let mut values = Vec::with_capacity(3 * n * t);
    for _ in 0..3 * n * t {
        values.push(r.f64("modes")?);
    }
    let modes = DMatrix::from_vec(3 * n, t, values);
    let mut original_index = Vec::with_capacity(n);
    for _ in 0..n {
        original_index.push(r.u32("original indices")?);
    }
    let mut triangles = Vec::with_capacity(m);
    for _ in 0..m {
        triangles.push([
            r.u32("triangles")?,
            r.u32("triangles")?,
            r.u32("triangles")?,
        ]);
    }
    let mut landmarks = Vec::with_capacity(q);
    for _ in 0..q {
        let len = usize::from(u16::from_le_bytes(r.array("landmark name")?));
        let name = std::str::from_utf8(r.take(len, "landmark name")?)
            .map_err(|_| FileError::LandmarkName)?
            .to_owned();
        let protocol = Protocol::from_code(r.u8("landmark protocol")?)
            .ok_or(FileError::BadValue("landmark protocol"))?;
        let triangle_original = [
            r.u32("landmark triangle")?,
            r.u32("landmark triangle")?,
            r.u32("landmark triangle")?,
        ];
        let barycentric = [
            r.f64("landmark barycentric")?,
            r.f64("landmark barycentric")?,
            r.f64("landmark barycentric")?,
        ];
        let orientation_prior = match r.u8("landmark prior flag")? {
            0 => None,
            1 => {
                let mut a = [0.0; 6];
                for v in &mut a {
                    *v = r.f64("landmark prior")?;
                }
                Some(OrientationPrior::from_array(a))
            }
            _ => return Err(FileError::BadValue("landmark prior flag")),
        };
        landmarks.push(ModelLandmark {
            name,
            protocol,
            triangle_original,
            barycentric,
            orientation_prior,
        });
    }
    if !r.rest.is_empty() {
        return Err(FileError::TrailingBytes("body"));
    }
    Ok(TorsoModel {
        model: ShapeModel {
            mean_m,
            modes,
            variances_m2,
            total_variance_m2,
            triangles,
        },
        original_index,
        landmarks,
        provenance,
    })
}

fn put_u32(out: &mut Vec<u8>, v: u32) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn put_f64(out: &mut Vec<u8>, v: f64) {
    out.extend_from_slice(&v.to_le_bytes());
}

/// A cursor over the body that names what was cut short.
struct Reader<'a> {
    rest: &'a [u8],
}

impl<'a> Reader<'a> {
    fn take(&mut self, len: usize, what: &'static str) -> Result<&'a [u8], FileError> {
        if self.rest.len() < len {
            return Err(FileError::Truncated(what));
        }
        let (head, tail) = self.rest.split_at(len);
        self.rest = tail;
        Ok(head)
    }

    fn array<const N: usize>(&mut self, what: &'static str) -> Result<[u8; N], FileError> {
        let b = self.take(N, what)?;
        <[u8; N]>::try_from(b).map_err(|_| FileError::Truncated(what))
    }

    fn u8(&mut self, what: &'static str) -> Result<u8, FileError> {
        Ok(self.array::<1>(what)?[0])
    }

    fn u32(&mut self, what: &'static str) -> Result<u32, FileError> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }

    fn f64(&mut self, what: &'static str) -> Result<f64, FileError> {
        Ok(f64::from_le_bytes(self.array(what)?))
    }
}

#[cfg(test)]
#[path = "file_tests.rs"]
mod tests;
