//! [`KinectModel::apply`]: the Kinect model's per-pixel pass over a render, table-driven.
//!
//! The physics is the model's (see [`super::kinect`]); this file is about doing it in a few
//! milliseconds a frame:
//! * randomness is counter-based ([`super::noise`]): each row of each frame reads its
//!   Gaussian depth samples and colour noise as windows of precomputed tables from
//!   offsets hashed from `(seed, frame, row)`, and a pixel that may drop out (near an
//!   edge, at grazing incidence) hashes its own uniform, so no pixel waits on another's
//!   draw and the common path reads its samples in order;
//! * disparity quantisation, the range check and the millimetre rounding are one table
//!   from disparity step count to the reading in millimetres;
//! * the edge and shadow masks are row passes over plain slices the compiler can
//!   vectorise, into buffers kept from frame to frame ([`KinectScratch`]).

use super::kinect::{AxialNoise, KinectModel};
use super::noise::{ColourNoiseTable, NormalTable, mix64, pixel_bits};
use super::raster::Raster;
use super::scene::Rgb;

/// Mask bit: near a depth edge.
const EDGE: u8 = 1;
/// Mask bit: in the projector's shadow.
const SHADOW: u8 = 4;

/// Keys the dropout uniforms apart from the rows' table offsets.
const DROPOUT_SALT: u64 = 0x6472_6f70_6f75_7473;

/// Tables that depend on the model only, rebuilt when the model changes.
#[derive(Debug, Clone)]
struct Tables {
    model: KinectModel,
    width: usize,
    normal: NormalTable,
    colour: ColourNoiseTable,
    /// Reading in millimetres (0: out of range) per disparity step count, if quantising.
    mm_of_steps: Vec<u16>,
}

impl Tables {
    fn new(model: &KinectModel, width: usize) -> Tables {
        let mm_of_steps = match model.quantisation {
            Some(q) if model.min_depth_m > 0.0 => {
                let fbs = q.focal_px * q.baseline_m * q.steps_per_px;
                // Step counts beyond this are nearer than half the minimum range: 0.
                let most = (2.0 * fbs / model.min_depth_m).min(1e5) as usize;
                (0..=most)
                    .map(|k| {
                        let z_m = if k == 0 {
                            f64::INFINITY
                        } else {
                            fbs / k as f64
                        };
                        reading_mm(model, z_m)
                    })
                    .collect()
            }
            _ => Vec::new(),
        };
        Tables {
            model: *model,
            width,
            normal: NormalTable::new(width),
            colour: ColourNoiseTable::new(model.colour.noise_sigma, 3 * width),
            mm_of_steps,
        }
    }
}

/// A depth as the driver reports it: whole millimetres, 0 outside the range.
fn reading_mm(model: &KinectModel, z_m: f64) -> u16 {
    if z_m >= model.min_depth_m && z_m <= model.max_depth_m {
        // In range, so positive and far below 65.535 m: `+ 0.5` then `as` rounds.
        (z_m * 1000.0 + 0.5) as u16
    } else {
        0
    }
}

/// The buffers and tables [`KinectModel::apply`] reuses from frame to frame.
#[derive(Debug, Clone, Default)]
pub struct KinectScratch {
    tables: Option<Tables>,
    mask: Vec<u8>,
    grown: Vec<u8>,
}

impl KinectScratch {
    /// Empty; sized and filled by the first [`KinectModel::apply`].
    pub fn new() -> KinectScratch {
        KinectScratch::default()
    }
}

/// How the noise added before quantising is found per pixel.
#[derive(Clone, Copy)]
enum PreNoise {
    /// `k z^2` (the quadratic model, or none with `k = 0`).
    Quadratic(f32),
    /// The model's own sigma, less the quantisation's share: per pixel, slower.
    General,
}

/// One frame's constants of [`KinectModel::apply`].
struct Pass<'a> {
    model: &'a KinectModel,
    tables: &'a Tables,
    pre: PreNoise,
    /// `f b s`: disparity steps times depth, if quantising.
    fbs: Option<f64>,
    /// Grazing dropouts: the cosine where they start, and 1 / the cosine span to certainty.
    grazing: (f32, f32),
    edge_below: u32,
    frame_key: u64,
}

