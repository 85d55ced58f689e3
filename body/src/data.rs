//! The vendored MakeHuman data (`data/makehuman/hm08_body.bin.gz`, format version 1, and
//! `data/makehuman/hm08_local.bin.gz`, local format version 1; see
//! `data/makehuman/README.md`), each decoded once on first use.
//!
//! Layout of the gunzipped bytes, all integers little-endian:
//!
//! ```text
//! magic "TEMHBODY" | version u32 = 1 | n_vertices u32 | n_triangles u32 | n_targets u32
//! original_index: n_vertices x u32           (vendored vertex -> base.obj vertex, 0-based)
//! base:           n_vertices x 3 x i32       (x y z, units of 1e-5 m, MakeHuman axes)
//! triangles:      n_triangles x 3 x u32      (vendored vertex indices)
//! n_targets records:
//!   name_len u16 | name (UTF-8, e.g. "height/male-young-averagemuscle-averageweight-maxheight")
//!   reference u32                            (index of an earlier record, or u32::MAX)
//!   mask: ceil(n_vertices / 8) bytes         (bit v % 8 of byte v / 8: vertex v is listed)
//!   count u32                                (listed vertices)
//!   3 planes (x, y, z), each: count low bytes, then count high bytes of u16 codes
//! ```
//!
//! A plane's codes are zig-zag encoded differences between consecutive listed vertices'
//! values (the first against 0); a value is the target's offset minus its reference
//! target's offset at that vertex, in units of 1e-4 m. Offsets of vertices a record does not
//! list equal its reference's (or zero without one).
//!
//! The local targets' file has the same records after a shorter header:
//!
//! ```text
//! magic "TEMHLOCL" | version u32 = 1 | n_vertices u32 (the body's) | n_targets u32
//! n_targets records (names with their folder: "torso/measure-waist-circ-incr")
//! ```

use std::io::Read;
use std::sync::OnceLock;

use flate2::read::GzDecoder;

use super::BodyError;

/// The vendored file.
static DATA_GZ: &[u8] = include_bytes!("../data/makehuman/hm08_body.bin.gz");
/// The vendored local targets.
static LOCAL_GZ: &[u8] = include_bytes!("../data/makehuman/hm08_local.bin.gz");

/// First bytes of the decompressed data.
const MAGIC: &[u8; 8] = b"TEMHBODY";
/// The format version this decoder reads.
const VERSION: u32 = 1;
/// First bytes of the decompressed local targets' file.
const LOCAL_MAGIC: &[u8; 8] = b"TEMHLOCL";
/// The local targets' format version this decoder reads.
const LOCAL_VERSION: u32 = 1;
/// Metres per unit of a base position.
const BASE_UNIT_M: f64 = 1e-5;
/// Metres per unit of a target offset.
pub(crate) const TARGET_UNIT_M: f64 = 1e-4;
/// Refuse to inflate more than this (the real data is about 19 MB).
const MAX_INFLATED_BYTES: u64 = 256 << 20;

/// One morph target, sparse: the vertices it moves (ascending) and by how much (1e-4 m
/// units).
#[derive(Debug, Default)]
pub(crate) struct Target {
    pub(crate) vertices: Vec<u32>,
    pub(crate) offsets: Vec<[i16; 3]>,
}

/// Where one target's record sits in the inflated bytes.
#[derive(Debug)]
struct Record {
    reference: Option<usize>,
    /// Start of the mask.
    mask_at: usize,
    count: usize,
    /// Start of the three planes (`6 * count` bytes).
    planes_at: usize,
}

/// Gender anchors: female, male.
pub(crate) const GENDERS: [&str; 2] = ["female", "male"];
/// Age anchors: child (11 years), young (25), old (90).
pub(crate) const AGES: [&str; 3] = ["child", "young", "old"];
/// Muscle anchors.
pub(crate) const MUSCLES: [&str; 3] = ["minmuscle", "averagemuscle", "maxmuscle"];
/// Weight anchors.
pub(crate) const WEIGHTS: [&str; 3] = ["minweight", "averageweight", "maxweight"];
/// Races.
pub(crate) const RACES: [&str; 3] = ["african", "asian", "caucasian"];
/// Height targets: shorter, taller.
pub(crate) const HEIGHTS: [&str; 2] = ["minheight", "maxheight"];
/// Proportion targets: uncommon, ideal.
pub(crate) const PROPORTIONS: [&str; 2] = ["uncommonproportions", "idealproportions"];

