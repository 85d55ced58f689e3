//! `teleecho-master model build / info / render` as a user runs them: a small population
//! builds reproducibly (byte-identical files), and the file reads back.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use std::process::Command;

fn master() -> Command {
    Command::new(env!("CARGO_BIN_EXE_teleecho-master"))
}

fn run(args: &[&std::ffi::OsStr]) -> String {
    let output = master().args(args).output().expect("runs");
    assert!(
        output.status.success(),
        "{args:?}: {}\n{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout).expect("UTF-8")
}

#[test]
fn a_small_population_builds_byte_identically_and_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.bin");
    let b = dir.path().join("b.bin");
    for out in [&a, &b] {
        let report = run(&[
            "model".as_ref(),
            "build".as_ref(),
            "--bodies".as_ref(),
            "8".as_ref(),
            "--seed".as_ref(),
            "3".as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
        ]);
        assert!(report.contains("8 shapes"), "{report}");
        assert!(report.contains("13 targets"), "{report}");
    }
    let (bytes_a, bytes_b) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert!(bytes_a == bytes_b, "two builds of the same command differ");
    // Another seed is another population.
    let c = dir.path().join("c.bin");
    run(&[
        "model".as_ref(),
        "build".as_ref(),
        "--bodies".as_ref(),
        "8".as_ref(),
        "--seed".as_ref(),
        "4".as_ref(),
        "--out".as_ref(),
        c.as_os_str(),
    ]);
    assert!(std::fs::read(&c).unwrap() != bytes_a);

    let info = run(&["model".as_ref(), "info".as_ref(), a.as_os_str()]);
    assert!(info.contains("format version 1"), "{info}");
    assert!(info.contains("8 training shapes"), "{info}");
    assert!(info.contains("cardiac_a4c"), "{info}");
    assert!(info.contains("\"seed\": 3"), "{info}");
    let json = run(&[
        "model".as_ref(),
        "info".as_ref(),
        "--json".as_ref(),
        a.as_os_str(),
    ]);
    let provenance: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(
        provenance["training"]["bodies"].as_array().unwrap().len(),
        8
    );

    let svg = dir.path().join("m.svg");
    run(&[
        "model".as_ref(),
        "render".as_ref(),
        a.as_os_str(),
        "--out".as_ref(),
        svg.as_os_str(),
    ]);
    assert!(std::fs::read_to_string(&svg).unwrap().contains("fast_ruq"));
}

#[test]
fn corresponded_meshes_build_a_model_and_bad_files_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    // Three small "scans" of one topology (a tetrahedron, stretched differently).
    for (i, s) in [1.0, 1.2, 0.9].iter().enumerate() {
        let obj = format!(
            "v 0 0 0\nv {s} 0 0\nv 0 1 0\nv 0 0 {}\nv 0.3 0.3 0.3\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
            2.0 - s
        );
        std::fs::write(dir.path().join(format!("scan{i}.obj")), obj).unwrap();
    }
    let out = dir.path().join("m.bin");
    let report = run(&[
        "model".as_ref(),
        "build".as_ref(),
        "--meshes".as_ref(),
        dir.path().as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert!(report.contains("3 shapes, 5 points"), "{report}");
    let info = run(&["model".as_ref(), "info".as_ref(), out.as_os_str()]);
    assert!(info.contains("source meshes"), "{info}");

    let bad = dir.path().join("bad.bin");
    std::fs::write(&bad, b"TEECHOSM\x01\0\0\0garbage").unwrap();
    let output = master().args(["model", "info"]).arg(&bad).output().unwrap();
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("not a valid model file"));
}
