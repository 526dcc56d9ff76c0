//! The Python side of a run: which interpreter runs the Python actors
//! (`python -m rl_actor`, the package in `python/`), whether it has what they
//! import, and what a Gymnasium environment looks like (`rl_actor describe`).
//!
//! The interpreter is `--python PATH`, else `$RL_PYTHON`, else `python3` on
//! `PATH`. Every call is bounded in time; what goes wrong is an error that
//! names the interpreter, where it came from, and the `pip install` line.

use anyhow::{Context, bail};
use learner::env_name::EnvName;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

pub use learner::gym_eval::PYTHON_VAR;

/// What the Python actors import.
const MODULES: &[&str] = &["rl_actor", "gymnasium", "iceoryx2", "numpy"];

/// How long importing them may take.
const CHECK_WITHIN: Duration = Duration::from_secs(90);

/// How long `rl_actor describe` may take (importing Gymnasium, making the env).
const DESCRIBE_WITHIN: Duration = Duration::from_secs(120);

/// The install line every error repeats.
pub fn install_hint(program: &Path) -> String {
    format!(
        "install the Python actor and its dependencies (gymnasium, iceoryx2, numpy) with `{} -m pip install -e python/` \
         from the repository's root, or choose another interpreter with --python PATH or {PYTHON_VAR}",
        program.display()
    )
}

/// The interpreter the Python actors run with.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Python {
    /// The program.
    pub program: PathBuf,
    /// Where it came from: `--python`, `$RL_PYTHON`, or `python3 on PATH`.
    pub source: &'static str,
}

/// What `rl_actor describe` says about an environment.
#[derive(Debug, Clone, PartialEq, Eq, serde::Deserialize)]
pub struct Described {
    /// The id given to `gymnasium.make`.
    pub gym_id: String,
    /// Observation size (the flattened observation space).
    pub obs_dim: usize,
    /// Actions (a `Discrete`).
    pub n_actions: usize,
    /// The time limit, if it has one.
    #[serde(default)]
    pub max_episode_steps: Option<u64>,
    /// The observation space, if it is flattened (`Discrete(16) flattened`).
    #[serde(default)]
    pub observations: Option<String>,
    /// The action space behind the index, if it is not a `Discrete` from 0
    /// (`Box(-2.0, 2.0, (1,), float32) as 5 values per dimension`).
    #[serde(default)]
    pub actions: Option<String>,
}

impl Described {
    /// The launcher's line about the env: sizes, how its spaces are played
    /// where that is not plain, and its time limit.
    pub fn line(&self) -> String {
        let how = |h: &Option<String>| h.as_ref().map_or(String::new(), |h| format!(" ({h})"));
        format!(
            "{} observations{}, {} actions{}, {}",
            self.obs_dim,
            how(&self.observations),
            self.n_actions,
            how(&self.actions),
            self.max_episode_steps.map_or("no time limit".to_string(), |s| format!("{s}-step limit"))
        )
    }
}

/// What a bounded call of the interpreter printed.
struct Output {
    status: ExitStatus,
    stdout: String,
    stderr: String,
}

impl Python {
    /// `flag` (`--python`), else `$RL_PYTHON` if set and not empty, else `python3`.
    pub fn find(flag: Option<&Path>) -> Python {
        let (program, source) = learner::gym_eval::find_python(flag);
        Python { program, source }
    }

    /// What serves a `gym:` env with this interpreter, importing `modules` first.
    pub fn serve(&self, modules: &[String]) -> learner::gym_eval::GymServe {
        learner::gym_eval::GymServe {
            python: self.program.clone(),
            python_name: self.name(),
            modules: modules.to_vec(),
            reply_within: learner::gym_eval::REPLY_WITHIN,
        }
    }

    /// `python3 (python3 on PATH)`, for messages.
    pub fn name(&self) -> String {
        format!("{} ({})", self.program.display(), self.source)
    }

    /// Run the interpreter with `args`, killed after `within`.
    fn call(&self, args: &[&str], within: Duration) -> anyhow::Result<Output> {
        let mut child = Command::new(&self.program)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| {
                anyhow::anyhow!(
                    "cannot run the Python interpreter {}: {e}; install Python 3.10 or later, or give --python PATH \
                     (or set {PYTHON_VAR})",
                    self.name()
                )
            })?;
        let reader = |pipe: Option<Box<dyn Read + Send>>| {
            std::thread::spawn(move || {
                let mut text = String::new();
                if let Some(mut p) = pipe {
                    let _ = p.read_to_string(&mut text);
                }
                text
            })
        };
        let out = reader(child.stdout.take().map(|p| Box::new(p) as Box<dyn Read + Send>));
        let err = reader(child.stderr.take().map(|p| Box::new(p) as Box<dyn Read + Send>));
        let start = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait()? {
                break s;
            }
            if start.elapsed() > within {
                let _ = child.kill();
                let _ = child.wait();
                bail!("{} {} did not finish within {} s", self.name(), args.join(" "), within.as_secs());
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let stdout = out.join().unwrap_or_default();
        let stderr = err.join().unwrap_or_default();
        Ok(Output { status, stdout, stderr })
    }

