//! Running the Python side of interop tests (DracoPy, eclipse-zenoh, rosbags) with a deadline.
//!
//! The interpreter is `$TELEECHO_PYTHON`, else `<workspace>/target/pyenv/bin/python`
//! (tools/pyenv.sh), else `python3`. When a test's Python modules are missing it fails if
//! `CI` is set and otherwise prints a loud skip notice.
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::Duration;

/// How long a script may run before it is killed.
pub const DEADLINE: Duration = Duration::from_secs(60);
const POLL: Duration = Duration::from_millis(20);

/// The interpreter the tests use.
pub fn interpreter() -> PathBuf {
    if let Some(p) = std::env::var_os("TELEECHO_PYTHON") {
        return PathBuf::from(p);
    }
    let venv = Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .map(|dir| dir.join("target/pyenv/bin/python"))
        .find(|p| p.exists());
    venv.unwrap_or_else(|| PathBuf::from("python3"))
}

/// What a script printed, and how it ended.
pub struct Output {
    /// Exit status.
    pub status: ExitStatus,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
}

/// Runs `script` with `args`, killing it after [`DEADLINE`]. Output goes to files, not
/// pipes, so a chatty child cannot block on a full pipe while we wait.
pub fn run(script: &Path, args: &[&str]) -> Result<Output, String> {
    let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
    let out_path = dir.path().join("stdout");
    let err_path = dir.path().join("stderr");
    let py = interpreter();
    let mut child = Command::new(&py)
        .arg(script)
        .args(args)
        .stdin(Stdio::null())
        .stdout(fs::File::create(&out_path).map_err(|e| e.to_string())?)
        .stderr(fs::File::create(&err_path).map_err(|e| e.to_string())?)
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", py.display()))?;
    let mut waited = Duration::ZERO;
    let status = loop {
        if let Some(status) = child.try_wait().map_err(|e| e.to_string())? {
            break status;
        }
        if waited >= DEADLINE {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!(
                "{} {args:?} killed after {DEADLINE:?}",
                py.display()
            ));
        }
        std::thread::sleep(POLL);
        waited += POLL;
    };
    Ok(Output {
        status,
        stdout: fs::read_to_string(&out_path).unwrap_or_default(),
        stderr: fs::read_to_string(&err_path).unwrap_or_default(),
    })
}

/// True if `script probe` succeeds (its modules import); otherwise fails under CI or
/// prints a skip notice and returns false.
pub fn available(test: &str, script: &Path, what: &str) -> bool {
    let problem = match run(script, &["probe"]) {
        Ok(out) if out.status.success() => {
            eprintln!(
                "{test}: using {} {}",
                interpreter().display(),
                out.stdout.trim()
            );
            return true;
        }
        Ok(out) => format!("{what} import failed: {}", out.stderr.trim()),
        Err(e) => e,
    };
    let hint = "run tools/pyenv.sh and set TELEECHO_PYTHON to the interpreter it prints";
    if std::env::var_os("CI").is_some() {
        panic!(
            "{test}: CI is set but {what} is unavailable via {}: {problem}; {hint}",
            interpreter().display()
        );
    }
    eprintln!(
        "\n!!!!!!!! SKIPPED {test}: {what} unavailable via {} ({problem}); {hint} !!!!!!!!\n",
        interpreter().display()
    );
    false
}

/// Asserts the script succeeded, showing both streams if not.
pub fn check(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what} failed ({}):\nstdout: {}\nstderr: {}",
        out.status,
        out.stdout,
        out.stderr
    );
    eprintln!("{what}: {}", out.stdout.trim());
}
