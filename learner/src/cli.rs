//! The training flags shared by the `launcher` and `learner` binaries: the
//! config file, the metrics file, and every hyperparameter override.

use crate::checkpoint::{Checkpoint, CheckpointDir, CheckpointError, Checkpointing};
use crate::config::{Config, ConfigError, Overrides};
use crate::distributed::{LearnerOptions, default_broadcast_every, default_envs, default_max_ahead};
use crate::report::Progress;
use crate::session::{EvalEvery, Outputs};
use protocol::AlgoId;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// `cmd`, its subcommands' and theirs, with every flag that takes a value
/// also taking one that starts with a minus: `--lr -1` then reaches the
/// flag's own check and its message ("invalid lr = -1: expected a positive
/// number", "invalid digit found in string") instead of clap's "unexpected
/// argument '-1' found". Flags without a value (`-v`, `--quiet`) are
/// unchanged.
pub fn negative_values(cmd: clap::Command) -> clap::Command {
    cmd.mut_args(|a| {
        let takes_value = a.get_action().takes_values() && !a.is_positional();
        if takes_value { a.allow_negative_numbers(true) } else { a }
    })
    .mut_subcommands(negative_values)
}

/// Greedy episodes per periodic evaluation when `--eval-episodes` is not given.
pub const DEFAULT_EVAL_EPISODES: u64 = 10;

/// How to configure and report a training run.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct TrainArgs {
    /// TOML file of hyperparameters (any keys of the flags below, snake_case); flags override it. Keys the chosen algorithm does not use are ignored, so one file can serve several algorithms (a flag it does not use is an error).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Write one JSON line per episode, then a summary line, to FILE.
    #[arg(long, value_name = "FILE")]
    pub metrics: Option<PathBuf>,
    /// Also write the run's scalars (returns, their mean over 100 episodes, ε, learning rate, evaluations, the learner's duty cycle) as a TensorBoard event file in DIR, against env steps: `tensorboard --logdir DIR`.
    #[arg(long, value_name = "DIR")]
    pub tensorboard: Option<PathBuf>,
    /// Save the final policy to FILE when the run ends (written atomically; play it with `launcher eval --weights FILE`, export it with `learner export`).
    #[arg(long, value_name = "FILE")]
    pub save: Option<PathBuf>,
    /// Every N episodes, play --eval-episodes greedy episodes from start states of their own, write an {"eval": ...} line to the metrics file, and with --save keep the best policy so far as FILE.best.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub eval_every: Option<u64>,
    /// Greedy episodes per evaluation (at most 1000000) [default: 10 with --eval-every; 100 at the end of `learner --from-recording`, where 0 skips it].
    #[arg(long, value_name = "M", value_parser = clap::value_parser!(u64).range(0..=1_000_000))]
    pub eval_episodes: Option<u64>,
    /// Stop after this many seconds of training.
    #[arg(long, value_name = "SECONDS")]
    pub max_seconds: Option<f64>,
    /// Print no progress lines.
    #[arg(long, short)]
    pub quiet: bool,
    /// Print only the final summary line (the launcher prints its own status lines).
    #[arg(long, hide = true)]
    pub summary_only: bool,
    /// Hyperparameters (defaults: the report's Table 1 for the chosen algorithm).
    #[command(flatten)]
    pub overrides: Overrides,
    /// Checkpoints and resuming.
    #[command(flatten)]
    pub checkpoints: CheckpointArgs,
}

/// Where and how often a run checkpoints, and whether it resumes.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct CheckpointArgs {
    /// Write checkpoints to DIR (every --checkpoint-every updates, and when the run stops); without --resume, DIR must hold none yet.
    #[arg(long, value_name = "DIR")]
    pub checkpoint_dir: Option<PathBuf>,
    /// Updates between checkpoints (taken at the next episode end).
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(1..))]
    pub checkpoint_every: u64,
    /// Checkpoints kept (the newest).
    #[arg(long, default_value_t = 3, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=1000))]
    pub checkpoint_keep: usize,
    /// Leave DQN's replay memory out of checkpoints (smaller; a resumed run refills it).
    #[arg(long)]
    pub checkpoint_no_replay: bool,
    /// Continue from the newest sound checkpoint in --checkpoint-dir (episode numbering, EMA and metrics file continue); damaged newer ones are set aside as FILE.damaged.
    #[arg(long, requires = "checkpoint_dir")]
    pub resume: bool,
}

