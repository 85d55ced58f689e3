//! The ambulance's own view of a patient (its height field) over a synthesised body.
#![allow(clippy::unwrap_used, reason = "tests fail by panicking")]

use nalgebra::Point3;
use teleecho_body::{BodyParams, Landmarks, PatientPose, synthesize};
use teleecho_slave_core::robot::surface::HeightField;

#[test]
fn heightfield_of_a_body_is_plausible() {
    let mesh = synthesize(&BodyParams {
        gender: 1.0,
        age: 0.5,
        weight: 0.5,
        height: 0.5,
        ..BodyParams::default()
    })
    .unwrap();
    let l = Landmarks::from_mesh(&mesh).unwrap();
    let f = HeightField::from_triangles(&mesh.vertices_m, &mesh.triangles, 0.002, 0.05).unwrap();
    let d = f.dilated(0.02).unwrap();
    let max = f.max_height_m();
    assert!((0.2..0.5).contains(&max), "max height {max}");
    // Over the sternum the field is the skin: clearance sign is right.
    let p = l.xiphoid_m;
    let h = f.height_m(p.x, p.y);
    assert!((h - p.z).abs() < 0.01, "xiphoid {} vs field {h}", p.z);
    assert!(f.clearance_m(&Point3::new(p.x, p.y, h + 0.05)) > 0.049);
    assert!(f.clearance_m(&Point3::new(p.x, p.y, h - 0.05)) < -0.049);
    assert_eq!(f.height_m(0.0, 1.5), 0.0);
    let mut x = -0.3;
    while x < 0.3 {
        let mut y = -0.6;
        while y < 0.6 {
            assert!(d.height_m(x, y) >= f.height_m(x, y));
            y += 0.0123;
        }
        x += 0.0111;
    }
    // Posed, the field moves with the body.
    let pose = PatientPose {
        x_m: 0.1,
        y_m: -0.05,
        yaw_rad: 0.3,
    };
    let posed = mesh.posed(&pose);
    let g = HeightField::from_triangles(&posed.vertices_m, &posed.triangles, 0.002, 0.05).unwrap();
    let q = pose.apply_to_point(&l.xiphoid_m);
    assert!((g.height_m(q.x, q.y) - h).abs() < 0.01);
}
