//! A uniform grid over a point cloud for nearest-neighbour and radius queries.
//!
//! The cloud is a few thousand points on a 10 mm voxel lattice inside a box under a metre
//! across, so a dense grid (counting sort of the points by cell) beats a tree: building
//! it is two passes over the points, and a query visits a handful of cells. Nearest
//! neighbour searches grow Chebyshev shells of cells around the query and stop as soon as
//! no unvisited cell can hold a nearer point.

use nalgebra::Point3;

/// Most cells the grid allocates; a wider cloud gets coarser cells instead (slower
/// queries, same answers).
const MAX_CELLS: usize = 1 << 19;

/// Points sorted into cubic cells of edge `cell_m` over their bounding box.
#[derive(Debug, Clone)]
pub(crate) struct PointGrid {
    origin: [f64; 3],
    cell_m: f64,
    dims: [usize; 3],
    /// `starts[c]..starts[c + 1]` indexes `sorted` for cell `c`.
    starts: Vec<u32>,
    /// The points, grouped by cell.
    sorted: Vec<Point3<f64>>,
    /// For each entry of `sorted`, the index of the point in the input.
    ids: Vec<u32>,
}

impl PointGrid {
    /// Sorts finite `points` into cells of about `cell_m` (must be positive). The caller
    /// guarantees every coordinate is finite and `points.len()` fits in `u32`.
    pub(crate) fn build(points: &[Point3<f64>], cell_m: f64) -> PointGrid {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        if points.is_empty() {
            lo = [0.0; 3];
            hi = [0.0; 3];
        }
        let mut cell_m = cell_m;
        let dims = loop {
            let d =
                [0, 1, 2].map(|a| (((hi[a] - lo[a]) / cell_m).floor() as usize).saturating_add(1));
            if d.iter()
                .try_fold(1usize, |acc, &x| acc.checked_mul(x))
                .is_some_and(|n| n <= MAX_CELLS)
            {
                break d;
            }
            cell_m *= 2.0;
        };
        let n_cells = dims[0] * dims[1] * dims[2];
        let mut grid = PointGrid {
            origin: lo,
            cell_m,
            dims,
            starts: vec![0; n_cells + 1],
            sorted: Vec::with_capacity(points.len()),
            ids: vec![0; points.len()],
        };
        let cells: Vec<usize> = points.iter().map(|p| grid.cell_of(p)).collect();
        for &c in &cells {
            grid.starts[c + 1] += 1;
        }
        for c in 0..n_cells {
            grid.starts[c + 1] += grid.starts[c];
        }
        let mut next: Vec<u32> = grid.starts[..n_cells].to_vec();
        grid.sorted = vec![Point3::origin(); points.len()];
        for (i, (&c, p)) in cells.iter().zip(points).enumerate() {
            let slot = next[c] as usize;
            next[c] += 1;
            grid.sorted[slot] = *p;
            grid.ids[slot] = i as u32;
        }
        grid
    }

    fn coord(&self, p: &Point3<f64>, a: usize) -> i64 {
        ((p[a] - self.origin[a]) / self.cell_m).floor() as i64
    }

    fn cell_of(&self, p: &Point3<f64>) -> usize {
        let i = [0, 1, 2].map(|a| (self.coord(p, a).max(0) as usize).min(self.dims[a] - 1));
        (i[2] * self.dims[1] + i[1]) * self.dims[0] + i[0]
    }

    fn visit_cell(&self, c: [i64; 3], f: &mut impl FnMut(u32, &Point3<f64>)) {
        if (0..3).any(|a| c[a] < 0 || c[a] >= self.dims[a] as i64) {
            return;
        }
        let idx = (c[2] as usize * self.dims[1] + c[1] as usize) * self.dims[0] + c[0] as usize;
        let (s, e) = (self.starts[idx] as usize, self.starts[idx + 1] as usize);
        for k in s..e {
            f(self.ids[k], &self.sorted[k]);
        }
    }

    /// The input index of the point nearest `query` and its squared distance, if one lies
    /// within `max_dist_m`.
    pub(crate) fn nearest(&self, query: &Point3<f64>, max_dist_m: f64) -> Option<(usize, f64)> {
        let q = [0, 1, 2].map(|a| self.coord(query, a));
        let mut best: Option<(u32, f64)> = None;
        let max2 = max_dist_m * max_dist_m;
        // Beyond this shell no cell of the grid is left.
        let last_shell = (0..3)
            .map(|a| q[a].abs().max((q[a] - (self.dims[a] as i64 - 1)).abs()))
            .max()
            .unwrap_or(0);
        for k in 0..=last_shell {
            // Every point in shell k is at least (k - 1) cells away along some axis.
            let lower = (k - 1).max(0) as f64 * self.cell_m;
            if lower * lower > max2 {
                break;
            }
            let mut f = |id: u32, p: &Point3<f64>| {
                let d2 = (p - query).norm_squared();
                if d2 <= max2 && best.is_none_or(|(_, b)| d2 < b) {
                    best = Some((id, d2));
                }
            };
            self.visit_shell(q, k, &mut f);
            if let Some((_, b)) = best {
                let reach = k as f64 * self.cell_m;
                if b <= reach * reach {
                    break;
                }
            }
        }
        best.map(|(id, d2)| (id as usize, d2))
    }

