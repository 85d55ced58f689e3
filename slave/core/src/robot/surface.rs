//! The slave's own view of the patient surface: a height field over the bed, built from a
//! body mesh (or a camera scan) given in the `bed` frame, and the queries the 1 kHz
//! controller and the plan check make of it.
//!
//! - [`HeightField`]: a regular grid over the bed's xy plane holding, per cell, the highest
//!   body surface above the bed top (bed z, metres; `0.0` where there is only the bed).
//!   Queries ([`HeightField::height_m`], [`HeightField::normal`],
//!   [`HeightField::clearance_m`]) are O(1) and allocation-free.
//! - [`HeightField::dilated`]: the same surface grown by a probe radius (a max filter over a
//!   disc), so the clearance of a probe of that radius is one lookup.
//! - [`SurfaceView`]: a height field placed relative to the robot (`robot_base_from_bed`),
//!   queried with points in the `robot_base` frame.
//!
//! Grid convention: cell `(i, j)` covers `x in [x0 + i c, x0 + (i + 1) c)` and
//! `y in [y0 + j c, y0 + (j + 1) c)` where `(x0, y0)` is [`HeightField::origin_m`] and `c` is
//! [`HeightField::cell_m`]; its value belongs to the cell centre, and queries interpolate
//! bilinearly between cell centres, with `0.0` (the bed) beyond the grid.

use nalgebra::{Isometry3, Point2, Point3, Vector3};
use thiserror::Error;

/// The largest grid [`HeightField`] accepts, in cells (16 Mi cells, 64 MiB of heights:
/// a 2 m x 1 m bed at 0.5 mm).
pub const MAX_CELLS: usize = 1 << 24;

/// Largest vertex coordinate magnitude [`HeightField::from_triangles`] accepts, metres.
pub const MAX_COORDINATE_M: f64 = 1e6;

/// Triangles whose unit normal has a smaller |z| than this (steeper than 60 degrees) also
/// raise the cells their vertices lie in to the vertices' heights.
const STEEP_NORMAL_Z: f64 = 0.5;

/// Slack on barycentric coordinates when deciding whether a cell centre lies in a triangle,
/// so centres on a shared edge are never missed by both triangles.
const BARYCENTRIC_SLACK: f64 = 1e-9;

/// Why a height field or a surface view could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SurfaceError {
    /// The cell size is zero, negative or not finite.
    #[error("cell size must be positive and finite, got {0} m")]
    InvalidCellSize(f64),
    /// The margin is negative or not finite.
    #[error("margin must be non-negative and finite, got {0} m")]
    InvalidMargin(f64),
    /// A radius (probe or dilation) is negative or not finite.
    #[error("radius must be non-negative and finite, got {0} m")]
    InvalidRadius(f64),
    /// A vertex has a NaN or infinite coordinate, or one beyond [`MAX_COORDINATE_M`].
    #[error("vertex {index} has a coordinate that is not finite or beyond 1e6 m")]
    InvalidVertex {
        /// Index of the vertex.
        index: usize,
    },
    /// A triangle refers to a vertex that does not exist.
    #[error("triangle {triangle} refers to vertex {index}, but there are {count} vertices")]
    IndexOutOfRange {
        /// Index of the triangle.
        triangle: usize,
        /// The vertex index it names.
        index: u32,
        /// How many vertices there are.
        count: usize,
    },
    /// There are no triangles to rasterise.
    #[error("no triangles to rasterise")]
    NoTriangles,
    /// The grid would have more than [`MAX_CELLS`] cells (or none).
    #[error("a grid of {nx} x {ny} cells is empty or exceeds the limit of {MAX_CELLS} cells")]
    GridTooLarge {
        /// Cells along x.
        nx: usize,
        /// Cells along y.
        ny: usize,
    },
    /// The height values do not match the grid size.
    #[error("{got} height values for a grid of {expected} cells")]
    SizeMismatch {
        /// `nx * ny`.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// A height value is NaN or infinite.
    #[error("height at cell ({i}, {j}) is not finite")]
    NonFiniteHeight {
        /// Cell column.
        i: usize,
        /// Cell row.
        j: usize,
    },
    /// The grid origin is not finite.
    #[error("grid origin is not finite")]
    NonFiniteOrigin,
    /// The `robot_base_from_bed` transform has a NaN or infinite component.
    #[error("robot_base_from_bed is not finite")]
    NonFiniteTransform,
}