impl CheckpointArgs {
    /// `--checkpoint-every`, `--checkpoint-keep` and `--checkpoint-no-replay`
    /// say how a run checkpoints: given without `--checkpoint-dir` to a
    /// process that checkpoints only there (one process; a learner), they
    /// are an error. (A launcher with actors checkpoints its learner in a
    /// directory of its own without one.)
    ///
    /// # Errors
    /// The first such flag given, named.
    pub fn refuse_without_dir(&self, matches: &clap::ArgMatches) -> Result<(), String> {
        if self.checkpoint_dir.is_some() {
            return Ok(());
        }
        let flags = [
            ("checkpoint_every", "--checkpoint-every"),
            ("checkpoint_keep", "--checkpoint-keep"),
            ("checkpoint_no_replay", "--checkpoint-no-replay"),
        ];
        match flags.iter().find(|(id, _)| given(matches, id)) {
            Some((_, flag)) => {
                Err(format!("{flag} does nothing without --checkpoint-dir DIR (where the checkpoints go)"))
            }
            None => Ok(()),
        }
    }

    /// A run that does not `--resume` must not write into a
    /// `--checkpoint-dir` that holds another run's checkpoints: its own would
    /// mix with them, a later `--resume` could continue the other run, and
    /// the rotation would delete its own first (theirs are of later
    /// episodes). The launcher asks before it starts anything; the learner
    /// when it opens the directory.
    ///
    /// # Errors
    /// [`CheckpointError::InUse`], naming the newest of them.
    pub fn refuse_a_used_dir(&self) -> Result<(), CheckpointError> {
        let Some(dir) = self.checkpoint_dir.as_ref().filter(|_| !self.resume) else { return Ok(()) };
        match crate::checkpoint::newest_in(dir) {
            Some(newest) => Err(CheckpointError::InUse { dir: dir.clone(), newest }),
            None => Ok(()),
        }
    }

    /// The checkpointing these flags ask for, and with `--resume` the
    /// checkpoint to continue from (none yet: start from the beginning).
    ///
    /// # Errors
    /// The directory cannot be created; with `--resume`, its newest sound
    /// checkpoint is of another configuration or none can be read; without,
    /// it holds checkpoints already (another run's).
    pub fn open(&self, cfg: &Config) -> Result<(Option<Checkpointing>, Option<Checkpoint>), CheckpointError> {
        let Some(dir) = &self.checkpoint_dir else { return Ok((None, None)) };
        let dir = CheckpointDir::new(dir, self.checkpoint_keep)?;
        let resumed = if self.resume {
            match dir.latest(cfg)? {
                Some((path, c)) => {
                    eprintln!("resuming from {} (episode {}, {} env steps)", path.display(), c.episode, c.env_steps);
                    Some(c)
                }
                None => {
                    eprintln!(
                        "no checkpoint in {} yet: starting from the beginning",
                        self.checkpoint_dir.as_deref().unwrap_or(Path::new("")).display()
                    );
                    None
                }
            }
        } else {
            self.refuse_a_used_dir()?;
            None
        };
        let every = self.checkpoint_every.max(1);
        Ok((Some(Checkpointing { dir, every, replay: !self.checkpoint_no_replay }), resumed))
    }
}

impl TrainArgs {
    /// Table 1 for the algorithm, then the config file, then the flags.
    ///
    /// # Errors
    /// The file cannot be read or parsed, no algorithm is named, a value is
    /// out of range, or a flag does nothing for the algorithm.
    pub fn resolve(&self) -> Result<Config, ConfigError> {
        let file = match &self.config {
            Some(path) => Overrides::from_toml_file(path)?,
            None => Overrides::default(),
        };
        let cfg = Config::resolve_unchecked(&[&file, &self.overrides])?;
        self.overrides.refuse_unused(&cfg)?;
        if self.checkpoints.checkpoint_no_replay && !matches!(cfg.algo, AlgoId::Dqn | AlgoId::DqnSarsa) {
            return Err(ConfigError::Unused {
                flag: "checkpoint-no-replay",
                algo: cfg.algo,
                why: "only dqn and dqn-sarsa keep a replay memory to leave out",
            });
        }
        cfg.validate()?;
        Ok(cfg)
    }

    /// Fail now, not after training: `--save` in a directory that does not
    /// exist or onto a directory; and `--save` or `--metrics` onto a file the
    /// run reads (`--config`, `inputs`) or onto each other, which would
    /// overwrite it.
    ///
    /// # Errors
    /// The message names the flags and the file.
    pub fn check_outputs(&self, inputs: &[(&str, &Path)]) -> Result<(), String> {
        if let Some(save) = &self.save {
            let dir = dir_of(save);
            if !dir.is_dir() {
                return Err(format!("--save {}: the directory {} does not exist", save.display(), dir.display()));
            }
            if save.is_dir() {
                return Err(format!("--save {}: is a directory; give a file name", save.display()));
            }
        }
        let config = self.config.as_deref().map(|c| ("--config", c));
        let read: Vec<(&str, &Path)> = config.into_iter().chain(inputs.iter().copied()).collect();
        let written = [("--save", self.save.as_deref()), ("--metrics", self.metrics.as_deref())];
        let written: Vec<(&str, &Path)> = written.into_iter().filter_map(|(f, p)| p.map(|p| (f, p))).collect();
        for (i, &(flag, out)) in written.iter().enumerate() {
            let mut others = read.iter().chain(&written[i + 1..]);
            if let Some((other, _)) = others.find(|(_, p)| same_file(p, out)) {
                return Err(format!("{flag} {}: is the file of {other}, which it would overwrite", out.display()));
            }
        }
        Ok(())
    }

