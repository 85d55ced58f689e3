//! The live cloud made ready for fitting: invalid points dropped, a spatial grid built,
//! and local planes estimated on demand (only for the points the model matches, cached
//! for the frame).

use nalgebra::Point3;

use super::FitError;
use super::grid::PointGrid;
use super::normals::{LocalPlane, fit_plane};

/// Coordinates beyond this (metres) are not a point of a cloud around a bed: rejected
/// like NaN.
const MAX_ABS_COORD_M: f64 = 1.0e3;

/// How the cloud is prepared.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CloudOptions {
    /// Grid cell edge, metres (about twice the voxel size works well).
    pub cell_m: f64,
    /// Neighbourhood radius for local planes, metres.
    pub normal_radius_m: f64,
    /// Fewest neighbours (the point included) a local plane needs.
    pub min_neighbours: usize,
    /// Fewest valid points a cloud needs to be fitted.
    pub min_points: usize,
}

impl Default for CloudOptions {
    /// For the 10 mm voxel stream: 20 mm cells, planes over a 22 mm radius (about a dozen
    /// neighbours on a surface), at least 300 points.
    fn default() -> Self {
        CloudOptions {
            cell_m: 0.02,
            normal_radius_m: 0.022,
            min_neighbours: 6,
            min_points: 300,
        }
    }
}

/// A cloud ready for correspondence search, robot base frame, metres.
#[derive(Debug, Clone)]
pub struct PreparedCloud {
    points: Vec<Point3<f64>>,
    rejected: usize,
    grid: PointGrid,
    /// Local planes computed so far this frame (`None` inside: tried, no plane).
    planes: Vec<Option<Option<LocalPlane>>>,
    options: CloudOptions,
    scratch: Vec<Point3<f64>>,
}

impl PreparedCloud {
    /// Drops non-finite and absurd points and indexes the rest. Fails with
    /// [`FitError::TooFewPoints`] when fewer than `options.min_points` remain, and with
    /// [`FitError::InvalidOptions`] for a non-positive cell or radius.
    pub fn new(points_m: &[[f32; 3]], options: &CloudOptions) -> Result<PreparedCloud, FitError> {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !(positive(options.cell_m) && positive(options.normal_radius_m)) {
            return Err(FitError::InvalidOptions(
                "cloud cell and normal radius must be positive",
            ));
        }
        let points: Vec<Point3<f64>> = points_m
            .iter()
            .map(|p| Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
            .filter(|p| {
                p.coords
                    .iter()
                    .all(|c| c.is_finite() && c.abs() < MAX_ABS_COORD_M)
            })
            .take(u32::MAX as usize)
            .collect();
        let rejected = points_m.len() - points.len();
        if points.len() < options.min_points.max(3) {
            return Err(FitError::TooFewPoints {
                valid: points.len(),
                needed: options.min_points.max(3),
            });
        }
        let grid = PointGrid::build(&points, options.cell_m);
        Ok(PreparedCloud {
            planes: vec![None; points.len()],
            points,
            rejected,
            grid,
            options: *options,
            scratch: Vec::with_capacity(64),
        })
    }

    /// The valid points, robot base frame, metres.
    pub fn points(&self) -> &[Point3<f64>] {
        &self.points
    }

    /// How many input points were dropped (NaN, infinite or absurd coordinates).
    pub fn rejected(&self) -> usize {
        self.rejected
    }

    /// The nearest valid point to `query` within `max_dist_m`: its index and squared
    /// distance.
    pub fn nearest(&self, query: &Point3<f64>, max_dist_m: f64) -> Option<(usize, f64)> {
        self.grid.nearest(query, max_dist_m)
    }

    /// The local plane around point `index` (cached), `None` where the neighbourhood is too
    /// sparse or degenerate, or the index is out of range.
    pub fn plane(&mut self, index: usize) -> Option<LocalPlane> {
        if let Some(cached) = *self.planes.get(index)? {
            return cached;
        }
        let centre = self.points[index];
        self.scratch.clear();
        let scratch = &mut self.scratch;
        self.grid
            .for_each_within(&centre, self.options.normal_radius_m, |_, p| {
                scratch.push(*p)
            });
        let plane = if self.scratch.len() >= self.options.min_neighbours {
            fit_plane(&self.scratch)
        } else {
            None
        };
        self.planes[index] = Some(plane);
        plane
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_points_are_rejected_and_tiny_clouds_refused() {
        let mut pts: Vec<[f32; 3]> = (0..400)
            .map(|i| [(i % 20) as f32 * 0.01, (i / 20) as f32 * 0.01, 0.2])
            .collect();
        pts.push([f32::NAN, 0.0, 0.0]);
        pts.push([0.0, f32::INFINITY, 0.0]);
        pts.push([1e9, 0.0, 0.0]);
        let mut cloud = PreparedCloud::new(&pts, &CloudOptions::default()).unwrap();
        assert_eq!(cloud.rejected(), 3);
        assert_eq!(cloud.points().len(), 400);
        let plane = cloud.plane(210).unwrap();
        assert!((plane.normal.z - 1.0).abs() < 1e-9);
        assert!(cloud.plane(10_000).is_none());
        let nan = vec![[f32::NAN; 3]; 1000];
        assert!(matches!(
            PreparedCloud::new(&nan, &CloudOptions::default()),
            Err(FitError::TooFewPoints { valid: 0, .. })
        ));
        assert!(matches!(
            PreparedCloud::new(&[], &CloudOptions::default()),
            Err(FitError::TooFewPoints { valid: 0, .. })
        ));
    }
}
