//! The robot-loop benchmark's load: a synthetic point-cloud stream of the pipeline's order
//! (CPU on a tokio worker, bytes on zenoh) built from the breathing patient.

use std::sync::Arc;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use teleecho_slave_sim::SimPatient;

/// Depth image of the stand-in camera, pixels.
const DEPTH_WIDTH: usize = 256;
/// See [`DEPTH_WIDTH`].
const DEPTH_HEIGHT: usize = 192;
/// Focal length of the stand-in camera, pixels (about 56 by 44 degrees).
const FOCAL_PX: f64 = 240.0;
/// The camera's height above the bed top, looking straight down, metres.
const CAMERA_HEIGHT_M: f64 = 1.0;
/// Voxel size of the downsampling, metres.
const VOXEL_M: f64 = 0.005;
/// Low bits of a voxel sort key that hold the point's index.
const INDEX_BITS: u32 = 18;
/// See [`INDEX_BITS`].
const INDEX_MASK: u64 = (1 << INDEX_BITS) - 1;
const _: () = assert!(DEPTH_WIDTH * DEPTH_HEIGHT <= 1 << INDEX_BITS);
/// The breathing displacement is sampled every this many pixels (each way).
const BREATHING_STEP_PX: usize = 8;
/// Quantum of the compressed points, metres.
const QUANTUM_M: f64 = 0.001;

/// One compressed frame.
#[derive(Debug)]
pub struct CloudFrame {
    /// Points after downsampling.
    pub points: usize,
    /// The encoded frame: see [`encode_points`].
    pub bytes: Vec<u8>,
}

/// A load of the point-cloud pipeline's order, cheaper to set up than the real pipeline
/// and independent of its tuning: a depth camera 1 m above the bed looking straight down (256 x 192 pixels, 240 px focal length)
/// sees the breathing patient with depth noise (1 mm at 1 m, growing with the square of the
/// depth); each frame is ray-cast against the skin at rest plus the breathing
/// displacement (sampled every 8 pixels), deprojected into the bed frame,
/// downsampled to 5 mm voxels (centroids), quantised to 1 mm and compressed by sorting and
/// delta + varint coding ([`encode_points`]). Its purpose is CPU of the right order on a
/// tokio worker and bytes of the right order on zenoh, not fidelity.
pub struct CloudSynth {
    patient: Arc<SimPatient>,
    bed_from_camera: Isometry3<f64>,
    /// Per pixel, the ray `(x/z, y/z, 1)` in the camera frame.
    rays: Vec<Vector3<f64>>,
    rng: StdRng,
    points: Vec<Point3<f64>>,
    keyed: Vec<u64>,
    quantised: Vec<[i32; 3]>,
    breathing_dz: Vec<f64>,
}

