//! Landing poses (Ma et al. II.B): the surface point under a target, the surface normal by
//! the patch method, and the probe pose on the skin with an entry pose above it.
//!
//! The live cloud is unorganised (voxel means, robot base frame), so the paper's
//! "deprojection of a pixel" becomes a *line probe*: the cloud points within a small
//! radius of a line through the query point along the current normal estimate, those of
//! the surface layer nearest the query point (within a thin band along the line)
//! averaged. The
//! patch: `P0` the surface point, `P1..P8` the line probes at the corners and edge
//! midpoints of a square of edge `L` centred on `P0` in the tangent plane, in ring order;
//! sub-plane `S_i` is `(P0, P_i, P_i+1)` with normal `(P_i − P0) × (P_i+1 − P0)`; the 8
//! unit sub-plane normals are summed and normalised (`V_avg`), and the probe's z axis is
//! `−V_avg` (eq. 2). The patch is re-laid in the tangent plane of the new normal and
//! measured again (`refinements` times), so a poor first guess does not skew it.
//!
//! The paper does not state `L`; the default 40 mm is the probe face's length, four voxels
//! of the 10 mm cloud, the scale at which the probe actually sits on the skin.
//!
//! **Hidden skin.** The arm hovering at the last target's entry pose hides part of the
//! patient from the cameras, often the next target's patch (the near-side lower BLUE
//! point after the upper ones). A cloud given the fitted surface
//! ([`SurfaceCloud::with_hidden_fill`]) takes a line probe that finds no cloud point from
//! that surface instead (where the line crosses the fitted mesh within the probe depth),
//! and the landing reports how many of its 9 patch points came from it
//! ([`Landing::hidden_points`]). The fitted surface is the statistical model the tracker
//! keeps on the visible skin, so it follows breathing there. Without it, a probe that
//! finds no point counts as missing, and the target point falls back to the nearest cloud
//! point within the search radius.

use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use teleecho_geometry::line_triangle;

use super::grid::Grid;
use super::orientation::{BodyFrame, ProbeOrientation, probe_rotation};
use super::refusal::PlanRefusal;

/// Fewest usable sub-planes (of 8) for a normal.
const MIN_SUB_PLANES: usize = 5;

/// The live point cloud indexed for neighbourhood queries, robot base frame, metres;
/// optionally with the fitted surface that fills what the cameras do not see.
#[derive(Debug, Clone)]
pub struct SurfaceCloud {
    points_m: Vec<Point3<f64>>,
    grid: Option<Grid>,
    fill: Option<FittedSurface>,
}

/// A triangle mesh (the fitted torso, robot base frame, metres) line probes fall back to.
#[derive(Debug, Clone)]
struct FittedSurface {
    vertices_m: Vec<Point3<f64>>,
    triangles: Vec<[u32; 3]>,
}

impl FittedSurface {
    /// Where the line through `origin_m` along unit `direction` crosses the mesh within
    /// `depth_m` of `origin_m`: the crossing nearest `origin_m`.
    fn cross(
        &self,
        origin_m: &Point3<f64>,
        direction: &Vector3<f64>,
        depth_m: f64,
    ) -> Option<Point3<f64>> {
        let mut best: Option<f64> = None;
        for t in &self.triangles {
            let (Some(a), Some(b), Some(c)) = (
                self.vertices_m.get(t[0] as usize),
                self.vertices_m.get(t[1] as usize),
                self.vertices_m.get(t[2] as usize),
            ) else {
                continue;
            };
            if let Some((along, _)) = line_triangle(origin_m, direction, a, b, c)
                && along.abs() <= depth_m
                && best.is_none_or(|b| along.abs() < b.abs())
            {
                best = Some(along);
            }
        }
        best.map(|along| origin_m + direction * along)
    }
}

/// A line probe's answer: the surface point, and whether it came from the fitted surface
/// (the cloud had no point there).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Probed {
    point_m: Point3<f64>,
    hidden: bool,
}