/// The highest body surface above each cell of a regular grid over the bed (bed frame).
#[derive(Debug, Clone, PartialEq)]
pub struct HeightField {
    origin_m: Point2<f64>,
    cell_m: f64,
    nx: usize,
    ny: usize,
    /// Row-major: cell `(i, j)` is at `j * nx + i`. Bed z, metres.
    heights_m: Vec<f32>,
}

impl HeightField {
    /// A height field from explicit values: `origin_m` is the bed-frame `(x, y)` of the
    /// grid's lower corner (cell `(0, 0)`'s corner), `cell_m` the square cell's side,
    /// `heights_m` row-major (`j * nx + i`), bed z in metres.
    pub fn new(
        origin_m: Point2<f64>,
        cell_m: f64,
        nx: usize,
        ny: usize,
        heights_m: Vec<f32>,
    ) -> Result<HeightField, SurfaceError> {
        check_cell(cell_m)?;
        if !(origin_m.x.is_finite() && origin_m.y.is_finite()) {
            return Err(SurfaceError::NonFiniteOrigin);
        }
        let expected = grid_cells(nx, ny)?;
        if heights_m.len() != expected {
            return Err(SurfaceError::SizeMismatch {
                expected,
                got: heights_m.len(),
            });
        }
        if let Some(k) = heights_m.iter().position(|h| !h.is_finite()) {
            return Err(SurfaceError::NonFiniteHeight {
                i: k % nx,
                j: k / nx,
            });
        }
        Ok(HeightField {
            origin_m,
            cell_m,
            nx,
            ny,
            heights_m,
        })
    }