/// One `T` per `[gender][age][muscle][weight]` anchor combination.
pub(crate) type PerMacroAnchor<T> = [[[[T; 3]; 3]; 3]; 2];

/// Target slots by anchor indices; `None` is an empty (identity) target.
#[derive(Debug, Default)]
pub(crate) struct Slots {
    /// `[race][gender][age]`.
    pub(crate) race: [[[Option<usize>; 3]; 2]; 3],
    /// `[gender][age][muscle][weight]`.
    pub(crate) universal: PerMacroAnchor<Option<usize>>,
    /// `[gender][age][muscle][weight][min, max]`.
    pub(crate) height: PerMacroAnchor<[Option<usize>; 2]>,
    /// `[gender][age][muscle][weight][uncommon, ideal]`.
    pub(crate) proportions: PerMacroAnchor<[Option<usize>; 2]>,
}

/// The model: base mesh, correspondence and macro targets. Targets are decoded from the
/// inflated bytes when first used, so a synthesis only pays for the ones it weights.
#[derive(Debug)]
pub(crate) struct Model {
    /// Vendored vertex -> original base.obj vertex (0-based).
    pub(crate) original_index: Vec<u32>,
    /// Base mesh positions, metres, MakeHuman axes (standing: y up, z front, x left).
    pub(crate) base_m: Vec<[f64; 3]>,
    pub(crate) triangles: Vec<[u32; 3]>,
    pub(crate) slots: Slots,
    targets: TargetSet,
}

/// Sparse morph targets stored as records (see the module documentation), each decoded on
/// first use.
#[derive(Debug)]
pub(crate) struct TargetSet {
    n_vertices: usize,
    bytes: Vec<u8>,
    records: Vec<Record>,
    names: Vec<String>,
    decoded: Vec<OnceLock<Result<Target, BodyError>>>,
}

impl Model {
    /// The vendored vertex for an original base.obj index.
    pub(crate) fn vendored_of_original(&self, original: u32) -> Option<usize> {
        // The body group is a contiguous prefix of base.obj, so this is usually direct.
        let direct = original as usize;
        if self.original_index.get(direct) == Some(&original) {
            return Some(direct);
        }
        self.original_index.iter().position(|&o| o == original)
    }

    /// Number of targets.
    #[cfg(test)]
    pub(crate) fn target_count(&self) -> usize {
        self.targets.len()
    }

    /// Target `k`, decoded on first use (with the targets it is predicted from).
    pub(crate) fn target(&self, k: usize) -> Result<&Target, BodyError> {
        self.targets.target(k)
    }
}