impl SurfaceCloud {
    /// Indexes `points_m` (non-finite points are dropped) in cells of `cell_m`.
    pub fn new(points_m: &[Point3<f64>], cell_m: f64) -> SurfaceCloud {
        let points_m: Vec<Point3<f64>> = points_m
            .iter()
            .filter(|p| p.coords.iter().all(|v| v.is_finite()))
            .copied()
            .collect();
        let grid = Grid::build(points_m.len(), cell_m, |i| (points_m[i], points_m[i]));
        SurfaceCloud {
            points_m,
            grid,
            fill: None,
        }
    }

    /// The same cloud, its line probes that find no point answered by the fitted surface
    /// `vertices_m` / `triangles` (robot base frame, metres; see the module docs). Non-finite
    /// vertices and triangles naming missing vertices are dropped.
    pub fn with_hidden_fill(
        mut self,
        vertices_m: &[Point3<f64>],
        triangles: &[[u32; 3]],
    ) -> SurfaceCloud {
        let finite = |i: u32| {
            vertices_m
                .get(i as usize)
                .is_some_and(|p| p.coords.iter().all(|v| v.is_finite()))
        };
        let triangles: Vec<[u32; 3]> = triangles
            .iter()
            .filter(|t| t.iter().all(|&i| finite(i)))
            .copied()
            .collect();
        self.fill = Some(FittedSurface {
            vertices_m: vertices_m.to_vec(),
            triangles,
        });
        self
    }

    /// A line probe (see [`SurfaceCloud::probe_line`]), answered by the fitted surface
    /// where the cloud has no point and a fill is set.
    fn probe(
        &self,
        origin_m: &Point3<f64>,
        outward: &Vector3<f64>,
        config: &LandingConfig,
        depth_m: f64,
    ) -> Option<Probed> {
        if let Some(point_m) = self.probe_line(
            origin_m,
            outward,
            config.probe_radius_m,
            depth_m,
            config.layer_band_m,
        ) {
            return Some(Probed {
                point_m,
                hidden: false,
            });
        }
        let point_m = self.fill.as_ref()?.cross(origin_m, outward, depth_m)?;
        Some(Probed {
            point_m,
            hidden: true,
        })
    }

    /// The points kept.
    pub fn points_m(&self) -> &[Point3<f64>] {
        &self.points_m
    }

    /// The line probe: the mean of the cloud points within `radius_m` of the line through
    /// `origin_m` along the unit `outward` direction, within `depth_m` of `origin_m` along
    /// it, and within `band_m` along it of the such point nearest `origin_m` (one surface
    /// layer: the one nearest the query). `None` when no point is that close.
    pub fn probe_line(
        &self,
        origin_m: &Point3<f64>,
        outward: &Vector3<f64>,
        radius_m: f64,
        depth_m: f64,
        band_m: f64,
    ) -> Option<Point3<f64>> {
        let grid = self.grid.as_ref()?;
        let mut hits: Vec<(f64, Point3<f64>)> = Vec::new();
        // Walk the line in steps of one cell, gathering the points near each stop.
        let step = grid.cell_m().min(depth_m.max(1e-3));
        let stops = ((2.0 * depth_m / step).ceil() as usize).clamp(1, 10_000);
        let mut seen = std::collections::HashSet::new();
        for k in 0..=stops {
            let along = -depth_m + 2.0 * depth_m * k as f64 / stops as f64;
            let centre = origin_m + outward * along;
            grid.for_items_near(&centre, step + radius_m, |i| {
                if !seen.insert(i) {
                    return;
                }
                let Some(p) = self.points_m.get(i as usize) else {
                    return;
                };
                let d = p - origin_m;
                let a = d.dot(outward);
                if a.abs() <= depth_m && (d - outward * a).norm() <= radius_m {
                    hits.push((a, *p));
                }
            });
        }
        // The surface layer nearest the query point along the line (not the front-most:
        // an arm held over the target must not become the landing surface).
        let nearest = hits
            .iter()
            .map(|(a, _)| *a)
            .min_by(|a, b| a.abs().total_cmp(&b.abs()))?;
        let near: Vec<Point3<f64>> = hits
            .iter()
            .filter(|(a, _)| (*a - nearest).abs() <= band_m)
            .map(|(_, p)| *p)
            .collect();
        if near.is_empty() {
            return None;
        }
        let sum = near.iter().fold(Vector3::zeros(), |s, p| s + p.coords);
        Some(Point3::from(sum / near.len() as f64))
    }

