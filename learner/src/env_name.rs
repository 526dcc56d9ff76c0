//! The environment a run names: a built-in one (`acrobot-v1`,
//! `mountaincar-v0`, `cartpole-v1`, stepped in Rust) or any Gymnasium id (`gym:CartPole-v1`,
//! stepped only by Python actors, `python -m rl_actor`).
//!
//! It is written as the plain string everywhere (`--env`, the TOML `env` key,
//! the run spec, recordings, policy files), so a built-in's name is exactly
//! what it was before Gymnasium ids existed. A `gym:` name may carry options
//! after its id, each after a comma (`gym:Pendulum-v1,action-bins=5`: how its
//! continuous actions are played; `gym:FrozenLake-v1,is_slippery=false`: a
//! keyword argument of `gymnasium.make`); the Python side (`rl_actor.envs`)
//! reads and checks them, since every process that makes the env does so
//! there.
//!
//! ```
//! use learner::env_name::EnvName;
//! use rlcore::env::EnvId;
//! let e: EnvName = "gym:CartPole-v1".parse().unwrap();
//! assert_eq!((e.as_str(), e.gym_id()), ("gym:CartPole-v1", "CartPole-v1"));
//! assert_eq!("acrobot-v1".parse::<EnvName>().unwrap(), EnvName::Builtin(EnvId::AcrobotV1));
//! ```

use rlcore::env::EnvId;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The prefix of a Gymnasium id.
pub const GYM_PREFIX: &str = "gym:";

/// The longest name the run spec carries (its `env` field is 64 bytes with a NUL).
pub const MAX_NAME_LEN: usize = protocol::spec::ENV_NAME_LEN - 1;

/// A run's environment.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum EnvName {
    /// One of the environments in `rlcore::env`.
    Builtin(EnvId),
    /// A Gymnasium id; holds the whole name, `gym:` included.
    Gym(String),
}

/// A name that is neither a built-in environment nor a valid `gym:<Id>`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown environment '{0}' (expected acrobot-v1, mountaincar-v0, cartpole-v1, or gym:<Gymnasium id> such as gym:CartPole-v1, the whole name at most 63 bytes of printable ASCII)"
)]
pub struct BadEnvName(pub String);

impl EnvName {
    /// The name as written (`acrobot-v1`, `gym:CartPole-v1`).
    pub fn as_str(&self) -> &str {
        match self {
            EnvName::Builtin(id) => id.as_str(),
            EnvName::Gym(name) => name,
        }
    }

    /// The built-in environment, if it is one.
    pub fn builtin(&self) -> Option<EnvId> {
        match self {
            EnvName::Builtin(id) => Some(*id),
            EnvName::Gym(_) => None,
        }
    }

    /// Whether only Python actors can step it.
    pub fn is_gym(&self) -> bool {
        matches!(self, EnvName::Gym(_))
    }

    /// The id `gymnasium.make` takes: the part after `gym:` up to its options
    /// (`gym:Pendulum-v1,action-bins=5` → `Pendulum-v1`), or a built-in's
    /// Gymnasium twin (`acrobot-v1` → `Acrobot-v1`).
    pub fn gym_id(&self) -> &str {
        match self {
            EnvName::Builtin(id) => gym_twin(*id),
            EnvName::Gym(name) => name[GYM_PREFIX.len()..].split(',').next().unwrap_or_default(),
        }
    }
}

/// Gymnasium's id of a built-in environment (the one it is an exact port
/// of; the test-only `probe-100` has none in Gymnasium, and its name here
/// is registered nowhere).
pub fn gym_twin(id: EnvId) -> &'static str {
    match id {
        EnvId::AcrobotV1 => "Acrobot-v1",
        EnvId::MountainCarV0 => "MountainCar-v0",
        EnvId::CartPoleV1 => "CartPole-v1",
        EnvId::Probe100 => "rl-probe-100",
    }
}

impl From<EnvId> for EnvName {
    fn from(id: EnvId) -> Self {
        EnvName::Builtin(id)
    }
}

