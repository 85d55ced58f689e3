//! Per-frame cloud stages (Zhang et al. II.B): deproject each camera's depth image into the
//! robot base frame, keep what lies inside the region of interest, merge the cameras, and
//! voxel-downsample.
//!
//! Points stay in scan order (camera by camera, row by row) through deprojection; the
//! downsampler emits voxels either in that order or row by row over the grid
//! ([`VoxelOrder`]), so neighbouring output points are neighbours on the surface, which is
//! what Draco's sequential coder predicts from.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use nalgebra::{Isometry3, Point3, Vector3};
use thiserror::Error;

use super::camera::RgbdFrame;

/// The region of interest: an oriented box, set at start-up around the bed's torso area.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CropBox {
    /// The box's centre and axes, in the robot base frame.
    pub robot_base_from_box: Isometry3<f64>,
    /// Half the box's size along each of its axes, metres.
    pub half_extent_m: Vector3<f64>,
}

impl CropBox {
    /// Whether a robot-base-frame point lies inside the box (faces included).
    pub fn contains(&self, p_robot_base: &Point3<f64>) -> bool {
        let p = self
            .robot_base_from_box
            .inverse_transform_point(p_robot_base);
        p.x.abs() <= self.half_extent_m.x
            && p.y.abs() <= self.half_extent_m.y
            && p.z.abs() <= self.half_extent_m.z
    }
}

/// A merged point cloud in the robot base frame, points and colours index-aligned.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Cloud {
    /// Points, metres, robot base frame.
    pub points_m: Vec<[f32; 3]>,
    /// Colours, RGB8, one per point.
    pub colours: Vec<[u8; 3]>,
}

impl Cloud {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.points_m.len()
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.points_m.is_empty()
    }

    /// Drops every point, keeping the allocations for the next frame.
    pub fn clear(&mut self) {
        self.points_m.clear();
        self.colours.clear();
    }
}

/// Why a frame could not be turned into points.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CloudError {
    /// The frame's buffers do not match its intrinsics.
    #[error("frame from {camera} is malformed: {reason}")]
    BadFrame {
        /// The camera.
        camera: String,
        /// What is wrong.
        reason: String,
    },
    /// A voxel size that is not a positive finite length.
    #[error("voxel size {0} m is not a positive length")]
    BadVoxel(f64),
    /// A cloud whose colours are not one per point.
    #[error("{points} points but {colours} colours")]
    ColourCount {
        /// Points in the cloud.
        points: usize,
        /// Colours in the cloud.
        colours: usize,
    },
}

/// Deprojects `frame` into the robot base frame and appends the points inside `crop` to
/// `out` in scan order. Depth outside `[min_depth_m, max_depth_m]` is skipped. Returns how
/// many pixels had a depth reading.
pub fn deproject_cropped(
    frame: &RgbdFrame,
    robot_base_from_camera: &Isometry3<f64>,
    crop: &CropBox,
    depth_range_m: (f64, f64),
    out: &mut Cloud,
) -> Result<usize, CloudError> {
    frame.validate().map_err(|e| CloudError::BadFrame {
        camera: frame.camera_id.clone(),
        reason: e.to_string(),
    })?;
    let k = frame.intrinsics;
    // Fold the crop into the camera frame once: box_from_camera maps a camera point straight
    // into box coordinates, so each pixel costs one affine transform and three compares.
    let box_from_camera = crop.robot_base_from_box.inverse() * robot_base_from_camera;
    let box_from_camera_m = box_from_camera.to_homogeneous();
    let robot_base_from_camera_m = robot_base_from_camera.to_homogeneous();
    let half = crop.half_extent_m;
    let (min_mm, max_mm) = (depth_range_m.0 * 1e3, depth_range_m.1 * 1e3);
    let mut readings = 0;
    let width = k.width as usize;
    for (i, &mm) in frame.depth_mm.iter().enumerate() {
        if mm == 0 {
            continue;
        }
        readings += 1;
        let mm_f = f64::from(mm);
        if mm_f < min_mm || mm_f > max_mm {
            continue;
        }
        let z = mm_f * 1e-3;
        let (u, v) = ((i % width) as f64, (i / width) as f64);
        let pc = nalgebra::Vector4::new((u - k.cx) / k.fx * z, (v - k.cy) / k.fy * z, z, 1.0);
        let pb = box_from_camera_m * pc;
        if pb.x.abs() > half.x || pb.y.abs() > half.y || pb.z.abs() > half.z {
            continue;
        }
        let pr = robot_base_from_camera_m * pc;
        out.points_m.push([pr.x as f32, pr.y as f32, pr.z as f32]);
        let c = &frame.rgb[3 * i..3 * i + 3];
        out.colours.push([c[0], c[1], c[2]]);
    }
    Ok(readings)
}