impl TargetSet {
    /// Number of targets.
    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.records.len()
    }

    /// The index of the target called `name` (`"torso/measure-waist-circ-incr"`).
    pub(crate) fn find(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// The target names, in record order.
    #[cfg(test)]
    pub(crate) fn names(&self) -> &[String] {
        &self.names
    }

    /// Target `k`, decoded on first use (with the targets it is predicted from).
    pub(crate) fn target(&self, k: usize) -> Result<&Target, BodyError> {
        let cell = self.decoded.get(k).ok_or(corrupt("no such target"))?;
        cell.get_or_init(|| self.decode_target(k))
            .as_ref()
            .map_err(Clone::clone)
    }

    fn decode_target(&self, k: usize) -> Result<Target, BodyError> {
        let rec = &self.records[k];
        let reference = match rec.reference {
            Some(r) => Some(self.target(r)?),
            None => None,
        };
        let n = self.n_vertices;
        let mask = &self.bytes[rec.mask_at..rec.mask_at + n.div_ceil(8)];
        let mut listed = Vec::with_capacity(rec.count);
        for (byte_index, &byte) in mask.iter().enumerate() {
            let mut bits = byte;
            while bits != 0 {
                let bit = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                listed.push(byte_index * 8 + bit);
            }
        }
        if listed.len() != rec.count || listed.last().is_some_and(|&v| v >= n) {
            return Err(corrupt("mask and count disagree"));
        }
        // Residuals of the listed vertices.
        let count = rec.count;
        let mut residual = vec![[0_i32; 3]; count];
        for c in 0..3 {
            let at = rec.planes_at + 2 * c * count;
            let lo = &self.bytes[at..at + count];
            let hi = &self.bytes[at + count..at + 2 * count];
            let mut running = 0_i32;
            for m in 0..count {
                let code = u32::from(lo[m]) | (u32::from(hi[m]) << 8);
                let delta = ((code >> 1) as i32) ^ -((code & 1) as i32);
                running = running
                    .checked_add(delta)
                    .ok_or(corrupt("offset overflow"))?;
                residual[m][c] = running;
            }
        }
        // Merge with the reference (both ascending by vertex).
        let (ref_vertices, ref_offsets): (&[u32], &[[i16; 3]]) =
            reference.map_or((&[], &[]), |t| (&t.vertices, &t.offsets));
        let mut out = Target {
            vertices: Vec::with_capacity(count.max(ref_vertices.len())),
            offsets: Vec::with_capacity(count.max(ref_vertices.len())),
        };
        let (mut a, mut b) = (0, 0);
        while a < count || b < ref_vertices.len() {
            let va = listed.get(a).copied().unwrap_or(usize::MAX);
            let vb = ref_vertices.get(b).map_or(usize::MAX, |&v| v as usize);
            let v = va.min(vb);
            let mut value = [0_i32; 3];
            if va == v {
                value = residual[a];
                a += 1;
            }
            if vb == v {
                for (x, &r) in value.iter_mut().zip(&ref_offsets[b]) {
                    *x += i32::from(r);
                }
                b += 1;
            }
            if value != [0; 3] {
                let mut q = [0_i16; 3];
                for (q, &x) in q.iter_mut().zip(&value) {
                    *q = i16::try_from(x).map_err(|_| corrupt("offset out of range"))?;
                }
                out.vertices.push(v as u32);
                out.offsets.push(q);
            }
        }
        Ok(out)
    }
}

/// The model, decoded on first use (tens of milliseconds in an optimised build).
pub(crate) fn model() -> Result<&'static Model, BodyError> {
    static MODEL: OnceLock<Result<Model, BodyError>> = OnceLock::new();
    MODEL
        .get_or_init(|| decode(DATA_GZ))
        .as_ref()
        .map_err(Clone::clone)
}

/// The vendored local targets (torso, stomach, hip, breast), decoded on first use.
pub(crate) fn local_targets() -> Result<&'static TargetSet, BodyError> {
    static LOCAL: OnceLock<Result<TargetSet, BodyError>> = OnceLock::new();
    LOCAL
        .get_or_init(|| decode_local(LOCAL_GZ, model()?.base_m.len()))
        .as_ref()
        .map_err(Clone::clone)
}

fn corrupt(what: &'static str) -> BodyError {
    BodyError::CorruptData(what)
}

struct Reader<'a> {
    bytes: &'a [u8],
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], BodyError> {
        if n > self.bytes.len() {
            return Err(corrupt("truncated"));
        }
        let (head, tail) = self.bytes.split_at(n);
        self.bytes = tail;
        Ok(head)
    }

    fn u16(&mut self) -> Result<u16, BodyError> {
        let b = self.take(2)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }

    fn u32(&mut self) -> Result<u32, BodyError> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// Where the reader is within `whole` (which it reads from).
    fn offset(&self, whole: &[u8]) -> usize {
        whole.len() - self.bytes.len()
    }

    fn count(&mut self) -> Result<usize, BodyError> {
        usize::try_from(self.u32()?).map_err(|_| corrupt("count too large"))
    }
}

