//! The training flags shared by the `launcher` and `learner` binaries: the
//! config file, the metrics file, and every hyperparameter override.

use crate::config::{Config, ConfigError, Overrides};
use crate::report::Progress;
use std::path::PathBuf;

/// How to configure and report a training run.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct TrainArgs {
    /// TOML file of hyperparameters (any keys of the flags below, snake_case); flags override it.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Write one JSON line per episode, then a summary line, to FILE.
    #[arg(long, value_name = "FILE")]
    pub metrics: Option<PathBuf>,
    /// Print no progress lines.
    #[arg(long, short)]
    pub quiet: bool,
    /// Hyperparameters (defaults: the report's Table 1 for the chosen algorithm).
    #[command(flatten)]
    pub overrides: Overrides,
}

impl TrainArgs {
    /// Table 1 for the algorithm, then the config file, then the flags.
    ///
    /// # Errors
    /// The file cannot be read or parsed, no algorithm is named, or a value is
    /// out of range.
    pub fn resolve(&self) -> Result<Config, ConfigError> {
        let file = match &self.config {
            Some(path) => Overrides::from_toml_file(path)?,
            None => Overrides::default(),
        };
        Config::resolve(&[&file, &self.overrides])
    }

    /// The run's reporter: the metrics file (if any, created now) and the
    /// progress lines (unless quiet).
    ///
    /// # Errors
    /// The metrics file cannot be created; the message names it.
    pub fn progress(&self) -> std::io::Result<Progress> {
        let progress = Progress::new(self.metrics.as_deref()).map_err(|e| {
            let path = self.metrics.as_deref().map(|p| p.display().to_string()).unwrap_or_default();
            std::io::Error::new(e.kind(), format!("cannot create metrics file {path}: {e}"))
        })?;
        Ok(if self.quiet { progress.quiet() } else { progress })
    }
}
