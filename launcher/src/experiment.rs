//! `launcher experiment --config experiments/<name>.toml`: the report's
//! comparisons. Every configuration the file lists is trained `runs` times
//! (seeds 1, 2, ...), each run's metrics file is kept, and a PNG shows the
//! mean ± std of the EMA of returns against episodes, one band per
//! configuration, as in the report's figures.
//!
//! ```toml
//! title = "Figure 3: DQN with ε-greedy, softmax, and C = 1"
//! runs = 4          # --runs overrides
//! episodes = 1000   # --episodes overrides
//! [[config]]
//! name = "ε-greedy"
//! algo = "dqn"      # and any other training key (hidden, tau, target_period, ...)
//! [[config]]
//! name = "C = 1"
//! algo = "dqn"
//! target_period = 1
//! actors = 2        # optional: train with actor processes (the launcher, one run at a time)
//! ```
//!
//! Runs in one process go two at a time (one per core). A run's metrics file
//! is written under a temporary name and renamed when the run ends, so an
//! experiment stopped half-way and started again redoes only unfinished runs.

use anyhow::{Context, bail};
use learner::config::{Config, Overrides};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// One configuration of an experiment.
#[derive(Debug, Clone)]
pub struct Arm {
    /// Its legend.
    pub name: String,
    /// Actor processes (0: one process).
    pub actors: usize,
    /// Its training keys.
    pub overrides: Overrides,
}

/// An experiment file, read.
#[derive(Debug, Clone)]
pub struct Experiment {
    /// The figure's title.
    pub title: String,
    /// Runs per configuration.
    pub runs: u64,
    /// Episodes per run.
    pub episodes: usize,
    /// The configurations.
    pub arms: Vec<Arm>,
}

impl Experiment {
    /// Read `path`; unknown keys and bad values are errors naming them.
    ///
    /// # Errors
    /// Unreadable, not TOML, or a configuration that does not resolve.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
        let mut table: toml::Table = toml::from_str(&text).with_context(|| format!("{}: not TOML", path.display()))?;
        let at = |what: &str| format!("{}: {what}", path.display());
        let title = take_str(&mut table, "title").map_err(|e| anyhow::anyhow!(at(&e)))?.unwrap_or_default();
        let runs = take_count(&mut table, "runs", 1).map_err(|e| anyhow::anyhow!(at(&e)))?.unwrap_or(4);
        let episodes = take_count(&mut table, "episodes", 1).map_err(|e| anyhow::anyhow!(at(&e)))?.unwrap_or(1000);
        let configs = match table.remove("config") {
            Some(toml::Value::Array(configs)) if !configs.is_empty() => configs,
            Some(toml::Value::Array(_)) => bail!("{}: no configurations ([[config]] is empty)", path.display()),
            _ => bail!("{}: no [[config]] tables", path.display()),
        };
        if let Some(key) = table.keys().next() {
            bail!("{}: unknown key '{key}' (expected title, runs, episodes, [[config]])", path.display());
        }
        let mut arms = Vec::new();
        for (i, c) in configs.into_iter().enumerate() {
            let toml::Value::Table(mut c) = c else { bail!("{}: config {} is not a table", path.display(), i + 1) };
            let here = |e: String| anyhow::anyhow!(at(&format!("config {}: {e}", i + 1)));
            let name = take_str(&mut c, "name").map_err(here)?.unwrap_or_else(|| format!("config {}", i + 1));
            let actors = take_count(&mut c, "actors", 0).map_err(here)?.unwrap_or(0) as usize;
            for key in ["seed", "episodes"] {
                if c.contains_key(key) {
                    bail!(
                        "{}: config '{name}': {key} is the experiment's (its runs have seeds 1 to runs, and episodes \
                         is set at the top of the file or by --episodes)",
                        path.display()
                    );
                }
            }
            let overrides: Overrides =
                toml::Value::Table(c).try_into().with_context(|| format!("{}: config '{name}'", path.display()))?;
            Config::resolve(&[&overrides]).with_context(|| format!("{}: config '{name}'", path.display()))?;
            arms.push(Arm { name, actors, overrides });
        }
        Ok(Experiment { title, runs, episodes: episodes as usize, arms })
    }
}

/// `key` of `t`, removed: a string, if there.
fn take_str(t: &mut toml::Table, key: &str) -> Result<Option<String>, String> {
    match t.remove(key) {
        None => Ok(None),
        Some(toml::Value::String(s)) => Ok(Some(s)),
        Some(v) => Err(format!("{key} = {v}: expected a string")),
    }
}

