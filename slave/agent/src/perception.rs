//! The ambulance's perception pipeline (Zhang et al. II.A-B, III.A), one frame at a time:
//! capture every camera, deproject into the robot base frame, crop to the region of
//! interest, merge, voxel-downsample, Draco-encode, and describe the result in a
//! [`FrameMeta`]. The sans-IO stages live in `teleecho_slave_core::perception`; this shell
//! owns the drivers, reads the clock around each stage and hands the encoded frame to a
//! [`CloudSink`] (zenoh in the agent, a plain function in the benchmark).

use std::time::{Duration, Instant};

use teleecho_cloud::{CameraPose, CloudFrame, CloudQuality, CodecMeta, DracoParams, FrameMeta};
use teleecho_link::clock;
use teleecho_slave_core::perception::{
    CameraDriver, CameraError, CameraInfo, Cloud, CloudError, CropBox, MarkerSpec, Registration,
    RegistrationError, RgbdFrame, VoxelGrid, VoxelOrder, deproject_cropped, register_camera,
};
use thiserror::Error;

use crate::budget::QualityLevel;

/// How the pipeline turns frames into a cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct PerceptionSettings {
    /// The region of interest (robot base frame), set at start-up around the torso.
    pub crop: CropBox,
    /// Voxel edge for downsampling, metres.
    pub voxel_m: f64,
    /// The order the downsampled points are sent in.
    pub order: VoxelOrder,
    /// Draco settings.
    pub codec: DracoParams,
    /// The co-registration markers, with their positions in the robot base frame.
    pub markers: Vec<MarkerSpec>,
    /// Largest marker residual accepted when registering a camera, metres.
    pub max_residual_m: f64,
}

