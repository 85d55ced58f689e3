//! Geometry the crate generates (the sphere and probe models) and the CPU side of mesh
//! uploads (index validation, vertex normals). Pure code, testable without GL.

use eframe::egui;
use nalgebra::{Isometry3, Point3, Vector3};

/// A shaded vertex as uploaded: position then unit normal, both in the model frame.
pub type ShadedVertex = [f32; 6];

/// An indexed triangle mesh with normals, ready to upload.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ShadedMesh {
    /// Interleaved position (m) and normal per vertex.
    pub vertices: Vec<ShadedVertex>,
    /// Three indices per triangle, counter-clockwise seen from outside.
    pub indices: Vec<u32>,
}

/// One coloured part of the probe model: a range of the model's index buffer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbePart {
    /// First index of the part in [`ProbeModel::mesh`]'s indices.
    pub first_index: usize,
    /// Number of indices (three per triangle).
    pub index_count: usize,
    /// Linear RGB colour.
    pub colour_linear: [f32; 3],
}

/// The probe drawn at `world_from_probe_tip`: a body 40 mm along the array (x) by 15 mm
/// (y) reaching 110 mm behind the face (-z), a thinner handle behind it, and a small
/// orientation bump on the body's +x end (where a real probe's marker notch is).
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeModel {
    /// All parts' triangles in the probe-tip frame (m).
    pub mesh: ShadedMesh,
    /// The parts, each with its colour.
    pub parts: Vec<ProbePart>,
}

/// Body size of the probe model (m): x along the array, y across it, z behind the face.
pub const PROBE_BODY_M: [f32; 3] = [0.040, 0.015, 0.110];
/// Handle size of the probe model (m), behind the body.
pub const PROBE_HANDLE_M: [f32; 3] = [0.022, 0.012, 0.080];

