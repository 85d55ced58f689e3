//! Every GL object the viewport owns, and what each frame uploads into them: the cloud
//! and the meshes only when they changed (an [`UploadKey`] per layer), the lines every
//! frame (they face the camera). The GL calls are in `program` and `mesh`.

use std::sync::Arc;

use glow::HasContext as _;
use nalgebra::{Isometry3, Point3, Vector3};

use super::error::ViewportError;
use super::mesh::{GpuMesh, colour_attr, float_attr, gpu_mesh, shaded_gpu_mesh};
use super::program::Programs;
use crate::camera::OrbitCamera;
use crate::geometry::{self, ProbePart};
use crate::scene::{LineLayer, MeshLayer, PointLayer, Sphere};

/// Icosphere subdivisions for [`Sphere`]s: 320 triangles, round at cursor sizes.
const SPHERE_SUBDIVISIONS: u32 = 2;

/// What one frame's callback draws: the camera and the scene's layers (big arrays shared
/// through their `Arc`s, not copied).
pub(super) struct FrameData {
    pub(super) camera: OrbitCamera,
    pub(super) points: Option<PointLayer>,
    pub(super) meshes: Vec<MeshLayer>,
    pub(super) lines: Vec<LineLayer>,
    pub(super) spheres: Vec<Sphere>,
    pub(super) probe: Option<Isometry3<f32>>,
    pub(super) line_width_px: f32,
}

/// Identifies uploaded data: the layer's version and its arrays' allocations, so a
/// different `Arc` is uploaded even if the app forgot to bump the version.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct UploadKey {
    version: u64,
    first: usize,
    second: usize,
}

/// One of the scene's meshes on the GPU, with what it was uploaded from.
pub(super) struct UploadedMesh {
    pub(super) mesh: GpuMesh,
    key: Option<UploadKey>,
    /// Centre of the mesh's bounding box (world, m), for sorting transparent meshes.
    pub(super) centre_m: Point3<f32>,
}

/// The viewport's GL objects: the programs, the cloud's, lines', sphere's and probe's
/// buffers, and one buffer set per scene mesh.
pub(super) struct Gpu {
    pub(super) embedded: bool,
    pub(super) destroyed: bool,
    pub(super) programs: Programs,
    pub(super) points: GpuMesh,
    points_key: Option<UploadKey>,
    pub(super) lines: GpuMesh,
    pub(super) sphere: GpuMesh,
    pub(super) probe: GpuMesh,
    pub(super) probe_parts: Vec<ProbePart>,
    pub(super) meshes: Vec<UploadedMesh>,
}

fn upload_key<A, B>(version: u64, first: &Arc<A>, second: &Arc<B>) -> UploadKey {
    UploadKey {
        version,
        first: Arc::as_ptr(first) as usize,
        second: Arc::as_ptr(second) as usize,
    }
}

impl Gpu {
    /// Links the programs and creates the buffers (the sphere's and the probe's filled).
    pub(super) fn new(gl: &glow::Context) -> Result<Gpu, ViewportError> {
        let embedded = gl.version().is_embedded;
        let programs = Programs::new(gl)?;
        let points = gpu_mesh(gl, 16, &[float_attr(0, 3, 0), colour_attr(1, 12)], false)?;
        let lines = gpu_mesh(
            gl,
            32,
            &[
                float_attr(0, 3, 0),
                float_attr(1, 3, 12),
                float_attr(2, 1, 24),
                colour_attr(3, 28),
            ],
            false,
        )?;
        let mut sphere = shaded_gpu_mesh(gl)?;
        sphere.upload_indexed(gl, &geometry::icosphere(SPHERE_SUBDIVISIONS));
        let model = geometry::probe_model();
        let mut probe = shaded_gpu_mesh(gl)?;
        probe.upload_indexed(gl, &model.mesh);
        Ok(Gpu {
            embedded,
            destroyed: false,
            programs,
            points,
            points_key: None,
            lines,
            sphere,
            probe,
            probe_parts: model.parts,
            meshes: Vec::new(),
        })
    }

    /// Deletes every GL object, once; later frames draw nothing.
    pub(super) fn destroy(&mut self, gl: &glow::Context) {
        if self.destroyed {
            return;
        }
        self.destroyed = true;
        for m in [&self.points, &self.lines, &self.sphere, &self.probe] {
            m.delete(gl);
        }
        for m in &self.meshes {
            m.mesh.delete(gl);
        }
        self.meshes.clear();
        self.programs.delete(gl);
    }

    /// Uploads what changed since the last frame.
    pub(super) fn upload(&mut self, gl: &glow::Context, frame: &FrameData) {
        match &frame.points {
            Some(layer) => {
                let key = upload_key(layer.version, &layer.positions_m, &layer.colours);
                if self.points_key != Some(key) {
                    let vertices = geometry::point_vertices(&layer.positions_m, &layer.colours);
                    self.points.upload_vertices(gl, &vertices);
                    self.points_key = Some(key);
                }
            }
            None => self.points.count = 0,
        }
        for (i, layer) in frame.meshes.iter().enumerate() {
            if i == self.meshes.len() {
                match shaded_gpu_mesh(gl) {
                    Ok(mesh) => self.meshes.push(UploadedMesh {
                        mesh,
                        key: None,
                        centre_m: Point3::origin(),
                    }),
                    // Out of GL objects: draw the meshes we have.
                    Err(_) => break,
                }
            }
            let Some(slot) = self.meshes.get_mut(i) else {
                break;
            };
            let key = upload_key(layer.version, &layer.positions_m, &layer.triangles);
            if slot.key != Some(key) {
                let shaded = geometry::shade_mesh(&layer.positions_m, &layer.triangles);
                slot.mesh.upload_indexed(gl, &shaded);
                slot.centre_m = bounding_centre(&layer.positions_m);
                slot.key = Some(key);
            }
        }
        let vertices = geometry::line_vertices(
            frame
                .lines
                .iter()
                .map(|l| (&l.points_m[..], &l.colours[..])),
            &frame.camera.view_from_world(),
            frame.camera.clip_planes_m().0,
        );
        self.lines.upload_vertices(gl, &vertices);
    }
}

/// Centre of the finite points' bounding box (the origin if there are none).
fn bounding_centre(positions_m: &[[f32; 3]]) -> Point3<f32> {
    let mut lo = Vector3::repeat(f32::INFINITY);
    let mut hi = Vector3::repeat(f32::NEG_INFINITY);
    for p in positions_m
        .iter()
        .filter(|p| p.iter().all(|v| v.is_finite()))
    {
        let p = Vector3::from(*p);
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    }
    if lo.iter().all(|v| v.is_finite()) {
        Point3::from((lo + hi) * 0.5)
    } else {
        Point3::origin()
    }
}