impl Pass<'_> {
    /// One row's colour: the seen triangle's colour shaded by incidence (the background
    /// where none), plus the row's window of colour noise from `offset`.
    fn colour_row(&self, ids: &[u32], cos: &[f32], palette: &[Rgb], offset: u64, out: &mut [u8]) {
        let colour = self.model.colour;
        let noise = self.tables.colour.window(offset, out.len());
        let pixels = ids
            .iter()
            .zip(cos)
            .zip(out.chunks_exact_mut(3).zip(noise.chunks_exact(3)));
        for ((&tri, &cos), (out, noise)) in pixels {
            let (base, shade) = match palette.get(tri as usize) {
                Some(c) => (*c, 1.0 - colour.shading + colour.shading * cos),
                None => (colour.background, 1.0),
            };
            for ((o, &b), &dn) in out.iter_mut().zip(&base).zip(noise) {
                *o = ((f32::from(b) * shade + dn).clamp(0.0, 255.0) + 0.5) as u8;
            }
        }
    }

    /// One row's depth readings; pixel `first + u` is the row's `u`-th.
    fn depth_row(
        &self,
        first: usize,
        (ids, z, cos, mask): (&[u32], &[f32], &[f32], &[u8]),
        triangles: usize,
        row_bits: u64,
        out: &mut [u16],
    ) {
        let gauss = self.tables.normal.window(row_bits, out.len());
        let fbs_f32 = self.fbs.map_or(0.0, |f| f as f32);
        let (grazing_c0, grazing_inv_span) = self.grazing;
        let pixels = ids
            .iter()
            .zip(z)
            .zip(cos)
            .zip(mask)
            .zip(out.iter_mut().zip(gauss))
            .enumerate();
        for (u, ((((&tri, &z), &cos), &m), (out, &gauss))) in pixels {
            if tri as usize >= triangles || m & SHADOW != 0 {
                continue;
            }
            if m & EDGE != 0 || cos < grazing_c0 {
                // A dropout candidate: its own 32 uniform bits, edge then grazing.
                let bits = pixel_bits(self.frame_key ^ DROPOUT_SALT, first + u);
                if m & EDGE != 0 && ((bits & 0xffff) as u32) < self.edge_below {
                    continue;
                }
                let uniform = ((bits >> 16) & 0xffff) as f32 * (1.0 / 65536.0);
                if cos < grazing_c0 && uniform < (grazing_c0 - cos) * grazing_inv_span {
                    continue;
                }
            }
            let sigma = match self.pre {
                PreNoise::Quadratic(k) => k * z * z,
                PreNoise::General => self
                    .model
                    .pre_sigma_m(f64::from(z), f64::from(cos), self.fbs)
                    as f32,
            };
            let noisy = z + sigma * gauss;
            *out = match self.fbs {
                // Nearest disparity step (`as` truncates a non-negative value: + 0.5
                // rounds); a step count past the table is nearer than the range.
                Some(_) if noisy > 0.0 => {
                    let steps = (fbs_f32 / noisy + 0.5) as usize;
                    self.tables.mm_of_steps.get(steps).copied().unwrap_or(0)
                }
                Some(_) => 0,
                None => reading_mm(self.model, f64::from(noisy)),
            };
        }
    }
}