    /// What the run keeps besides its metrics: `--save`, `--eval-every`
    /// (with `--eval-episodes`), `--max-seconds`.
    ///
    /// # Errors
    /// `--eval-episodes` without `--eval-every`, a time limit that is not a
    /// positive number of seconds, or a `--save` path in no directory.
    pub fn outputs(&self) -> Result<Outputs, String> {
        if self.eval_episodes.is_some() && self.eval_every.is_none() {
            return Err("--eval-episodes needs --eval-every N (evaluate every N episodes)".into());
        }
        if self.eval_episodes == Some(0) {
            return Err("--eval-episodes must be at least 1 with --eval-every".into());
        }
        if self.max_seconds.is_some_and(|s| !(s > 0.0 && s.is_finite())) {
            return Err("--max-seconds must be a positive number of seconds".into());
        }
        self.check_outputs(&[])?;
        if self.eval_every.is_some() && self.quiet && self.metrics.is_none() && self.save.is_none() {
            return Err(
                "--eval-every with --quiet and neither --metrics nor --save: its evaluations would go nowhere".into()
            );
        }
        Ok(Outputs {
            save: self.save.clone(),
            eval: self.eval_every.map(|every| EvalEvery {
                every: every as usize,
                episodes: self.eval_episodes.unwrap_or(DEFAULT_EVAL_EPISODES) as usize,
            }),
            max_seconds: self.max_seconds,
            gym: None,
        })
    }

    /// The run's reporter: the metrics file (if any, created now; or, when
    /// resuming after `episodes` episodes, cut back to them and continued)
    /// and the progress lines (unless quiet).
    ///
    /// # Errors
    /// The metrics file cannot be created; the message names it.
    pub fn progress(&self, resumed: Option<(usize, u64)>) -> std::io::Result<Progress> {
        let progress = Progress::new(self.metrics.as_deref(), resumed.map(|r| r.0)).map_err(|e| {
            let path = self.metrics.as_deref().map(|p| p.display().to_string()).unwrap_or_default();
            std::io::Error::new(e.kind(), format!("cannot create metrics file {path}: {e}"))
        })?;
        let progress = match &self.tensorboard {
            Some(dir) => progress.tensorboard(dir, resumed.map(|r| r.1)).map_err(|e| {
                std::io::Error::new(
                    e.kind(),
                    format!("cannot write a TensorBoard event file in {}: {e}", dir.display()),
                )
            })?,
            None => progress,
        };
        Ok(if self.quiet {
            progress.quiet()
        } else if self.summary_only {
            progress.summary_only()
        } else {
            progress
        })
    }
}

/// Why a `gym:` environment cannot run as asked: `in_process` (no actors:
/// this process would step it). Built-in environments always pass.
///
/// # Errors
/// A message naming the flag and what to do instead.
pub fn refuse_gym_in_process(cfg: &Config, in_process: bool) -> Result<(), String> {
    if !cfg.env.is_gym() {
        return Ok(());
    }
    if in_process {
        return Err(format!(
            "{} is stepped by Python actors only (python -m rl_actor): it cannot train in one process; \
             give --actors N (N ≥ 1)",
            cfg.env
        ));
    }
    Ok(())
}

/// `a` and `b` name one file: one device and inode (a hard link too), or
/// the same path once made absolute with links resolved (for a file that
/// does not exist yet, its directory's).
pub fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt as _;
    // Two names of one file (hard links) have one device and inode.
    if let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b))
        && (ma.dev(), ma.ino()) == (mb.dev(), mb.ino())
    {
        return true;
    }
    let resolve = |p: &Path| {
        std::fs::canonicalize(p).ok().or_else(|| Some(std::fs::canonicalize(dir_of(p)).ok()?.join(p.file_name()?)))
    };
    match (resolve(a), resolve(b)) {
        (Some(a), Some(b)) => a == b,
        _ => a == b,
    }
}

