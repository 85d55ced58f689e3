//! The `teleecho-master` command line, as scripts use it: certificates, loopback, a real
//! two-process session with `teleecho-slave`, and actionable refusals.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use teleecho_testkit::free_port;

fn master() -> Command {
    Command::new(env!("CARGO_BIN_EXE_teleecho-master"))
}

/// `teleecho-slave` sits next to this package's binary: `cargo test --workspace` builds
/// every package's binaries before any test runs.
fn slave_binary() -> PathBuf {
    let path = Path::new(env!("CARGO_BIN_EXE_teleecho-master")).with_file_name("teleecho-slave");
    assert!(
        path.exists(),
        "build with `cargo test --workspace` so {path:?} exists"
    );
    path
}

fn make_certs(dir: &Path) {
    let output = master()
        .args(["certs", "--out"])
        .arg(dir)
        .output()
        .expect("runs");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
}

struct KillOnDrop(Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Asserts the run exited 0 (showing both streams if not) and returns its stdout.
fn succeeded(output: &std::process::Output) -> String {
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    assert!(
        output.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    stdout
}

/// Starts `teleecho-slave --sim` with the certificates in `certs` on a free port.
fn spawn_slave(certs: &Path) -> (String, KillOnDrop) {
    let listen = format!("127.0.0.1:{}", free_port());
    let child = Command::new(slave_binary())
        .args(["--sim", "--listen", &listen, "--certs"])
        .arg(certs)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("slave starts");
    (listen, KillOnDrop(child))
}

#[test]
fn certs_writes_a_fleet_and_refuses_to_overwrite_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    make_certs(dir.path());
    for file in [
        "ca.crt",
        "ca.key",
        "ambulance.crt",
        "ambulance.key",
        "console.crt",
        "console.key",
        "observer.crt",
        "observer.key",
    ] {
        assert!(dir.path().join(file).exists(), "{file} missing");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(dir.path().join("console.key"))
            .expect("meta")
            .permissions()
            .mode();
        assert_eq!(mode & 0o077, 0, "keys are private");
    }
    let again = master()
        .args(["certs", "--out"])
        .arg(dir.path())
        .output()
        .expect("runs");
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
}

#[test]
fn loopback_headless_runs_the_session_and_exits_zero() {
    // A free port rather than the default 7447, which another process may hold.
    let zenoh_listen = format!("tcp/127.0.0.1:{}", free_port());
    let output = master()
        .args(["--loopback", "--headless", "--seconds", "2"])
        .args(["--zenoh-listen", &zenoh_listen])
        .output()
        .expect("runs");
    let stdout = succeeded(&output);
    assert!(stdout.contains("accepted for execution"), "{stdout}");
    let status_lines: Vec<&str> = stdout.lines().filter(|l| l.starts_with("t=")).collect();
    assert_eq!(status_lines.len(), 2, "{stdout}");
    for line in status_lines {
        for field in ["rtt=", "heartbeat_age=", "peer_role=ambulance", "link=ok"] {
            assert!(line.contains(field), "{line}");
        }
    }
    assert!(stdout.contains("session healthy for 2 s"));
}

#[test]
fn without_a_display_the_window_gives_way_to_the_headless_run_and_says_so() {
    let output = master()
        .args(["--loopback", "--no-cloud", "--seconds", "1"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .expect("runs");
    let stdout = succeeded(&output);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("no display"), "{stderr}");
    assert!(stdout.contains("session healthy for 1 s"), "{stdout}");
}

#[test]
fn the_autopilot_is_refused_for_a_remote_ambulance() {
    let output = master()
        .args(["--connect", "127.0.0.1:9", "--autopilot"])
        .env("DISPLAY", ":nowhere")
        .output()
        .expect("runs");
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("--autopilot drives only a loopback exam"),
        "{stderr}"
    );
}

#[test]
fn two_processes_with_real_certificates() {
    let dir = tempfile::tempdir().expect("tempdir");
    make_certs(dir.path());
    let (listen, _slave) = spawn_slave(dir.path());
    // QUIC retransmits its first packet until the slave is up: no sleep needed.
    let output = master()
        .args(["--connect", &listen, "--certs"])
        .arg(dir.path())
        .args(["--headless", "--seconds", "2"])
        .output()
        .expect("runs");
    let stdout = succeeded(&output);
    assert!(stdout.contains("connected to ambulance-1"), "{stdout}");
    assert!(stdout.contains("our_role=console"), "{stdout}");

    // The observer identity from the same directory is granted the observer role.
    let output = master()
        .args(["--connect", &listen, "--certs"])
        .arg(dir.path())
        .args(["--identity", "observer", "--headless", "--seconds", "1"])
        .output()
        .expect("runs");
    let stdout = succeeded(&output);
    assert!(stdout.contains("our_role=observer"), "{stdout}");
}

#[test]
fn an_unreachable_ambulance_is_an_actionable_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    make_certs(dir.path());
    let output = master()
        .args([
            "--connect",
            &format!("127.0.0.1:{}", free_port()),
            "--certs",
        ])
        .arg(dir.path())
        .args(["--headless", "--seconds", "1", "--connect-timeout-s", "1"])
        .output()
        .expect("runs");
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("no answer from 127.0.0.1"), "{stderr}");
    assert!(stderr.contains("teleecho-slave is running"), "{stderr}");
}

#[test]
fn a_certificate_from_another_fleet_is_an_actionable_error() {
    let ours = tempfile::tempdir().expect("tempdir");
    let theirs = tempfile::tempdir().expect("tempdir");
    make_certs(ours.path());
    make_certs(theirs.path());
    // Trust our CA for the server, but present the other fleet's console certificate.
    let mixed = tempfile::tempdir().expect("tempdir");
    std::fs::copy(ours.path().join("ca.crt"), mixed.path().join("ca.crt")).expect("copy");
    for file in ["console.crt", "console.key"] {
        std::fs::copy(theirs.path().join(file), mixed.path().join(file)).expect("copy");
    }
    let (listen, _slave) = spawn_slave(ours.path());
    let output = master()
        .args(["--connect", &listen, "--certs"])
        .arg(mixed.path())
        .args(["--headless", "--seconds", "1"])
        .output()
        .expect("runs");
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("certificate refused"), "{stderr}");
    assert!(stderr.contains("signed by this fleet's CA"), "{stderr}");
}
