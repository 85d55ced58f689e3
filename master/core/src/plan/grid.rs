//! A uniform grid over axis-aligned boxes: the spatial index behind the clearance oracle
//! and the live-cloud neighbourhood queries. Items (triangles, points) are binned into
//! every cell their bounding box touches; the cells are stored compactly (one offset per
//! cell into one item list), so a query touches only the cells near it.

use nalgebra::Point3;

/// Most cells a grid allocates; a coarser cell is chosen above this (bounds memory on
/// hostile inputs: a cloud with one point a kilometre away).
const MAX_CELLS: usize = 1 << 21;

/// A uniform grid of cells of side `cell_m` over the items' bounding box, robot base frame.
#[derive(Debug, Clone)]
pub(crate) struct Grid {
    origin_m: Point3<f64>,
    cell_m: f64,
    dims: [usize; 3],
    /// `cell_start[c]..cell_start[c + 1]` indexes `items` for cell `c`.
    cell_start: Vec<u32>,
    items: Vec<u32>,
    /// Per cell, the Chebyshev distance in cells to the nearest non-empty cell (0 for a
    /// non-empty cell), capped at 255: no item lies in a nearer ring.
    empty_rings: Vec<u8>,
}

impl Grid {
    /// Bins the items whose bounds `bounds(i) = (min, max)` are given, `count` items, in
    /// cells of at least `cell_m` (finite, positive; larger if the box would need more
    /// than [`MAX_CELLS`] cells). Items with a non-finite bound are left out. `None` when
    /// no item is left.
    pub(crate) fn build(
        count: usize,
        cell_m: f64,
        bounds: impl Fn(usize) -> (Point3<f64>, Point3<f64>),
    ) -> Option<Grid> {
        if !(cell_m.is_finite() && cell_m > 0.0) {
            return None;
        }
        let finite = |p: &Point3<f64>| p.coords.iter().all(|v| v.is_finite());
        let mut lo = Point3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut hi = Point3::new(f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        let mut any = false;
        for i in 0..count {
            let (a, b) = bounds(i);
            if finite(&a) && finite(&b) {
                lo = lo.inf(&a);
                hi = hi.sup(&b);
                any = true;
            }
        }
        if !any {
            return None;
        }
        let extent = hi - lo;
        let mut cell = cell_m;
        let dims = loop {
            let d = [0, 1, 2].map(|k| ((extent[k] / cell).floor() as usize).saturating_add(1));
            let total = d[0].saturating_mul(d[1]).saturating_mul(d[2]);
            if total <= MAX_CELLS {
                break d;
            }
            cell *= 2.0;
        };
        let mut grid = Grid {
            origin_m: lo,
            cell_m: cell,
            dims,
            cell_start: Vec::new(),
            items: Vec::new(),
            empty_rings: Vec::new(),
        };
        let n_cells = dims[0] * dims[1] * dims[2];
        let mut counts = vec![0u32; n_cells + 1];
        let mut ranges = Vec::with_capacity(count);
        for i in 0..count {
            let (a, b) = bounds(i);
            if !(finite(&a) && finite(&b)) {
                ranges.push(None);
                continue;
            }
            let (ca, cb) = (grid.cell_of(&a), grid.cell_of(&b));
            ranges.push(Some((ca, cb)));
            grid.for_cells(ca, cb, |c| counts[c] += 1);
        }
        let mut start = vec![0u32; n_cells + 1];
        for c in 0..n_cells {
            start[c + 1] = start[c] + counts[c];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; start[n_cells] as usize];
        for (i, range) in ranges.iter().enumerate() {
            if let Some((ca, cb)) = range {
                grid.for_cells(*ca, *cb, |c| {
                    items[fill[c] as usize] = i as u32;
                    fill[c] += 1;
                });
            }
        }
        grid.empty_rings = chebyshev_rings(&start, dims);
        grid.cell_start = start;
        grid.items = items;
        Some(grid)
    }

    /// The cell side actually used, metres.
    pub(crate) fn cell_m(&self) -> f64 {
        self.cell_m
    }

    /// The (clamped) cell holding `p`.
    fn cell_of(&self, p: &Point3<f64>) -> [usize; 3] {
        [0, 1, 2].map(|k| {
            let f = ((p[k] - self.origin_m[k]) / self.cell_m).floor();
            if f.is_nan() || f < 0.0 {
                0
            } else {
                (f as usize).min(self.dims[k] - 1)
            }
        })
    }

    /// The cell index of `p`, unclamped (may lie outside the grid).
    fn cell_unclamped(&self, p: &Point3<f64>) -> [i64; 3] {
        [0, 1, 2].map(|k| {
            let f = ((p[k] - self.origin_m[k]) / self.cell_m).floor();
            f.clamp(-1e9, 1e9) as i64
        })
    }

    fn for_cells(&self, a: [usize; 3], b: [usize; 3], mut f: impl FnMut(usize)) {
        for z in a[2]..=b[2] {
            for y in a[1]..=b[1] {
                for x in a[0]..=b[0] {
                    f((z * self.dims[1] + y) * self.dims[0] + x);
                }
            }
        }
    }

    fn cell_items(&self, c: usize) -> &[u32] {
        match (self.cell_start.get(c), self.cell_start.get(c + 1)) {
            (Some(&a), Some(&b)) => self.items.get(a as usize..b as usize).unwrap_or(&[]),
            _ => &[],
        }
    }

    /// Calls `f` with every item binned in a cell that touches the box of half-side
    /// `radius_m` around `p` (items may repeat).
    pub(crate) fn for_items_near(&self, p: &Point3<f64>, radius_m: f64, mut f: impl FnMut(u32)) {
        let r = nalgebra::Vector3::repeat(radius_m.max(0.0));
        let (lo, hi) = (self.cell_unclamped(&(p - r)), self.cell_unclamped(&(p + r)));
        let clip = |k: usize, v: i64| v.clamp(0, self.dims[k] as i64 - 1) as usize;
        if (0..3).any(|k| hi[k] < 0 || lo[k] >= self.dims[k] as i64) {
            return;
        }
        let a = [0, 1, 2].map(|k| clip(k, lo[k]));
        let b = [0, 1, 2].map(|k| clip(k, hi[k]));
        self.for_cells(a, b, |c| {
            for &i in self.cell_items(c) {
                f(i);
            }
        });
    }

    /// Nearest-item search by growing shells of cells around `p`: `distance(i)` is the
    /// distance from `p` to item `i`. Returns the least distance found, or `cap_m` if no
    /// item lies closer than `cap_m`.
    pub(crate) fn nearest(
        &self,
        p: &Point3<f64>,
        cap_m: f64,
        distance: impl Fn(u32) -> f64,
    ) -> f64 {
        let centre = self.cell_unclamped(p);
        let mut best = cap_m;
        // The first ring that reaches the grid at all.
        let gap = (0..3)
            .map(|k| {
                let d = self.dims[k] as i64;
                if centre[k] < 0 {
                    -centre[k]
                } else if centre[k] >= d {
                    centre[k] - d + 1
                } else {
                    0
                }
            })
            .max()
            .unwrap_or(0);
        let max_ring = (cap_m / self.cell_m).ceil() as i64 + 1;
        let dims = self.dims.map(|d| d as i64);
        // Rings nearer than the nearest non-empty cell hold nothing: start there. From a
        // point outside the grid, the nearest in-grid cell's count less the gap is a bound.
        let clamped = [0, 1, 2].map(|k| centre[k].clamp(0, dims[k] - 1) as usize);
        let index = (clamped[2] * self.dims[1] + clamped[1]) * self.dims[0] + clamped[0];
        let empty = i64::from(self.empty_rings.get(index).copied().unwrap_or(0));
        let first = gap.max(empty - gap);
        for ring in first..=max_ring.max(first) {
            // Every cell of ring `ring` lies at least (ring - 1) cells from p.
            if (ring - 1) as f64 * self.cell_m >= best {
                break;
            }
            let lo = [0, 1, 2].map(|k| (centre[k] - ring).max(0));
            let hi = [0, 1, 2].map(|k| (centre[k] + ring).min(dims[k] - 1));
            if (0..3).any(|k| lo[k] > hi[k]) {
                continue;
            }
            for z in lo[2]..=hi[2] {
                let z_face = (z - centre[2]).abs() == ring;
                for y in lo[1]..=hi[1] {
                    let y_face = (y - centre[1]).abs() == ring;
                    if z_face || y_face {
                        for x in lo[0]..=hi[0] {
                            best = self.scan_cell([x, y, z], best, &distance);
                        }
                    } else {
                        for x in [centre[0] - ring, centre[0] + ring] {
                            if x >= lo[0] && x <= hi[0] {
                                best = self.scan_cell([x, y, z], best, &distance);
                            }
                            if ring == 0 {
                                break;
                            }
                        }
                    }
                }
            }
            if best <= ring as f64 * self.cell_m {
                break;
            }
        }
        best
    }

    fn scan_cell(&self, cell: [i64; 3], best: f64, distance: &impl Fn(u32) -> f64) -> f64 {
        let c =
            (cell[2] as usize * self.dims[1] + cell[1] as usize) * self.dims[0] + cell[0] as usize;
        self.cell_items(c)
            .iter()
            .fold(best, |b, &i| b.min(distance(i)))
    }
}

/// Chebyshev distance (in cells) from each cell to the nearest non-empty one, by two
/// chamfer passes over the 26-neighbourhood (exact for the Chebyshev metric), capped at 255.
fn chebyshev_rings(cell_start: &[u32], dims: [usize; 3]) -> Vec<u8> {
    let n = dims[0] * dims[1] * dims[2];
    let mut d: Vec<u8> = (0..n)
        .map(|c| match (cell_start.get(c), cell_start.get(c + 1)) {
            (Some(a), Some(b)) if b > a => 0,
            _ => 255,
        })
        .collect();
    let index = |x: usize, y: usize, z: usize| (z * dims[1] + y) * dims[0] + x;
    let forward: Vec<(i64, i64, i64)> = (-1..=1)
        .flat_map(|dz| (-1..=1).flat_map(move |dy| (-1..=1).map(move |dx| (dx, dy, dz))))
        .filter(|&(dx, dy, dz)| (dz, dy, dx) < (0, 0, 0))
        .collect();
    let pass =
        |d: &mut Vec<u8>, offsets: &[(i64, i64, i64)], order: &mut dyn Iterator<Item = usize>| {
            for c in order {
                let x = c % dims[0];
                let y = (c / dims[0]) % dims[1];
                let z = c / (dims[0] * dims[1]);
                let mut best = d[c];
                for &(dx, dy, dz) in offsets {
                    let (nx, ny, nz) = (x as i64 + dx, y as i64 + dy, z as i64 + dz);
                    if nx < 0 || ny < 0 || nz < 0 {
                        continue;
                    }
                    let (nx, ny, nz) = (nx as usize, ny as usize, nz as usize);
                    if nx >= dims[0] || ny >= dims[1] || nz >= dims[2] {
                        continue;
                    }
                    best = best.min(d[index(nx, ny, nz)].saturating_add(1));
                }
                d[c] = best;
            }
        };
    pass(&mut d, &forward, &mut (0..n));
    let backward: Vec<(i64, i64, i64)> = forward.iter().map(|&(x, y, z)| (-x, -y, -z)).collect();
    pass(&mut d, &backward, &mut (0..n).rev());
    d
}
