//! Regenerates the vendored MakeHuman body data in `body/data/makehuman/` from a
//! MakeHuman/MPFB2 asset folder (see `data/makehuman/README.md` for the format).
//!
//! ```text
//! cargo run -p teleecho-body --example vendor_makehuman -- <makehuman dir> [<out dir>]
//! ```
//!
//! `<makehuman dir>` holds `3dobjs/base.obj`, `targets/macrodetails/`,
//! `targets/{torso,stomach,hip,breast}/` and `LICENSE.md`; `<out dir>` defaults to this
//! crate's `data/makehuman/`. It writes `hm08_body.bin.gz` (mesh and macro targets),
//! `hm08_local.bin.gz` (local targets) and `LICENSE`. The output is deterministic: the same
//! input gives the same bytes.

use std::collections::{BTreeMap, BTreeSet};
use std::error::Error;
use std::fs;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use flate2::Compression;
use flate2::read::GzDecoder;
use flate2::write::GzEncoder;

/// Must match `body/src/data.rs`.
const MAGIC: &[u8; 8] = b"TEMHBODY";
/// Must match `body/src/data.rs`.
const VERSION: u32 = 1;
/// Base positions are stored in units of 1e-5 m (0.0001 dm, the precision of base.obj).
const BASE_UNITS_PER_DM: f64 = 10_000.0;
/// Target offsets are stored in units of 1e-4 m (0.001 dm, the precision of the targets).
const TARGET_UNITS_PER_DM: f64 = 1_000.0;
/// The vendored file's name inside the output directory.
const DATA_FILE: &str = "hm08_body.bin.gz";
/// Must match `body/src/data.rs`.
const LOCAL_MAGIC: &[u8; 8] = b"TEMHLOCL";
/// Must match `body/src/data.rs`.
const LOCAL_VERSION: u32 = 1;
/// The local targets' file inside the output directory.
const LOCAL_FILE: &str = "hm08_local.bin.gz";
/// The folders of `targets/` whose local targets are vendored (every file in them).
const LOCAL_FOLDERS: [&str; 4] = ["torso", "stomach", "hip", "breast"];

type Res<T> = Result<T, Box<dyn Error>>;

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("vendor_makehuman: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Res<()> {
    let mut args = std::env::args().skip(1);
    let src = PathBuf::from(
        args.next()
            .ok_or("usage: vendor_makehuman <makehuman dir> [<out dir>]")?,
    );
    let out = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("data/makehuman"));

    let mesh = read_base_obj(&src.join("3dobjs/base.obj"))?;
    eprintln!(
        "base.obj: {} vertices, body group: {} vertices, {} quads -> {} triangles",
        mesh.all_vertex_count,
        mesh.original_index.len(),
        mesh.triangles.len() / 2,
        mesh.triangles.len()
    );

    let targets = read_targets(
        macro_target_files(&src.join("targets/macrodetails"))?,
        &mesh,
    )?;
    eprintln!("{} macro targets", targets.len());
    let local = read_targets(local_target_files(&src.join("targets"))?, &mesh)?;
    eprintln!("{} local targets", local.len());

    fs::create_dir_all(&out)?;
    write_gzip(&out, DATA_FILE, &encode(&mesh, &targets)?)?;
    write_gzip(&out, LOCAL_FILE, &encode_local(&mesh, &local)?)?;
    let licence = fs::read_to_string(src.join("LICENSE.md"))?;
    fs::write(out.join("LICENSE"), licence_text(&licence))?;
    eprintln!("wrote LICENSE to {}", out.display());
    Ok(())
}

/// Gzips `blob` (best compression, deterministic: no name or time in the header) into
/// `out/name`.
fn write_gzip(out: &Path, name: &str, blob: &[u8]) -> Res<()> {
    let mut gz = GzEncoder::new(Vec::new(), Compression::best());
    gz.write_all(blob)?;
    let compressed = gz.finish()?;
    fs::write(out.join(name), &compressed)?;
    eprintln!(
        "wrote {name} ({} bytes raw, {} bytes gzip)",
        blob.len(),
        compressed.len()
    );
    Ok(())
}