/// `key` of `t`, removed: a whole number of at least `min`, if there.
fn take_count(t: &mut toml::Table, key: &str, min: u64) -> Result<Option<u64>, String> {
    match t.remove(key) {
        None => Ok(None),
        Some(toml::Value::Integer(n)) if u64::try_from(n).is_ok_and(|n| n >= min) => Ok(Some(n as u64)),
        Some(v) => Err(format!("{key} = {v}: expected a whole number of at least {min}")),
    }
}

/// A file-name-safe version of a legend.
fn slug(name: &str) -> String {
    let s: String =
        name.chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_lowercase() } else { '-' }).collect();
    let s = s.split('-').filter(|p| !p.is_empty()).collect::<Vec<_>>().join("-");
    if s.is_empty() { "config".into() } else { s }
}

/// Where run `seed` of `arm` keeps its metrics.
fn metrics_path(out: &Path, arm: &Arm, index: usize, seed: u64) -> PathBuf {
    arm_dir(out, arm, index).join(format!("seed-{seed}.jsonl"))
}

/// Where the runs of the `index`-th configuration, `arm`, are kept.
fn arm_dir(out: &Path, arm: &Arm, index: usize) -> PathBuf {
    out.join(format!("{index:02}-{}", slug(&arm.name)))
}

/// The configuration `dir`'s runs are of, written there as `config.toml`
/// (the arm's resolved keys and the episodes): runs already in `dir` count
/// as done only if they are of this one, so a changed file never reuses
/// another configuration's runs.
///
/// # Errors
/// `dir` holds runs of another configuration, or cannot be written.
fn claim(dir: &Path, arm: &Arm, episodes: usize) -> anyhow::Result<()> {
    let cfg = Config::resolve(&[&arm.overrides, &Overrides { episodes: Some(episodes), ..Overrides::default() }])?;
    let text = toml::to_string(&cfg)?;
    let marker = dir.join("config.toml");
    match std::fs::read_to_string(&marker) {
        Ok(held) if held == text => Ok(()),
        Ok(_) => bail!(
            "{} holds runs of another configuration than '{}' (see its config.toml): give another --out, or remove it",
            dir.display(),
            arm.name
        ),
        Err(_) => std::fs::write(&marker, text).with_context(|| format!("cannot write {}", marker.display())),
    }
}

/// Whether a metrics file is complete (ends with its summary).
fn finished(path: &Path) -> bool {
    std::fs::read_to_string(path).is_ok_and(|t| t.lines().last().is_some_and(|l| l.starts_with("{\"summary\"")))
}

/// Train one run in this process.
fn train_here(arm: &Arm, seed: u64, episodes: usize, path: &Path) -> anyhow::Result<()> {
    let run = Overrides { seed: Some(seed), episodes: Some(episodes), ..Overrides::default() };
    let cfg = Config::resolve(&[&arm.overrides, &run])?;
    let tmp = path.with_extension("jsonl.partial");
    let mut progress = learner::report::Progress::new(Some(&tmp), None)?.quiet();
    learner::train::run(&cfg, &mut progress)?;
    std::fs::rename(&tmp, path)?;
    Ok(())
}

/// Train one run with actor processes (this launcher, again).
fn train_with_actors(arm: &Arm, seed: u64, episodes: usize, path: &Path) -> anyhow::Result<()> {
    let run = Overrides { seed: Some(seed), episodes: Some(episodes), ..Overrides::default() };
    let cfg = Config::resolve(&[&arm.overrides, &run])?;
    let tmp = path.with_extension("jsonl.partial");
    let config = path.with_extension("toml");
    std::fs::write(&config, toml::to_string(&cfg)?)?;
    let exe = std::env::current_exe()?;
    let out = crate::orphans::end_with_this_thread(&mut std::process::Command::new(exe))
        .args(["--actors", &arm.actors.to_string(), "-q", "--config"])
        .arg(&config)
        .arg("--metrics")
        .arg(&tmp)
        .output()?;
    let _ = std::fs::remove_file(&config);
    if !out.status.success() {
        bail!("run with actors failed: {}", String::from_utf8_lossy(&out.stderr).lines().last().unwrap_or_default());
    }
    std::fs::rename(&tmp, path)?;
    Ok(())
}

