//! Algorithm identifiers, with their command-line spellings and wire codes.
//! (Environments are named by their spelling on the wire: `rlcore::env::EnvId`.)

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// A name that is not one of the known identifiers.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown {kind} '{given}' (expected one of: {expected})")]
pub struct UnknownId {
    /// What was being parsed ("environment" or "algorithm").
    pub kind: &'static str,
    /// The text that did not match.
    pub given: String,
    /// The accepted spellings, comma separated.
    pub expected: String,
}

macro_rules! id_enum {
    ($(#[$meta:meta])* $name:ident, $kind:literal, { $($(#[$vmeta:meta])* $variant:ident = $code:literal => $text:literal),+ $(,)? }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
        #[repr(u8)]
        pub enum $name {
            $($(#[$vmeta])* #[serde(rename = $text)] $variant = $code),+
        }

        impl $name {
            /// Every identifier, in code order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The command-line spelling.
            pub fn as_str(self) -> &'static str {
                match self { $($name::$variant => $text),+ }
            }

            /// The one-byte wire code.
            pub fn code(self) -> u8 {
                self as u8
            }

            /// The identifier with this wire code, if any.
            pub fn from_code(code: u8) -> Option<Self> {
                match code { $($code => Some($name::$variant),)+ _ => None }
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.as_str())
            }
        }

        impl FromStr for $name {
            type Err = UnknownId;
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                let lower = s.to_ascii_lowercase();
                $(if lower == $text { return Ok($name::$variant); })+
                Err(UnknownId {
                    kind: $kind,
                    given: s.to_string(),
                    expected: [$($text),+].join(", "),
                })
            }
        }
    };
}

id_enum!(
    /// A learning algorithm of the report.
    AlgoId, "algorithm", {
        /// Semi-gradient Q-learning (one hidden layer, update every step).
        Q = 1 => "q",
        /// Semi-gradient SARSA (one hidden layer, update every step).
        Sarsa = 2 => "sarsa",
        /// DQN: replay memory and a target network (Mnih et al., 2015).
        Dqn = 3 => "dqn",
        /// DQN with a SARSA target instead of the max.
        DqnSarsa = 4 => "dqn-sarsa",
        /// Monte-Carlo policy gradient (Williams, 1992).
        Reinforce = 5 => "reinforce",
        /// Monte-Carlo advantage actor-critic.
        McA2c = 6 => "mc-a2c",
        /// One-step (TD(0)) advantage actor-critic.
        TdA2c = 7 => "td-a2c",
        /// Batched advantage actor-critic over n-step rollouts of every
        /// environment (Mnih et al., 2016; Stable-Baselines3's A2C).
        A2c = 8 => "a2c",
        /// Proximal policy optimisation: clipped surrogate, GAE, minibatch
        /// epochs (Schulman et al., 2017).
        Ppo = 9 => "ppo",
        /// TD(λ) advantage actor-critic: eligibility traces over actor and
        /// critic (Sutton & Barto 2018, §13.6; the report's future work).
        TdLambdaA2c = 10 => "td-lambda-a2c",
    }
);

impl AlgoId {
    /// True for the agents whose network is a policy (softmax over actions).
    pub fn is_policy_gradient(self) -> bool {
        matches!(
            self,
            AlgoId::Reinforce | AlgoId::McA2c | AlgoId::TdA2c | AlgoId::A2c | AlgoId::Ppo | AlgoId::TdLambdaA2c
        )
    }

    /// True for the batched actor-critics, which learn from rollouts of
    /// `n_steps` steps of every environment at once (A2C, PPO).
    pub fn is_batched(self) -> bool {
        matches!(self, AlgoId::A2c | AlgoId::Ppo)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spellings_round_trip_and_codes_are_unique() {
        for &a in AlgoId::ALL {
            assert_eq!(a.as_str().parse::<AlgoId>(), Ok(a));
            assert_eq!(AlgoId::from_code(a.code()), Some(a));
        }
    }

    #[test]
    fn unknown_names_list_the_alternatives() {
        let err = "trpo".parse::<AlgoId>().unwrap_err();
        assert!(err.to_string().contains("unknown algorithm 'trpo'"));
        assert!(err.to_string().contains("td-a2c"));
        assert_eq!(AlgoId::from_code(0), None);
    }
}