    /// Rasterises a triangle mesh given in the bed frame (metres): each cell holds the
    /// highest point of the mesh above its centre (barycentric interpolation of the
    /// triangles covering it), or `0.0` (the bed) where none does. The grid covers the
    /// bounding box of the vertices the triangles use, plus `margin_m` on every side.
    ///
    /// To stay conservative where triangles are steep (sides of the body, seen nearly
    /// edge-on from above, which may cover no cell centre), a triangle steeper than 60
    /// degrees also raises the cells its vertices lie in to the vertices' heights, so the
    /// field is not lower than such walls; there a cell can sit up to half a cell's run of
    /// the slope above the true surface. Gentler triangles are sampled exactly at the cell
    /// centres.
    pub fn from_triangles(
        vertices_m: &[Point3<f64>],
        triangles: &[[u32; 3]],
        cell_m: f64,
        margin_m: f64,
    ) -> Result<HeightField, SurfaceError> {
        check_cell(cell_m)?;
        if !(margin_m.is_finite() && margin_m >= 0.0) {
            return Err(SurfaceError::InvalidMargin(margin_m));
        }
        if let Some(index) = vertices_m
            .iter()
            .position(|v| !v.iter().all(|c| c.abs() <= MAX_COORDINATE_M))
        {
            return Err(SurfaceError::InvalidVertex { index });
        }
        if triangles.is_empty() {
            return Err(SurfaceError::NoTriangles);
        }
        let count = vertices_m.len();
        let (mut lo, mut hi) = (
            Point2::new(f64::INFINITY, f64::INFINITY),
            Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for (triangle, tri) in triangles.iter().enumerate() {
            for &index in tri {
                let Some(v) = vertices_m.get(index as usize) else {
                    return Err(SurfaceError::IndexOutOfRange {
                        triangle,
                        index,
                        count,
                    });
                };
                lo = Point2::new(lo.x.min(v.x), lo.y.min(v.y));
                hi = Point2::new(hi.x.max(v.x), hi.y.max(v.y));
            }
        }
        let origin_m = Point2::new(lo.x - margin_m, lo.y - margin_m);
        let nx = cells_along(hi.x - lo.x + 2.0 * margin_m, cell_m)?;
        let ny = cells_along(hi.y - lo.y + 2.0 * margin_m, cell_m)?;
        let cells = grid_cells(nx, ny)?;
        let mut field = HeightField {
            origin_m,
            cell_m,
            nx,
            ny,
            heights_m: vec![0.0; cells],
        };
        for tri in triangles {
            let [a, b, c] = tri.map(|k| vertices_m[k as usize]);
            field.rasterise(&a, &b, &c);
        }
        Ok(field)
    }

    fn rasterise(&mut self, a: &Point3<f64>, b: &Point3<f64>, c: &Point3<f64>) {
        let det = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
        let area2 = (b - a).cross(&(c - a)).norm();
        if det.abs() < STEEP_NORMAL_Z * area2 {
            for v in [a, b, c] {
                if let Some(k) = self.cell_index_containing(v.x, v.y) {
                    raise(&mut self.heights_m[k], v.z);
                }
            }
        }
        if det.abs() <= f64::EPSILON * self.cell_m * self.cell_m {
            return; // seen edge-on from above: its vertices were splatted
        }
        let Some((i_lo, i_hi)) = self.centre_range(
            a.x.min(b.x).min(c.x),
            a.x.max(b.x).max(c.x),
            self.origin_m.x,
            self.nx,
        ) else {
            return;
        };
        let Some((j_lo, j_hi)) = self.centre_range(
            a.y.min(b.y).min(c.y),
            a.y.max(b.y).max(c.y),
            self.origin_m.y,
            self.ny,
        ) else {
            return;
        };
        for j in j_lo..=j_hi {
            let py = self.origin_m.y + (j as f64 + 0.5) * self.cell_m;
            for i in i_lo..=i_hi {
                let px = self.origin_m.x + (i as f64 + 0.5) * self.cell_m;
                let wa = ((b.x - px) * (c.y - py) - (c.x - px) * (b.y - py)) / det;
                let wb = ((c.x - px) * (a.y - py) - (a.x - px) * (c.y - py)) / det;
                let wc = 1.0 - wa - wb;
                if wa >= -BARYCENTRIC_SLACK && wb >= -BARYCENTRIC_SLACK && wc >= -BARYCENTRIC_SLACK
                {
                    let z = wa * a.z + wb * b.z + wc * c.z;
                    raise(&mut self.heights_m[j * self.nx + i], z);
                }
            }
        }
    }

    /// Indices of the cell centres within `[lo, hi]` along one axis, clamped to the grid.
    fn centre_range(&self, lo: f64, hi: f64, origin: f64, n: usize) -> Option<(usize, usize)> {
        let first = ((lo - origin) / self.cell_m - 0.5).ceil().max(0.0);
        let last = ((hi - origin) / self.cell_m - 0.5)
            .floor()
            .min(n as f64 - 1.0);
        (first <= last).then_some((first as usize, last as usize))
    }

    fn cell_index_containing(&self, x: f64, y: f64) -> Option<usize> {
        let u = ((x - self.origin_m.x) / self.cell_m).floor();
        let v = ((y - self.origin_m.y) / self.cell_m).floor();
        let inside = u >= 0.0 && v >= 0.0 && u < self.nx as f64 && v < self.ny as f64;
        inside.then(|| v as usize * self.nx + u as usize)
    }

    /// The bed-frame `(x, y)` of the grid's lower corner, metres.
    pub fn origin_m(&self) -> Point2<f64> {
        self.origin_m
    }

    /// The side of a (square) cell, metres.
    pub fn cell_m(&self) -> f64 {
        self.cell_m
    }

    /// Cells along the bed's x axis.
    pub fn nx(&self) -> usize {
        self.nx
    }

    /// Cells along the bed's y axis.
    pub fn ny(&self) -> usize {
        self.ny
    }

    /// All heights, row-major (`j * nx + i`), bed z in metres.
    pub fn heights_m(&self) -> &[f32] {
        &self.heights_m
    }

    /// The height stored for cell `(i, j)`, metres; `None` outside the grid.
    pub fn cell_height_m(&self, i: usize, j: usize) -> Option<f64> {
        if i < self.nx && j < self.ny {
            Some(f64::from(self.heights_m[j * self.nx + i]))
        } else {
            None
        }
    }

    /// The bed-frame `(x, y)` of cell `(i, j)`'s centre, metres.
    pub fn cell_centre_m(&self, i: usize, j: usize) -> Point2<f64> {
        Point2::new(
            self.origin_m.x + (i as f64 + 0.5) * self.cell_m,
            self.origin_m.y + (j as f64 + 0.5) * self.cell_m,
        )
    }

    /// The bed-frame `(x, y)` of the grid's upper corner, metres.
    pub fn far_corner_m(&self) -> Point2<f64> {
        Point2::new(
            self.origin_m.x + self.nx as f64 * self.cell_m,
            self.origin_m.y + self.ny as f64 * self.cell_m,
        )
    }

    /// Whether bed-frame `(x_m, y_m)` lies over the grid.
    pub fn contains(&self, x_m: f64, y_m: f64) -> bool {
        let far = self.far_corner_m();
        x_m >= self.origin_m.x && y_m >= self.origin_m.y && x_m < far.x && y_m < far.y
    }

    /// The highest stored height, metres (`0.0` for a bare bed).
    pub fn max_height_m(&self) -> f64 {
        f64::from(self.heights_m.iter().copied().fold(0.0_f32, f32::max))
    }

    /// The surface height above bed-frame `(x_m, y_m)`, metres: bilinear between cell
    /// centres, `0.0` (the bed) beyond the grid; NaN if either coordinate is NaN.
    pub fn height_m(&self, x_m: f64, y_m: f64) -> f64 {
        if x_m.is_nan() || y_m.is_nan() {
            return f64::NAN;
        }
        let u = (x_m - self.origin_m.x) / self.cell_m - 0.5;
        let v = (y_m - self.origin_m.y) / self.cell_m - 0.5;
        if !(u > -1.0 && v > -1.0 && u < self.nx as f64 && v < self.ny as f64) {
            return 0.0;
        }
        let (fu, fv) = (u.floor(), v.floor());
        let (tu, tv) = (u - fu, v - fv);
        // fu, fv are in [-1, n - 1]; samples beyond the grid read as the bed.
        let (i, j) = (fu as isize, fv as isize);
        let h00 = self.sample(i, j);
        let h10 = self.sample(i + 1, j);
        let h01 = self.sample(i, j + 1);
        let h11 = self.sample(i + 1, j + 1);
        let bottom = h00 + (h10 - h00) * tu;
        let top = h01 + (h11 - h01) * tu;
        bottom + (top - bottom) * tv
    }

    /// Cell `(i, j)`'s height, `0.0` outside the grid.
    fn sample(&self, i: isize, j: isize) -> f64 {
        if i < 0 || j < 0 {
            return 0.0;
        }
        let (i, j) = (i as usize, j as usize);
        if i >= self.nx || j >= self.ny {
            return 0.0;
        }
        f64::from(self.heights_m[j * self.nx + i])
    }

    /// The upward unit normal of the surface above bed-frame `(x_m, y_m)`, from central
    /// differences one cell either side; `+z` where that is degenerate (or for NaN input).
    pub fn normal(&self, x_m: f64, y_m: f64) -> Vector3<f64> {
        let c = self.cell_m;
        let dh_dx = (self.height_m(x_m + c, y_m) - self.height_m(x_m - c, y_m)) / (2.0 * c);
        let dh_dy = (self.height_m(x_m, y_m + c) - self.height_m(x_m, y_m - c)) / (2.0 * c);
        Vector3::new(-dh_dx, -dh_dy, 1.0)
            .try_normalize(f64::EPSILON)
            .filter(|n| n.iter().all(|c| c.is_finite()))
            .unwrap_or_else(Vector3::z)
    }

    /// How far a bed-frame point is above the surface (its z minus the surface height
    /// below it), metres; negative inside the body, NaN for a NaN point.
    pub fn clearance_m(&self, point_in_bed: &Point3<f64>) -> f64 {
        point_in_bed.z - self.height_m(point_in_bed.x, point_in_bed.y)
    }

    /// The surface grown by `radius_m`: a max filter over a disc, so that
    /// `dilated.height_m(x, y)` is the highest this field's surface rises within
    /// `radius_m` of `(x, y)`, and a probe of that radius clears the body when
    /// `dilated.clearance_m(tip) > 0`.
    ///
    /// Conservative, never lower than the exact disc maximum of the interpolated surface:
    /// each cell takes the maximum over all cell centres within `radius_m + 2 sqrt(2)`
    /// cells of its centre (the extra reach covers bilinear interpolation both in this
    /// field and in the result). The grid grows by that reach (rounded down to whole
    /// cells) on every side, values are never below `0.0` (the bed), and `radius_m == 0`
    /// returns the field unchanged. Cost is about `3 r / c` operations per cell (rows of
    /// the disc as running maxima): about 25 ms for a whole body at 2 mm cells and a 20 mm
    /// radius in an optimised build.
    pub fn dilated(&self, radius_m: f64) -> Result<HeightField, SurfaceError> {
        if !(radius_m.is_finite() && radius_m >= 0.0) {
            return Err(SurfaceError::InvalidRadius(radius_m));
        }
        if radius_m == 0.0 {
            return Ok(self.clone());
        }
        let reach_cells = radius_m / self.cell_m + 2.0 * std::f64::consts::SQRT_2;
        if reach_cells > MAX_CELLS as f64 {
            return Err(SurfaceError::GridTooLarge {
                nx: usize::MAX,
                ny: usize::MAX,
            });
        }
        let k = reach_cells.floor() as usize;
        let (nxo, nyo) = (self.nx + 2 * k, self.ny + 2 * k);
        let cells = grid_cells(nxo, nyo)?;
        // Half-width of the disc's row at each row offset.
        let reach2 = reach_cells * reach_cells;
        let half_width: Vec<usize> = (0..=k)
            .map(|d| (reach2 - (d * d) as f64).max(0.0).sqrt().floor() as usize)
            .collect();
        let mut out = vec![0.0_f32; cells];
        // running[w] = max of the padded row over [io - w, io + w], for w = 0..=k.
        let mut running = vec![0.0_f32; (k + 1) * nxo];
        for j in 0..self.ny {
            let row = &self.heights_m[j * self.nx..(j + 1) * self.nx];
            let padded = &mut running[..nxo];
            padded.fill(0.0);
            padded[k..k + self.nx].copy_from_slice(row);
            for w in 1..=k {
                let (done, todo) = running.split_at_mut(w * nxo);
                let padded = &done[..nxo];
                let previous = &done[(w - 1) * nxo..];
                for (io, m) in todo[..nxo].iter_mut().enumerate() {
                    let mut v = previous[io];
                    if io >= w {
                        v = v.max(padded[io - w]);
                    }
                    if io + w < nxo {
                        v = v.max(padded[io + w]);
                    }
                    *m = v;
                }
            }
            // Input row j reaches output rows j .. j + 2k (output row jo holds input row
            // jo - k), through the disc's row at offset d = |jo - k - j|.
            for (d, &w) in half_width.iter().enumerate() {
                let source = &running[w * nxo..(w + 1) * nxo];
                let rows = if d == 0 {
                    [Some(j + k), None]
                } else {
                    [Some(j + k + d), (j + k).checked_sub(d)]
                };
                for jo in rows.into_iter().flatten() {
                    let dest = &mut out[jo * nxo..(jo + 1) * nxo];
                    for (o, s) in dest.iter_mut().zip(source) {
                        *o = o.max(*s);
                    }
                }
            }
        }
        Ok(HeightField {
            origin_m: Point2::new(
                self.origin_m.x - k as f64 * self.cell_m,
                self.origin_m.y - k as f64 * self.cell_m,
            ),
            cell_m: self.cell_m,
            nx: nxo,
            ny: nyo,
            heights_m: out,
        })
    }

    /// A field on the same grid with each cell's height replaced by
    /// `f(x_m, y_m, height_m)` at its centre (for example the skin's breathing
    /// displacement added on). Results below `0.0` are clamped to the bed; a NaN or
    /// infinite result is an error.
    pub fn map_heights(
        &self,
        f: impl Fn(f64, f64, f64) -> f64,
    ) -> Result<HeightField, SurfaceError> {
        let mut heights_m = Vec::with_capacity(self.heights_m.len());
        for j in 0..self.ny {
            for i in 0..self.nx {
                let centre = self.cell_centre_m(i, j);
                let h = f(
                    centre.x,
                    centre.y,
                    f64::from(self.heights_m[j * self.nx + i]),
                );
                // Finite in f64, and still finite once stored as f32.
                let stored = h.max(0.0) as f32;
                if !(h.is_finite() && stored.is_finite()) {
                    return Err(SurfaceError::NonFiniteHeight { i, j });
                }
                heights_m.push(stored);
            }
        }
        Ok(HeightField {
            heights_m,
            ..self.clone_shape()
        })
    }

    fn clone_shape(&self) -> HeightField {
        HeightField {
            origin_m: self.origin_m,
            cell_m: self.cell_m,
            nx: self.nx,
            ny: self.ny,
            heights_m: Vec::new(),
        }
    }
}

fn raise(cell: &mut f32, z: f64) {
    let z = z as f32;
    if z > *cell {
        *cell = z;
    }
}

fn check_cell(cell_m: f64) -> Result<(), SurfaceError> {
    if cell_m.is_finite() && cell_m > 0.0 {
        Ok(())
    } else {
        Err(SurfaceError::InvalidCellSize(cell_m))
    }
}

/// Cells needed to cover `length_m` (at least one).
fn cells_along(length_m: f64, cell_m: f64) -> Result<usize, SurfaceError> {
    // The small allowance keeps an exact multiple of the cell from rounding up a cell.
    let n = (length_m / cell_m * (1.0 - 1e-12)).ceil().max(1.0);
    if n.is_finite() && n <= MAX_CELLS as f64 {
        Ok(n as usize)
    } else {
        Err(SurfaceError::GridTooLarge {
            nx: usize::MAX,
            ny: usize::MAX,
        })
    }
}

fn grid_cells(nx: usize, ny: usize) -> Result<usize, SurfaceError> {
    match nx.checked_mul(ny) {
        Some(n) if n > 0 && n <= MAX_CELLS => Ok(n),
        _ => Err(SurfaceError::GridTooLarge { nx, ny }),
    }
}

/// The slave's view of the patient surface placed relative to the robot: a height field in
/// the bed frame, where the bed is (`robot_base_from_bed`), and the probe's radius for
/// clearance checks (the field dilated by it is kept alongside).
#[derive(Debug, Clone)]
pub struct SurfaceView {
    robot_base_from_bed: Isometry3<f64>,
    bed_from_robot_base: Isometry3<f64>,
    heights: HeightField,
    probe_radius_m: f64,
    dilated: HeightField,
}

impl SurfaceView {
    /// A view of `heights` (bed frame) with the bed at `robot_base_from_bed`, for a probe
    /// of radius `probe_radius_m` (its face's half-width, metres). Builds the dilated field
    /// once, here.
    pub fn new(
        robot_base_from_bed: Isometry3<f64>,
        heights: HeightField,
        probe_radius_m: f64,
    ) -> Result<SurfaceView, SurfaceError> {
        let finite = robot_base_from_bed
            .translation
            .vector
            .iter()
            .chain(robot_base_from_bed.rotation.coords.iter())
            .all(|c| c.is_finite());
        if !finite {
            return Err(SurfaceError::NonFiniteTransform);
        }
        let dilated = heights.dilated(probe_radius_m)?;
        Ok(SurfaceView {
            robot_base_from_bed,
            bed_from_robot_base: robot_base_from_bed.inverse(),
            heights,
            probe_radius_m,
            dilated,
        })
    }