/// Run every unfinished run of `exp` into `out`, then draw `out/<stem>.png`.
///
/// # Errors
/// A run failed, or the figure could not be drawn.
pub fn run(exp: &Experiment, out: &Path, stem: &str) -> anyhow::Result<PathBuf> {
    let mut jobs = Vec::new();
    for (i, arm) in exp.arms.iter().enumerate() {
        let dir = arm_dir(out, arm, i);
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("--out {}: cannot create {}", out.display(), dir.display()))?;
        claim(&dir, arm, exp.episodes)?;
        for seed in 1..=exp.runs {
            let path = metrics_path(out, arm, i, seed);
            if !finished(&path) {
                jobs.push((arm.clone(), seed, path));
            }
        }
    }
    let total = exp.arms.len() * exp.runs as usize;
    eprintln!(
        "experiment: {} — {total} runs, {} already done; metrics in {}",
        exp.title,
        total - jobs.len(),
        out.display()
    );
    let (here, actors): (Vec<_>, Vec<_>) = jobs.into_iter().partition(|(arm, _, _)| arm.actors == 0);
    let todo = here.len() + actors.len();
    let done = AtomicUsize::new(0);
    let start = Instant::now();
    let report = |done: usize| {
        let per = start.elapsed().as_secs_f64() / done.max(1) as f64;
        eprintln!("experiment: {done}/{todo} runs done, ETA {:.0} s", per * (todo - done) as f64);
    };
    let queue = Arc::new(Mutex::new(here));
    let errors = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| {
                loop {
                    let job = queue.lock().map(|mut q| q.pop()).ok().flatten();
                    let Some((arm, seed, path)) = job else { break };
                    if let Err(e) = train_here(&arm, seed, exp.episodes, &path)
                        && let Ok(mut errs) = errors.lock()
                    {
                        errs.push(format!("{} seed {seed}: {e:#}", arm.name));
                    }
                    report(done.fetch_add(1, Ordering::Relaxed) + 1);
                }
            });
        }
    });
    for (arm, seed, path) in actors {
        if let Err(e) = train_with_actors(&arm, seed, exp.episodes, &path)
            && let Ok(mut errs) = errors.lock()
        {
            errs.push(format!("{} seed {seed}: {e:#}", arm.name));
        }
        report(done.fetch_add(1, Ordering::Relaxed) + 1);
    }
    let errors = errors.into_inner().unwrap_or_default();
    if !errors.is_empty() {
        bail!("{} runs failed (run the command again to retry them): {}", errors.len(), errors.join("; "));
    }
    let bands: Vec<(String, Vec<Vec<f64>>)> = exp
        .arms
        .iter()
        .enumerate()
        .map(|(i, arm)| {
            let runs =
                (1..=exp.runs).map(|seed| ema_series(&metrics_path(out, arm, i, seed))).collect::<Result<_, _>>();
            runs.map(|r| (arm.name.clone(), r))
        })
        .collect::<anyhow::Result<_>>()?;
    let png = out.join(format!("{stem}.png"));
    crate::figure::draw(&png, &exp.title, &bands)?;
    let mut table = format!(
        "# {}\n\n![{stem}]({stem}.png)\n\n| configuration | runs | final EMA | EMA −100 reached (episode, mean ± std) | EMA −75 reached |\n|---|---|---|---|---|\n",
        exp.title
    );
    for (i, (arm, (name, runs))) in exp.arms.iter().zip(&bands).enumerate() {
        let (m, s) = crate::figure::final_mean_std(runs);
        let reached = |threshold: &str| -> String {
            let eps: Vec<f64> = (1..=exp.runs)
                .filter_map(|seed| first_reached(&metrics_path(out, arm, i, seed), threshold))
                .map(|e| e as f64)
                .collect();
            if eps.is_empty() {
                return format!("0 of {}", runs.len());
            }
            let (mean, std) = rlcore::stats::mean_std(&eps);
            format!("{} of {}: {mean:.0} ± {std:.0}", eps.len(), runs.len())
        };
        let line = format!("| {name} | {} | {m:.1} ± {s:.1} | {} | {} |", runs.len(), reached("-100"), reached("-75"));
        eprintln!("experiment: {line}");
        table.push_str(&line);
        table.push('\n');
    }
    std::fs::write(out.join(format!("{stem}.md")), table)?;
    Ok(png)
}

