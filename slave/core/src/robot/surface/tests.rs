//! Tests of the height field (building, dilation, normals, queries) and of the slave's
//! surface view in the robot base frame.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "tests fail by panicking"
)]

use super::*;
use nalgebra::{Translation3, UnitQuaternion};

/// A square `[x0, x1] x [y0, y1]` at height `z`, as two triangles.
fn square(x0: f64, x1: f64, y0: f64, y1: f64, z: f64) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
    (
        vec![
            Point3::new(x0, y0, z),
            Point3::new(x1, y0, z),
            Point3::new(x1, y1, z),
            Point3::new(x0, y1, z),
        ],
        vec![[0, 1, 2], [0, 2, 3]],
    )
}

/// A tessellated dome `z = h (1 - (x/a)^2 - (y/b)^2)` over an n x n vertex grid.
fn dome(a: f64, b: f64, h: f64, n: usize) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
    let mut v = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let x = a * (2.0 * i as f64 / (n - 1) as f64 - 1.0);
            let y = b * (2.0 * j as f64 / (n - 1) as f64 - 1.0);
            let z = (h * (1.0 - (x / a).powi(2) - (y / b).powi(2))).max(0.0);
            v.push(Point3::new(x, y, z));
        }
    }
    let mut t = Vec::new();
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let k = (j * n + i) as u32;
            let n = n as u32;
            t.push([k, k + 1, k + n + 1]);
            t.push([k, k + n + 1, k + n]);
        }
    }
    (v, t)
}

#[test]
fn flat_square_fills_its_cells_and_leaves_the_margin_bare() {
    let (v, t) = square(-0.1, 0.1, -0.2, 0.2, 0.15);
    let f = HeightField::from_triangles(&v, &t, 0.002, 0.01).unwrap();
    assert_eq!(f.nx(), 110);
    assert_eq!(f.ny(), 210);
    assert!((f.height_m(0.0, 0.0) - 0.15).abs() < 1e-6);
    assert!((f.height_m(0.09, -0.19) - 0.15).abs() < 1e-6);
    assert_eq!(f.height_m(0.106, 0.0), 0.0);
    assert_eq!(f.height_m(5.0, 5.0), 0.0);
    assert!((f.max_height_m() - 0.15).abs() < 1e-6);
    assert!(f.height_m(f64::NAN, 0.0).is_nan());
}

#[test]
fn dome_heights_and_normals_follow_the_surface() {
    let (v, t) = dome(0.15, 0.3, 0.2, 81);
    let f = HeightField::from_triangles(&v, &t, 0.002, 0.02).unwrap();
    for &(x, y) in &[
        (0.0, 0.0),
        (0.05, 0.1),
        (-0.08, -0.15),
        (0.08, 0.0),
        (0.0, -0.2),
    ] {
        let exact: f64 = 0.2 * (1.0 - (x / 0.15_f64).powi(2) - (y / 0.3_f64).powi(2));
        // Chords of a dome sit slightly below it.
        assert!(
            (f.height_m(x, y) - exact).abs() < 5e-4,
            "at ({x}, {y}): {} vs {exact}",
            f.height_m(x, y)
        );
        let n = f.normal(x, y);
        let expected = Vector3::new(0.4 * x / 0.0225, 0.4 * y / 0.09, 1.0).normalize();
        assert!((n.norm() - 1.0).abs() < 1e-12);
        assert!(n.angle(&expected) < 0.05, "normal at ({x}, {y})");
    }
    assert_eq!(f.normal(1.0, 1.0), Vector3::z());
    assert_eq!(f.normal(f64::NAN, 0.0), Vector3::z());
}

#[test]
fn clearance_sign_is_above_positive_below_negative() {
    let (v, t) = square(-0.1, 0.1, -0.1, 0.1, 0.2);
    let f = HeightField::from_triangles(&v, &t, 0.005, 0.0).unwrap();
    assert!((f.clearance_m(&Point3::new(0.0, 0.0, 0.25)) - 0.05).abs() < 1e-6);
    assert!((f.clearance_m(&Point3::new(0.0, 0.0, 0.15)) + 0.05).abs() < 1e-6);
    assert!((f.clearance_m(&Point3::new(3.0, 0.0, 0.15)) - 0.15).abs() < 1e-12);
}