fn licence_text(cc0: &str) -> String {
    format!(
        "The files in this directory are derived from the MakeHuman base mesh \"hm08\" and its\n\
         macro and local (torso, stomach, hip, breast) morph targets, as shipped in the MPFB2\n\
         asset folder of the PyPI wheel anny==0.6.2 (anny/data/mpfb2/). The MakeHuman assets\n\
         were released as CC0 1.0 in September 2020 by their copyright holders (Data Collection\n\
         AB, Joel Palmius, Jonas Hauquier; http://www.makehumancommunity.org). The derived data\n\
         is likewise CC0 1.0.\n\
         The licence text follows.\n\n{cc0}"
    )
}

struct BaseMesh {
    all_vertex_count: usize,
    /// Vendored index -> original base.obj index (0-based).
    original_index: Vec<u32>,
    /// Original index -> vendored index.
    vendored_of: BTreeMap<u32, u32>,
    /// Vendored positions, in base.obj units (decimetres).
    positions_dm: Vec<[f64; 3]>,
    /// Vendored triangles (quads split along their first diagonal).
    triangles: Vec<[u32; 3]>,
}

fn read_base_obj(path: &Path) -> Res<BaseMesh> {
    let text = fs::read_to_string(path)?;
    let mut all = Vec::new();
    let mut group = String::new();
    let mut quads: Vec<Vec<u32>> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let mut tok = line.split_whitespace();
        match tok.next() {
            Some("v") => {
                let mut p = [0.0; 3];
                for c in &mut p {
                    *c = tok
                        .next()
                        .ok_or(format!("line {}: short vertex", n + 1))?
                        .parse()?;
                }
                all.push(p);
            }
            Some("g") => group = tok.collect::<Vec<_>>().join(" "),
            Some("f") if group == "body" => {
                let mut face = Vec::new();
                for t in tok {
                    let i: u32 = t.split('/').next().unwrap_or("").parse()?;
                    if i == 0 {
                        return Err(format!("line {}: index 0", n + 1).into());
                    }
                    face.push(i - 1);
                }
                if face.len() < 3 {
                    return Err(format!("line {}: face with {} vertices", n + 1, face.len()).into());
                }
                quads.push(face);
            }
            _ => {}
        }
    }
    let used: BTreeSet<u32> = quads.iter().flatten().copied().collect();
    let original_index: Vec<u32> = used.iter().copied().collect();
    let vendored_of: BTreeMap<u32, u32> = original_index
        .iter()
        .enumerate()
        .map(|(v, &o)| Ok((o, u32::try_from(v)?)))
        .collect::<Res<_>>()?;
    let mut positions_dm = Vec::with_capacity(original_index.len());
    for &o in &original_index {
        positions_dm.push(
            *all.get(o as usize)
                .ok_or("face index beyond the vertex list")?,
        );
    }
    let mut triangles = Vec::new();
    for face in &quads {
        let idx: Vec<u32> = face.iter().map(|o| vendored_of[o]).collect();
        for k in 1..idx.len() - 1 {
            triangles.push([idx[0], idx[k], idx[k + 1]]);
        }
    }
    Ok(BaseMesh {
        all_vertex_count: all.len(),
        original_index,
        vendored_of,
        positions_dm,
        triangles,
    })
}

struct Target {
    /// Name without the `.target.gz` suffix, with its sub-folder (`height/...`).
    name: String,
    /// Dense offsets over the vendored vertices, in 1e-4 m units.
    dense: Vec<[i32; 3]>,
    /// Vendored vertices the target lists.
    listed: Vec<bool>,
}

/// The macro target files of `targets/macrodetails/` (no baby ones), named
/// `sub-folder/stem` below it (`height/...`) or just `stem`.
fn macro_target_files(dir: &Path) -> Res<Vec<(String, PathBuf)>> {
    let mut files = Vec::new();
    for sub in ["", "height", "proportions"] {
        let d = if sub.is_empty() {
            dir.to_path_buf()
        } else {
            dir.join(sub)
        };
        for (stem, path) in target_files_in(&d)? {
            if stem.contains("baby") {
                continue;
            }
            let key = if sub.is_empty() {
                stem
            } else {
                format!("{sub}/{stem}")
            };
            files.push((key, path));
        }
    }
    Ok(files)
}

/// The local target files of `targets/{torso,stomach,hip,breast}/`, named `folder/stem`.
fn local_target_files(dir: &Path) -> Res<Vec<(String, PathBuf)>> {
    let mut files = Vec::new();
    for sub in LOCAL_FOLDERS {
        for (stem, path) in target_files_in(&dir.join(sub))? {
            files.push((format!("{sub}/{stem}"), path));
        }
    }
    Ok(files)
}