impl CloudSynth {
    /// The camera over the torso of `patient`, noise seeded with `seed`.
    pub fn new(patient: Arc<SimPatient>, seed: u64) -> CloudSynth {
        let (cx, cy) = (DEPTH_WIDTH as f64 / 2.0, DEPTH_HEIGHT as f64 / 2.0);
        let rays = (0..DEPTH_HEIGHT)
            .flat_map(|v| {
                (0..DEPTH_WIDTH).map(move |u| {
                    Vector3::new(
                        (u as f64 + 0.5 - cx) / FOCAL_PX,
                        (v as f64 + 0.5 - cy) / FOCAL_PX,
                        1.0,
                    )
                })
            })
            .collect();
        // Camera z (forward) is the bed's -z: turned half a turn about x.
        let bed_from_camera = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, CAMERA_HEIGHT_M),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        );
        CloudSynth {
            patient,
            bed_from_camera,
            rays,
            rng: StdRng::seed_from_u64(seed),
            points: Vec::with_capacity(DEPTH_WIDTH * DEPTH_HEIGHT),
            keyed: Vec::with_capacity(DEPTH_WIDTH * DEPTH_HEIGHT),
            quantised: Vec::new(),
            breathing_dz: Vec::new(),
        }
    }

    /// Where `ray` meets the skin at rest, roughly: the height under the ray 0.15 m above
    /// the bed, and the ray at that height (one fixed-point step of a ray cast).
    fn ray_cast(&self, ray: &Vector3<f64>) -> Point3<f64> {
        let p = self.bed_from_camera * Point3::from(ray * (CAMERA_HEIGHT_M - 0.15));
        let h = self.patient.heights().height_m(p.x, p.y);
        let depth_m = CAMERA_HEIGHT_M - if h.is_finite() { h.max(0.0) } else { 0.0 };
        self.bed_from_camera * Point3::from(ray * depth_m)
    }

    /// The frame the camera sees at `t_s` (breathing phase), downsampled and encoded.
    pub fn frame(&mut self, t_s: f64) -> CloudFrame {
        self.points.clear();
        // Breathing moves the skin by millimetres over centimetres: sample it on a coarse
        // grid of pixels (the breathing model is far costlier than the height lookup).
        self.breathing_dz.clear();
        for v in (0..DEPTH_HEIGHT).step_by(BREATHING_STEP_PX) {
            for u in (0..DEPTH_WIDTH).step_by(BREATHING_STEP_PX) {
                let dz = match self.rays.get(v * DEPTH_WIDTH + u) {
                    Some(ray) => {
                        let p = self.ray_cast(ray);
                        // The displacement alone, at one spot: ground truth minus rest.
                        let breathing = self.patient.height_m(p.x, p.y, t_s)
                            - self.patient.heights().height_m(p.x, p.y);
                        if breathing.is_finite() {
                            breathing
                        } else {
                            0.0
                        }
                    }
                    None => 0.0,
                };
                self.breathing_dz.push(dz);
            }
        }
        let coarse_width = DEPTH_WIDTH.div_ceil(BREATHING_STEP_PX);
        for (pixel, ray) in self.rays.iter().enumerate() {
            let (u, v) = (pixel % DEPTH_WIDTH, pixel / DEPTH_WIDTH);
            let dz = self
                .breathing_dz
                .get((v / BREATHING_STEP_PX) * coarse_width + u / BREATHING_STEP_PX)
                .copied()
                .unwrap_or(0.0);
            let mut depth_m = CAMERA_HEIGHT_M - self.ray_cast(ray).z - dz;
            depth_m += gaussian(&mut self.rng) * 0.001 * depth_m * depth_m;
            // Deprojection: the pixel's ray at the measured depth, into the bed frame.
            self.points
                .push(self.bed_from_camera * Point3::from(ray * depth_m));
        }
        // Voxel downsample: sort by voxel, one centroid per voxel. Key and point index
        // share one u64 (y, x, z cells of 16, 16, 14 bits above an 18-bit index) so the
        // sort moves plain integers.
        self.keyed.clear();
        for (i, p) in self.points.iter().enumerate() {
            // Offset so truncation is floor for any point within 160 m (40 m in z).
            let cell = |c: f64, bits: u32| {
                let offset = f64::from(1u32 << (bits - 1));
                ((c / VOXEL_M + offset).max(0.0) as u64).min((1 << bits) - 1)
            };
            let key = (cell(p.y, 16) << 30) | (cell(p.x, 16) << 14) | cell(p.z, 14);
            self.keyed
                .push((key << INDEX_BITS) | (i as u64 & INDEX_MASK));
        }
        self.keyed.sort_unstable();
        self.quantised.clear();
        let mut rest = self.keyed.as_slice();
        while let Some(&first) = rest.first() {
            let key = first >> INDEX_BITS;
            let n = rest.iter().take_while(|&&k| k >> INDEX_BITS == key).count();
            let (voxel, tail) = rest.split_at(n);
            let sum = voxel.iter().fold(Vector3::zeros(), |acc, &k| {
                acc + self
                    .points
                    .get((k & INDEX_MASK) as usize)
                    .map_or(Vector3::zeros(), |p| p.coords)
            });
            let centroid = sum / n as f64;
            self.quantised
                .push([centroid.x, centroid.y, centroid.z].map(|c| (c / QUANTUM_M).round() as i32));
            rest = tail;
        }
        CloudFrame {
            points: self.quantised.len(),
            bytes: encode_points(&self.quantised),
        }
    }
}