impl KinectModel {
    /// Turns a render into a frame's buffers: `depth_mm` (one value per pixel) and `rgb`
    /// (three bytes per pixel), both resized to the raster. Every random decision is a
    /// function of `frame_key` (see [`super::noise::frame_key`]) and the pixel, so the
    /// same key gives the same frame.
    pub fn apply(
        &self,
        raster: &Raster,
        triangle_rgb: &[Rgb],
        frame_key: u64,
        scratch: &mut KinectScratch,
        depth_mm: &mut Vec<u16>,
        rgb: &mut Vec<u8>,
    ) {
        let n = raster.width() * raster.height();
        depth_mm.clear();
        depth_mm.resize(n, 0);
        rgb.clear();
        rgb.resize(3 * n, 0);
        let w = raster.width();
        if scratch
            .tables
            .as_ref()
            .is_none_or(|t| t.model != *self || t.width != w)
        {
            scratch.tables = Some(Tables::new(self, w));
        }
        self.build_mask(raster, &mut scratch.mask, &mut scratch.grown);
        let (Some(tables), true) = (scratch.tables.as_ref(), w > 0) else {
            return;
        };
        let fbs = self
            .quantisation
            .map(|q| q.focal_px * q.baseline_m * q.steps_per_px);
        let pass = Pass {
            model: self,
            tables,
            pre: match self.noise {
                AxialNoise::Off => PreNoise::Quadratic(0.0),
                // The step is z^2 / fbs, so the noise left after quantisation's own share
                // is z^2 sqrt(c^2 - 1 / (12 fbs^2)).
                AxialNoise::Quadratic { coefficient_per_m } => PreNoise::Quadratic(match fbs {
                    Some(fbs) => (coefficient_per_m.powi(2) - 1.0 / (12.0 * fbs * fbs))
                        .max(0.0)
                        .sqrt() as f32,
                    None => coefficient_per_m as f32,
                }),
                AxialNoise::Nguyen2012 => PreNoise::General,
            },
            fbs,
            grazing: self.grazing.map_or((-1.0, 0.0), |g| {
                let (c0, c1) = (g.start_rad.cos(), g.full_rad.cos());
                (c0 as f32, 1.0 / (c0 - c1).max(1e-9) as f32)
            }),
            // Drop an edge pixel when its 16-bit uniform is below p * 2^16.
            edge_below: self
                .edges
                .map_or(0, |e| (e.probability.clamp(0.0, 1.0) * 65536.0) as u32),
            frame_key,
        };
        let rows = raster
            .triangle_ids()
            .chunks_exact(w)
            .zip(raster.depth_m().chunks_exact(w))
            .zip(raster.cos_incidence().chunks_exact(w))
            .zip(scratch.mask.chunks_exact(w))
            .zip(
                depth_mm
                    .chunks_exact_mut(w)
                    .zip(rgb.chunks_exact_mut(3 * w)),
            )
            .enumerate();
        for (v, ((((ids, z), cos), mask), (out_depth, out_rgb))) in rows {
            let row_bits = mix64(frame_key ^ mix64(v as u64 + 1));
            pass.colour_row(ids, cos, triangle_rgb, row_bits >> 32, out_rgb);
            pass.depth_row(
                v * w,
                (ids, z, cos, mask),
                triangle_rgb.len(),
                row_bits,
                out_depth,
            );
        }
    }

    /// The noise to add before quantising at depth `z_m` and incidence cosine `cos`: the
    /// model's sigma less the quantisation's own share (`step^2 / 12`), metres.
    fn pre_sigma_m(&self, z_m: f64, cos: f64, fbs: Option<f64>) -> f64 {
        let sigma = self.noise.sigma_m(z_m, cos);
        match fbs {
            Some(fbs) => {
                let step = z_m * z_m / fbs;
                (sigma * sigma - step * step / 12.0).max(0.0).sqrt()
            }
            None => sigma,
        }
    }

    /// Marks edge and shadow pixels in `mask` (`grown` is scratch for the edge growth).
    fn build_mask(&self, raster: &Raster, mask: &mut Vec<u8>, grown: &mut Vec<u8>) {
        let (w, h) = (raster.width(), raster.height());
        mask.clear();
        mask.resize(w * h, 0);
        if w == 0 || h == 0 {
            return;
        }
        if let Some(edges) = self.edges.filter(|e| e.probability > 0.0) {
            mark_edges(raster.depth_m(), w, edges.threshold_m as f32, mask);
            for _ in 1..edges.width_px {
                grow_edges(mask, w, grown);
                std::mem::swap(mask, grown);
            }
        }
        if let Some(shadow) = self.shadow {
            let fx_px = raster.intrinsics().map_or(0.0, |k| k.fx);
            let fb = (fx_px * shadow.baseline_m) as f32;
            mark_shadow(raster.inv_depth(), w, fb, mask);
        }
    }
}

/// Sets [`EDGE`] on both pixels of every 4-neighbour pair whose depths differ by more
/// than `threshold_m` (zero depth, no surface, next to a surface counts too).
fn mark_edges(depth: &[f32], w: usize, threshold_m: f32, mask: &mut [u8]) {
    let jump = |a: f32, b: f32| u8::from((a - b).abs() > threshold_m);
    for (v, (row, out)) in depth
        .chunks_exact(w)
        .zip(mask.chunks_exact_mut(w))
        .enumerate()
    {
        // Horizontal: pixel u is on an edge with u - 1 or u + 1.
        if w > 1 {
            out[0] |= jump(row[0], row[1]);
            out[w - 1] |= jump(row[w - 2], row[w - 1]);
            for (o, win) in out[1..w - 1].iter_mut().zip(row.windows(3)) {
                *o |= jump(win[0], win[1]) | jump(win[1], win[2]);
            }
        }
        // Vertical: with the rows above and below.
        if v > 0 {
            let above = &depth[(v - 1) * w..v * w];
            for ((o, &a), &d) in out.iter_mut().zip(above).zip(row) {
                *o |= jump(a, d);
            }
        }
        if let Some(below) = depth.get((v + 1) * w..(v + 2) * w) {
            for ((o, &b), &d) in out.iter_mut().zip(below).zip(row) {
                *o |= jump(d, b);
            }
        }
    }
}