    /// The cloud point nearest `point_m` within `radius_m`.
    pub fn nearest_within(&self, point_m: &Point3<f64>, radius_m: f64) -> Option<Point3<f64>> {
        let grid = self.grid.as_ref()?;
        let mut best: Option<(f64, Point3<f64>)> = None;
        grid.for_items_near(point_m, radius_m, |i| {
            if let Some(p) = self.points_m.get(i as usize) {
                let d = (p - point_m).norm();
                if d <= radius_m && best.is_none_or(|(b, _)| d < b) {
                    best = Some((d, *p));
                }
            }
        });
        best.map(|(_, p)| p)
    }
}

/// Settings of the landing-pose computation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LandingConfig {
    /// Edge `L` of the square patch, metres (see the module docs for the default).
    pub patch_edge_m: f64,
    /// Radius of the line probe around each patch point, metres (about a voxel).
    pub probe_radius_m: f64,
    /// How far along the normal, either way, a line probe looks for the surface, metres.
    pub probe_depth_m: f64,
    /// Thickness of the surface layer a line probe averages, metres.
    pub layer_band_m: f64,
    /// How far from the target the surface may lie before it is off the patient, metres.
    pub search_radius_m: f64,
    /// Re-measurements of the patch in the tangent plane of the last normal.
    pub refinements: usize,
    /// Distance of the entry pose from the landing point along the outward normal,
    /// metres (the ambulance accepts 5-150 mm). The default 50 mm keeps the probe clear
    /// of a belly rising 15 mm with breath, with the planner's margin to spare.
    pub entry_clearance_m: f64,
}

impl Default for LandingConfig {
    fn default() -> Self {
        LandingConfig {
            patch_edge_m: 0.04,
            probe_radius_m: 0.008,
            probe_depth_m: 0.06,
            layer_band_m: 0.01,
            search_radius_m: 0.06,
            refinements: 2,
            entry_clearance_m: 0.05,
        }
    }
}

/// A landing: where and how the probe touches the skin, and where it waits before.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Landing {
    /// The surface point the probe lands on, robot base frame, metres.
    pub surface_point_m: Point3<f64>,
    /// The outward unit surface normal there (`V_avg`), robot base frame.
    pub outward_normal: Vector3<f64>,
    /// How many of the patch's 8 sub-planes gave the normal.
    pub sub_planes: usize,
    /// How many of the patch's 9 points (the landing point and the 8 around it) came from
    /// the fitted surface because the cameras did not see the skin there (0 without a fill;
    /// see the module docs).
    pub hidden_points: usize,
    /// The landing pose (`Plan.robot_base_from_goal`): probe tip on the skin.
    pub robot_base_from_goal: Isometry3<f64>,
    /// The entry pose: the landing pose moved `entry_clearance_m` back along the probe
    /// axis (out along the normal unless a prior tilts the probe).
    pub robot_base_from_entry: Isometry3<f64>,
}

/// A patch-method normal: the outward unit normal, the sub-planes that gave it, and how
/// many of the ring's 8 points came from the fitted surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatchNormal {
    /// The outward unit normal (`V_avg`), robot base frame.
    pub outward: Vector3<f64>,
    /// Sub-planes used, of 8.
    pub sub_planes: usize,
    /// Ring points taken from the fitted surface (hidden from the cameras), of 8.
    pub hidden_ring_points: usize,
}

/// The patch-method outward normal at surface point `p0` (Ma et al. II.B, see the module
/// docs), starting from the guess `outward_guess`.
pub fn patch_normal(
    cloud: &SurfaceCloud,
    p0: &Point3<f64>,
    outward_guess: &Vector3<f64>,
    config: &LandingConfig,
) -> Result<PatchNormal, PlanRefusal> {
    let outward = outward_guess
        .try_normalize(1e-9)
        .ok_or(PlanRefusal::InvalidInput(
            "the outward normal guess is zero or not finite",
        ))?;
    let mut patch = PatchNormal {
        outward,
        sub_planes: 0,
        hidden_ring_points: 0,
    };
    for _ in 0..=config.refinements {
        patch = one_patch(cloud, p0, &patch.outward, config)?;
    }
    Ok(patch)
}