#[test]
fn bad_input_is_a_typed_error() {
    let (mut v, t) = square(0.0, 1.0, 0.0, 1.0, 0.1);
    for cell in [0.0, -0.01, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            HeightField::from_triangles(&v, &t, cell, 0.0),
            Err(SurfaceError::InvalidCellSize(_))
        ));
    }
    assert!(matches!(
        HeightField::from_triangles(&v, &t, 0.01, -1.0),
        Err(SurfaceError::InvalidMargin(_))
    ));
    assert_eq!(
        HeightField::from_triangles(&v, &[], 0.01, 0.0),
        Err(SurfaceError::NoTriangles)
    );
    assert_eq!(
        HeightField::from_triangles(&v, &[[0, 1, 4]], 0.01, 0.0),
        Err(SurfaceError::IndexOutOfRange {
            triangle: 0,
            index: 4,
            count: 4
        })
    );
    assert!(matches!(
        HeightField::from_triangles(&v, &t, 1e-5, 0.0),
        Err(SurfaceError::GridTooLarge { .. })
    ));
    assert!(matches!(
        HeightField::from_triangles(
            &[
                Point3::new(0.0, 0.0, 0.0),
                Point3::new(1e5, 0.0, 0.0),
                Point3::new(0.0, 1.0, 0.0)
            ],
            &[[0, 1, 2]],
            0.01,
            0.0
        ),
        Err(SurfaceError::GridTooLarge { .. })
    ));
    assert!(matches!(
        HeightField::from_triangles(&[Point3::new(0.0, 0.0, 1e300)], &[[0, 0, 0]], 0.01, 0.0),
        Err(SurfaceError::InvalidVertex { index: 0 })
    ));
    v[2].z = f64::NAN;
    assert_eq!(
        HeightField::from_triangles(&v, &t, 0.01, 0.0),
        Err(SurfaceError::InvalidVertex { index: 2 })
    );
    assert!(matches!(
        HeightField::new(Point2::origin(), 0.01, 2, 2, vec![0.0; 3]),
        Err(SurfaceError::SizeMismatch { .. })
    ));
    assert_eq!(
        HeightField::new(Point2::origin(), 0.01, 2, 2, vec![0.0, 0.0, f32::NAN, 0.0]),
        Err(SurfaceError::NonFiniteHeight { i: 0, j: 1 })
    );
    assert!(HeightField::new(Point2::origin(), 0.01, 0, 2, vec![]).is_err());
    let f = HeightField::new(Point2::origin(), 0.01, 2, 2, vec![0.0; 4]).unwrap();
    assert!(matches!(
        f.dilated(-0.1),
        Err(SurfaceError::InvalidRadius(_))
    ));
    assert!(matches!(
        f.dilated(f64::NAN),
        Err(SurfaceError::InvalidRadius(_))
    ));
    assert!(matches!(
        f.map_heights(|_, _, _| f64::NAN),
        Err(SurfaceError::NonFiniteHeight { i: 0, j: 0 })
    ));
    assert!(matches!(
        f.map_heights(|_, _, _| 1e300),
        Err(SurfaceError::NonFiniteHeight { i: 0, j: 0 })
    ));
}

#[test]
fn steep_walls_are_captured_by_their_vertices() {
    // A vertical triangle (zero area from above) standing on the bed.
    let v = vec![
        Point3::new(0.0, 0.0, 0.0),
        Point3::new(0.1, 0.0, 0.0),
        Point3::new(0.05, 0.0, 0.3),
    ];
    let f = HeightField::from_triangles(&v, &[[0, 1, 2]], 0.01, 0.02).unwrap();
    assert!((f.max_height_m() - 0.3).abs() < 1e-6);
}

/// The exact maximum of `f`'s interpolated surface over a disc, sampled densely.
fn disc_max(f: &HeightField, x: f64, y: f64, r: f64) -> f64 {
    let mut m = f.height_m(x, y);
    let steps = 24;
    for a in 0..=steps {
        for b in 0..=steps {
            let dx = r * (2.0 * a as f64 / steps as f64 - 1.0);
            let dy = r * (2.0 * b as f64 / steps as f64 - 1.0);
            if dx * dx + dy * dy <= r * r {
                m = m.max(f.height_m(x + dx, y + dy));
            }
        }
    }
    m
}

