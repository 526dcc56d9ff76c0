//! Helpers for the end-to-end tests: the real `launcher`, `learner` and
//! `actor` binaries, built once per test run in the same profile as the
//! tests, and a scratch directory per test.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The target directory and profile these tests were built in.
fn target_profile_dir() -> PathBuf {
    // The test executable lives in <target>/<profile>/deps/.
    let exe = std::env::current_exe().expect("test executable path");
    exe.parent().and_then(Path::parent).expect("target/<profile> directory").to_path_buf()
}

/// Build the workspace's binaries once (they are not dependencies of this
/// crate, so `cargo test` alone would not), then return the path of `name`.
///
/// The nested cargo must see what the top-level one saw, or it compiles
/// much of the dependency tree again (about 2 min of CI): it runs without
/// the package variables `cargo test` sets for a test (`CARGO_MANIFEST_DIR`,
/// `CARGO_PKG_*`, …), since build scripts such as ring's declare
/// `rerun-if-env-changed` on them and would run again (and all that depends
/// on them be rebuilt) when they differ from the top-level build's; and it
/// builds every binary of the workspace (`--workspace`), as cargo unifies
/// the dependencies' features over the packages it builds.
///
/// # Panics
/// If the build fails.
pub fn bin(name: &str) -> PathBuf {
    static BUILT: OnceLock<()> = OnceLock::new();
    let dir = target_profile_dir();
    BUILT.get_or_init(|| {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let mut cmd = Command::new(cargo);
        cmd.args(["build", "--workspace", "--bins"]);
        for (key, _) in std::env::vars_os() {
            let key = key.to_string_lossy();
            let set_for_the_test = key.starts_with("CARGO_PKG_")
                || key.starts_with("CARGO_MANIFEST_")
                || ["CARGO_CRATE_NAME", "CARGO_PRIMARY_PACKAGE", "CARGO_TARGET_TMPDIR", "OUT_DIR"].contains(&&*key);
            if set_for_the_test {
                cmd.env_remove(&*key);
            }
        }
        if dir.file_name().is_some_and(|p| p == "release") {
            cmd.arg("--release");
        }
        let status = cmd.status().expect("run cargo build");
        assert!(status.success(), "cargo build of the binaries failed");
    });
    dir.join(name)
}

/// A fresh, empty scratch directory for one test.
///
/// # Panics
/// If it cannot be created.
pub fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rl-tests-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch dir");
    dir
}

/// A metrics file's lines with every `wall_s` field removed (the one value
/// that depends on the machine's speed), re-serialised.
///
/// # Panics
/// If the file is missing or a line is not JSON.
pub fn metrics_without_wall_time(path: &Path) -> Vec<String> {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                m.remove("wall_s");
                m.values_mut().for_each(strip);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    std::fs::read_to_string(path)
        .expect("metrics file")
        .lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).expect("JSON line");
            strip(&mut v);
            v.to_string()
        })
        .collect()
}

/// CPU seconds (user + system) that process `pid` has used so far, from
/// `/proc/<pid>/stat` (clock ticks of 1/100 s, as Linux reports them).
///
/// # Panics
/// If the process does not exist.
pub fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).expect("process stat");
    let rest = stat.rsplit_once(')').map(|(_, r)| r).expect("stat format");
    let fields: Vec<&str> = rest.split_whitespace().collect();
    fields[11..13].iter().map(|f| f.parse::<f64>().expect("tick count")).sum::<f64>() / 100.0
}

/// Run `launcher` with `args` plus `-q --metrics <dir>/<name>`; returns the
/// episode lines, the summary and the launcher's stderr.
///
/// # Panics
/// If the launcher fails or the metrics file is not JSON lines.
pub fn launch(dir: &Path, name: &str, args: &[&str]) -> (Vec<serde_json::Value>, serde_json::Value, String) {
    let metrics = dir.join(name);
    let out = Command::new(bin("launcher")).args(args).arg("-q").arg("--metrics").arg(&metrics).output().expect("run");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "launcher {args:?} failed: {stderr}");
    let (lines, summary) = read_metrics(&metrics);
    (lines, summary, stderr)
}

/// Run `program` (`launcher` or `learner`) with `args` and check that it
/// refuses them: a failing exit that is not a panic, and an error that says
/// `expected`.
///
/// # Panics
/// If it succeeds, panics, or its error does not say `expected`.
pub fn assert_refused(program: &str, args: &[&str], expected: &str) {
    let out = Command::new(bin(program)).args(args).output().expect("run");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{program} {args:?} succeeded");
    assert_ne!(out.status.code(), Some(101), "{program} {args:?} panicked: {stderr}");
    assert!(stderr.contains(expected), "{program} {args:?}: expected '{expected}' in: {stderr}");
}

/// A finished run's metrics file: its lines before the summary, and the
/// summary.
///
/// # Panics
/// If the file is missing, a line is not JSON, or there is no summary.
pub fn read_metrics(path: &Path) -> (Vec<serde_json::Value>, serde_json::Value) {
    let mut lines: Vec<serde_json::Value> = std::fs::read_to_string(path)
        .expect("metrics file")
        .lines()
        .map(|l| serde_json::from_str(l).expect("JSON line"))
        .collect();
    let summary = lines.pop().expect("a summary line")["summary"].clone();
    (lines, summary)
}

/// The shared-memory segments of run `run` that exist now in `/dev/shm`
/// (its iceoryx2 prefix is `rl_<run>_`).
///
/// # Panics
/// If `/dev/shm` cannot be read.
pub fn shm_segments(run: &str) -> Vec<String> {
    let prefix = format!("rl_{run}_");
    std::fs::read_dir("/dev/shm")
        .expect("read /dev/shm")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(&prefix))
        .collect()
}

/// The interpreter of the Python actor tests: `$RL_PYTHON`. `None` (with the
/// reason printed, so a skipped test says why) when it is not set, unless
/// `RL_REQUIRE_PYTHON=1`, which CI sets: then a missing interpreter fails.
///
/// # Panics
/// `RL_REQUIRE_PYTHON=1` and no usable `$RL_PYTHON`.
pub fn python_or_skip(test: &str) -> Option<PathBuf> {
    let required = std::env::var("RL_REQUIRE_PYTHON").is_ok_and(|v| v == "1");
    let python = std::env::var_os("RL_PYTHON").filter(|v| !v.is_empty()).map(PathBuf::from);
    match python {
        Some(p) if p.is_file() => Some(p),
        other => {
            let why = match other {
                Some(p) => format!("RL_PYTHON={} is not a file", p.display()),
                None => "RL_PYTHON is not set (see .ci/run: a venv with `pip install -e python/`)".to_string(),
            };
            assert!(!required, "{test}: RL_REQUIRE_PYTHON=1 but {why}");
            eprintln!("skipping {test}: {why}");
            None
        }
    }
}

/// The pid of a child of `parent` whose command line (arguments joined by
/// spaces) contains `needle`.
pub fn child_of(parent: u32, needle: &str) -> Option<u32> {
    std::fs::read_dir("/proc").ok()?.flatten().find_map(|entry| {
        let pid: u32 = entry.file_name().to_str()?.parse().ok()?;
        let stat = std::fs::read_to_string(entry.path().join("stat")).ok()?;
        let ppid: u32 = stat.rsplit_once(')')?.1.split_whitespace().nth(1)?.parse().ok()?;
        let cmd = String::from_utf8_lossy(&std::fs::read(entry.path().join("cmdline")).ok()?).replace('\0', " ");
        (ppid == parent && cmd.contains(needle)).then_some(pid)
    })
}
