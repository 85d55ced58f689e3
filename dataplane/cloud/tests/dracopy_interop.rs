//! Interop with Google's Draco as packaged for Python (DracoPy): our streams decode there,
//! DracoPy's decode here.
//!
//! The interpreter and the skip rules: `teleecho_testkit::python`. Every subprocess is killed
//! after 60 s.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

mod common;
use teleecho_testkit::python;

use std::fs;
use std::path::{Path, PathBuf};

use common::{axis_bound_m, point_bound_m, torso_cloud};
use teleecho_cloud::{DracoParams, decode, encode, metrics};

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/dracopy_interop.py")
}

fn run(args: &[&str]) -> Result<python::Output, String> {
    python::run(&script(), args)
}

fn dracopy_available(test: &str) -> bool {
    python::available(test, &script(), "DracoPy")
}

fn f32_bytes(points: &[[f32; 3]]) -> Vec<u8> {
    points
        .iter()
        .flatten()
        .flat_map(|v| v.to_le_bytes())
        .collect()
}

fn read_f32_points(path: &Path) -> Vec<[f32; 3]> {
    let bytes = fs::read(path).unwrap();
    bytes
        .chunks_exact(12)
        .map(|c| {
            let f = |i: usize| f32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
            [f(0), f(4), f(8)]
        })
        .collect()
}

fn check(out: &python::Output, what: &str) {
    python::check(out, what);
}

#[test]
fn dracopy_decodes_our_stream() {
    if !dracopy_available("dracopy_decodes_our_stream") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // 20k points on a curved surface, in scan order, with colours; the default
    // (order-preserving) speed so DracoPy's point i is our point i.
    let (points, colours) = torso_cloud(100, 200, 41);
    let encoded = encode(&points, Some(&colours), &DracoParams::default()).unwrap();
    assert!(encoded.order_preserved);
    fs::write(dir.path().join("cloud.drc"), &encoded.bytes).unwrap();
    fs::write(dir.path().join("points.f32"), f32_bytes(&points)).unwrap();
    fs::write(dir.path().join("colours.rgb"), colours.concat()).unwrap();
    let params = format!(
        r#"{{"step_m": {}, "order_preserved": true}}"#,
        encoded.step_m
    );
    fs::write(dir.path().join("params.json"), params).unwrap();
    let out = run(&["check-decode", dir.path().to_str().unwrap()]).unwrap();
    check(&out, "DracoPy decode");
}

#[test]
fn we_decode_dracopy_streams() {
    if !dracopy_available("we_decode_dracopy_streams") {
        return;
    }
    for (order, bits) in [("kdtree", "12"), ("ordered", "11")] {
        let dir = tempfile::tempdir().unwrap();
        let out = run(&["encode", dir.path().to_str().unwrap(), bits, order]).unwrap();
        check(&out, &format!("DracoPy encode ({order}, {bits} bits)"));
        let params: serde_json::Value =
            serde_json::from_slice(&fs::read(dir.path().join("params.json")).unwrap()).unwrap();
        let step_m = params["step_m"].as_f64().unwrap();
        let original = read_f32_points(&dir.path().join("points.f32"));
        let colours: Vec<[u8; 3]> = fs::read(dir.path().join("colours.rgb"))
            .unwrap()
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();

        let decoded = decode(&fs::read(dir.path().join("cloud.drc")).unwrap()).unwrap();
        assert_eq!(decoded.points_m.len(), original.len());
        let mut got_colours = decoded.colours.clone().expect("colours");
        if order == "ordered" {
            for (a, b) in original.iter().zip(&decoded.points_m) {
                for axis in 0..3 {
                    assert!(
                        f64::from((a[axis] - b[axis]).abs()) <= axis_bound_m(step_m),
                        "{a:?} {b:?}"
                    );
                }
            }
            assert_eq!(got_colours, colours);
        } else {
            let nn = metrics::by_nearest(&original, &decoded.points_m, step_m).unwrap();
            assert!(nn.max_m <= point_bound_m(step_m), "{nn:?} step {step_m}");
            let mut want = colours.clone();
            want.sort_unstable();
            got_colours.sort_unstable();
            assert_eq!(got_colours, want);
        }
    }
}