fn one_patch(
    cloud: &SurfaceCloud,
    p0: &Point3<f64>,
    outward: &Vector3<f64>,
    config: &LandingConfig,
) -> Result<PatchNormal, PlanRefusal> {
    // A tangent basis (t1, t2) with t1 x t2 = outward, so the ring below runs
    // counter-clockwise seen from outside and its sub-plane normals point outward.
    let helper = if outward.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let t1 = (helper - outward * outward.dot(&helper)).normalize();
    let t2 = outward.cross(&t1);
    let h = config.patch_edge_m / 2.0;
    let ring: [(f64, f64); 8] = [
        (-h, -h),
        (0.0, -h),
        (h, -h),
        (h, 0.0),
        (h, h),
        (0.0, h),
        (-h, h),
        (-h, 0.0),
    ];
    let probed: Vec<Option<Probed>> = ring
        .iter()
        .map(|(a, b)| {
            let origin = p0 + t1 * *a + t2 * *b;
            cloud.probe(&origin, outward, config, config.probe_depth_m)
        })
        .collect();
    let hidden_ring_points = probed.iter().flatten().filter(|p| p.hidden).count();
    let points: Vec<Option<Point3<f64>>> = probed.iter().map(|p| p.map(|p| p.point_m)).collect();
    let mut sum = Vector3::zeros();
    let mut used = 0;
    for i in 0..8 {
        let (Some(Some(a)), Some(Some(b))) = (points.get(i), points.get((i + 1) % 8)) else {
            continue;
        };
        let Some(mut n) = (a - p0).cross(&(b - p0)).try_normalize(1e-12) else {
            continue;
        };
        if n.dot(outward) < 0.0 {
            n = -n;
        }
        sum += n;
        used += 1;
    }
    if used < MIN_SUB_PLANES {
        return Err(PlanRefusal::NoNormal { sub_planes: used });
    }
    let normal = sum
        .try_normalize(1e-9)
        .ok_or(PlanRefusal::NoNormal { sub_planes: used })?;
    Ok(PatchNormal {
        outward: normal,
        sub_planes: used,
        hidden_ring_points,
    })
}

/// The landing for `target_m` (from the fitted model, robot base frame): the live surface
/// point under it (a line probe along `outward_guess`, e.g. the model's normal there, or
/// else the nearest cloud point within the search radius), the patch normal there, the
/// probe turned per `orientation` relative to `body`, and the entry pose.
pub fn landing_pose(
    cloud: &SurfaceCloud,
    target_m: &Point3<f64>,
    outward_guess: &Vector3<f64>,
    body: &BodyFrame,
    orientation: &ProbeOrientation,
    config: &LandingConfig,
) -> Result<Landing, PlanRefusal> {
    check_config(config)?;
    if !target_m.coords.iter().all(|v| v.is_finite()) {
        return Err(PlanRefusal::InvalidInput("the target is not finite"));
    }
    let guess = outward_guess
        .try_normalize(1e-9)
        .ok_or(PlanRefusal::InvalidInput(
            "the outward normal guess is zero or not finite",
        ))?;
    let off = PlanRefusal::OffSurface {
        search_radius_mm: config.search_radius_m * 1e3,
    };
    // Under the target along the guess; where the cameras do not see it, the fitted
    // surface there, or (without one) the nearest cloud point.
    let surface = cloud
        .probe(target_m, &guess, config, config.search_radius_m)
        .or_else(|| {
            if cloud.fill.is_some() {
                return None;
            }
            let point_m = cloud.nearest_within(target_m, config.search_radius_m)?;
            Some(Probed {
                point_m,
                hidden: false,
            })
        })
        .ok_or(off)?;
    let patch = patch_normal(cloud, &surface.point_m, &guess, config)?;
    let (outward, sub_planes) = (patch.outward, patch.sub_planes);
    let hidden_points = patch.hidden_ring_points + usize::from(surface.hidden);
    let surface = surface.point_m;
    let rotation = probe_rotation(&-outward, body, orientation)?;
    let goal = Isometry3::from_parts(Translation3::from(surface.coords), rotation);
    // On the probe axis (the ambulance checks that), which is the normal unless a prior
    // tilts the probe.
    let axis = rotation * Vector3::z();
    let entry = Isometry3::from_parts(
        Translation3::from(surface.coords - axis * config.entry_clearance_m),
        rotation,
    );
    Ok(Landing {
        surface_point_m: surface,
        outward_normal: outward,
        sub_planes,
        hidden_points,
        robot_base_from_goal: goal,
        robot_base_from_entry: entry,
    })
}