/// Why the pipeline produced no frame.
#[derive(Debug, Error)]
pub enum PerceptionError {
    /// A camera delivered no frame.
    #[error("camera {camera}: {source}")]
    Camera {
        /// The camera.
        camera: String,
        /// The driver's error.
        source: CameraError,
    },
    /// A camera could not be co-registered.
    #[error(transparent)]
    Registration(#[from] RegistrationError),
    /// A frame could not be deprojected.
    #[error(transparent)]
    Cloud(#[from] CloudError),
    /// The cloud could not be encoded.
    #[error("draco: {0}")]
    Codec(#[from] teleecho_cloud::CodecError),
    /// The frame metadata could not be built.
    #[error("frame metadata: {0}")]
    Meta(#[from] teleecho_cloud::MetaError),
    /// The pipeline has no camera.
    #[error("no camera configured")]
    NoCameras,
    /// Frames were requested before every camera was registered.
    #[error("camera {0} is not co-registered yet")]
    NotRegistered(String),
}

/// Wall-clock time spent in each stage of one frame, seconds.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// Waiting for and reading every camera (the simulator renders here).
    pub capture_s: f64,
    /// Deprojection, transform, crop and merge of all cameras.
    pub deproject_s: f64,
    /// Voxel downsampling.
    pub downsample_s: f64,
    /// Draco encoding and metadata.
    pub encode_s: f64,
}

/// One encoded frame, ready to publish.
#[derive(Debug, Clone)]
pub struct EncodedFrame {
    /// The Draco bitstream (the zenoh payload).
    pub payload: Vec<u8>,
    /// The metadata (the zenoh attachment is its JSON).
    pub meta: FrameMeta,
    /// Pixels with a depth reading, all cameras.
    pub depth_points: usize,
    /// Points inside the region of interest, before downsampling.
    pub cropped_points: usize,
    /// Where the time went.
    pub stages: StageTimes,
    /// The monotonic instant of the oldest camera's capture, for in-process latency.
    pub captured_at: Instant,
}

/// Where encoded frames go.
pub trait CloudSink {
    /// Publishes one frame; must not block on a slow receiver (latest-value semantics).
    fn publish(&mut self, frame: &EncodedFrame) -> Result<(), String>;
}

/// The pipeline: cameras, their registrations, and reusable buffers.
pub struct Perception {
    cameras: Vec<Box<dyn CameraDriver>>,
    infos: Vec<CameraInfo>,
    registrations: Vec<Option<Registration>>,
    settings: PerceptionSettings,
    /// The region of interest as configured; a quality level narrows it from this.
    configured_crop: CropBox,
    level: u32,
    merged: Cloud,
    downsampled: Cloud,
    grid: VoxelGrid,
    sequence: u64,
    epoch: Instant,
}

fn seconds_since(start: Instant) -> f64 {
    (clock::now() - start).as_secs_f64()
}

impl Perception {
    /// A pipeline over `cameras`. `epoch` is the agent's monotonic epoch: capture times in
    /// the metadata are seconds since it.
    pub fn new(
        cameras: Vec<Box<dyn CameraDriver>>,
        settings: PerceptionSettings,
        epoch: Instant,
    ) -> Perception {
        let infos = cameras.iter().map(|c| c.info()).collect();
        let registrations = cameras.iter().map(|_| None).collect();
        Perception {
            cameras,
            infos,
            registrations,
            configured_crop: settings.crop,
            level: 0,
            settings,
            merged: Cloud::default(),
            downsampled: Cloud::default(),
            grid: VoxelGrid::new(),
            sequence: 0,
            epoch,
        }
    }

    /// The downsampled cloud of the last frame (what was encoded), robot base frame.
    pub fn last_cloud(&self) -> &Cloud {
        &self.downsampled
    }

    /// Seconds since the pipeline's epoch, on the agent's monotonic clock.
    pub fn seconds_since_epoch(&self) -> f64 {
        seconds_since(self.epoch)
    }

    /// The settings in use.
    pub fn settings(&self) -> &PerceptionSettings {
        &self.settings
    }

    /// Codes the next frames at `quality` (level `level` of the uplink budget's ladder):
    /// its voxel and step, the configured region narrowed across the bed by its width
    /// scale (about the region's centre).
    pub fn set_quality(&mut self, level: usize, quality: &QualityLevel) {
        self.settings.voxel_m = quality.voxel_m;
        self.settings.codec.precision_m = quality.precision_m;
        let mut crop = self.configured_crop;
        crop.half_extent_m.x *= quality.region_width_scale.clamp(0.0, 1.0);
        self.settings.crop = crop;
        self.level = u32::try_from(level).unwrap_or(u32::MAX);
    }

    /// The cameras' static facts.
    pub fn cameras(&self) -> &[CameraInfo] {
        &self.infos
    }

    /// The current registrations, one per camera (`None`: not registered yet).
    pub fn registrations(&self) -> &[Option<Registration>] {
        &self.registrations
    }

    /// Captures one frame from every camera and co-registers each (at start-up and on
    /// request). A camera that fails keeps its previous registration; the first error is
    /// returned after every camera was tried.
    pub fn register(&mut self) -> Result<&[Option<Registration>], PerceptionError> {
        let mut first_error = None;
        for i in 0..self.cameras.len() {
            let result = self.capture(i).and_then(|frame| {
                Ok(register_camera(
                    &frame,
                    &self.settings.markers,
                    self.settings.max_residual_m,
                )?)
            });
            match result {
                Ok(registration) => self.registrations[i] = Some(registration),
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
        match first_error {
            Some(e) => Err(e),
            None => Ok(&self.registrations),
        }
    }

    fn capture(&mut self, i: usize) -> Result<RgbdFrame, PerceptionError> {
        let camera = &mut self.cameras[i];
        let frame = camera.capture().map_err(|source| PerceptionError::Camera {
            camera: self.infos[i].id.clone(),
            source,
        })?;
        frame.validate().map_err(|source| PerceptionError::Camera {
            camera: self.infos[i].id.clone(),
            source,
        })?;
        Ok(frame)
    }

    /// Counts the last frame as published: the next frame gets the next sequence number,
    /// so `sequence` counts published frames and a gap is a frame lost on the way.
    pub fn mark_published(&mut self) {
        self.sequence += 1;
    }

    /// Captures, processes and encodes the next frame. Its sequence number is the count of
    /// frames [marked published](Self::mark_published) so far.
    pub fn next_frame(&mut self) -> Result<EncodedFrame, PerceptionError> {
        if self.cameras.is_empty() {
            return Err(PerceptionError::NoCameras);
        }
        let start = clock::now();
        let mut frames = Vec::with_capacity(self.cameras.len());
        for i in 0..self.cameras.len() {
            frames.push(self.capture(i)?);
        }
        let capture_s = seconds_since(start);

        let t = clock::now();
        self.merged.clear();
        let mut depth_points = 0;
        let mut poses = Vec::with_capacity(frames.len());
        for (i, frame) in frames.iter().enumerate() {
            let Some(registration) = &self.registrations[i] else {
                return Err(PerceptionError::NotRegistered(self.infos[i].id.clone()));
            };
            let info = &self.infos[i];
            depth_points += deproject_cropped(
                frame,
                &registration.robot_base_from_camera,
                &self.settings.crop,
                (info.min_depth_m, info.max_depth_m),
                &mut self.merged,
            )?;
            poses.push(camera_pose(&info.id, registration));
        }
        let cropped_points = self.merged.len();
        let deproject_s = seconds_since(t);

        let t = clock::now();
        self.grid.downsample(
            &self.merged,
            self.settings.voxel_m,
            self.settings.order,
            &mut self.downsampled,
        )?;
        let downsample_s = seconds_since(t);

        let t = clock::now();
        let encoded = teleecho_cloud::encode(
            &self.downsampled.points_m,
            Some(&self.downsampled.colours),
            &self.settings.codec,
        )?;
        let capture_time_s = frames
            .iter()
            .map(|f| f.capture_time_s)
            .fold(f64::INFINITY, f64::min);
        let now = clock::now();
        let publish_time_unix_ns = clock::unix_now_ns();
        let captured_at = self.epoch + Duration::from_secs_f64(capture_time_s.max(0.0));
        let since_capture_ns =
            u64::try_from(now.saturating_duration_since(captured_at).as_nanos()).unwrap_or(0);
        let meta = FrameMeta {
            sequence: self.sequence,
            capture_time_s,
            capture_time_unix_ns: publish_time_unix_ns.saturating_sub(since_capture_ns),
            publish_time_unix_ns,
            camera_ids: self.infos.iter().map(|i| i.id.clone()).collect(),
            robot_base_from_camera: poses,
            codec: CodecMeta::from_encoded(&encoded),
            frame: CloudFrame::RobotBase,
            quality: Some(CloudQuality {
                points: self.downsampled.len() as u64,
                voxel_m: self.settings.voxel_m,
                precision_m: self.settings.codec.precision_m,
                region_half_extent_m: self.settings.crop.half_extent_m.into(),
                level: self.level,
            }),
            budget: None,
        };
        meta.validate()?;
        let encode_s = seconds_since(t);
        Ok(EncodedFrame {
            payload: encoded.bytes,
            meta,
            depth_points,
            cropped_points,
            stages: StageTimes {
                capture_s,
                deproject_s,
                downsample_s,
                encode_s,
            },
            captured_at,
        })
    }
}

/// A registration as the wire's [`CameraPose`].
pub fn camera_pose(camera_id: &str, registration: &Registration) -> CameraPose {
    let iso = registration.robot_base_from_camera;
    let q = iso.rotation.into_inner();
    CameraPose {
        camera_id: camera_id.to_owned(),
        translation_m: iso.translation.vector.into(),
        rotation_xyzw: [q.i, q.j, q.k, q.w],
    }
}