/// The order in which [`VoxelGrid::downsample`] emits its voxels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VoxelOrder {
    /// Where each voxel was first seen: scan order, camera by camera.
    FirstSeen,
    /// Row by row across the grid's x-y plane, alternating direction (boustrophedon),
    /// z within a cell: consecutive points are grid neighbours, the order Draco's
    /// sequential coder predicts best.
    #[default]
    Serpentine,
}

/// Voxel-grid downsampling: each occupied voxel of edge `voxel_m` becomes one point, the
/// mean of its points (averaging also lowers the depth noise), with the colour of its first
/// point.
///
/// Buffers are reused across frames so steady-state calls do not allocate.
#[derive(Debug, Default)]
pub struct VoxelGrid {
    index: HashMap<u64, u32, BuildHasherDefault<KeyHasher>>,
    sums: Vec<([f64; 3], u32, u64)>,
    first_colours: Vec<[u8; 3]>,
    order: Vec<u32>,
}

/// Largest voxel coordinate, either way, that [`voxel_key`] packs: points further out
/// (over 10 km at 1 cm voxels) are skipped by the grid.
const MAX_VOXEL_COORD: i64 = (1 << 20) - 1;

/// Packs three voxel coordinates (each within +-[`MAX_VOXEL_COORD`]) into one key.
fn voxel_key(x: i64, y: i64, z: i64) -> u64 {
    const BIAS: i64 = 1 << 20;
    const MASK: u64 = (1 << 21) - 1;
    let [x, y, z] = [x, y, z].map(|c| ((c + BIAS) as u64) & MASK);
    (y << 42) | (x << 21) | z
}

/// A multiplicative hash for packed voxel keys: the std SipHash costs most of the
/// downsampling time, and voxel keys come from our own arithmetic, not from an attacker.
#[derive(Debug, Default, Clone, Copy)]
struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(5) ^ u64::from(b)).wrapping_mul(0x517c_c1b7_2722_0a95);
        }
    }

    /// splitmix64's finaliser: every key bit reaches the low bits, which pick the bucket
    /// (a bare multiply would leave x's low bits, the ones that vary most, out of them).
    fn write_u64(&mut self, key: u64) {
        let mut z = key;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        self.0 = z ^ (z >> 31);
    }
}

impl VoxelGrid {
    /// An empty grid.
    pub fn new() -> VoxelGrid {
        VoxelGrid::default()
    }