fn check_config(config: &LandingConfig) -> Result<(), PlanRefusal> {
    let positive = |v: f64| v.is_finite() && v > 0.0;
    if !(positive(config.patch_edge_m)
        && positive(config.probe_radius_m)
        && positive(config.probe_depth_m)
        && positive(config.search_radius_m)
        && config.layer_band_m.is_finite()
        && config.layer_band_m >= 0.0
        && config.refinements <= 10)
    {
        return Err(PlanRefusal::InvalidInput(
            "landing configuration out of range",
        ));
    }
    if !(0.005..=0.15).contains(&config.entry_clearance_m) {
        return Err(PlanRefusal::InvalidInput(
            "entry clearance must lie within the ambulance's 5-150 mm",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 10 mm grid of points on the plane z = 0.3 + sx x + sy y (robot base frame).
    fn tilted_plane(sx: f64, sy: f64, noise_m: f64) -> Vec<Point3<f64>> {
        let mut points = Vec::new();
        for j in -20..=20 {
            for i in -20..=20 {
                let (x, y) = (0.5 + f64::from(i) * 0.01, f64::from(j) * 0.01);
                let wobble =
                    noise_m * ((f64::from(i) * 1.7).sin() + (f64::from(j) * 2.3).cos()) / 2.0;
                points.push(Point3::new(x, y, 0.3 + sx * (x - 0.5) + sy * y + wobble));
            }
        }
        points
    }

    fn body() -> BodyFrame {
        BodyFrame::from_axes(&-Vector3::x(), &-Vector3::y()).expect("axes")
    }

    #[test]
    fn patch_normal_of_a_tilted_plane() {
        let (sx, sy) = (0.3, -0.2);
        let cloud = SurfaceCloud::new(&tilted_plane(sx, sy, 0.0), 0.02);
        let truth = Vector3::new(-sx, -sy, 1.0).normalize();
        let landing = landing_pose(
            &cloud,
            &Point3::new(0.5, 0.0, 0.35),
            &Vector3::z(),
            &body(),
            &ProbeOrientation::default(),
            &LandingConfig::default(),
        )
        .expect("a landing");
        assert_eq!((landing.sub_planes, landing.hidden_points), (8, 0));
        assert!(landing.outward_normal.angle(&truth) < 0.5f64.to_radians());
        // On the plane, under the target along the guess.
        let p = landing.surface_point_m;
        assert!((p.z - (0.3 + sx * (p.x - 0.5) + sy * p.y)).abs() < 1e-3);
        let z_axis = landing.robot_base_from_goal.rotation * Vector3::z();
        assert!((z_axis + landing.outward_normal).norm() < 1e-12);
        let lift = landing.robot_base_from_entry.translation.vector
            - landing.robot_base_from_goal.translation.vector;
        assert!((lift - landing.outward_normal * 0.05).norm() < 1e-12);
    }

    #[test]
    fn noise_is_averaged_out() {
        let cloud = SurfaceCloud::new(&tilted_plane(0.0, 0.0, 0.002), 0.02);
        let patch = patch_normal(
            &cloud,
            &Point3::new(0.5, 0.0, 0.3),
            &Vector3::new(0.3, 0.0, 1.0),
            &LandingConfig::default(),
        )
        .expect("a normal");
        assert_eq!((patch.sub_planes, patch.hidden_ring_points), (8, 0));
        let n = patch.outward;
        assert!(n.angle(&Vector3::z()) < 3f64.to_radians(), "{n:?}");
    }

    #[test]
    fn off_the_cloud_or_degenerate_input_is_refused() {
        let cloud = SurfaceCloud::new(&tilted_plane(0.0, 0.0, 0.0), 0.02);
        let config = LandingConfig::default();
        let go = |target: Point3<f64>, guess: Vector3<f64>| {
            landing_pose(
                &cloud,
                &target,
                &guess,
                &body(),
                &ProbeOrientation::default(),
                &config,
            )
        };
        assert!(matches!(
            go(Point3::new(2.0, 0.0, 0.3), Vector3::z()),
            Err(PlanRefusal::OffSurface { .. })
        ));
        // At the cloud's corner too few sub-planes find points.
        assert!(matches!(
            go(Point3::new(0.7, 0.2, 0.3), Vector3::z()),
            Err(PlanRefusal::NoNormal { .. })
        ));
        assert!(go(Point3::new(f64::NAN, 0.0, 0.3), Vector3::z()).is_err());
        assert!(go(Point3::new(0.5, 0.0, 0.3), Vector3::zeros()).is_err());
        let empty = SurfaceCloud::new(&[Point3::new(f64::NAN, 0.0, 0.0)], 0.02);
        assert!(
            landing_pose(
                &empty,
                &Point3::new(0.5, 0.0, 0.3),
                &Vector3::z(),
                &body(),
                &ProbeOrientation::default(),
                &config
            )
            .is_err()
        );
    }

    /// Two triangles covering the plane z = 0.3 + sx (x - 0.5) + sy y over the test cloud.
    fn plane_mesh(sx: f64, sy: f64) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
        let z = |x: f64, y: f64| 0.3 + sx * (x - 0.5) + sy * y;
        let corners = [(0.2, -0.3), (0.8, -0.3), (0.8, 0.3), (0.2, 0.3)];
        let vertices = corners
            .iter()
            .map(|&(x, y)| Point3::new(x, y, z(x, y)))
            .collect();
        (vertices, vec![[0, 1, 2], [0, 2, 3]])
    }

    #[test]
    fn skin_hidden_from_the_cameras_is_filled_from_the_fitted_surface() {
        let (sx, sy) = (0.3, -0.2);
        let truth = Vector3::new(-sx, -sy, 1.0).normalize();
        // The arm's shadow: no cloud within 35 mm of the target (x 0.5, y 0).
        let holed: Vec<Point3<f64>> = tilted_plane(sx, sy, 0.0)
            .into_iter()
            .filter(|p| ((p.x - 0.5).powi(2) + p.y.powi(2)).sqrt() > 0.035)
            .collect();
        let target = Point3::new(0.5, 0.0, 0.35);
        let land = |cloud: &SurfaceCloud| {
            landing_pose(
                cloud,
                &target,
                &Vector3::z(),
                &body(),
                &ProbeOrientation::default(),
                &LandingConfig::default(),
            )
        };
        // Cloud alone: the landing point snaps to the hole's edge and the patch is cut.
        let bare = SurfaceCloud::new(&holed, 0.02);
        assert!(matches!(land(&bare), Err(PlanRefusal::NoNormal { .. })));
        // With the fitted surface: the point under the target and the ring from it.
        let (vertices, triangles) = plane_mesh(sx, sy);
        let filled = SurfaceCloud::new(&holed, 0.02).with_hidden_fill(&vertices, &triangles);
        let landing = land(&filled).expect("a landing on the filled patch");
        assert_eq!(landing.sub_planes, 8);
        assert!(landing.hidden_points >= 5, "{landing:?}");
        assert!(landing.outward_normal.angle(&truth) < 0.5f64.to_radians());
        let p = landing.surface_point_m;
        assert!((p.x - 0.5).abs() < 0.01 && p.y.abs() < 0.01, "{p}");
        assert!((p.z - (0.3 + sx * (p.x - 0.5) + sy * p.y)).abs() < 1e-6);
        // Where the cloud sees the skin, the fill changes nothing.
        let full = SurfaceCloud::new(&tilted_plane(sx, sy, 0.0), 0.02);
        let seen = land(&full).expect("a landing");
        let seen_filled =
            land(&full.clone().with_hidden_fill(&vertices, &triangles)).expect("a landing");
        assert_eq!(seen, seen_filled);
        // A fill of nothing but broken triangles fills nothing.
        let broken = SurfaceCloud::new(&holed, 0.02)
            .with_hidden_fill(&[Point3::new(f64::NAN, 0.0, 0.0)], &[[0, 0, 0], [0, 1, 7]]);
        assert!(land(&broken).is_err());
    }
}
