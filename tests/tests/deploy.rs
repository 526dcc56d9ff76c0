//! The systemd units in `deploy/` say what they run: their `ExecStart`
//! lines, with `deploy/rl.env` substituted as systemd would, start a real
//! learner and two real actors (told only their run and index) that finish
//! a short run; the learner removes the run's shared memory itself, and
//! `deploy/rl-clean-run` is harmless after it.

use integration_tests::{bin, scratch, shm_segments};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

const DEPLOY: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../deploy");

/// `KEY=VALUE` lines of the environment file.
fn env_file() -> BTreeMap<String, String> {
    std::fs::read_to_string(Path::new(DEPLOY).join("rl.env"))
        .unwrap()
        .lines()
        .filter(|l| !l.trim_start().starts_with('#') && l.contains('='))
        .filter_map(|l| l.split_once('=').map(|(k, v)| (k.trim().to_string(), v.trim().to_string())))
        .collect()
}

/// The unit's `ExecStart` as arguments: `${VAR}` is one word, `$VAR` splits
/// on spaces (systemd's rules), `%i` is the instance.
fn exec_start(unit: &str, env: &BTreeMap<String, String>, instance: &str) -> Vec<String> {
    let text = std::fs::read_to_string(Path::new(DEPLOY).join(unit)).unwrap().replace("\\\n", " ");
    let line = text.lines().find_map(|l| l.strip_prefix("ExecStart=")).expect("an ExecStart line");
    let mut args = Vec::new();
    for word in line.split_whitespace() {
        let mut word = word.replace("%i", instance);
        while let Some(start) = word.find("${") {
            let end = start + word[start..].find('}').expect("a closing brace");
            let name = &word[start + 2..end];
            let value = env.get(name).unwrap_or_else(|| panic!("{unit}: {name} is not in rl.env"));
            word = format!("{}{value}{}", &word[..start], &word[end + 1..]);
        }
        if let Some(name) = word.strip_prefix('$') {
            args.extend(
                env.get(name).map(|v| v.split_whitespace().map(String::from).collect::<Vec<_>>()).unwrap_or_default(),
            );
        } else {
            args.push(word.to_string());
        }
    }
    args
}

#[test]
fn the_units_run_a_learner_and_its_actors() {
    let dir = scratch("deploy");
    let mut env = env_file();
    let run = format!("t{}-deploy", std::process::id());
    env.insert("RL_RUN".into(), run.clone());
    env.insert("RL_LEARNER_FLAGS".into(), "--episodes 12 --quiet".into());
    // Short: iceoryx2's event sockets live under it (Unix socket paths are at most 107 bytes).
    let tmp = std::path::PathBuf::from(format!("/tmp/rld{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    // What the learner unit's ExecStartPre makes.
    std::fs::create_dir_all(dir.join(&run)).unwrap();
    let locate = |args: Vec<String>| -> (std::path::PathBuf, Vec<String>) {
        let program = args[0].strip_prefix("/opt/rl/bin/").map(bin).expect("a binary in /opt/rl/bin");
        let rest = args[1..].iter().map(|a| a.replace("/var/lib/rl", &dir.display().to_string())).collect();
        (program, rest)
    };
    let (learner, learner_args) = locate(exec_start("rl-learner.service", &env, ""));
    let mut learner = Command::new(learner).args(&learner_args).env("TMPDIR", &tmp).spawn().unwrap();
    let actors: Vec<_> = (0..2)
        .map(|i| {
            let (actor, args) = locate(exec_start("rl-actor@.service", &env, &i.to_string()));
            Command::new(actor).args(&args).env("TMPDIR", &tmp).stderr(std::process::Stdio::null()).spawn().unwrap()
        })
        .collect();
    assert!(learner.wait().unwrap().success(), "learner {learner_args:?}");
    for mut a in actors {
        assert!(a.wait().unwrap().success(), "an actor did not stop cleanly");
    }
    let metrics = std::fs::read_to_string(dir.join(&run).join("metrics.jsonl")).unwrap();
    assert_eq!(metrics.lines().count(), 13, "12 episodes and the summary");
    assert!(std::fs::read_dir(dir.join(&run).join("checkpoints")).unwrap().count() >= 1, "no checkpoint");
    let segments = || shm_segments(&run);
    // The learner, with no launcher, removed its run once its actors had left.
    assert_eq!(segments(), Vec::<String>::new(), "the learner left shared memory behind");
    assert!(!tmp.join(format!("rl-iceoryx2-{run}")).exists(), "the learner left its root directory");

    let clean = Command::new(Path::new(DEPLOY).join("rl-clean-run")).arg(&run).env("TMPDIR", &tmp).status().unwrap();
    assert!(clean.success(), "rl-clean-run on a run already removed");
    assert!(segments().is_empty(), "shared memory left behind");
    assert!(!tmp.join(format!("rl-iceoryx2-{run}")).exists());
    let _ = std::fs::remove_dir_all(&tmp);
}
