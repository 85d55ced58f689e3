//! The console's loop end to end: scripted device → mapping → surface → wall → force.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use nalgebra::{Isometry3, Point3, Unit, Vector3};
use teleecho_haptic::{
    Buttons, CursorMapping, DeviceSample, HapticDevice, ScriptedDevice, TriangleSurface,
    VirtualWall, probe_pose_at,
};

/// A UV sphere of `radius_m` at the origin, about 3,000 triangles like the fitted torso.
fn sphere(radius_m: f64) -> TriangleSurface {
    let (rings, sectors) = (40u32, 40u32);
    let mut v = Vec::new();
    for r in 0..=rings {
        let theta = std::f64::consts::PI * f64::from(r) / f64::from(rings);
        for s in 0..sectors {
            let phi = std::f64::consts::TAU * f64::from(s) / f64::from(sectors);
            v.push(Point3::new(
                radius_m * theta.sin() * phi.cos(),
                radius_m * theta.sin() * phi.sin(),
                radius_m * theta.cos(),
            ));
        }
    }
    let mut t = Vec::new();
    for r in 0..rings {
        for s in 0..sectors {
            let a = r * sectors + s;
            let b = r * sectors + (s + 1) % sectors;
            let c = a + sectors;
            let d = b + sectors;
            // Outward winding (pole rows give degenerate triangles, which are skipped).
            t.push([a, c, b]);
            t.push([b, c, d]);
        }
    }
    TriangleSurface::new(v, t).unwrap()
}

#[test]
fn sphere_signed_distance_and_normals() {
    let s = sphere(0.2);
    assert!(s.triangle_count() > 3000);
    for dir in [
        Vector3::new(1.0, 0.2, 0.3),
        Vector3::new(-0.3, -1.0, 0.5),
        Vector3::new(0.0, 0.1, -1.0),
    ] {
        let dir = dir.normalize();
        for (radius, sign) in [(0.25, 1.0), (0.15, -1.0)] {
            let hit = s.closest(&Point3::from(dir * radius)).unwrap();
            // Chord error of a 40x40 sphere is well under 1 mm at r = 0.2 m.
            assert!((hit.distance_m - (radius - 0.2)).abs() < 1e-3, "{hit:?}");
            assert_eq!(hit.distance_m.signum(), sign);
            assert!(hit.outward_normal.angle(&dir) < 0.1);
        }
        let ray = s
            .raycast(&Point3::from(dir * 1.0), &Unit::new_normalize(-dir))
            .unwrap();
        assert!((ray.point_m.coords.norm() - 0.2).abs() < 1e-3);
        assert!(ray.outward_normal.dot(&dir) > 0.99);
    }
}

#[test]
fn pressing_into_the_surface_pushes_back_and_snap_gives_the_goal() {
    let floor = TriangleSurface::new(
        vec![
            Point3::new(-1.0, -1.0, 0.0),
            Point3::new(1.0, -1.0, 0.0),
            Point3::new(1.0, 1.0, 0.0),
            Point3::new(-1.0, 1.0, 0.0),
        ],
        vec![[0, 1, 2], [0, 2, 3]],
    )
    .unwrap();
    let at = |t: f64, z: f64| {
        (
            t,
            DeviceSample {
                device_from_handle: Isometry3::translation(0.0, 0.0, z),
                buttons: Buttons::default(),
            },
        )
    };
    // The stylus goes down 3 cm; at scale 2 the cursor goes from +2 cm to −4 cm.
    let mut device = ScriptedDevice::new(vec![at(0.0, 0.0), at(1.0, -0.03)]);
    let mut mapping = CursorMapping::new(
        2.0,
        Isometry3::identity(),
        Isometry3::translation(0.1, 0.0, 0.02),
    );
    let wall = VirtualWall {
        stiffness_n_per_m: 200.0,
        max_force_n: 5.0,
    };
    for i in 0..=10 {
        let now_s = f64::from(i) * 0.1;
        let sample = device.poll(now_s).unwrap().unwrap();
        let cursor = mapping.update(&sample);
        let force_scene_n = wall.force_n(&floor, &Point3::from(cursor.translation.vector));
        let force_device_n = mapping.scene_from_device.rotation.inverse() * force_scene_n;
        device.set_force(force_device_n).unwrap();
    }
    let forces = device.forces();
    assert_eq!(forces.len(), 11);
    assert_eq!(forces[0], Vector3::zeros(), "starts above the surface");
    let last = forces[10];
    // 4 cm deep at 200 N/m = 8 N, capped at 5 N, straight up.
    assert!(
        (last - Vector3::new(0.0, 0.0, 5.0)).norm() < 1e-9,
        "{last:?}"
    );
    assert!(forces.iter().all(|f| f.z >= 0.0 && f.z <= 5.0));

    // Snap: the closest surface point becomes the probe goal, z pointing into the floor.
    let hit = floor
        .closest(&Point3::from(mapping.cursor().translation.vector))
        .unwrap();
    let goal = probe_pose_at(&hit, &Vector3::x());
    assert!((goal.translation.vector - Vector3::new(0.1, 0.0, 0.0)).norm() < 1e-9);
    assert!((goal.rotation * Vector3::z() + Vector3::z()).norm() < 1e-9);
    assert!((goal.rotation * Vector3::x() - Vector3::x()).norm() < 1e-9);
    mapping.set_cursor(goal);
    assert_eq!(mapping.cursor(), goal);
}