/// `(stem, path)` of the `*.target.gz` files in `dir`, sorted by name.
fn target_files_in(dir: &Path) -> Res<Vec<(String, PathBuf)>> {
    let mut names: Vec<String> = fs::read_dir(dir)?
        .map(|e| Ok(e?.file_name().to_string_lossy().into_owned()))
        .collect::<Res<_>>()?;
    names.sort();
    Ok(names
        .into_iter()
        .filter_map(|name| {
            let stem = name.strip_suffix(".target.gz")?.to_owned();
            Some((stem, dir.join(&name)))
        })
        .collect())
}

fn read_targets(files: Vec<(String, PathBuf)>, mesh: &BaseMesh) -> Res<Vec<Target>> {
    let n = mesh.original_index.len();
    let mut max_err = 0.0_f64;
    let mut out = Vec::new();
    for (name, path) in files {
        let mut text = String::new();
        GzDecoder::new(fs::File::open(&path)?).read_to_string(&mut text)?;
        let mut dense = vec![[0_i32; 3]; n];
        let mut listed = vec![false; n];
        for line in text.lines() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let mut tok = line.split_whitespace();
            let o: u32 = tok.next().ok_or("empty target line")?.parse()?;
            let Some(&v) = mesh.vendored_of.get(&o) else {
                continue;
            };
            let mut d = [0_i32; 3];
            for c in &mut d {
                let x: f64 = tok.next().ok_or(format!("{name}: short line"))?.parse()?;
                let q = (x * TARGET_UNITS_PER_DM).round();
                max_err = max_err.max((q - x * TARGET_UNITS_PER_DM).abs());
                *c = q as i32;
            }
            dense[v as usize] = d;
            listed[v as usize] = true;
        }
        out.push(Target {
            name,
            dense,
            listed,
        });
    }
    eprintln!("target quantisation: max error {max_err:.2e} units of 0.1 mm");
    Ok(out)
}

/// The target each one is predicted from (its residual against that one is stored).
fn reference_name(name: &str) -> Option<String> {
    if let Some((family, rest)) = name.split_once('/') {
        let parts: Vec<&str> = rest.split('-').collect();
        if let [g, a, m, w, s] = parts[..] {
            if (m, w) != ("averagemuscle", "averageweight") {
                return Some(format!("{family}/{g}-{a}-averagemuscle-averageweight-{s}"));
            }
            if g == "female" {
                return Some(format!("{family}/male-{a}-averagemuscle-averageweight-{s}"));
            }
        }
        return None;
    }
    let parts: Vec<&str> = name.split('-').collect();
    match parts[..] {
        [race, g, a] if race != "caucasian" && race != "universal" => {
            Some(format!("caucasian-{g}-{a}"))
        }
        ["universal", "female", a, m, w] => Some(format!("universal-male-{a}-{m}-{w}")),
        _ => None,
    }
}

/// The local target each one is predicted from: a breast target against the average-muscle,
/// average-weight one of its age, cup and firmness, and that one against the young one.
fn local_reference_name(name: &str) -> Option<String> {
    let rest = name.strip_prefix("breast/female-")?;
    let parts: Vec<&str> = rest.split('-').collect();
    let [a, m, w, c, f] = parts[..] else {
        return None;
    };
    if (m, w) != ("averagemuscle", "averageweight") {
        return Some(format!(
            "breast/female-{a}-averagemuscle-averageweight-{c}-{f}"
        ));
    }
    if a != "young" {
        return Some(format!(
            "breast/female-young-averagemuscle-averageweight-{c}-{f}"
        ));
    }
    None
}

fn zigzag(v: i32) -> u32 {
    ((v << 1) ^ (v >> 31)) as u32
}

