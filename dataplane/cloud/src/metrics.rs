//! Reconstruction error of a decoded cloud against its original: by index when the coder
//! kept point order, by nearest neighbour (a uniform grid hash) when it did not.

use std::collections::HashMap;

/// Rings searched around a query's cell before falling back to a linear scan.
const MAX_RINGS: i64 = 8;

/// Per-point Euclidean error statistics, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorStats {
    /// Root mean square of the per-point errors.
    pub rms_m: f64,
    /// Largest per-point error.
    pub max_m: f64,
}

fn distance_sq(a: &[f32; 3], b: &[f32; 3]) -> f64 {
    (0..3)
        .map(|i| {
            let d = f64::from(a[i]) - f64::from(b[i]);
            d * d
        })
        .sum()
}

/// Statistics of squared per-point errors.
fn stats(errors_sq: impl Iterator<Item = f64>) -> ErrorStats {
    let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0usize);
    for e in errors_sq {
        sum += e;
        max = max.max(e);
        n += 1;
    }
    let rms_m = if n == 0 { 0.0 } else { (sum / n as f64).sqrt() };
    ErrorStats {
        rms_m,
        max_m: max.sqrt(),
    }
}

/// Errors of `decoded[i]` against `original[i]`; `None` if the lengths differ.
pub fn by_index(original: &[[f32; 3]], decoded: &[[f32; 3]]) -> Option<ErrorStats> {
    (original.len() == decoded.len())
        .then(|| stats(original.iter().zip(decoded).map(|(a, b)| distance_sq(a, b))))
}

/// Errors of each decoded point against its nearest original point (a lower bound on the
/// true displacement when points are closer together than the error). `cell_m` is the grid
/// cell size; about the expected error or the point spacing works best.
/// `None` if `original` is empty while `decoded` is not.
pub fn by_nearest(original: &[[f32; 3]], decoded: &[[f32; 3]], cell_m: f64) -> Option<ErrorStats> {
    let grid = Grid::new(original, cell_m)?;
    let mut errors = Vec::with_capacity(decoded.len());
    for q in decoded {
        let (_, distance_m) = grid.nearest(q)?;
        errors.push(distance_m * distance_m);
    }
    Some(stats(errors.into_iter()))
}

/// A uniform grid over a point set for exact nearest-neighbour queries.
pub struct Grid<'a> {
    points: &'a [[f32; 3]],
    cell_m: f64,
    cells: HashMap<[i64; 3], Vec<u32>>,
    /// Largest ring that can hold any point, from any query inside the bounds.
    max_ring: i64,
}

impl<'a> Grid<'a> {
    /// Indexes `points` (finite, at most `u32::MAX`) with cubic cells of side `cell_m`.
    /// `None` for an empty or oversized set, non-finite points or a bad cell size.
    pub fn new(points: &'a [[f32; 3]], cell_m: f64) -> Option<Self> {
        if points.is_empty() || points.len() > u32::MAX as usize {
            return None;
        }
        if !(cell_m.is_finite() && cell_m > 0.0) {
            return None;
        }
        let mut cells: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
        let (mut lo, mut hi) = ([i64::MAX; 3], [i64::MIN; 3]);
        for (i, p) in (0u32..).zip(points) {
            let key = cell_of(p, cell_m)?;
            for a in 0..3 {
                lo[a] = lo[a].min(key[a]);
                hi[a] = hi[a].max(key[a]);
            }
            cells.entry(key).or_default().push(i);
        }
        let max_ring = (0..3).map(|a| hi[a] - lo[a]).max().unwrap_or(0) + 2;
        Some(Self {
            points,
            cell_m,
            cells,
            max_ring,
        })
    }

    /// Index of and distance to the point nearest `q`.
    pub fn nearest(&self, q: &[f32; 3]) -> Option<(usize, f64)> {
        let centre = cell_of(q, self.cell_m)?;
        let mut best: Option<(usize, f64)> = None;
        // Points in ring r (Chebyshev distance r in cells) are at least (r - 1) * cell away.
        // Sparse neighbourhoods and queries far outside the bounds fall back to a scan.
        for ring in 0..=self.max_ring.min(MAX_RINGS) {
            if let Some((_, d)) = best
                && d <= (ring - 1) as f64 * self.cell_m
            {
                return best;
            }
            self.visit_ring(centre, ring, |i| {
                let d = distance_sq(q, &self.points[i]).sqrt();
                if best.is_none_or(|(_, bd)| d < bd) {
                    best = Some((i, d));
                }
            });
        }
        (0..self.points.len())
            .map(|i| (i, distance_sq(q, &self.points[i]).sqrt()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    fn visit_ring(&self, c: [i64; 3], r: i64, mut f: impl FnMut(usize)) {
        for dx in -r..=r {
            for dy in -r..=r {
                for dz in -r..=r {
                    if dx.abs().max(dy.abs()).max(dz.abs()) != r {
                        continue;
                    }
                    if let Some(ids) = self.cells.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                        ids.iter().for_each(|&i| f(i as usize));
                    }
                }
            }
        }
    }
}

fn cell_of(p: &[f32; 3], cell_m: f64) -> Option<[i64; 3]> {
    let mut key = [0i64; 3];
    for a in 0..3 {
        let v = (f64::from(p[a]) / cell_m).floor();
        if !v.is_finite() || v.abs() > 1e15 {
            return None;
        }
        key[a] = v as i64;
    }
    Some(key)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_matches_brute_force() {
        let pts: Vec<[f32; 3]> = (0..500)
            .map(|i| {
                let t = i as f32 * 0.37;
                [t.sin(), (t * 1.3).cos(), (t * 0.7).sin() * 0.5]
            })
            .collect();
        let grid = Grid::new(&pts, 0.05).unwrap();
        for q in [
            [0.0, 0.0, 0.0],
            [0.3, -0.2, 0.1],
            [5.0, 5.0, 5.0],
            [-0.99, 0.5, 0.0],
        ] {
            let (_, d) = grid.nearest(&q).unwrap();
            let brute = pts
                .iter()
                .map(|p| distance_sq(&q, p).sqrt())
                .fold(f64::INFINITY, f64::min);
            assert!((d - brute).abs() < 1e-12, "{q:?}: {d} vs {brute}");
        }
    }

    #[test]
    fn by_index_needs_equal_lengths() {
        assert!(by_index(&[[0.0; 3]], &[]).is_none());
        let s = by_index(
            &[[0.0; 3], [1.0, 0.0, 0.0]],
            &[[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]],
        )
        .unwrap();
        assert_eq!(s.max_m, 1.0);
        assert!((s.rms_m - 0.5f64.sqrt()).abs() < 1e-12);
    }
}
