//! The names of the built-in environments, as the command line spells them.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// A built-in environment, as Gymnasium names it (in lower case).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum EnvId {
    /// Gymnasium's `Acrobot-v1`: 6 observations, 3 actions, 500-step limit.
    #[serde(rename = "acrobot-v1")]
    AcrobotV1,
    /// Gymnasium's `MountainCar-v0`: 2 observations, 3 actions, 200-step limit.
    #[serde(rename = "mountaincar-v0")]
    MountainCarV0,
    /// Gymnasium's `CartPole-v1`: 4 observations, 2 actions, 500-step limit.
    #[serde(rename = "cartpole-v1")]
    CartPoleV1,
    /// **For tests only**: `probe-100`, 100 distinct, recomputable observation
    /// values, 4 actions that change nothing (`rlcore::env::probe`).
    #[serde(rename = "probe-100")]
    Probe100,
}

/// A name that is not one of the built-in environments.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown environment '{0}' (expected one of: acrobot-v1, mountaincar-v0, cartpole-v1, probe-100)")]
pub struct UnknownEnv(pub String);

impl EnvId {
    /// Every built-in environment.
    pub const ALL: &'static [EnvId] = &[EnvId::AcrobotV1, EnvId::MountainCarV0, EnvId::CartPoleV1, EnvId::Probe100];

    /// The command-line spelling (`acrobot-v1`), also what recordings and
    /// the run spec carry.
    pub fn as_str(self) -> &'static str {
        match self {
            EnvId::AcrobotV1 => "acrobot-v1",
            EnvId::MountainCarV0 => "mountaincar-v0",
            EnvId::CartPoleV1 => "cartpole-v1",
            EnvId::Probe100 => "probe-100",
        }
    }
}

impl fmt::Display for EnvId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for EnvId {
    type Err = UnknownEnv;
    /// Case-insensitive: `Acrobot-v1` (Gymnasium's spelling) is `acrobot-v1`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let lower = s.to_ascii_lowercase();
        EnvId::ALL.iter().copied().find(|e| e.as_str() == lower).ok_or_else(|| UnknownEnv(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spellings_round_trip() {
        for &e in EnvId::ALL {
            assert_eq!(e.to_string().parse::<EnvId>(), Ok(e));
            assert_eq!(serde_json::to_string(&e).unwrap(), format!("\"{e}\""));
        }
        assert_eq!("Acrobot-v1".parse::<EnvId>(), Ok(EnvId::AcrobotV1));
        assert_eq!("CartPole-v1".parse::<EnvId>(), Ok(EnvId::CartPoleV1));
        assert!("cartpole-v0".parse::<EnvId>().unwrap_err().to_string().contains("mountaincar-v0"));
    }
}
