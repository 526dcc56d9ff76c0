//! The Python actor (`python/`, package `rl_actor`) in a run of the real
//! learner, started by hand: two Python actors stepping Gymnasium's
//! `Acrobot-v1` train DQN to the EMA goal, and one told another `--envs`
//! than the learner's is refused naming both values; and the package's own
//! unit tests pass.
//!
//! The interpreter comes from `RL_PYTHON` (one with `pip install -e python/`
//! done); without it the tests are skipped with a printed reason, unless
//! `RL_REQUIRE_PYTHON=1`, which makes a missing interpreter a failure.

use integration_tests::{bin, scratch, shm_segments};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The interpreter to run `python -m rl_actor` with, or `None` (skip).
fn python() -> Option<PathBuf> {
    integration_tests::python_or_skip("python_actor")
}

/// The package's own unit tests (`python/tests`, standard-library
/// unittest): layouts against protocol/README.md, the layout hash, the
/// network, the policies, `describe`, the environment checks, and that an
/// actor no learner answers leaves nothing of the run behind.
#[test]
fn the_python_package_passes_its_unit_tests() {
    let Some(py) = python() else { return };
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../python");
    let out = Command::new(py)
        .args(["-m", "unittest", "discover", "-s", ".", "-p", "test_*.py"])
        .current_dir(&dir)
        .output()
        .expect("run python -m unittest");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "python unit tests failed:\n{stderr}");
    let ran: usize = stderr
        .lines()
        .find_map(|l| l.strip_prefix("Ran ")?.split(' ').next()?.parse().ok())
        .expect("unittest's 'Ran N tests' line");
    assert!(ran >= 20, "only {ran} Python tests ran:\n{stderr}");
}

/// Wait (bounded) for the child to end; kill it if it does not.
fn wait_bounded(child: &mut Child, within: Duration) -> std::process::ExitStatus {
    let deadline = Instant::now() + within;
    loop {
        if let Some(status) = child.try_wait().expect("try_wait") {
            return status;
        }
        if Instant::now() >= deadline {
            let _ = child.kill();
            return child.wait().expect("wait");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn stderr_of(child: &mut Child) -> String {
    let mut s = String::new();
    if let Some(e) = child.stderr.as_mut() {
        let _ = std::io::Read::read_to_string(e, &mut s);
    }
    s
}

fn py_actor(python: &PathBuf, run: &str, index: u16, extra: &[&str]) -> Child {
    Command::new(python)
        .args(["-m", "rl_actor", "--run", run, "--index", &index.to_string()])
        .args(extra)
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the Python actor")
}

/// Within the budget of the Rust actors' test (`dqn_with_two_actors_reaches_an_ema_of_minus_100_and_cleans_up`
/// in distributed.rs: 800 episodes). Measured with `launcher --actors 2 --algo dqn --seed S --until-ema -100`:
/// Rust actors on acrobot-v1 after 497 / 492 / 510 episodes (seeds 1 / 2 / 3), Python actors on
/// gym:Acrobot-v1 (`--python-actors 2`) after 535 / 558 / 488.
#[test]
fn two_python_actors_train_dqn_to_the_ema_goal() {
    let Some(python) = python() else { return };
    let dir = scratch("python-dqn");
    let run = format!("t{}-pydqn", std::process::id());
    let metrics = dir.join("metrics.jsonl");
    let mut learner = Command::new(bin("learner"))
        .args(["--run", &run, "--actors", "2", "--algo", "dqn", "--until-ema", "-100", "--episodes", "800"])
        .args(["--seed", "3", "--idle-timeout", "60", "-q", "--metrics"])
        .arg(&metrics)
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the learner");
    let mut actors: Vec<Child> = (0..2).map(|i| py_actor(&python, &run, i, &[])).collect();
    let status = wait_bounded(&mut learner, Duration::from_secs(400));
    let actor_status: Vec<_> = actors.iter_mut().map(|a| wait_bounded(a, Duration::from_secs(30))).collect();
    let lerr = stderr_of(&mut learner);
    let aerr: Vec<String> = actors.iter_mut().map(stderr_of).collect();
    assert!(status.success(), "learner failed: {lerr}\nactors: {aerr:?}");
    for (i, (s, e)) in actor_status.iter().zip(&aerr).enumerate() {
        assert!(s.success(), "Python actor {i} failed: {e}");
        assert!(e.contains(" 0 refused"), "Python actor {i} refused weights: {e}");
        eprintln!("{}", e.trim());
    }
    let (lines, summary) = integration_tests::read_metrics(&metrics);
    assert_eq!(summary["stopped"], "until-ema", "the EMA goal: {summary}");
    assert!(summary["final_ema"].as_f64().is_some_and(|e| e >= -100.0), "{summary}");
    for i in 0..2 {
        assert!(lines.iter().any(|e| e["actor"] == i), "no episode from Python actor {i}");
    }
    assert_eq!(summary["distributed"]["transitions_rejected"], 0, "{summary}");
    eprintln!("Python actors: EMA -100 after {} episodes, {} env steps", summary["episodes"], summary["env_steps"]);
    assert_eq!(shm_segments(&run), Vec::<String>::new(), "the learner left shared memory");
    assert!(!std::env::temp_dir().join(format!("rl-iceoryx2-{run}")).exists(), "root directory left");
}

#[test]
fn a_python_actor_with_other_envs_than_the_learner_is_refused_naming_both() {
    let Some(python) = python() else { return };
    let run = format!("t{}-pyenvs", std::process::id());
    let mut learner = Command::new(bin("learner"))
        .args(["--run", &run, "--actors", "1", "--algo", "dqn", "--envs", "3", "--episodes", "5", "-q"])
        .args(["--idle-timeout", "30", "--hidden", "32"])
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the learner");
    let mut actor = py_actor(&python, &run, 0, &["--envs", "5"]);
    let status = wait_bounded(&mut actor, Duration::from_secs(60));
    let aerr = stderr_of(&mut actor);
    let _ = Command::new("kill").args(["-TERM", &learner.id().to_string()]).status();
    let lstatus = wait_bounded(&mut learner, Duration::from_secs(30));
    assert!(!status.success(), "the actor took part: {aerr}");
    assert!(aerr.contains("--envs 5") && aerr.contains("spec's 3"), "both values named: {aerr}");
    let lerr = stderr_of(&mut learner);
    assert!(lstatus.code().is_some(), "the learner did not end on SIGTERM within 30 s: {lerr}");
    assert_eq!(shm_segments(&run), Vec::<String>::new(), "the learner left shared memory");
}
