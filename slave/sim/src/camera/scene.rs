//! [`Scene`]: what the simulated cameras see, as coloured triangles in the bed frame.
//!
//! A scene is one indexed triangle mesh (bed frame, metres) with a colour per triangle and
//! named parts (ranges of triangle ids), so a test can ask which part a pixel shows. The
//! builders add the ambulance's contents: the bed, an optional floor, the patient's
//! surface, the three registration markers (see [`super::markers`]) and the arm as an
//! occluder (see [`super::arm_geometry`]).

use std::ops::Range;

use nalgebra::{Isometry3, Point3, Vector3};

use teleecho_body::BodyMesh;

/// An 8-bit RGB colour.
pub type Rgb = [u8; 3];

/// Skin colour of the patient (a mid tone; shading and noise vary it per pixel).
pub const SKIN_RGB: Rgb = [205, 160, 130];
/// Colour of the bed's vinyl mattress: grey-blue, unsaturated so marker colour windows
/// reject it.
pub const BED_RGB: Rgb = [95, 110, 135];
/// Colour of the ambulance floor.
pub const FLOOR_RGB: Rgb = [70, 70, 72];
/// Colour of the arm's links (the iiwa's light grey).
pub const ARM_RGB: Rgb = [215, 215, 210];
/// Colour of the ultrasound probe and its F/T sensor.
pub const PROBE_RGB: Rgb = [55, 55, 60];

/// Part name of the bed box.
pub const BED_PART: &str = "bed";
/// Part name of the floor.
pub const FLOOR_PART: &str = "floor";
/// Part name of the patient's surface.
pub const BODY_PART: &str = "body";
/// Part name of the arm's links.
pub const ARM_PART: &str = "arm";
/// Part name of the probe and F/T sensor.
pub const PROBE_PART: &str = "probe";

/// A named range of triangle ids in a [`Scene`], so renders can be attributed to objects.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScenePart {
    /// What it is, e.g. [`BODY_PART`] or a marker's name.
    pub name: String,
    /// Its triangle ids (indices into the scene's triangles).
    pub triangles: Range<u32>,
}

/// The bed as a box: its top face is the bed frame's `z = 0`, centred on the origin in x
/// and y (docs/frames.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bed {
    /// Extent across the bed (bed x), metres.
    pub width_m: f64,
    /// Extent along the bed (bed y), metres.
    pub length_m: f64,
    /// Thickness below the top, metres.
    pub thickness_m: f64,
    /// Colour.
    pub rgb: Rgb,
}

impl Default for Bed {
    /// An ambulance stretcher: 0.9 m wide, 2.0 m long, 0.5 m thick, grey-blue.
    fn default() -> Self {
        Bed {
            width_m: 0.9,
            length_m: 2.0,
            thickness_m: 0.5,
            rgb: BED_RGB,
        }
    }
}

/// Coloured triangles in the bed frame. See the module docs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Scene {
    vertices_in_bed: Vec<Point3<f64>>,
    triangles: Vec<[u32; 3]>,
    triangle_rgb: Vec<Rgb>,
    single_sided: Vec<bool>,
    parts: Vec<ScenePart>,
}

impl Scene {
    /// An empty scene.
    pub fn new() -> Scene {
        Scene::default()
    }

    /// Vertex positions, bed frame, metres.
    pub fn vertices_in_bed(&self) -> &[Point3<f64>] {
        &self.vertices_in_bed
    }

    /// Vertex positions to move in place (e.g. a breathing patient's), bed frame, metres.
    pub fn vertices_in_bed_mut(&mut self) -> &mut [Point3<f64>] {
        &mut self.vertices_in_bed
    }

    /// Triangles as indices into [`Scene::vertices_in_bed`]; a triangle's id is its index.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Colour of each triangle (same indexing as [`Scene::triangles`]).
    pub fn triangle_rgb(&self) -> &[Rgb] {
        &self.triangle_rgb
    }

    /// Whether each triangle is seen only from its front (counter-clockwise) side: the
    /// renderer skips it when it faces away, as it is then hidden by the rest of its
    /// closed mesh (same indexing as [`Scene::triangles`]).
    pub fn single_sided(&self) -> &[bool] {
        &self.single_sided
    }

    /// The named parts, in the order they were added.
    pub fn parts(&self) -> &[ScenePart] {
        &self.parts
    }

    /// The first part called `name`.
    pub fn part(&self, name: &str) -> Option<&ScenePart> {
        self.parts.iter().find(|p| p.name == name)
    }

    /// The part a triangle id belongs to.
    pub fn part_of(&self, triangle: u32) -> Option<&ScenePart> {
        self.parts.iter().find(|p| p.triangles.contains(&triangle))
    }