/// The inflated bytes of a gzip stream, refusing more than [`MAX_INFLATED_BYTES`].
fn inflate(gz: &[u8]) -> Result<Vec<u8>, BodyError> {
    let mut bytes = Vec::new();
    GzDecoder::new(gz)
        .take(MAX_INFLATED_BYTES)
        .read_to_end(&mut bytes)
        .map_err(|_| corrupt("not a valid gzip stream"))?;
    Ok(bytes)
}

fn decode(gz: &[u8]) -> Result<Model, BodyError> {
    let bytes = inflate(gz)?;
    let mut r = Reader { bytes: &bytes };
    if r.take(MAGIC.len())? != MAGIC {
        return Err(corrupt("bad magic"));
    }
    if r.u32()? != VERSION {
        return Err(corrupt("unsupported format version"));
    }
    let n = r.count()?;
    let n_triangles = r.count()?;
    let n_targets = r.count()?;
    // Every count is backed by at least that many bytes, so a bad count fails as truncation
    // before it can allocate much.
    let original_index = r
        .take(n.checked_mul(4).ok_or(corrupt("count too large"))?)?
        .chunks_exact(4)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect::<Vec<_>>();
    let base_m = r
        .take(n.checked_mul(12).ok_or(corrupt("count too large"))?)?
        .chunks_exact(12)
        .map(|b| {
            let c = |k: usize| {
                f64::from(i32::from_le_bytes([b[k], b[k + 1], b[k + 2], b[k + 3]])) * BASE_UNIT_M
            };
            [c(0), c(4), c(8)]
        })
        .collect::<Vec<_>>();
    let triangles = r
        .take(
            n_triangles
                .checked_mul(12)
                .ok_or(corrupt("count too large"))?,
        )?
        .chunks_exact(12)
        .map(|b| {
            let c = |k: usize| u32::from_le_bytes([b[k], b[k + 1], b[k + 2], b[k + 3]]);
            [c(0), c(4), c(8)]
        })
        .collect::<Vec<_>>();
    if triangles.iter().flatten().any(|&i| i as usize >= n) {
        return Err(corrupt("triangle index out of range"));
    }

    let (records, names) = read_records(&mut r, &bytes, n, n_targets)?;
    let slots = slots(&names);
    Ok(Model {
        original_index,
        base_m,
        triangles,
        slots,
        targets: TargetSet::new(n, bytes, records, names),
    })
}

/// Decodes the local targets' file, for a body of `n_vertices` vertices.
fn decode_local(gz: &[u8], n_vertices: usize) -> Result<TargetSet, BodyError> {
    let bytes = inflate(gz)?;
    let mut r = Reader { bytes: &bytes };
    if r.take(LOCAL_MAGIC.len())? != LOCAL_MAGIC {
        return Err(corrupt("bad magic in the local targets"));
    }
    if r.u32()? != LOCAL_VERSION {
        return Err(corrupt("unsupported local targets format version"));
    }
    if r.count()? != n_vertices {
        return Err(corrupt("local targets are for another vertex count"));
    }
    let n_targets = r.count()?;
    let (records, names) = read_records(&mut r, &bytes, n_vertices, n_targets)?;
    Ok(TargetSet::new(n_vertices, bytes, records, names))
}

/// Reads `n_targets` records (checking their layout, not yet their values) up to the end
/// of `whole`, which `r` reads.
fn read_records(
    r: &mut Reader<'_>,
    whole: &[u8],
    n: usize,
    n_targets: usize,
) -> Result<(Vec<Record>, Vec<String>), BodyError> {
    let mask_len = n.div_ceil(8);
    let mut records = Vec::with_capacity(n_targets.min(4096));
    let mut names = Vec::with_capacity(n_targets.min(4096));
    for k in 0..n_targets {
        let name_len = usize::from(r.u16()?);
        let name = std::str::from_utf8(r.take(name_len)?)
            .map_err(|_| corrupt("target name is not UTF-8"))?
            .to_owned();
        let reference = match r.u32()? {
            u32::MAX => None,
            i if (i as usize) < k => Some(i as usize),
            _ => return Err(corrupt("reference to a later target")),
        };
        let mask_at = r.offset(whole);
        r.take(mask_len)?;
        let count = r.count()?;
        let planes_at = r.offset(whole);
        r.take(count.checked_mul(6).ok_or(corrupt("count too large"))?)?;
        records.push(Record {
            reference,
            mask_at,
            count,
            planes_at,
        });
        names.push(name);
    }
    if !r.bytes.is_empty() {
        return Err(corrupt("trailing bytes"));
    }
    Ok((records, names))
}