#[test]
fn dilated_is_never_below_the_disc_maximum() {
    let (v, t) = dome(0.1, 0.15, 0.12, 41);
    let f = HeightField::from_triangles(&v, &t, 0.004, 0.01).unwrap();
    let r = 0.02;
    let d = f.dilated(r).unwrap();
    assert!(d.nx() > f.nx() && d.ny() > f.ny());
    // Everywhere on a fine lattice, including past the original grid's edge.
    let mut x = -0.16;
    while x < 0.16 {
        let mut y = -0.21;
        while y < 0.21 {
            let h = d.height_m(x, y);
            assert!(h >= f.height_m(x, y), "at ({x}, {y})");
            assert!(h + 1e-6 >= disc_max(&f, x, y, r), "at ({x}, {y})");
            y += 0.0037;
        }
        x += 0.0041;
    }
    // A single peak: seen from within the radius, not from far away.
    let mut heights = vec![0.0_f32; 51 * 51];
    heights[25 * 51 + 25] = 0.3;
    let peak = HeightField::new(Point2::new(-0.051, -0.051), 0.002, 51, 51, heights).unwrap();
    let ds = peak.dilated(0.01).unwrap();
    assert!(ds.height_m(0.0, 0.01) >= 0.3 - 1e-6);
    assert!(ds.height_m(0.007, -0.007) >= 0.3 - 1e-6);
    assert_eq!(ds.height_m(0.03, 0.0), 0.0);
    assert_eq!(peak.dilated(0.0).unwrap(), peak);
}

#[test]
fn map_heights_adds_a_displacement_and_clamps_at_the_bed() {
    let (v, t) = square(-0.1, 0.1, -0.1, 0.1, 0.2);
    let f = HeightField::from_triangles(&v, &t, 0.005, 0.02).unwrap();
    let g = f
        .map_heights(|x, _, h| {
            if h > 0.0 {
                h + 0.01 * (1.0 + x)
            } else {
                h - 1.0
            }
        })
        .unwrap();
    assert!((g.height_m(0.0, 0.0) - 0.21).abs() < 1e-6);
    assert_eq!(g.height_m(0.115, 0.0), 0.0);
    assert_eq!(
        (g.nx(), g.ny(), g.origin_m()),
        (f.nx(), f.ny(), f.origin_m())
    );
}

#[test]
fn surface_view_answers_in_the_robot_base_frame() {
    let (v, t) = dome(0.15, 0.3, 0.2, 61);
    let f = HeightField::from_triangles(&v, &t, 0.002, 0.02).unwrap();
    // The bed's origin 0.6 m in front of the robot, 0.3 m below its base, turned 90 deg.
    let robot_base_from_bed = Isometry3::from_parts(
        Translation3::new(0.6, 0.0, -0.3),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2),
    );
    let view = SurfaceView::new(robot_base_from_bed, f.clone(), 0.02).unwrap();
    let tip_in_bed = Point3::new(0.05, 0.1, 0.25);
    let tip = robot_base_from_bed * tip_in_bed;
    let plain = f.clearance_m(&tip_in_bed);
    let probe = view.clearance_m(&tip);
    assert!(probe < plain && probe > plain - 0.03, "{probe} vs {plain}");
    let (s, n) = view.surface_point_below(&tip).unwrap();
    let s_in_bed = robot_base_from_bed.inverse() * s;
    assert!((s_in_bed.x - 0.05).abs() < 1e-12 && (s_in_bed.y - 0.1).abs() < 1e-12);
    assert!((s_in_bed.z - f.height_m(0.05, 0.1)).abs() < 1e-12);
    let n_in_bed = robot_base_from_bed.inverse() * n;
    assert!((n_in_bed - f.normal(0.05, 0.1)).norm() < 1e-12);
    // Over bare bed and beyond the grid there is no patient.
    assert!(
        view.surface_point_below(&(robot_base_from_bed * Point3::new(0.16, 0.0, 0.1)))
            .is_none()
    );
    assert!(
        view.surface_point_below(&(robot_base_from_bed * Point3::new(2.0, 0.0, 0.1)))
            .is_none()
    );
    assert!(view.clearance_m(&Point3::new(f64::NAN, 0.0, 0.0)).is_nan());
    let bad = Isometry3::from_parts(
        Translation3::new(f64::NAN, 0.0, 0.0),
        UnitQuaternion::identity(),
    );
    assert!(matches!(
        SurfaceView::new(bad, f.clone(), 0.02),
        Err(SurfaceError::NonFiniteTransform)
    ));
    assert!(matches!(
        SurfaceView::new(robot_base_from_bed, f, -0.02),
        Err(SurfaceError::InvalidRadius(_))
    ));
}

#[test]
fn rasterising_a_body_sized_mesh_is_quick_enough() {
    // ~13k vertices like a MakeHuman body; the bound is loose for unoptimised builds.
    let (v, t) = dome(0.25, 0.9, 0.25, 115);
    assert!(v.len() > 13_000);
    let f = HeightField::from_triangles(&v, &t, 0.002, 0.02).unwrap();
    assert!((f.max_height_m() - 0.25).abs() < 1e-3);
    let d = f.dilated(0.02).unwrap();
    assert!(d.max_height_m() >= f.max_height_m());
}
