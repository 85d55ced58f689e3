//! Finding the co-registration markers in one RGB-D frame (Zhang et al. III.A): threshold
//! the colour image in HSV, keep the largest connected cluster per marker colour, and take
//! the cluster's 3-D geometric centre from depth.

use nalgebra::{Point3, Vector3};

use super::camera::RgbdFrame;

/// An HSV colour window that selects one marker's pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct HsvWindow {
    /// Hue at the window's centre, in degrees (0 red, 120 green, 240 blue).
    pub hue_deg: f64,
    /// Half-width of the hue window, in degrees.
    pub hue_tolerance_deg: f64,
    /// Lowest saturation accepted, 0 to 1.
    pub min_saturation: f64,
    /// Lowest value (brightness) accepted, 0 to 1.
    pub min_value: f64,
}

impl HsvWindow {
    /// A window around `hue_deg` with the defaults that separate saturated marker paint
    /// from skin, bed vinyl and grey equipment.
    pub fn around(hue_deg: f64) -> HsvWindow {
        HsvWindow {
            hue_deg,
            hue_tolerance_deg: 25.0,
            min_saturation: 0.6,
            min_value: 0.3,
        }
    }

    /// Whether an RGB8 colour falls inside the window.
    pub fn contains(&self, rgb: [u8; 3]) -> bool {
        let (h, s, v) = hsv_from_rgb(rgb);
        let dh = (h - self.hue_deg).rem_euclid(360.0);
        let dh = dh.min(360.0 - dh);
        s >= self.min_saturation && v >= self.min_value && dh <= self.hue_tolerance_deg
    }
}

/// Hue in degrees [0, 360), saturation and value in [0, 1] of an RGB8 colour.
pub fn hsv_from_rgb(rgb: [u8; 3]) -> (f64, f64, f64) {
    let [r, g, b] = rgb.map(|c| f64::from(c) / 255.0);
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let delta = max - min;
    let hue = if delta <= 0.0 {
        0.0
    } else if max == r {
        60.0 * ((g - b) / delta).rem_euclid(6.0)
    } else if max == g {
        60.0 * ((b - r) / delta + 2.0)
    } else {
        60.0 * ((r - g) / delta + 4.0)
    };
    let saturation = if max <= 0.0 { 0.0 } else { delta / max };
    (hue, saturation, max)
}

/// One marker as a camera sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerObservation {
    /// Geometric centre of the cluster's points, in the camera frame, metres.
    pub centre_in_camera: Point3<f64>,
    /// Pixels in the cluster (colour matched, connected).
    pub pixels: usize,
    /// Of those, pixels with a depth reading (the points the centre is made of).
    pub points: usize,
}

/// Fewest points with depth a cluster needs before its centre is trusted.
pub const MIN_MARKER_POINTS: usize = 20;