impl TargetSet {
    fn new(n_vertices: usize, bytes: Vec<u8>, records: Vec<Record>, names: Vec<String>) -> Self {
        let decoded = records.iter().map(|_| OnceLock::new()).collect();
        TargetSet {
            n_vertices,
            bytes,
            records,
            names,
            decoded,
        }
    }
}

fn position(list: &[&str], name: &str) -> Option<usize> {
    list.iter().position(|&n| n == name)
}

/// Files the targets by name; names this version does not know are ignored.
fn slots(names: &[String]) -> Slots {
    let mut s = Slots::default();
    for (k, name) in names.iter().enumerate() {
        let (family, rest) = name.split_once('/').unwrap_or(("", name));
        let parts: Vec<&str> = rest.split('-').collect();
        match (family, parts.as_slice()) {
            ("", ["universal", g, a, m, w]) => {
                if let (Some(g), Some(a), Some(m), Some(w)) = (
                    position(&GENDERS, g),
                    position(&AGES, a),
                    position(&MUSCLES, m),
                    position(&WEIGHTS, w),
                ) {
                    s.universal[g][a][m][w] = Some(k);
                }
            }
            ("", [race, g, a]) => {
                if let (Some(r), Some(g), Some(a)) = (
                    position(&RACES, race),
                    position(&GENDERS, g),
                    position(&AGES, a),
                ) {
                    s.race[r][g][a] = Some(k);
                }
            }
            ("height" | "proportions", [g, a, m, w, which]) => {
                let list = if family == "height" {
                    &HEIGHTS
                } else {
                    &PROPORTIONS
                };
                if let (Some(g), Some(a), Some(m), Some(w), Some(x)) = (
                    position(&GENDERS, g),
                    position(&AGES, a),
                    position(&MUSCLES, m),
                    position(&WEIGHTS, w),
                    position(list, which),
                ) {
                    let slot = if family == "height" {
                        &mut s.height[g][a][m][w][x]
                    } else {
                        &mut s.proportions[g][a][m][w][x]
                    };
                    *slot = Some(k);
                }
            }
            _ => {}
        }
    }
    s
}