    /// Adds a mesh (bed frame) in one colour as part `name`, drawn from both sides (no
    /// assumption about its winding); triangles whose indices fall outside
    /// `vertices_in_bed` are skipped. Returns the part's triangle ids.
    pub fn add_mesh(
        &mut self,
        name: &str,
        vertices_in_bed: &[Point3<f64>],
        triangles: &[[u32; 3]],
        rgb: Rgb,
    ) -> Range<u32> {
        self.add_mesh_sided(name, vertices_in_bed, triangles, rgb, false)
    }

    /// [`Scene::add_mesh`] for a closed mesh wound counter-clockwise seen from outside:
    /// its triangles facing away from a camera are skipped (half the work).
    pub fn add_outward_mesh(
        &mut self,
        name: &str,
        vertices_in_bed: &[Point3<f64>],
        triangles: &[[u32; 3]],
        rgb: Rgb,
    ) -> Range<u32> {
        self.add_mesh_sided(name, vertices_in_bed, triangles, rgb, true)
    }

    fn add_mesh_sided(
        &mut self,
        name: &str,
        vertices_in_bed: &[Point3<f64>],
        triangles: &[[u32; 3]],
        rgb: Rgb,
        single_sided: bool,
    ) -> Range<u32> {
        let base = self.vertices_in_bed.len();
        let first = self.triangles.len();
        self.vertices_in_bed.extend_from_slice(vertices_in_bed);
        let n = vertices_in_bed.len();
        for t in triangles {
            if t.iter().all(|&i| (i as usize) < n) {
                self.triangles.push(t.map(|i| (i as usize + base) as u32));
                self.triangle_rgb.push(rgb);
                self.single_sided.push(single_sided);
            }
        }
        self.close_part(name, first)
    }

    /// Adds the patient's surface (bed frame) in [`SKIN_RGB`] as [`BODY_PART`]; a
    /// [`BodyMesh`] faces outwards (counter-clockwise seen from outside), so it is added
    /// with [`Scene::add_outward_mesh`].
    pub fn add_body(&mut self, surface_in_bed: &BodyMesh) -> Range<u32> {
        self.add_outward_mesh(
            BODY_PART,
            &surface_in_bed.vertices_m,
            &surface_in_bed.triangles,
            SKIN_RGB,
        )
    }

    /// Adds the bed box as [`BED_PART`].
    pub fn add_bed(&mut self, bed: &Bed) -> Range<u32> {
        let first = self.triangles.len();
        let bed_from_box = Isometry3::translation(0.0, 0.0, -0.5 * bed.thickness_m);
        let half = Vector3::new(bed.width_m, bed.length_m, bed.thickness_m) * 0.5;
        self.push_box(&bed_from_box, &half, bed.rgb);
        self.close_part(BED_PART, first)
    }

    /// Adds a square floor `half_extent_m` either side of the origin at height `z_m` (bed
    /// frame; the ambulance floor is about 0.9 m below a stretcher's top), as
    /// [`FLOOR_PART`]. It gives the cameras a background where the bed ends.
    pub fn add_floor(&mut self, z_m: f64, half_extent_m: f64) -> Range<u32> {
        let first = self.triangles.len();
        let h = half_extent_m;
        let base = self.vertex_count();
        for (x, y) in [(-h, -h), (h, -h), (h, h), (-h, h)] {
            self.vertices_in_bed.push(Point3::new(x, y, z_m));
        }
        self.push_triangle([base, base + 1, base + 2], FLOOR_RGB);
        self.push_triangle([base, base + 2, base + 3], FLOOR_RGB);
        self.close_part(FLOOR_PART, first)
    }

    /// Adds a box with half extents `half_m` centred on `bed_from_box`'s origin, outward
    /// faces counter-clockwise, as part `name`.
    pub fn add_box(
        &mut self,
        name: &str,
        bed_from_box: &Isometry3<f64>,
        half_m: &Vector3<f64>,
        rgb: Rgb,
    ) -> Range<u32> {
        let first = self.triangles.len();
        self.push_box(bed_from_box, half_m, rgb);
        self.close_part(name, first)
    }

    /// Adds a closed cylinder of radius `radius_m` from `a_in_bed` to `b_in_bed` with
    /// `segments` sides (at least 3), as part `name`. A zero-length axis adds nothing.
    pub fn add_cylinder(
        &mut self,
        name: &str,
        a_in_bed: &Point3<f64>,
        b_in_bed: &Point3<f64>,
        radius_m: f64,
        segments: u32,
        rgb: Rgb,
    ) -> Range<u32> {
        let first = self.triangles.len();
        self.push_cylinder(a_in_bed, b_in_bed, radius_m, segments, rgb);
        self.close_part(name, first)
    }