    /// Where the bed is relative to the robot's base.
    pub fn robot_base_from_bed(&self) -> &Isometry3<f64> {
        &self.robot_base_from_bed
    }

    /// The surface itself (bed frame).
    pub fn heights(&self) -> &HeightField {
        &self.heights
    }

    /// The surface grown by the probe radius (bed frame), which clearances use.
    pub fn dilated_heights(&self) -> &HeightField {
        &self.dilated
    }

    /// The probe radius the clearances allow for, metres.
    pub fn probe_radius_m(&self) -> f64 {
        self.probe_radius_m
    }

    /// How far the probe clears the patient with its tip at `point_in_robot_base`, metres:
    /// the tip's height above the bed minus the highest surface within the probe radius
    /// of it (the probe taken as a flat-bottomed cylinder along bed z). Negative when the
    /// probe would be in the body; NaN for a NaN point (treat a non-finite clearance as a
    /// violation). O(1), no allocation.
    pub fn clearance_m(&self, point_in_robot_base: &Point3<f64>) -> f64 {
        let p = self.bed_from_robot_base * point_in_robot_base;
        self.dilated.clearance_m(&p)
    }

    /// The patient surface straight above or below `point_in_robot_base` (along bed z) and
    /// its outward unit normal, both in the robot base frame; `None` where the view has no
    /// patient (beyond the grid, or bare bed). O(1), no allocation.
    pub fn surface_point_below(
        &self,
        point_in_robot_base: &Point3<f64>,
    ) -> Option<(Point3<f64>, Vector3<f64>)> {
        let p = self.bed_from_robot_base * point_in_robot_base;
        if !self.heights.contains(p.x, p.y) {
            return None;
        }
        let h = self.heights.height_m(p.x, p.y);
        if h <= 0.0 {
            return None;
        }
        let surface_in_bed = Point3::new(p.x, p.y, h);
        let normal_in_bed = self.heights.normal(p.x, p.y);
        Some((
            self.robot_base_from_bed * surface_in_bed,
            self.robot_base_from_bed * normal_in_bed,
        ))
    }
}

#[cfg(test)]
mod tests;