/// A roughly standard normal sample, cheaply: the sum of four uniforms (Irwin-Hall),
/// centred and scaled to unit variance.
fn gaussian(rng: &mut StdRng) -> f64 {
    let bits: u64 = rng.random();
    let sum: f64 = (0..4)
        .map(|i| f64::from((bits >> (16 * i)) as u16) / 65_535.0)
        .sum();
    (sum - 2.0) * 3.0_f64.sqrt()
}

/// Encodes integer points (already sorted so neighbours are close): a little-endian `u32`
/// count, then per point the difference to the previous point (the first to zero) per
/// axis, zigzag-mapped and LEB128-coded.
pub fn encode_points(points: &[[i32; 3]]) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(4 + points.len() * 4);
    bytes.extend_from_slice(&(points.len() as u32).to_le_bytes());
    let mut previous = [0i32; 3];
    for point in points {
        for (c, p) in point.iter().zip(previous.iter()) {
            let delta = i64::from(*c) - i64::from(*p);
            let mut zigzag = ((delta << 1) ^ (delta >> 63)) as u64;
            loop {
                let byte = (zigzag & 0x7f) as u8;
                zigzag >>= 7;
                if zigzag == 0 {
                    bytes.push(byte);
                    break;
                }
                bytes.push(byte | 0x80);
            }
        }
        previous = *point;
    }
    bytes
}

/// Decodes what [`encode_points`] wrote; `None` if it is malformed (the tests read the
/// load back with it).
#[cfg(test)]
pub fn decode_points(bytes: &[u8]) -> Option<Vec<[i32; 3]>> {
    let (count, mut rest) = bytes.split_first_chunk::<4>()?;
    let count = u32::from_le_bytes(*count) as usize;
    let mut points = Vec::with_capacity(count.min(rest.len()));
    let mut previous = [0i64; 3];
    for _ in 0..count {
        let mut point = [0i32; 3];
        for (c, p) in point.iter_mut().zip(previous.iter_mut()) {
            let mut zigzag = 0u64;
            let mut shift = 0;
            loop {
                let (&byte, tail) = rest.split_first()?;
                rest = tail;
                if shift > 63 {
                    return None;
                }
                zigzag |= u64::from(byte & 0x7f) << shift;
                shift += 7;
                if byte & 0x80 == 0 {
                    break;
                }
            }
            let delta = (zigzag >> 1) as i64 ^ -((zigzag & 1) as i64);
            *p += delta;
            *c = i32::try_from(*p).ok()?;
        }
        points.push(point);
    }
    rest.is_empty().then_some(points)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "tests")]
mod tests {
    use teleecho_slave_sim::{World, WorldOptions};

    use super::*;

    #[test]
    fn point_codec_round_trips() {
        let points = vec![
            [0, 0, 0],
            [5, -3, 120],
            [-70_000, 1_000_000, -1],
            [i32::MAX, i32::MIN, 0],
        ];
        let bytes = encode_points(&points);
        assert_eq!(decode_points(&bytes).unwrap(), points);
        assert!(decode_points(&bytes[..bytes.len() - 1]).is_none());
        assert_eq!(
            decode_points(&encode_points(&[])).unwrap(),
            Vec::<[i32; 3]>::new()
        );
    }

    #[test]
    fn load_frames_are_clouds_of_the_intended_size() {
        let patient = World::build(&WorldOptions::default()).unwrap().patient;
        let mut synth = CloudSynth::new(patient, 1);
        let frame = synth.frame(0.5);
        assert!((20_000..50_000).contains(&frame.points), "{}", frame.points);
        let len = frame.bytes.len();
        assert!((60_000..200_000).contains(&len), "{len}");
        let points = decode_points(&frame.bytes).unwrap();
        assert_eq!(points.len(), frame.points);
        // Millimetres in the bed frame: under the camera, on or above the bed.
        for p in &points {
            assert!(p[0].abs() < 700 && p[1].abs() < 600, "{p:?}");
            assert!((-10..500).contains(&p[2]), "{p:?}");
        }
    }
}
