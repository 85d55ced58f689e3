//! The probe the arm holds: where its tip sits on the flange and the size of its face.

use nalgebra::Isometry3;

/// Distance from the flange face to the face of the default linear probe, along the flange
/// z axis, metres (probe, F/T sensor and adapter together).
pub const PROBE_TIP_OFFSET_M: f64 = 0.16;

/// Length of the default linear probe's face along its array (probe x), metres.
pub const LINEAR_FACE_LENGTH_M: f64 = 0.04;

/// Width of the default linear probe's face across its array (probe y), metres.
pub const LINEAR_FACE_WIDTH_M: f64 = 0.01;

/// The name the description gives the default probe.
pub const LINEAR_MODEL_NAME: &str = "linear 40 mm";

/// The tool transform of the default linear probe: the probe tip [`PROBE_TIP_OFFSET_M`]
/// along the flange z axis, its axes aligned with the flange's (probe z out of the flange,
/// into the patient; probe x along the flange x, the transducer array).
pub fn default_probe_tool() -> Isometry3<f64> {
    Isometry3::translation(0.0, 0.0, PROBE_TIP_OFFSET_M)
}

/// A probe on the flange: its tool transform and its face (the `probe_tip` frame of
/// docs/frames.md is the middle of the face, z into the patient, x along the array).
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeModel {
    /// The probe's name, for logs and the screen.
    pub model: String,
    /// The tool transform: the probe tip in the flange frame.
    pub flange_from_probe_tip: Isometry3<f64>,
    /// The face's length along the array (probe x), metres.
    pub face_length_m: f64,
    /// The face's width across the array (probe y), metres.
    pub face_width_m: f64,
}

impl ProbeModel {
    /// The default linear probe mounted with `flange_from_probe_tip`.
    pub fn linear(flange_from_probe_tip: Isometry3<f64>) -> ProbeModel {
        ProbeModel {
            model: LINEAR_MODEL_NAME.into(),
            flange_from_probe_tip,
            face_length_m: LINEAR_FACE_LENGTH_M,
            face_width_m: LINEAR_FACE_WIDTH_M,
        }
    }

    /// Half the face's length: how far the face reaches either side of the tip along the
    /// array, metres (the radius clearances allow for).
    pub fn face_half_length_m(&self) -> f64 {
        self.face_length_m / 2.0
    }
}

impl Default for ProbeModel {
    /// The default linear probe on the default tool transform.
    fn default() -> Self {
        ProbeModel::linear(default_probe_tool())
    }
}