    /// Fail unless the interpreter imports everything a Python actor does.
    ///
    /// # Errors
    /// It cannot be run, or lacks a module (named, with the install line).
    pub fn check(&self) -> anyhow::Result<()> {
        let code = format!("import {}", MODULES.join(", "));
        let out = self.call(&["-c", &code], CHECK_WITHIN)?;
        if out.status.success() {
            return Ok(());
        }
        let missing = out
            .stderr
            .lines()
            .rev()
            .find_map(|l| l.split("No module named '").nth(1).and_then(|rest| rest.split('\'').next()))
            .map(str::to_string);
        match missing {
            Some(m) => bail!("{} has no module '{m}': {}", self.name(), install_hint(&self.program)),
            None => bail!(
                "{} cannot import {} ({}): {}",
                self.name(),
                MODULES.join(", "),
                last_line(&out.stderr),
                install_hint(&self.program)
            ),
        }
    }

    /// Ask Gymnasium what `env` is: `python -m rl_actor describe ENV [--gym-module M]...`.
    ///
    /// # Errors
    /// The call failed (an unknown id, an unsupported space: its message), or
    /// printed something else than one JSON object.
    pub fn describe(&self, env: &EnvName, gym_modules: &[String]) -> anyhow::Result<Described> {
        let mut args = vec!["-m", "rl_actor", "describe", env.as_str()];
        for m in gym_modules {
            args.extend(["--gym-module", m.as_str()]);
        }
        let out = self.call(&args, DESCRIBE_WITHIN)?;
        if !out.status.success() {
            bail!("{env}: {} (asked {} -m rl_actor describe)", last_line(&out.stderr), self.name());
        }
        let line = out.stdout.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("");
        serde_json::from_str(line).with_context(|| {
            format!("{env}: {} -m rl_actor describe printed {line:?}, not the JSON line expected", self.name())
        })
    }
}

pub use learner::gym_eval::last_line;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_flag_wins_and_messages_name_the_interpreter() {
        let p = Python::find(Some(Path::new("/opt/py/bin/python")));
        assert_eq!((p.program.as_path(), p.source), (Path::new("/opt/py/bin/python"), "--python"));
        assert_eq!(p.name(), "/opt/py/bin/python (--python)");
        assert!(install_hint(&p.program).contains("/opt/py/bin/python -m pip install -e python/"));
    }

    #[test]
    fn a_missing_interpreter_is_a_clear_error() {
        let p = Python { program: PathBuf::from("/nonexistent/python9"), source: "--python" };
        let err = p.check().unwrap_err().to_string();
        assert!(err.starts_with("cannot run the Python interpreter /nonexistent/python9 (--python)"), "{err}");
    }

    #[test]
    fn a_missing_module_is_named_with_the_install_line() {
        // `sh -c CODE` stands in for an interpreter whose import fails.
        let dir = std::env::temp_dir().join(format!("rl-python-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let fake = dir.join("python");
        std::fs::write(&fake, "#!/bin/sh\necho \"ModuleNotFoundError: No module named 'gymnasium'\" >&2\nexit 1\n")
            .unwrap();
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
        let p = Python { program: fake.clone(), source: "$RL_PYTHON" };
        // Just written, it may be held open by a child another test thread forked (ETXTBSY).
        let mut err = p.check().unwrap_err().to_string();
        for _ in 0..100 {
            if !err.contains("Text file busy") {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
            err = p.check().unwrap_err().to_string();
        }
        assert!(err.contains("has no module 'gymnasium'"), "{err}");
        assert!(err.contains("-m pip install -e python/"), "{err}");
        let err = p.describe(&"gym:CartPole-v1".parse().unwrap(), &[]).unwrap_err().to_string();
        assert!(err.starts_with("gym:CartPole-v1: ModuleNotFoundError"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_description_is_read_from_its_json_line() {
        let d: Described = serde_json::from_str(
            r#"{"env": "gym:CartPole-v1", "gym_id": "CartPole-v1", "obs_dim": 4, "n_actions": 2, "max_episode_steps": 500}"#,
        )
        .unwrap();
        assert_eq!((d.gym_id.as_str(), d.obs_dim, d.n_actions, d.max_episode_steps), ("CartPole-v1", 4, 2, Some(500)));
        assert_eq!(d.line(), "4 observations, 2 actions, 500-step limit");
        let d: Described = serde_json::from_str(
            r#"{"gym_id": "P-v1", "obs_dim": 16, "n_actions": 5, "max_episode_steps": null,
                "observations": "Discrete(16) flattened", "actions": "Box(-2.0, 2.0, (1,), float32) as 5 values per dimension"}"#,
        )
        .unwrap();
        assert_eq!(
            d.line(),
            "16 observations (Discrete(16) flattened), 5 actions (Box(-2.0, 2.0, (1,), float32) as 5 values per dimension), no time limit"
        );
    }
}