/// A unit icosphere (radius 1, centred at the origin) subdivided `subdivisions` times:
/// 20·4ⁿ triangles (320 for n = 2). Normals are the positions. At most 4 subdivisions.
pub fn icosphere(subdivisions: u32) -> ShadedMesh {
    let t = (1.0 + 5.0_f32.sqrt()) / 2.0;
    let mut pos: Vec<Vector3<f32>> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|p| Vector3::from(*p).normalize())
    .collect();
    let mut tris: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions.min(4) {
        let mut midpoints = std::collections::HashMap::new();
        let mut mid = |a: u32, b: u32, pos: &mut Vec<Vector3<f32>>| -> u32 {
            let key = (a.min(b), a.max(b));
            *midpoints.entry(key).or_insert_with(|| {
                let m = (pos[a as usize] + pos[b as usize]).normalize();
                pos.push(m);
                (pos.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(tris.len() * 4);
        for [a, b, c] in tris {
            let ab = mid(a, b, &mut pos);
            let bc = mid(b, c, &mut pos);
            let ca = mid(c, a, &mut pos);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        tris = next;
    }
    ShadedMesh {
        vertices: pos.iter().map(|p| [p.x, p.y, p.z, p.x, p.y, p.z]).collect(),
        indices: tris.into_iter().flatten().collect(),
    }
}

/// Appends an axis-aligned box from `min` to `max` with flat face normals (24 vertices,
/// 12 triangles, counter-clockwise seen from outside).
pub fn push_box(mesh: &mut ShadedMesh, min: [f32; 3], max: [f32; 3]) {
    // Each face: its normal, and its four corners counter-clockwise seen from outside.
    let [x0, y0, z0] = min;
    let [x1, y1, z1] = max;
    let faces: [([f32; 3], [[f32; 3]; 4]); 6] = [
        (
            [1.0, 0.0, 0.0],
            [[x1, y0, z0], [x1, y1, z0], [x1, y1, z1], [x1, y0, z1]],
        ),
        (
            [-1.0, 0.0, 0.0],
            [[x0, y0, z0], [x0, y0, z1], [x0, y1, z1], [x0, y1, z0]],
        ),
        (
            [0.0, 1.0, 0.0],
            [[x0, y1, z0], [x0, y1, z1], [x1, y1, z1], [x1, y1, z0]],
        ),
        (
            [0.0, -1.0, 0.0],
            [[x0, y0, z0], [x1, y0, z0], [x1, y0, z1], [x0, y0, z1]],
        ),
        (
            [0.0, 0.0, 1.0],
            [[x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]],
        ),
        (
            [0.0, 0.0, -1.0],
            [[x0, y0, z0], [x0, y1, z0], [x1, y1, z0], [x1, y0, z0]],
        ),
    ];
    for (n, corners) in faces {
        let base = mesh.vertices.len() as u32;
        for c in corners {
            mesh.vertices.push([c[0], c[1], c[2], n[0], n[1], n[2]]);
        }
        mesh.indices
            .extend([base, base + 1, base + 2, base, base + 2, base + 3]);
    }
}

/// The probe model in the probe-tip frame (see [`ProbeModel`]).
pub fn probe_model() -> ProbeModel {
    let mut mesh = ShadedMesh::default();
    let mut parts = Vec::new();
    let mut part = |mesh: &mut ShadedMesh, min, max, colour_linear| {
        let first_index = mesh.indices.len();
        push_box(mesh, min, max);
        parts.push(ProbePart {
            first_index,
            index_count: mesh.indices.len() - first_index,
            colour_linear,
        });
    };
    let [bx, by, bz] = PROBE_BODY_M;
    let [hx, hy, hz] = PROBE_HANDLE_M;
    part(
        &mut mesh,
        [-bx / 2.0, -by / 2.0, -bz],
        [bx / 2.0, by / 2.0, 0.0],
        [0.35, 0.35, 0.37],
    );
    part(
        &mut mesh,
        [-hx / 2.0, -hy / 2.0, -bz - hz],
        [hx / 2.0, hy / 2.0, -bz],
        [0.12, 0.12, 0.13],
    );
    part(
        &mut mesh,
        [bx / 2.0, -0.003, -0.030],
        [bx / 2.0 + 0.004, 0.003, -0.015],
        [0.9, 0.35, 0.05],
    );
    ProbeModel { mesh, parts }
}

/// Prepares an app mesh for upload: drops triangles with an index out of range or a
/// non-finite corner, and gives every vertex the area-weighted mean of its triangles'
/// normals (+z where that is undefined). The result's vertices match the input's, one for
/// one (non-finite ones are zeroed so they cannot reach the rasteriser).
pub fn shade_mesh(positions_m: &[[f32; 3]], triangles: &[[u32; 3]]) -> ShadedMesh {
    let finite = |p: &[f32; 3]| p.iter().all(|c| c.is_finite());
    let mut normals = vec![Vector3::<f32>::zeros(); positions_m.len()];
    let mut indices = Vec::with_capacity(triangles.len() * 3);
    for tri in triangles {
        let corners: Option<Vec<Vector3<f32>>> = tri
            .iter()
            .map(|&i| {
                positions_m
                    .get(i as usize)
                    .filter(|p| finite(p))
                    .map(|p| Vector3::from(*p))
            })
            .collect();
        let Some(c) = corners else { continue };
        // Twice the area times the unit normal: area weighting for free.
        let n = (c[1] - c[0]).cross(&(c[2] - c[0]));
        if !n.iter().all(|v| v.is_finite()) {
            continue;
        }
        for &i in tri {
            normals[i as usize] += n;
        }
        indices.extend_from_slice(tri);
    }
    let vertices = positions_m
        .iter()
        .zip(&normals)
        .map(|(p, n)| {
            let n = n.try_normalize(1e-20).unwrap_or_else(Vector3::z);
            let p = if finite(p) { *p } else { [0.0; 3] };
            [p[0], p[1], p[2], n.x, n.y, n.z]
        })
        .collect();
    ShadedMesh { vertices, indices }
}

/// A point as uploaded: position bits (f32) then the sRGB colour's bytes, 16 bytes.
pub type PointVertex = [u32; 4];

/// Packs a cloud for upload: skips non-finite points and points whose alpha is below 128
/// (the mask); points without a colour are grey.
pub fn point_vertices(positions_m: &[[f32; 3]], colours: &[[u8; 4]]) -> Vec<PointVertex> {
    const GREY: [u8; 4] = [160, 160, 160, 255];
    positions_m
        .iter()
        .enumerate()
        .filter_map(|(i, p)| {
            let c = colours.get(i).copied().unwrap_or(GREY);
            (p.iter().all(|v| v.is_finite()) && c[3] >= 128).then(|| {
                [
                    p[0].to_bits(),
                    p[1].to_bits(),
                    p[2].to_bits(),
                    u32::from_ne_bytes(c),
                ]
            })
        })
        .collect()
}

/// A line-strip vertex as uploaded: this end (3 × f32), the segment's other end
/// (3 × f32), the side of the strip (f32, ±1) and the colour's bytes; 32 bytes. The vertex
/// shader pushes each vertex sideways in screen space by half the line width.
pub type LineVertex = [u32; 8];

/// Turns polylines into screen-facing strips: two triangles (six vertices) per segment
/// whose ends are both finite, so a non-finite point breaks the line. Missing colours are
/// white. Segments are clipped to the camera's near plane (`near_m` in front of the eye,
/// along the view frame's -z): the shader's screen-space offset needs both ends in front
/// of the eye.
pub fn line_vertices<'a>(
    lines: impl IntoIterator<Item = (&'a [[f32; 3]], &'a [egui::Color32])>,
    view_from_world: &Isometry3<f32>,
    near_m: f32,
) -> Vec<LineVertex> {
    let depth = |p: [f32; 3]| -(view_from_world * Point3::from(p)).z;
    let mut out = Vec::new();
    for (points, colours) in lines {
        let colour = |i: usize| {
            let c = colours.get(i).copied().unwrap_or(egui::Color32::WHITE);
            u32::from_ne_bytes(c.to_array())
        };
        for (i, seg) in points.windows(2).enumerate() {
            let (mut a, mut b) = (seg[0], seg[1]);
            if !a.iter().chain(&b).all(|v| v.is_finite()) {
                continue;
            }
            let (da, db) = (depth(a), depth(b));
            if da < near_m && db < near_m || !(da.is_finite() && db.is_finite()) {
                continue;
            }
            let towards = |from: [f32; 3], to: [f32; 3], t: f32| {
                [0, 1, 2].map(|k| from[k] + (to[k] - from[k]) * t)
            };
            // Move the end behind the near plane onto it (a hair in front).
            let near = near_m * 1.001;
            if da < near_m {
                a = towards(a, b, (near - da) / (db - da));
            } else if db < near_m {
                b = towards(b, a, (near - db) / (da - db));
            }
            let v = |this: [f32; 3], other: [f32; 3], side: f32, colour: u32| -> LineVertex {
                [
                    this[0].to_bits(),
                    this[1].to_bits(),
                    this[2].to_bits(),
                    other[0].to_bits(),
                    other[1].to_bits(),
                    other[2].to_bits(),
                    side.to_bits(),
                    colour,
                ]
            };
            // Seen from `b` the segment runs the other way, so its sides swap sign.
            let a_left = v(a, b, 1.0, colour(i));
            let a_right = v(a, b, -1.0, colour(i));
            let b_left = v(b, a, -1.0, colour(i + 1));
            let b_right = v(b, a, 1.0, colour(i + 1));
            out.extend([a_left, a_right, b_right, a_left, b_right, b_left]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    /// Checks that a mesh is closed and consistently wound once coincident vertices are
    /// welded: every directed edge has exactly one opposite. Returns the signed volume.
    fn closed_volume(mesh: &ShadedMesh) -> f32 {
        let key = |i: u32| {
            let v = mesh.vertices[i as usize];
            [v[0], v[1], v[2]].map(|c| (c * 1e5).round() as i64)
        };
        let mut edges: HashMap<([i64; 3], [i64; 3]), i32> = HashMap::new();
        let mut volume = 0.0;
        assert_eq!(mesh.indices.len() % 3, 0);
        for t in mesh.indices.chunks_exact(3) {
            for k in 0..3 {
                *edges.entry((key(t[k]), key(t[(k + 1) % 3]))).or_default() += 1;
            }
            let p = |i: u32| {
                let v = mesh.vertices[i as usize];
                Vector3::new(v[0], v[1], v[2])
            };
            volume += p(t[0]).dot(&p(t[1]).cross(&p(t[2]))) / 6.0;
        }
        for ((a, b), n) in &edges {
            assert_eq!(*n, 1, "edge used twice in one direction");
            // An edge between welded vertices along a box face's split is interior to a face
            // pair; every directed edge must have its opposite.
            assert_eq!(edges.get(&(*b, *a)), Some(&1), "open edge");
        }
        volume
    }

    #[test]
    fn icosphere_is_closed_unit_and_outward() {
        let s = icosphere(2);
        assert_eq!(s.indices.len() / 3, 320);
        assert_eq!(s.vertices.len(), 162);
        let v = closed_volume(&s);
        let ball = 4.0 / 3.0 * std::f32::consts::PI;
        assert!(v > 0.95 * ball && v < ball, "{v}");
        for p in &s.vertices {
            let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            assert!((r - 1.0).abs() < 1e-5);
        }
        assert_eq!(icosphere(9).indices.len() / 3, 20 * 4usize.pow(4));
    }

    #[test]
    fn probe_boxes_are_closed_and_sized() {
        let mut b = ShadedMesh::default();
        push_box(&mut b, [0.0; 3], [1.0, 2.0, 3.0]);
        assert_eq!((b.vertices.len(), b.indices.len() / 3), (24, 12));
        assert!((closed_volume(&b) - 6.0).abs() < 1e-4);

        let probe = probe_model();
        assert_eq!(probe.parts.len(), 3);
        let total: usize = probe.parts.iter().map(|p| p.index_count).sum();
        assert_eq!(total, probe.mesh.indices.len());
        assert_eq!(probe.mesh.indices.len() / 3, 36);
        for part in &probe.parts {
            let mesh = ShadedMesh {
                vertices: probe.mesh.vertices.clone(),
                indices: probe.mesh.indices[part.first_index..][..part.index_count].to_vec(),
            };
            assert!(closed_volume(&mesh) > 0.0);
        }
        // The face is at z = 0 and the model lies behind it (-z).
        let zs = probe.mesh.vertices.iter().map(|v| v[2]);
        let (lo, hi) = zs.fold((f32::MAX, f32::MIN), |(l, h), z| (l.min(z), h.max(z)));
        assert_eq!(hi, 0.0);
        assert!((lo + PROBE_BODY_M[2] + PROBE_HANDLE_M[2]).abs() < 1e-6);
    }

    #[test]
    fn shade_mesh_drops_bad_triangles_and_normalises() {
        let pos = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [f32::NAN, 0.0, 0.0],
        ];
        let tris = [[0, 1, 2], [0, 1, 3], [0, 1, 99]];
        let m = shade_mesh(&pos, &tris);
        assert_eq!(m.indices, vec![0, 1, 2]);
        assert_eq!(m.vertices.len(), 4);
        for v in &m.vertices {
            assert!(v.iter().all(|c| c.is_finite()));
            assert!((v[5] - 1.0).abs() < 1e-6, "+z normal");
        }
        assert!(shade_mesh(&[], &[[0, 0, 0]]).indices.is_empty());
    }

    #[test]
    fn point_vertices_skip_nan_and_masked_points() {
        let pos = [
            [0.0, 1.0, 2.0],
            [f32::NAN, 0.0, 0.0],
            [1.0, 1.0, 1.0],
            [3.0, 3.0, 3.0],
        ];
        let col = [[1, 2, 3, 255], [1, 2, 3, 255], [9, 9, 9, 0]];
        let v = point_vertices(&pos, &col);
        assert_eq!(v.len(), 2);
        assert_eq!(f32::from_bits(v[0][2]), 2.0);
        assert_eq!(v[0][3].to_ne_bytes(), [1, 2, 3, 255]);
        assert_eq!(f32::from_bits(v[1][0]), 3.0, "colourless point kept, grey");
        assert!(point_vertices(&[], &col).is_empty());
    }

    #[test]
    fn line_vertices_two_triangles_per_finite_segment() {
        let pts = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [f32::NAN, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [3.0, 0.0, 0.0],
        ];
        let col = [egui::Color32::RED];
        // A camera 10 m out on +z looking down at the line.
        let view_from_world = Isometry3::translation(0.0, 0.0, -10.0);
        let v = line_vertices([(&pts[..], &col[..])], &view_from_world, 0.1);
        // Segments 0-1 and 3-4 survive; 1-2 and 2-3 touch the NaN.
        assert_eq!(v.len(), 12);
        assert_eq!(v[0][7].to_ne_bytes(), egui::Color32::RED.to_array());
        assert_eq!(v[2][7].to_ne_bytes(), egui::Color32::WHITE.to_array());
        assert!(line_vertices([(&pts[..1], &col[..])], &view_from_world, 0.1).is_empty());
        assert!(line_vertices(std::iter::empty(), &view_from_world, 0.1).is_empty());

        // A segment from in front of the eye to behind it is cut at the near plane; one
        // wholly behind is dropped.
        let through = [[0.0, 0.0, 5.0], [0.0, 0.0, 15.0], [0.0, 0.0, 20.0]];
        let v = line_vertices([(&through[..], &col[..])], &view_from_world, 0.1);
        assert_eq!(v.len(), 6);
        let z_of = |v: &LineVertex| f32::from_bits(v[2]);
        let far_end = v.iter().map(z_of).fold(f32::MIN, f32::max);
        assert!((far_end - 9.9).abs() < 1e-3, "{far_end}");
    }
}