#[cfg(test)]
mod tests {
    #![allow(
        clippy::unwrap_used,
        clippy::expect_used,
        reason = "tests fail by panicking"
    )]

    use super::*;

    #[test]
    fn vendored_data_decodes_with_every_macro_slot_filled() {
        let m = model().unwrap();
        assert_eq!(m.base_m.len(), 13_380);
        assert_eq!(m.triangles.len(), 26_756);
        assert_eq!(m.original_index.len(), 13_380);
        assert_eq!(m.vendored_of_original(4329), Some(4329));
        assert!(m.original_index.windows(2).all(|w| w[0] < w[1]));
        let s = &m.slots;
        assert!(s.race.iter().flatten().flatten().all(Option::is_some));
        assert!(
            s.height
                .iter()
                .flatten()
                .flatten()
                .flatten()
                .flatten()
                .all(Option::is_some)
        );
        assert!(
            s.proportions
                .iter()
                .flatten()
                .flatten()
                .flatten()
                .flatten()
                .all(Option::is_some)
        );
        // Every target decodes; only the average-muscle, average-weight universal ones are
        // empty.
        assert_eq!(m.target_count(), 288);
        let empty = (0..m.target_count())
            .filter(|&k| m.target(k).unwrap().vertices.is_empty())
            .count();
        assert_eq!(empty, 6);
        for g in 0..2 {
            for a in 0..3 {
                let average = m.target(s.universal[g][a][1][1].unwrap()).unwrap();
                assert!(average.vertices.is_empty());
                let other = m.target(s.universal[g][a][0][2].unwrap()).unwrap();
                assert!(!other.vertices.is_empty());
            }
        }
        // A known value: the male young average height target lifts the head top by 0.72 m
        // at most (7202 units of 0.1 mm).
        let t = m.target(s.height[1][1][1][1][1].unwrap()).unwrap();
        let max_dy = t.offsets.iter().map(|d| d[1]).max().unwrap();
        assert_eq!(max_dy, 7202);
    }

    #[test]
    fn damaged_data_is_refused() {
        assert!(matches!(
            decode(b"not gzip"),
            Err(BodyError::CorruptData(_))
        ));
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        std::io::Write::write_all(&mut gz, b"TEMHBODY\x02\x00\x00\x00").unwrap();
        let bytes = gz.finish().unwrap();
        assert_eq!(
            decode(&bytes).unwrap_err(),
            BodyError::CorruptData("unsupported format version")
        );
    }

    fn gzip(raw: &[u8]) -> Vec<u8> {
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        std::io::Write::write_all(&mut gz, raw).unwrap();
        gz.finish().unwrap()
    }

    /// One record: name, reference, and `(vertex, [x, y, z])` values (ascending vertices,
    /// residuals against the reference), encoded as the generator does.
    fn record(
        out: &mut Vec<u8>,
        n: usize,
        name: &str,
        reference: u32,
        values: &[(usize, [i32; 3])],
    ) {
        out.extend_from_slice(&(name.len() as u16).to_le_bytes());
        out.extend_from_slice(name.as_bytes());
        out.extend_from_slice(&reference.to_le_bytes());
        let mut mask = vec![0_u8; n.div_ceil(8)];
        for &(v, _) in values {
            mask[v / 8] |= 1 << (v % 8);
        }
        out.extend_from_slice(&mask);
        out.extend_from_slice(&(values.len() as u32).to_le_bytes());
        for c in 0..3 {
            let mut prev = 0_i32;
            let codes: Vec<u32> = values
                .iter()
                .map(|(_, d)| {
                    let z = ((d[c] - prev) << 1) ^ ((d[c] - prev) >> 31);
                    prev = d[c];
                    z as u32
                })
                .collect();
            out.extend(codes.iter().map(|z| (z & 0xff) as u8));
            out.extend(codes.iter().map(|z| ((z >> 8) & 0xff) as u8));
        }
    }

    /// A small local targets' file for a 10-vertex body: "a", and "b" against "a".
    fn small_local_file() -> Vec<u8> {
        let mut raw = Vec::new();
        raw.extend_from_slice(LOCAL_MAGIC);
        raw.extend_from_slice(&LOCAL_VERSION.to_le_bytes());
        raw.extend_from_slice(&10_u32.to_le_bytes());
        raw.extend_from_slice(&2_u32.to_le_bytes());
        record(
            &mut raw,
            10,
            "x/a",
            u32::MAX,
            &[(1, [5, -3, 0]), (9, [-100, 7, 2])],
        );
        record(&mut raw, 10, "x/b", 0, &[(1, [-5, 3, 0]), (4, [1, 1, 1])]);
        raw
    }

    #[test]
    fn vendored_local_targets_decode() {
        let set = local_targets().unwrap();
        assert_eq!(set.len(), 284);
        for k in 0..set.len() {
            assert!(
                !set.target(k).unwrap().vertices.is_empty(),
                "{}",
                set.names()[k]
            );
        }
        // A known value: the pregnant belly moves a vertex 91.1 mm forward at most.
        let t = set
            .target(set.find("stomach/stomach-pregnant-incr").unwrap())
            .unwrap();
        assert_eq!(t.offsets.iter().map(|d| d[2]).max(), Some(911));
        assert_eq!(
            decode_local(LOCAL_GZ, 13_379).unwrap_err(),
            BodyError::CorruptData("local targets are for another vertex count")
        );
    }

    #[test]
    fn local_records_decode_with_their_references() {
        let set = decode_local(&gzip(&small_local_file()), 10).unwrap();
        assert_eq!(set.find("x/b"), Some(1));
        let a = set.target(0).unwrap();
        assert_eq!(a.vertices, [1, 9]);
        assert_eq!(a.offsets, [[5, -3, 0], [-100, 7, 2]]);
        // b = a + residual; vertex 1 cancels out, so it is dropped.
        let b = set.target(1).unwrap();
        assert_eq!(b.vertices, [4, 9]);
        assert_eq!(b.offsets, [[1, 1, 1], [-100, 7, 2]]);
    }

    #[test]
    fn damaged_local_data_is_refused() {
        let good = small_local_file();
        let refuse = |raw: &[u8], what: &str| {
            assert_eq!(
                decode_local(&gzip(raw), 10).unwrap_err(),
                BodyError::CorruptData(match what {
                    "magic" => "bad magic in the local targets",
                    "version" => "unsupported local targets format version",
                    "count" => "local targets are for another vertex count",
                    "truncated" => "truncated",
                    "trailing" => "trailing bytes",
                    "later" => "reference to a later target",
                    _ => unreachable!(),
                })
            );
        };
        let mut bad = good.clone();
        bad[0] = b'X';
        refuse(&bad, "magic");
        let mut bad = good.clone();
        bad[8] = 2;
        refuse(&bad, "version");
        let mut bad = good.clone();
        bad[12] = 11;
        refuse(&bad, "count");
        refuse(&good[..good.len() - 1], "truncated");
        refuse(&good[..20], "truncated");
        let mut bad = good.clone();
        bad.push(0);
        refuse(&bad, "trailing");
        // Record "x/b" names itself as its reference.
        let at = 20 + 2 + 3 + 4 + 2 + 4 + 12 + 2 + 3;
        let mut bad = good.clone();
        bad[at..at + 4].copy_from_slice(&1_u32.to_le_bytes());
        refuse(&bad, "later");
        assert!(matches!(
            decode_local(b"\x1f\x8b garbage", 10),
            Err(BodyError::CorruptData("not a valid gzip stream"))
        ));
        // A mask bit beyond the vertices.
        let mut raw = good[..20].to_vec();
        record(&mut raw, 10, "x/a", u32::MAX, &[(15, [1, 0, 0])]);
        raw[16..20].copy_from_slice(&1_u32.to_le_bytes());
        let set = decode_local(&gzip(&raw), 10).unwrap();
        assert_eq!(
            set.target(0).unwrap_err(),
            BodyError::CorruptData("mask and count disagree")
        );
        // An offset beyond i16: two residuals of 30,000 units add up to 60,000.
        let mut raw = good[..20].to_vec();
        record(&mut raw, 10, "x/a", u32::MAX, &[(1, [30_000, 0, 0])]);
        record(&mut raw, 10, "x/b", 0, &[(1, [30_000, 0, 0])]);
        let set = decode_local(&gzip(&raw), 10).unwrap();
        assert_eq!(set.target(0).unwrap().offsets, [[30_000, 0, 0]]);
        assert_eq!(
            set.target(1).unwrap_err(),
            BodyError::CorruptData("offset out of range")
        );
    }

    #[test]
    fn arbitrary_local_bytes_never_panic() {
        // Every truncation and, per byte, a few corruptions of a small valid file (a cheap
        // deterministic fuzz): decoding returns, Ok or a typed error.
        let good = small_local_file();
        let mut cases: Vec<Vec<u8>> = (0..good.len()).map(|n| good[..n].to_vec()).collect();
        for i in 0..good.len() {
            for x in [0x01_u8, 0x80, 0xff] {
                let mut bad = good.clone();
                bad[i] ^= x;
                cases.push(bad);
            }
        }
        let mut decoded = 0;
        for raw in &cases {
            if let Ok(set) = decode_local(&gzip(raw), 10) {
                decoded += 1;
                for k in 0..set.len() {
                    let _ = set.target(k);
                }
            }
        }
        assert!(decoded > 0 && decoded < cases.len());
    }
}