/// Finds the marker selected by `window` in `frame`: the 4-connected cluster of matching
/// pixels with the most depth readings, and the area-weighted centroid of its deprojected points (each pixel
/// covers an area proportional to z², so weighting by z² removes the perspective bias
/// towards the near edge). `None` if no cluster has [`MIN_MARKER_POINTS`] depth points.
///
/// The frame must have passed [`RgbdFrame::validate`].
pub fn find_marker(frame: &RgbdFrame, window: &HsvWindow) -> Option<MarkerObservation> {
    let k = frame.intrinsics;
    let (w, h) = (k.width as usize, k.height as usize);
    if frame.validate().is_err() {
        return None;
    }
    let mask: Vec<bool> = frame
        .rgb
        .chunks_exact(3)
        .map(|c| window.contains([c[0], c[1], c[2]]))
        .collect();
    let mut label = vec![u32::MAX; w * h];
    // The cluster with the most depth readings: a large patch of marker colour that
    // dropped out (grazing view) must not hide a smaller one with depth.
    let mut best: Option<(usize, Vec<usize>)> = None;
    let mut stack = Vec::new();
    for seed in 0..w * h {
        if !mask[seed] || label[seed] != u32::MAX {
            continue;
        }
        let mut cluster = Vec::new();
        label[seed] = seed as u32;
        stack.push(seed);
        while let Some(i) = stack.pop() {
            cluster.push(i);
            let (x, y) = (i % w, i / w);
            let neighbours = [
                (x > 0).then(|| i - 1),
                (x + 1 < w).then(|| i + 1),
                (y > 0).then(|| i - w),
                (y + 1 < h).then(|| i + w),
            ];
            for j in neighbours.into_iter().flatten() {
                if mask[j] && label[j] == u32::MAX {
                    label[j] = seed as u32;
                    stack.push(j);
                }
            }
        }
        let with_depth = cluster.iter().filter(|&&i| frame.depth_mm[i] > 0).count();
        if best.as_ref().is_none_or(|(n, _)| with_depth > *n) {
            best = Some((with_depth, cluster));
        }
    }
    let (_, cluster) = best?;
    let mut sum = Vector3::zeros();
    let mut weight = 0.0;
    let mut points = 0;
    for &i in &cluster {
        let mm = frame.depth_mm[i];
        if mm == 0 {
            continue;
        }
        let z_m = f64::from(mm) * 1e-3;
        let p = k.deproject((i % w) as f64, (i / w) as f64, z_m);
        let wgt = z_m * z_m;
        sum += p.coords * wgt;
        weight += wgt;
        points += 1;
    }
    (points >= MIN_MARKER_POINTS).then(|| MarkerObservation {
        centre_in_camera: Point3::from(sum / weight),
        pixels: cluster.len(),
        points,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::camera::Intrinsics;

    #[test]
    fn hsv_of_primaries() {
        let (h, s, v) = hsv_from_rgb([255, 0, 0]);
        assert!(h.abs() < 1e-9 && (s - 1.0).abs() < 1e-9 && (v - 1.0).abs() < 1e-9);
        assert!((hsv_from_rgb([0, 200, 0]).0 - 120.0).abs() < 1e-9);
        assert!((hsv_from_rgb([0, 0, 90]).0 - 240.0).abs() < 1e-9);
        assert_eq!(hsv_from_rgb([80, 80, 80]).1, 0.0);
    }

    #[test]
    fn red_window_wraps_around_zero_hue() {
        let red = HsvWindow::around(0.0);
        assert!(red.contains([230, 20, 40])); // hue ~355
        assert!(red.contains([230, 40, 20])); // hue ~5
        assert!(!red.contains([220, 170, 140])); // skin: low saturation
        assert!(!red.contains([20, 230, 40]));
    }

    #[test]
    fn largest_cluster_centre_comes_from_depth() {
        let k = Intrinsics {
            width: 40,
            height: 30,
            fx: 50.0,
            fy: 50.0,
            cx: 19.5,
            cy: 14.5,
        };
        let mut frame = RgbdFrame {
            camera_id: "cam0".into(),
            capture_time_s: 0.0,
            intrinsics: k,
            depth_mm: vec![1500; k.pixel_count()],
            rgb: vec![128; 3 * k.pixel_count()],
        };
        let mut paint = |u0: usize, v0: usize, size: usize| {
            for v in v0..v0 + size {
                for u in u0..u0 + size {
                    let i = 3 * (v * 40 + u);
                    frame.rgb[i..i + 3].copy_from_slice(&[0, 0, 255]);
                }
            }
        };
        paint(2, 2, 3); // a small blue speck
        paint(20, 10, 6); // the marker: pixels 20..26 x 10..16
        let obs = find_marker(&frame, &HsvWindow::around(240.0));
        let obs = obs.expect("marker found");
        assert_eq!(obs.pixels, 36);
        let expected = k.deproject(22.5, 12.5, 1.5);
        assert!((obs.centre_in_camera - expected).norm() < 1e-9);
        assert!(find_marker(&frame, &HsvWindow::around(120.0)).is_none());
    }
}