    /// Calls `f(index, point)` for every cell of the shell at Chebyshev distance `k`
    /// around cell `q`, clipped to the grid.
    fn visit_shell(&self, q: [i64; 3], k: i64, f: &mut impl FnMut(u32, &Point3<f64>)) {
        let lo = |a: usize| (q[a] - k).max(0);
        let hi = |a: usize| (q[a] + k).min(self.dims[a] as i64 - 1);
        for z in lo(2)..=hi(2) {
            let z_edge = (z - q[2]).abs() == k;
            for y in lo(1)..=hi(1) {
                let y_edge = z_edge || (y - q[1]).abs() == k;
                if y_edge {
                    for x in lo(0)..=hi(0) {
                        self.visit_cell([x, y, z], f);
                    }
                } else {
                    // Inside the shell's faces in z and y: only its two x faces.
                    self.visit_cell([q[0] - k, y, z], f);
                    self.visit_cell([q[0] + k, y, z], f);
                }
            }
        }
    }

    /// Calls `f(index, point)` for every point within `radius_m` of `query`.
    pub(crate) fn for_each_within(
        &self,
        query: &Point3<f64>,
        radius_m: f64,
        mut f: impl FnMut(usize, &Point3<f64>),
    ) {
        let r2 = radius_m * radius_m;
        let lo = [0, 1, 2].map(|a| self.coord(&(query - nalgebra::Vector3::repeat(radius_m)), a));
        let hi = [0, 1, 2].map(|a| self.coord(&(query + nalgebra::Vector3::repeat(radius_m)), a));
        let lo = [0, 1, 2].map(|a| lo[a].max(0));
        let hi = [0, 1, 2].map(|a| hi[a].min(self.dims[a] as i64 - 1));
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    self.visit_cell([x, y, z], &mut |id, p| {
                        if (p - query).norm_squared() <= r2 {
                            f(id as usize, p);
                        }
                    });
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lattice() -> Vec<Point3<f64>> {
        // A pseudo-random cloud (a fixed LCG, no dependency).
        let mut s: u64 = 12345;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        (0..3000)
            .map(|_| Point3::new(next(), next() * 0.8, next() * 0.3))
            .collect()
    }

    #[test]
    fn nearest_matches_brute_force_inside_and_outside_the_grid() {
        let points = lattice();
        let grid = PointGrid::build(&points, 0.02);
        let queries = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.31, -0.2, 0.1),
            Point3::new(0.9, 0.9, 0.5),
            Point3::new(-0.55, 0.0, -0.2),
        ];
        for q in queries {
            let brute = points
                .iter()
                .enumerate()
                .map(|(i, p)| (i, (p - q).norm_squared()))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            let got = grid.nearest(&q, 10.0).unwrap();
            assert_eq!(got.0, brute.0, "query {q}");
            // Gated: nothing within a hair of the nearest distance's square root.
            assert!(grid.nearest(&q, brute.1.sqrt() * 0.999).is_none());
        }
    }

    #[test]
    fn radius_query_finds_exactly_the_points_within() {
        let points = lattice();
        let grid = PointGrid::build(&points, 0.03);
        let q = Point3::new(0.05, 0.1, 0.0);
        let mut got = Vec::new();
        grid.for_each_within(&q, 0.07, |i, _| got.push(i));
        got.sort_unstable();
        let want: Vec<usize> = (0..points.len())
            .filter(|&i| (points[i] - q).norm() <= 0.07)
            .collect();
        assert_eq!(got, want);
    }

    #[test]
    fn far_outlier_coarsens_the_grid_but_answers_stay_right() {
        let mut points = lattice();
        points.push(Point3::new(1e4, -1e4, 1e4));
        let grid = PointGrid::build(&points, 0.01);
        let q = Point3::new(0.0, 0.0, 0.0);
        let brute = points
            .iter()
            .enumerate()
            .map(|(i, p)| (i, (p - q).norm_squared()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert_eq!(grid.nearest(&q, 1.0).map(|x| x.0), Some(brute.0));
        assert!(PointGrid::build(&[], 0.01).nearest(&q, 1.0).is_none());
    }
}