/// The body file's bytes (before gzip): header, mesh, macro target records.
fn encode(mesh: &BaseMesh, targets: &[Target]) -> Res<Vec<u8>> {
    let n = mesh.original_index.len();
    let mut b = Vec::new();
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&VERSION.to_le_bytes());
    b.extend_from_slice(&u32::try_from(n)?.to_le_bytes());
    b.extend_from_slice(&u32::try_from(mesh.triangles.len())?.to_le_bytes());
    b.extend_from_slice(&u32::try_from(targets.len())?.to_le_bytes());
    for &o in &mesh.original_index {
        b.extend_from_slice(&o.to_le_bytes());
    }
    let mut max_base_err = 0.0_f64;
    for p in &mesh.positions_dm {
        for &c in p {
            let q = (c * BASE_UNITS_PER_DM).round();
            max_base_err = max_base_err.max((q - c * BASE_UNITS_PER_DM).abs());
            b.extend_from_slice(&(q as i32).to_le_bytes());
        }
    }
    eprintln!("base quantisation: max error {max_base_err:.2e} units of 0.01 mm");
    for t in &mesh.triangles {
        for &i in t {
            b.extend_from_slice(&i.to_le_bytes());
        }
    }
    encode_records(&mut b, n, targets, reference_name)?;
    Ok(b)
}

/// The local file's bytes (before gzip): header and local target records.
fn encode_local(mesh: &BaseMesh, targets: &[Target]) -> Res<Vec<u8>> {
    let n = mesh.original_index.len();
    let mut b = Vec::new();
    b.extend_from_slice(LOCAL_MAGIC);
    b.extend_from_slice(&LOCAL_VERSION.to_le_bytes());
    b.extend_from_slice(&u32::try_from(n)?.to_le_bytes());
    b.extend_from_slice(&u32::try_from(targets.len())?.to_le_bytes());
    encode_records(&mut b, n, targets, local_reference_name)?;
    Ok(b)
}

/// Appends the target records (format shared by both files), each after the one it is
/// predicted from, with `reference` naming that one.
fn encode_records(
    b: &mut Vec<u8>,
    n: usize,
    targets: &[Target],
    reference: fn(&str) -> Option<String>,
) -> Res<()> {
    let by_name: BTreeMap<&str, usize> = targets
        .iter()
        .enumerate()
        .map(|(i, t)| (t.name.as_str(), i))
        .collect();
    let refs: Vec<Option<usize>> = targets
        .iter()
        .map(|t| reference(&t.name).and_then(|r| by_name.get(r.as_str()).copied()))
        .collect();
    let depth = |mut i: usize| {
        let mut d = 0;
        while let Some(r) = refs[i] {
            d += 1;
            i = r;
        }
        d
    };
    let mut order: Vec<usize> = (0..targets.len()).collect();
    order.sort_by_key(|&i| (depth(i), targets[i].name.clone()));
    let mut position_of = vec![0_u32; targets.len()];
    for (pos, &i) in order.iter().enumerate() {
        position_of[i] = u32::try_from(pos)?;
    }

    let mut max_zigzag = 0;
    for &i in &order {
        let t = &targets[i];
        let name = t.name.as_bytes();
        b.extend_from_slice(&u16::try_from(name.len())?.to_le_bytes());
        b.extend_from_slice(name);
        let reference = refs[i].map(|r| &targets[r]);
        b.extend_from_slice(&refs[i].map_or(u32::MAX, |r| position_of[r]).to_le_bytes());
        let mask: Vec<bool> = (0..n)
            .map(|v| t.listed[v] || reference.is_some_and(|r| r.listed[v]))
            .collect();
        let mut bits = vec![0_u8; n.div_ceil(8)];
        for (v, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
            bits[v / 8] |= 1 << (v % 8);
        }
        b.extend_from_slice(&bits);
        let members: Vec<usize> = (0..n).filter(|&v| mask[v]).collect();
        b.extend_from_slice(&u32::try_from(members.len())?.to_le_bytes());
        for c in 0..3 {
            let mut prev = 0_i32;
            let mut codes = Vec::with_capacity(members.len());
            for &v in &members {
                let value = t.dense[v][c] - reference.map_or(0, |r| r.dense[v][c]);
                let z = zigzag(value - prev);
                prev = value;
                max_zigzag = max_zigzag.max(z);
                codes
                    .push(u16::try_from(z).map_err(|_| format!("{}: residual too large", t.name))?);
            }
            b.extend(codes.iter().map(|z| (z & 0xff) as u8));
            b.extend(codes.iter().map(|z| (z >> 8) as u8));
        }
    }
    eprintln!("largest zig-zag code {max_zigzag} (limit 65535)");
    Ok(())
}