    /// Downsamples `input` into `out` (cleared first), emitting voxels in `order`. Points
    /// that are not finite or lie beyond the grid's range are skipped.
    pub fn downsample(
        &mut self,
        input: &Cloud,
        voxel_m: f64,
        order: VoxelOrder,
        out: &mut Cloud,
    ) -> Result<(), CloudError> {
        if !(voxel_m.is_finite() && voxel_m > 0.0) {
            return Err(CloudError::BadVoxel(voxel_m));
        }
        if input.colours.len() != input.points_m.len() {
            return Err(CloudError::ColourCount {
                points: input.points_m.len(),
                colours: input.colours.len(),
            });
        }
        self.index.clear();
        self.sums.clear();
        self.first_colours.clear();
        out.clear();
        let inv = 1.0 / voxel_m;
        for (p, c) in input.points_m.iter().zip(&input.colours) {
            let coords = p.map(|v| (f64::from(v) * inv).floor());
            if !coords.iter().all(|c| c.abs() <= MAX_VOXEL_COORD as f64) {
                continue;
            }
            let [x, y, z] = coords.map(|c| c as i64);
            let key = voxel_key(x, y, z);
            let next = self.sums.len() as u32;
            let slot = *self.index.entry(key).or_insert(next);
            if slot == next {
                // Serpentine: odd rows run backwards in x.
                let x_run = if y & 1 == 0 { x } else { -x };
                let sort_key = voxel_key(x_run, y, z);
                self.sums.push(([0.0; 3], 0, sort_key));
                self.first_colours.push(*c);
            }
            let (sum, count, _) = &mut self.sums[slot as usize];
            for (s, v) in sum.iter_mut().zip(p) {
                *s += f64::from(*v);
            }
            *count += 1;
        }
        self.order.clear();
        self.order.extend(0..self.sums.len() as u32);
        if order == VoxelOrder::Serpentine {
            let sums = &self.sums;
            self.order.sort_unstable_by_key(|&i| sums[i as usize].2);
        }
        for &i in &self.order {
            let (sum, count, _) = &self.sums[i as usize];
            let n = f64::from(*count);
            out.points_m.push([
                (sum[0] / n) as f32,
                (sum[1] / n) as f32,
                (sum[2] / n) as f32,
            ]);
            out.colours.push(self.first_colours[i as usize]);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::camera::Intrinsics;
    use nalgebra::{Translation3, UnitQuaternion};

    fn flat_frame(depth_mm: u16) -> RgbdFrame {
        let k = Intrinsics {
            width: 64,
            height: 48,
            fx: 52.5,
            fy: 52.5,
            cx: 31.5,
            cy: 23.5,
        };
        RgbdFrame {
            camera_id: "cam0".into(),
            capture_time_s: 1.0,
            intrinsics: k,
            depth_mm: vec![depth_mm; k.pixel_count()],
            rgb: vec![200; 3 * k.pixel_count()],
        }
    }

    fn looking_down_from(height_m: f64) -> Isometry3<f64> {
        // Camera z (forward) along robot -z: rotate 180 degrees about x.
        Isometry3::from_parts(
            Translation3::new(0.0, 0.0, height_m),
            UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
        )
    }

    #[test]
    fn points_land_in_the_robot_frame_and_outside_points_are_cropped() {
        let frame = flat_frame(1000);
        let everything = CropBox {
            robot_base_from_box: Isometry3::identity(),
            half_extent_m: Vector3::new(10.0, 10.0, 10.0),
        };
        let mut cloud = Cloud::default();
        let readings = deproject_cropped(
            &frame,
            &looking_down_from(1.2),
            &everything,
            (0.5, 4.0),
            &mut cloud,
        )
        .expect("valid frame");
        assert_eq!(readings, 64 * 48);
        assert_eq!(cloud.len(), 64 * 48);
        assert!(cloud.points_m.iter().all(|p| (p[2] - 0.2).abs() < 1e-6));
        // A box around x > 0 only keeps half the image.
        let half = CropBox {
            robot_base_from_box: Isometry3::translation(5.0, 0.0, 0.0),
            half_extent_m: Vector3::new(5.0, 10.0, 10.0),
        };
        cloud.clear();
        deproject_cropped(
            &frame,
            &looking_down_from(1.2),
            &half,
            (0.5, 4.0),
            &mut cloud,
        )
        .expect("valid frame");
        assert_eq!(cloud.len(), 32 * 48);
        assert!(cloud.points_m.iter().all(|p| p[0] >= 0.0));
        // Out of the depth range: nothing.
        cloud.clear();
        deproject_cropped(
            &frame,
            &looking_down_from(1.2),
            &everything,
            (1.5, 4.0),
            &mut cloud,
        )
        .expect("valid frame");
        assert!(cloud.is_empty());
    }

    #[test]
    fn malformed_frames_are_refused() {
        let mut frame = flat_frame(1000);
        frame.depth_mm.truncate(10);
        let crop = CropBox {
            robot_base_from_box: Isometry3::identity(),
            half_extent_m: Vector3::new(1.0, 1.0, 1.0),
        };
        let mut cloud = Cloud::default();
        let r = deproject_cropped(
            &frame,
            &Isometry3::identity(),
            &crop,
            (0.5, 4.0),
            &mut cloud,
        );
        assert!(matches!(r, Err(CloudError::BadFrame { .. })));
        assert!(cloud.is_empty());
    }

    #[test]
    fn voxel_grid_averages_and_keeps_first_seen_order() {
        let input = Cloud {
            points_m: vec![
                [0.011, 0.0, 0.0],
                [0.001, 0.0, 0.0],
                [0.013, 0.0, 0.0],
                [0.003, 0.002, 0.0],
            ],
            colours: vec![[1, 1, 1], [2, 2, 2], [3, 3, 3], [4, 4, 4]],
        };
        let mut out = Cloud::default();
        VoxelGrid::new()
            .downsample(&input, 0.01, VoxelOrder::FirstSeen, &mut out)
            .expect("valid voxel");
        assert_eq!(out.len(), 2);
        assert!((out.points_m[0][0] - 0.012).abs() < 1e-6);
        assert!((out.points_m[1][0] - 0.002).abs() < 1e-6);
        assert!((out.points_m[1][1] - 0.001).abs() < 1e-6);
        assert_eq!(out.colours, vec![[1, 1, 1], [2, 2, 2]]);
        assert!(matches!(
            VoxelGrid::new().downsample(&input, 0.0, VoxelOrder::FirstSeen, &mut out),
            Err(CloudError::BadVoxel(_))
        ));
        let mut uncoloured = input.clone();
        uncoloured.colours.clear();
        assert!(matches!(
            VoxelGrid::new().downsample(&uncoloured, 0.01, VoxelOrder::FirstSeen, &mut out),
            Err(CloudError::ColourCount { .. })
        ));
        // Far-out and non-finite points are skipped, not wrapped onto near voxels.
        let mut wild = input.clone();
        wild.points_m
            .extend([[1e9, 0.0, 0.0], [f32::NAN, 0.0, 0.0], [f32::INFINITY; 3]]);
        wild.colours.extend([[9, 9, 9]; 3]);
        VoxelGrid::new()
            .downsample(&wild, 0.01, VoxelOrder::Serpentine, &mut out)
            .expect("valid voxel");
        assert_eq!(out.len(), 2);
    }
}