    pub(crate) fn push_cylinder(
        &mut self,
        a: &Point3<f64>,
        b: &Point3<f64>,
        radius_m: f64,
        segments: u32,
        rgb: Rgb,
    ) {
        let Some(axis) = (b - a).try_normalize(1e-12) else {
            return;
        };
        // Any vector not parallel to the axis gives the cross-section's basis.
        let helper = if axis.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let (Some(e1), n) = (axis.cross(&helper).try_normalize(1e-12), segments.max(3)) else {
            return;
        };
        let e2 = axis.cross(&e1);
        let base = self.vertex_count();
        self.vertices_in_bed.push(*a);
        self.vertices_in_bed.push(*b);
        for k in 0..n {
            let angle = std::f64::consts::TAU * f64::from(k) / f64::from(n);
            let offset = (e1 * angle.cos() + e2 * angle.sin()) * radius_m;
            self.vertices_in_bed.push(a + offset);
            self.vertices_in_bed.push(b + offset);
        }
        for k in 0..n {
            let (i, j) = (base + 2 + 2 * k, base + 2 + 2 * ((k + 1) % n));
            // Side (outward, counter-clockwise about the axis), then the two caps.
            self.push_triangle([i, j, j + 1], rgb);
            self.push_triangle([i, j + 1, i + 1], rgb);
            self.push_triangle([base, j, i], rgb);
            self.push_triangle([base + 1, i + 1, j + 1], rgb);
        }
    }

    pub(crate) fn push_box(
        &mut self,
        bed_from_box: &Isometry3<f64>,
        half: &Vector3<f64>,
        rgb: Rgb,
    ) {
        let base = self.vertex_count();
        for k in 0..8u32 {
            let sign = |bit: u32| if k & bit == 0 { -1.0 } else { 1.0 };
            let corner = Point3::new(sign(1) * half.x, sign(2) * half.y, sign(4) * half.z);
            self.vertices_in_bed.push(bed_from_box * corner);
        }
        // Corner k has x from bit 0, y from bit 1, z from bit 2.
        const QUADS: [[u32; 4]; 6] = [
            [0, 2, 3, 1], // -z
            [4, 5, 7, 6], // +z
            [0, 1, 5, 4], // -y
            [2, 6, 7, 3], // +y
            [0, 4, 6, 2], // -x
            [1, 3, 7, 5], // +x
        ];
        for q in QUADS {
            self.push_triangle([base + q[0], base + q[1], base + q[2]], rgb);
            self.push_triangle([base + q[0], base + q[2], base + q[3]], rgb);
        }
    }

    pub(crate) fn vertex_count(&self) -> u32 {
        self.vertices_in_bed.len() as u32
    }

    pub(crate) fn push_vertex(&mut self, p: Point3<f64>) -> u32 {
        self.vertices_in_bed.push(p);
        self.vertex_count() - 1
    }

    /// Adds a single-sided triangle (the built-in shapes are closed and wound outwards).
    pub(crate) fn push_triangle(&mut self, t: [u32; 3], rgb: Rgb) {
        self.triangles.push(t);
        self.triangle_rgb.push(rgb);
        self.single_sided.push(true);
    }

    pub(crate) fn triangle_count(&self) -> u32 {
        self.triangles.len() as u32
    }

    /// Records the triangles from `first` to the end as part `name`.
    pub(crate) fn close_part(&mut self, name: &str, first: usize) -> Range<u32> {
        let range = first as u32..self.triangles.len() as u32;
        self.parts.push(ScenePart {
            name: name.to_owned(),
            triangles: range.clone(),
        });
        range
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_are_ranges_of_triangle_ids() {
        let mut scene = Scene::new();
        let bed = scene.add_bed(&Bed::default());
        assert_eq!(bed, 0..12);
        let cyl = scene.add_cylinder(
            "c",
            &Point3::origin(),
            &Point3::new(0.0, 0.0, 1.0),
            0.1,
            8,
            ARM_RGB,
        );
        assert_eq!(cyl, 12..12 + 32);
        assert_eq!(scene.part_of(13).map(|p| p.name.as_str()), Some("c"));
        assert_eq!(scene.part_of(3).map(|p| p.name.as_str()), Some(BED_PART));
        assert_eq!(scene.triangle_rgb().len(), scene.triangles().len());
        // The bed's top is z = 0.
        let top = scene
            .vertices_in_bed()
            .iter()
            .take(8)
            .map(|v| v.z)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(top.abs() < 1e-12);
    }

    #[test]
    fn bad_indices_are_skipped() {
        let mut scene = Scene::new();
        let v = [Point3::origin(); 3];
        let r = scene.add_mesh("m", &v, &[[0, 1, 2], [0, 1, 3]], SKIN_RGB);
        assert_eq!(r, 0..1);
    }
}