/// The summary (last line) of a metrics file, if it has one.
pub(crate) fn summary_of(path: &Path) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut line: serde_json::Value = serde_json::from_str(text.lines().last()?).ok()?;
    line.get_mut("summary").map(serde_json::Value::take)
}

/// The episode at which a run's EMA first reached `threshold` (its summary says).
fn first_reached(path: &Path, threshold: &str) -> Option<u64> {
    summary_of(path)?["ema_reached"][threshold]["episode"].as_u64()
}

/// The EMA after each episode of a metrics file.
fn ema_series(path: &Path) -> anyhow::Result<Vec<f64>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    Ok(text
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter_map(|v| v.get("ema").and_then(serde_json::Value::as_f64))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_experiment_file_resolves() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../experiments");
        let mut names = Vec::new();
        for entry in std::fs::read_dir(dir).unwrap().flatten() {
            let exp = Experiment::load(&entry.path()).unwrap_or_else(|e| panic!("{}: {e:#}", entry.path().display()));
            assert!(!exp.arms.is_empty() && !exp.title.is_empty());
            names.push(entry.file_name().to_string_lossy().into_owned());
        }
        for figure in ["fig1", "fig2a", "fig2b", "fig3", "fig4", "fig5"] {
            assert!(names.contains(&format!("{figure}.toml")), "one file per figure of the report: {figure}.toml");
        }
    }

    #[test]
    fn an_experiment_file_is_read_and_checked() {
        let dir = std::env::temp_dir().join(format!("exp-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = dir.join("good.toml");
        std::fs::write(
            &good,
            "title = \"t\"\nruns = 2\n[[config]]\nname = \"C = 1\"\nalgo = \"dqn\"\ntarget_period = 1\n",
        )
        .unwrap();
        let exp = Experiment::load(&good).unwrap();
        assert_eq!((exp.runs, exp.episodes, exp.arms.len()), (2, 1000, 1));
        assert_eq!(exp.arms[0].overrides.target_period, Some(1));
        assert_eq!(slug(&exp.arms[0].name), "c-1");
        let bad = dir.join("bad.toml");
        std::fs::write(&bad, "[[config]]\nname = \"x\"\nalgo = \"dqn\"\nlearning_rate = 3\n").unwrap();
        let err = format!("{:#}", Experiment::load(&bad).unwrap_err());
        assert!(err.contains("config 'x'") && err.contains("learning_rate"), "{err}");
        // Values of the wrong kind or range are errors, not replaced by defaults.
        let cases = [
            ("runs = 0\n[[config]]\nalgo = \"dqn\"\n", "runs = 0: expected a whole number of at least 1"),
            ("runs = \"1\"\n[[config]]\nalgo = \"dqn\"\n", "runs = \"1\": expected a whole number"),
            ("episodes = 1.5\n[[config]]\nalgo = \"dqn\"\n", "episodes = 1.5: expected a whole number"),
            ("title = 5\n[[config]]\nalgo = \"dqn\"\n", "title = 5: expected a string"),
            ("[[config]]\nalgo = \"dqn\"\nactors = -1\n", "config 1: actors = -1"),
            ("[[config]]\nname = 5\nalgo = \"dqn\"\n", "config 1: name = 5: expected a string"),
            ("[[config]]\nname = \"s\"\nalgo = \"dqn\"\nseed = 7\n", "config 's': seed is the experiment's"),
            ("config = []\n", "no configurations"),
        ];
        for (text, expected) in cases {
            std::fs::write(&bad, text).unwrap();
            let err = format!("{:#}", Experiment::load(&bad).unwrap_err());
            assert!(err.contains(expected), "{text}: {err}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// An output directory keeps the configuration of its runs: the same
    /// arm claims it again, another is refused.
    #[test]
    fn runs_of_another_configuration_are_not_reused() {
        let dir = std::env::temp_dir().join(format!("exp-claim-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let arm = |algo: &str| Arm {
            name: "a".into(),
            actors: 0,
            overrides: toml::from_str(&format!("algo = \"{algo}\"")).unwrap(),
        };
        claim(&dir, &arm("reinforce"), 2).unwrap();
        claim(&dir, &arm("reinforce"), 2).unwrap();
        let err = format!("{:#}", claim(&dir, &arm("dqn"), 2).unwrap_err());
        assert!(err.contains("holds runs of another configuration than 'a'"), "{err}");
        assert!(claim(&dir, &arm("reinforce"), 5).is_err(), "other episodes are another configuration");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