/// `grown` := `mask` with [`EDGE`] spread to each edge pixel's 4-neighbours.
fn grow_edges(mask: &[u8], w: usize, grown: &mut Vec<u8>) {
    grown.clear();
    grown.extend_from_slice(mask);
    let h = mask.len() / w;
    for v in 0..h {
        let row = &mask[v * w..(v + 1) * w];
        let out = &mut grown[v * w..(v + 1) * w];
        if w > 1 {
            out[0] |= row[1] & EDGE;
            out[w - 1] |= row[w - 2] & EDGE;
            for (o, win) in out[1..w - 1].iter_mut().zip(row.windows(3)) {
                *o |= (win[0] | win[2]) & EDGE;
            }
        }
        if v > 0 {
            for (o, &a) in out.iter_mut().zip(&mask[(v - 1) * w..v * w]) {
                *o |= a & EDGE;
            }
        }
        if let Some(below) = mask.get((v + 1) * w..(v + 2) * w) {
            for (o, &b) in out.iter_mut().zip(below) {
                *o |= b & EDGE;
            }
        }
    }
}

/// Sets [`SHADOW`] where the projector, `fb` = focal length times baseline (px m) to the
/// camera's right, cannot see the surface: it sees column `u` at projector column
/// `u - f b / z`, so scanning from the right, a surface whose projector column lies right
/// of one already seen is hidden from it.
fn mark_shadow(inv_depth: &[f32], w: usize, fb: f32, mask: &mut [u8]) {
    for (row, out) in inv_depth.chunks_exact(w).zip(mask.chunks_exact_mut(w)) {
        let mut min_column = f32::INFINITY;
        for (u, (&iz, o)) in row.iter().zip(out.iter_mut()).enumerate().rev() {
            if iz <= 0.0 {
                continue;
            }
            let column = u as f32 - fb * iz;
            if column > min_column + 0.1 {
                *o |= SHADOW;
            } else {
                min_column = min_column.min(column);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edges_are_marked_on_both_sides_and_grown() {
        // A 6 x 5 image: a 2 x 1 patch at 1 m on a 2 m background.
        let (w, h) = (6, 5);
        let mut depth = vec![2.0f32; w * h];
        depth[2 * w + 2] = 1.0;
        depth[2 * w + 3] = 1.0;
        let mut mask = vec![0u8; w * h];
        mark_edges(&depth, w, 0.04, &mut mask);
        let edge = |m: &[u8]| -> Vec<usize> {
            (0..w * h).filter(|&i| m[i] & EDGE != 0).collect::<Vec<_>>()
        };
        // The patch and its 4-neighbours: 2 + 2 (sides) + 2 (above) + 2 (below).
        assert_eq!(edge(&mask), vec![8, 9, 13, 14, 15, 16, 20, 21]);
        let mut grown = Vec::new();
        grow_edges(&mask, w, &mut grown);
        let g = edge(&grown);
        assert!(g.len() > 8 && g.contains(&2) && g.contains(&12) && g.contains(&27));
        assert!(!g.contains(&0) && !g.contains(&5));
    }

    #[test]
    fn the_shadow_falls_left_of_a_nearer_surface() {
        // One row: background at 2 m, a surface at 1 m over columns 10..20.
        let w = 40;
        let mut inv = vec![0.5f32; w];
        for x in &mut inv[10..20] {
            *x = 1.0;
        }
        let mut mask = vec![0u8; w];
        // f b = 10 px m: the near surface's projector columns shift by 10 px, the far by 5.
        mark_shadow(&inv, w, 10.0, &mut mask);
        let shadowed: Vec<usize> = (0..w).filter(|&u| mask[u] & SHADOW != 0).collect();
        assert_eq!(shadowed, (6..10).collect::<Vec<_>>());
    }
}
