//! Builds the fuzz targets (cargo builds a package's binaries for its integration tests)
//! and runs each over the committed hostile corpus: libFuzzer executes every file given
//! on its command line once and fails on a crash.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use std::path::PathBuf;
use std::process::Command;

fn corpus() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../protocol/tests/hostile_corpus");
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("corpus dir")
        .map(|entry| entry.expect("entry").path())
        .filter(|path| path.extension().is_some_and(|e| e == "bin"))
        .collect();
    files.sort();
    files
}

fn run_target(binary: &str) {
    let files = corpus();
    assert!(files.len() >= 15);
    let output = Command::new(binary)
        .args(&files)
        .output()
        .expect("run the fuzz target");
    assert!(
        output.status.success(),
        "{binary} failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let log = String::from_utf8_lossy(&output.stderr);
    assert!(
        log.contains(&format!(
            "Executed {}",
            files.last().expect("files").display()
        )),
        "{binary} did not run the whole corpus: {log}"
    );
}

#[test]
fn decode_frame_target_survives_the_corpus() {
    run_target(env!("CARGO_BIN_EXE_decode_frame"));
}

#[test]
fn stream_decoder_target_survives_the_corpus() {
    run_target(env!("CARGO_BIN_EXE_stream_decoder"));
}

#[test]
fn roundtrip_target_survives_the_corpus() {
    run_target(env!("CARGO_BIN_EXE_roundtrip"));
}

#[test]
fn config_file_target_survives_the_corpus() {
    run_target(env!("CARGO_BIN_EXE_config_file"));
}

#[test]
fn peer_certificate_target_survives_the_corpus() {
    run_target(env!("CARGO_BIN_EXE_peer_certificate"));
}

#[test]
fn decode_cdr_target_survives_the_corpus() {
    run_target(env!("CARGO_BIN_EXE_decode_cdr"));
}

#[test]
fn decode_cloud_target_survives_the_corpus() {
    run_target(env!("CARGO_BIN_EXE_decode_cloud"));
}

#[test]
fn decode_shape_model_target_survives_the_corpus() {
    run_target(env!("CARGO_BIN_EXE_decode_shape_model"));
}

#[test]
fn checks_hold_on_the_corpus_in_process() {
    for file in corpus() {
        let bytes = std::fs::read(&file).expect("read");
        teleecho_fuzz::decode_frame_check(&bytes);
        teleecho_fuzz::stream_decoder_check(&bytes);
        teleecho_fuzz::roundtrip_check(&bytes);
        teleecho_fuzz::config_file_check(&bytes);
        teleecho_fuzz::peer_certificate_check(&bytes);
        teleecho_fuzz::decode_cdr_check(&bytes);
        teleecho_fuzz::decode_cloud_check(&bytes);
    }
}
