//! The camera driver trait and the RGB-D frame it delivers.
//!
//! A real Kinect (OpenNI), RealSense or Azure Kinect driver implements [`CameraDriver`]
//! the same way the simulator does: it delivers colour registered to depth (one pixel grid,
//! one set of intrinsics), depth in millimetres as the sensors' Z16 format does, and the
//! capture time on the agent's monotonic clock.

use nalgebra::{Point3, Vector3};
use thiserror::Error;

/// Pinhole intrinsics of a depth camera whose colour image is registered to depth.
///
/// Pixel `(u, v)` (column, row; the centre of the top-left pixel is `(0, 0)`) sees the ray
/// through `((u - cx) / fx, (v - cy) / fy, 1)` in the camera frame (x right, y down,
/// z forward: the OpenCV convention, see docs/frames.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Focal length along x, in pixels.
    pub fx: f64,
    /// Focal length along y, in pixels.
    pub fy: f64,
    /// Principal point, x, in pixels.
    pub cx: f64,
    /// Principal point, y, in pixels.
    pub cy: f64,
}

impl Intrinsics {
    /// The Kinect v1 (first generation) depth camera at 640x480: f = 525 px, principal
    /// point at the image centre (the values ROS's openni driver uses by default).
    pub fn kinect_v1() -> Intrinsics {
        Intrinsics {
            width: 640,
            height: 480,
            fx: 525.0,
            fy: 525.0,
            cx: 319.5,
            cy: 239.5,
        }
    }

    /// Number of pixels in one image.
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// The camera-frame point seen at pixel `(u, v)` at depth `z_m` along the optical axis.
    pub fn deproject(&self, u: f64, v: f64, z_m: f64) -> Point3<f64> {
        Point3::new(
            (u - self.cx) / self.fx * z_m,
            (v - self.cy) / self.fy * z_m,
            z_m,
        )
    }

    /// The pixel `(u, v)` a camera-frame point projects to, or `None` behind the camera.
    pub fn project(&self, p_camera: &Point3<f64>) -> Option<(f64, f64)> {
        (p_camera.z > 1e-9).then(|| {
            (
                self.fx * p_camera.x / p_camera.z + self.cx,
                self.fy * p_camera.y / p_camera.z + self.cy,
            )
        })
    }

    /// Unit direction of the ray through pixel `(u, v)`, in the camera frame.
    pub fn ray(&self, u: f64, v: f64) -> Vector3<f64> {
        self.deproject(u, v, 1.0).coords.normalize()
    }
}

/// Static facts about one camera: what the pipeline needs before the first frame.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraInfo {
    /// Stable identifier, e.g. `"cam0"` or a serial number; goes into frame metadata.
    pub id: String,
    /// Intrinsics shared by the registered colour and depth images.
    pub intrinsics: Intrinsics,
    /// Nominal frame rate, in frames per second.
    pub rate_hz: f64,
    /// Closest valid depth, in metres (the Kinect v1's default mode: 0.8 m).
    pub min_depth_m: f64,
    /// Farthest valid depth, in metres (Kinect v1: 4 m).
    pub max_depth_m: f64,
}

/// One registered colour + depth capture.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbdFrame {
    /// Which camera took it ([`CameraInfo::id`]).
    pub camera_id: String,
    /// Capture time on the agent's monotonic clock, in seconds (the exposure's midpoint as
    /// well as the driver knows it).
    pub capture_time_s: f64,
    /// Intrinsics of both images.
    pub intrinsics: Intrinsics,
    /// Depth along the optical axis in millimetres, row-major, `width * height` values;
    /// 0 means no reading (out of range, dropout, shadow).
    pub depth_mm: Vec<u16>,
    /// Colour registered to depth, row-major RGB8, `3 * width * height` bytes.
    pub rgb: Vec<u8>,
}

impl RgbdFrame {
    /// Checks that the buffers match the intrinsics, so consumers may index without fear.
    pub fn validate(&self) -> Result<(), CameraError> {
        let pixels = self.intrinsics.pixel_count();
        if pixels == 0 {
            return Err(CameraError::BadFrame("zero-sized image".into()));
        }
        if self.depth_mm.len() != pixels {
            return Err(CameraError::BadFrame(format!(
                "{} depth values for {} pixels",
                self.depth_mm.len(),
                pixels
            )));
        }
        if self.rgb.len() != 3 * pixels {
            return Err(CameraError::BadFrame(format!(
                "{} colour bytes for {} pixels",
                self.rgb.len(),
                pixels
            )));
        }
        if !self.capture_time_s.is_finite() {
            return Err(CameraError::BadFrame("capture time is not finite".into()));
        }
        Ok(())
    }

    /// Depth at pixel `(u, v)` in metres, or `None` where there is no reading.
    pub fn depth_m(&self, u: u32, v: u32) -> Option<f64> {
        let i = v as usize * self.intrinsics.width as usize + u as usize;
        match self.depth_mm.get(i) {
            Some(&mm) if mm > 0 => Some(f64::from(mm) * 1e-3),
            _ => None,
        }
    }

    /// Colour at pixel `(u, v)`.
    pub fn rgb_at(&self, u: u32, v: u32) -> Option<[u8; 3]> {
        let i = 3 * (v as usize * self.intrinsics.width as usize + u as usize);
        self.rgb.get(i..i + 3).map(|c| [c[0], c[1], c[2]])
    }
}

/// Why a camera produced no frame.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CameraError {
    /// The device is gone (unplugged, powered off, simulator stopped).
    #[error("camera disconnected: {0}")]
    Disconnected(String),
    /// No frame arrived within the driver's deadline.
    #[error("camera timed out waiting for a frame")]
    Timeout,
    /// A frame arrived but is unusable (wrong size, bad timestamp).
    #[error("bad frame: {0}")]
    BadFrame(String),
}

/// What a real RGB-D driver implements, and the simulator too.
///
/// `capture` blocks until the camera's next frame (real devices free-run at their rate);
/// drivers must not queue frames: a caller that falls behind gets the newest frame.
pub trait CameraDriver: Send {
    /// Static facts about this camera.
    fn info(&self) -> CameraInfo;
    /// The next frame, with its capture time.
    fn capture(&mut self) -> Result<RgbdFrame, CameraError>;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn project_inverts_deproject() {
        let k = Intrinsics::kinect_v1();
        let p = k.deproject(100.0, 400.0, 1.7);
        let (u, v) = k.project(&p).unwrap_or((0.0, 0.0));
        assert!((u - 100.0).abs() < 1e-9 && (v - 400.0).abs() < 1e-9);
        assert!(k.project(&Point3::new(0.0, 0.0, -1.0)).is_none());
    }

    #[test]
    fn validate_refuses_mismatched_buffers() {
        let k = Intrinsics::kinect_v1();
        let mut frame = RgbdFrame {
            camera_id: "cam0".into(),
            capture_time_s: 0.0,
            intrinsics: k,
            depth_mm: vec![0; k.pixel_count()],
            rgb: vec![0; 3 * k.pixel_count()],
        };
        assert!(frame.validate().is_ok());
        frame.rgb.pop();
        assert!(matches!(frame.validate(), Err(CameraError::BadFrame(_))));
        frame.rgb.push(0);
        frame.capture_time_s = f64::NAN;
        assert!(frame.validate().is_err());
    }
}