/// The directory a file `p` is (to be) in: its parent, or `.` for a bare name.
fn dir_of(p: &Path) -> &Path {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// The flags of a run with actors, shared by the `launcher` (which passes
/// them on) and the `learner`.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// Environments each actor steps as a batch (actors take it from the run spec and must match it); a2c and ppo learn from rollouts of actors × envs environments, so this sets their size too [default: 8 for dqn and dqn-sarsa, 1 for reinforce and td-lambda-a2c, for a2c one process's --n-envs shared out between the actors (tuned: 16, so 8 each for 2 actors; a rollout the size of one process's needs the fewest env steps: docs/performance.md), 4 for the others].
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=4096))]
    pub envs: Option<usize>,
    /// Learner updates between weight broadcasts to the actors (not with --lockstep, which broadcasts after every round) [default: 25 for dqn and dqn-sarsa, 1 for reinforce, 4 for the others].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub broadcast_every: Option<u64>,
    /// Transitions an actor may run ahead of what the learner consumed; it then waits, blocked (not with --lockstep, whose rounds pace the actors) [default: 32 for dqn and dqn-sarsa, 8 for the others].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_ahead: Option<u64>,
    /// Deterministic rounds: every actor plays S steps per environment with the same weights, the learner consumes the round in actor order, then publishes new weights.
    #[arg(long, value_name = "S", num_args = 0..=1, default_missing_value = "16", value_parser = clap::value_parser!(u64).range(1..))]
    pub lockstep: Option<u64>,
}

impl RunArgs {
    /// Refuse pacing flags that `--lockstep` makes meaningless: its rounds
    /// decide when weights go out and how far actors run.
    ///
    /// # Errors
    /// `--broadcast-every` or `--max-ahead` given with `--lockstep`, named.
    pub fn check(&self) -> Result<(), String> {
        let Some(s) = self.lockstep else { return Ok(()) };
        for (flag, given) in
            [("--broadcast-every", self.broadcast_every.is_some()), ("--max-ahead", self.max_ahead.is_some())]
        {
            if given {
                return Err(format!(
                    "{flag} does nothing with --lockstep {s}: every round of {s} steps per environment ends with \
                     a broadcast, and the actors wait for it"
                ));
            }
        }
        Ok(())
    }

    /// `--envs`, or its default for `algo` with `actors` actors, where one
    /// process would step `n_envs` environments ([`default_envs`]).
    pub fn envs(&self, algo: AlgoId, n_envs: usize, actors: usize) -> usize {
        self.envs.unwrap_or_else(|| default_envs(algo, n_envs, actors))
    }

    /// `--max-ahead`, or its default for `algo`.
    pub fn max_ahead(&self, algo: AlgoId) -> u64 {
        self.max_ahead.unwrap_or_else(|| default_max_ahead(algo)).max(1)
    }

    /// `--broadcast-every`, or its default for `algo`.
    pub fn broadcast_every(&self, algo: AlgoId) -> u64 {
        self.broadcast_every.unwrap_or_else(|| default_broadcast_every(algo)).max(1)
    }

    /// The learner's options for run `run` of `cfg` (as configured, before
    /// a rollout takes the actors' environments) with `actors` actors.
    pub fn options(&self, run: &str, actors: usize, cfg: &Config, idle_timeout: Duration) -> LearnerOptions {
        let algo = cfg.algo;
        LearnerOptions {
            run: run.to_string(),
            actors,
            envs: self.envs(algo, cfg.n_envs, actors),
            broadcast_every: self.broadcast_every(algo),
            max_ahead: self.max_ahead(algo),
            lockstep: self.lockstep.map(|s| s.max(1)),
            idle_timeout,
        }
    }
}

/// Whether the argument `id` was given on the command line itself (not by
/// default or a file): a flag a mode does not use is then an error that
/// names it, never ignored.
pub fn given(matches: &clap::ArgMatches, id: &str) -> bool {
    matches.value_source(id) == Some(clap::parser::ValueSource::CommandLine)
}

#[cfg(test)]
mod tests {
    use super::same_file;

    /// One file by a second path, a symbolic link or a hard link is the
    /// same file; a file that does not exist yet is its path's.
    #[test]
    fn a_file_is_the_same_by_any_name_or_link() {
        let dir = std::env::temp_dir().join(format!("same-file-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        let (file, other) = (dir.join("a.rlp"), dir.join("b.rlp"));
        std::fs::write(&file, b"policy").unwrap();
        std::fs::write(&other, b"policy").unwrap();
        std::os::unix::fs::symlink(&file, dir.join("soft")).unwrap();
        std::fs::hard_link(&file, dir.join("hard")).unwrap();
        assert!(same_file(&file, &dir.join("sub/../a.rlp")));
        assert!(same_file(&file, &dir.join("soft")));
        assert!(same_file(&file, &dir.join("hard")), "a hard link is the file itself");
        assert!(!same_file(&file, &other), "a copy is another file");
        assert!(same_file(&dir.join("new.st"), &dir.join("sub/../new.st")) && !same_file(&file, &dir.join("new.st")));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