impl fmt::Display for EnvName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for EnvName {
    type Err = BadEnvName;
    /// `gym:` and a Gymnasium id (printable ASCII, no spaces, the whole name at
    /// most [`MAX_NAME_LEN`] bytes), or a built-in's name (any case).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || BadEnvName(s.to_string());
        match s.strip_prefix(GYM_PREFIX) {
            Some(id) => {
                let printable = id.bytes().all(|b| b.is_ascii_graphic());
                if id.is_empty() || !printable || s.len() > MAX_NAME_LEN {
                    return Err(bad());
                }
                Ok(EnvName::Gym(s.to_string()))
            }
            None => s.parse::<EnvId>().map(EnvName::Builtin).map_err(|_| bad()),
        }
    }
}

impl TryFrom<String> for EnvName {
    type Error = BadEnvName;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        s.parse()
    }
}

impl From<EnvName> for String {
    fn from(e: EnvName) -> String {
        e.as_str().to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_keep_their_names_and_gym_ids_keep_theirs() {
        for &id in EnvId::ALL {
            let e: EnvName = id.as_str().parse().unwrap();
            assert_eq!((e.clone(), e.as_str(), e.builtin()), (EnvName::Builtin(id), id.as_str(), Some(id)));
            assert!(!e.is_gym());
        }
        assert_eq!("Acrobot-v1".parse::<EnvName>().unwrap().gym_id(), "Acrobot-v1");
        assert_eq!(EnvName::Builtin(EnvId::MountainCarV0).gym_id(), "MountainCar-v0");
        assert_eq!("cartpole-v1".parse::<EnvName>().unwrap().gym_id(), "CartPole-v1");
        let g: EnvName = "gym:Pendulum-v1,action-bins=5".parse().unwrap();
        assert_eq!((g.as_str(), g.gym_id()), ("gym:Pendulum-v1,action-bins=5", "Pendulum-v1"));
        let g: EnvName = "gym:ALE/Pong-v5".parse().unwrap();
        assert_eq!((g.as_str(), g.gym_id(), g.builtin(), g.is_gym()), ("gym:ALE/Pong-v5", "ALE/Pong-v5", None, true));
        let g: EnvName = "gym:my_pkg.envs:Grid-v0".parse().unwrap();
        assert_eq!(g.gym_id(), "my_pkg.envs:Grid-v0");
    }

    #[test]
    fn bad_names_are_refused_with_what_is_expected() {
        let long = format!("gym:{}", "x".repeat(MAX_NAME_LEN));
        for s in ["", "cartpole", "gym:", "gym:Cart Pole-v1", "gym:Cart\0Pole", "gym:Café-v0", long.as_str()] {
            let err = s.parse::<EnvName>().unwrap_err().to_string();
            assert!(
                err.contains("expected acrobot-v1, mountaincar-v0, cartpole-v1, or gym:<Gymnasium id>"),
                "{s}: {err}"
            );
        }
        let longest = format!("gym:{}", "x".repeat(MAX_NAME_LEN - GYM_PREFIX.len()));
        assert!(longest.parse::<EnvName>().is_ok());
    }

    #[test]
    fn serde_is_the_plain_string() {
        #[derive(Serialize, Deserialize, PartialEq, Debug)]
        struct T {
            env: EnvName,
        }
        for (text, env) in [
            ("env = \"acrobot-v1\"\n", EnvName::Builtin(EnvId::AcrobotV1)),
            ("env = \"gym:CartPole-v1\"\n", EnvName::Gym("gym:CartPole-v1".into())),
        ] {
            let t = T { env };
            assert_eq!(toml::to_string(&t).unwrap(), text);
            assert_eq!(toml::from_str::<T>(text).unwrap(), t);
        }
        let err = toml::from_str::<T>("env = \"gym:\"").unwrap_err().to_string();
        assert!(err.contains("unknown environment 'gym:'"), "{err}");
    }
}
