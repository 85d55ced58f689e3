//! The `teleecho-slave` command line: flags and refusals.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use std::io::BufRead;
use std::process::{Command, Stdio};
use std::time::Duration;

fn slave() -> Command {
    Command::new(env!("CARGO_BIN_EXE_teleecho-slave"))
}

#[test]
fn help_explains_every_interface_flag() {
    let output = slave().arg("--help").output().expect("runs");
    assert!(output.status.success());
    let help = String::from_utf8_lossy(&output.stdout);
    for flag in [
        "--sim",
        "--listen",
        "--certs",
        "--zenoh-listen",
        "--zenoh-connect",
        "--config",
    ] {
        assert!(help.contains(flag), "--help lacks {flag}:\n{help}");
    }
}

#[test]
fn refuses_to_run_without_sim_or_certificates() {
    let output = slave()
        .args(["--listen", "127.0.0.1:0", "--certs", "/nonexistent"])
        .output()
        .expect("runs");
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("--sim"));

    let output = slave()
        .args([
            "--sim",
            "--listen",
            "127.0.0.1:0",
            "--certs",
            "/nonexistent",
        ])
        .output()
        .expect("runs");
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("/nonexistent/ca.crt"), "{stderr}");
}

#[test]
fn a_malformed_config_file_is_a_clear_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("slave.toml");
    std::fs::write(&path, "listen = 42\n").expect("write");
    let output = slave()
        .args(["--sim", "--config"])
        .arg(&path)
        .output()
        .expect("runs");
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("invalid config file"), "{stderr}");
}

#[test]
fn heartbeat_settings_outside_the_sane_range_are_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let status = Command::new(env!("CARGO_BIN_EXE_teleecho-slave"))
        .args(["--sim", "--listen", "127.0.0.1:0", "--certs"])
        .arg(dir.path())
        .args(["--heartbeat-ms", "0"])
        .output()
        .expect("runs");
    assert!(!status.status.success());
    // The certificate directory is empty, so a pass of the heartbeat check would fail on
    // ca.crt instead: the message proves the heartbeat was checked first.
    let stderr = String::from_utf8_lossy(&status.stderr);
    assert!(
        stderr.contains("heartbeat interval must be 1 ms to 10 s"),
        "{stderr}"
    );
}

#[test]
fn logs_go_to_a_piped_stderr_without_colour_codes() {
    let dir = tempfile::tempdir().expect("tempdir");
    teleecho_link::FleetFiles::new(dir.path())
        .create("fleet", "ambulance-1", "console-1", "observer-1", 1)
        .expect("fleet");
    let mut child = slave()
        .args(["--sim", "--listen", "127.0.0.1:0", "--certs"])
        .arg(dir.path())
        .env_remove("RUST_LOG")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("slave starts");
    let stderr = child.stderr.take().expect("piped stderr");
    let (lines, received) = std::sync::mpsc::sync_channel(64);
    let reader = std::thread::Builder::new()
        .name("slave-stderr".into())
        .spawn(move || {
            for line in std::io::BufReader::new(stderr).split(b'\n') {
                let Ok(line) = line else { break };
                if lines.send(line).is_err() {
                    break;
                }
            }
        })
        .expect("reader thread");
    // The agent logs its address once it runs; every line up to it is checked.
    let mut seen = Vec::new();
    let running = loop {
        match received.recv_timeout(Duration::from_secs(60)) {
            Ok(line) => {
                let running = String::from_utf8_lossy(&line).contains("ambulance agent running");
                seen.push(line);
                if running {
                    break true;
                }
            }
            Err(_) => break false,
        }
    };
    let _ = child.kill();
    let output = child.wait_with_output().expect("slave exits");
    drop(received);
    reader.join().expect("reader thread");
    let log = String::from_utf8_lossy(&seen.concat()).into_owned();
    assert!(running, "no start-up log on stderr within 60 s:\n{log}");
    assert!(
        !seen.concat().contains(&0x1b),
        "colour codes in a piped log:\n{log}"
    );
    assert!(
        !String::from_utf8_lossy(&output.stdout).contains("ambulance agent running"),
        "the log went to stdout"
    );
}
