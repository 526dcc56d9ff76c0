//! The run spec: everything an actor needs to act in a run that is not in the
//! weights — the environment, the behaviour network's shape, the behaviour
//! policy, the algorithm, how many environments each actor steps, and the
//! layout hash the weights will carry. The learner publishes it once at start
//! on `rl/<run>/spec` (the latest kept), so an actor needs only the run id
//! and its index to join.
//!
//! [`RunSpec`] is a fixed-size `#[repr(C)]` message (176 bytes, alignment 8);
//! `protocol/README.md` gives every offset, and [`RunSpec::validate`] is what
//! a receiver checks before building anything from it.
//!
//! ```
//! use protocol::spec::{Activation, BehaviourPolicy, Head, NetworkShape, RunSpec};
//! use protocol::AlgoId;
//! let shape = NetworkShape { sizes: &[6, 256, 256, 3], bias: false, head: Head::QValues, activation: Activation::Relu };
//! let spec = RunSpec::new("acrobot-v1", AlgoId::Dqn, BehaviourPolicy::EpsilonGreedy, shape,
//!     (2, 4), 16, 1).unwrap();
//! let ok = spec.validate().unwrap();
//! assert_eq!(ok.env, "acrobot-v1");
//! assert_eq!(ok.sizes, [6, 256, 256, 3]);
//! assert_eq!(spec.n_params, 6 * 256 + 256 * 256 + 256 * 3);
//! ```

use crate::AlgoId;
use iceoryx2::prelude::ZeroCopySend;

/// The version of the [`RunSpec`] layout this crate writes and reads, and of
/// the transitions a run carries: 2 since transitions became a header and
/// `obs_dim` values each (`[TransitionWord]`, up to [`OBS_MAX`](crate::OBS_MAX)
/// observations and [`ACTIONS_MAX`](crate::ACTIONS_MAX) actions), so that a
/// peer built for version 1's fixed 80-byte `Transition` is refused by name;
/// 3 since the last of 16 layer sizes became `epsilon_ladder` (the size
/// stays 176 bytes, so a version 2 peer still opens the service and is
/// refused by name, not by iceoryx2's type check).
pub const SPEC_VERSION: u32 = 3;

/// Bytes of the NUL-padded environment name (at most 63 bytes of UTF-8).
pub const ENV_NAME_LEN: usize = 64;

/// Layer sizes a spec can hold (input, up to 13 hidden, output).
pub const MAX_SIZES: usize = 15;

/// The largest `epsilon_ladder` α a spec may carry (Ape-X used 7).
pub const LADDER_MAX: f32 = 100.0;

/// The nonlinearity after every hidden layer of the behaviour network; the
/// output layer is always linear.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Activation {
    /// ReLU (code 1; the only one before codes were added, so version 2
    /// peers of any age agree on it).
    Relu = 1,
    /// tanh (code 2; a peer that knows only ReLU refuses the spec by name).
    Tanh = 2,
}

impl Activation {
    fn from_code(code: u8) -> Option<Activation> {
        [Activation::Relu, Activation::Tanh].into_iter().find(|a| *a as u8 == code)
    }
}

/// The behaviour policy an actor applies to the network's outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BehaviourPolicy {
    /// ε-greedy over the first `n_actions` outputs, ε from the weights' header (code 1).
    EpsilonGreedy = 1,
    /// Sample from softmax(outputs / τ), τ from the weights' header (code 2).
    Softmax = 2,
}

/// What the network's outputs are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Head {
    /// `n_actions` action values Q(s, a) (code 1).
    QValues = 1,
    /// `n_actions` logits of the policy (code 2).
    Logits = 2,
    /// `n_actions` logits, then V(s) as the last output (code 3; the shared
    /// actor-critic network).
    LogitsAndValue = 3,
}

impl Head {
    /// Outputs beyond the `n_actions` the policy reads.
    pub fn extra_outputs(self) -> usize {
        usize::from(self == Head::LogitsAndValue)
    }

    fn from_code(code: u8) -> Option<Head> {
        [Head::QValues, Head::Logits, Head::LogitsAndValue].into_iter().find(|h| *h as u8 == code)
    }
}

impl BehaviourPolicy {
    fn from_code(code: u8) -> Option<BehaviourPolicy> {
        [BehaviourPolicy::EpsilonGreedy, BehaviourPolicy::Softmax].into_iter().find(|p| *p as u8 == code)
    }
}

/// The behaviour network as [`RunSpec::new`] takes it.
#[derive(Debug, Clone, Copy)]
pub struct NetworkShape<'a> {
    /// Layer sizes, input first, output last.
    pub sizes: &'a [usize],
    /// Whether every layer has biases.
    pub bias: bool,
    /// What the outputs are.
    pub head: Head,
    /// The hidden layers' nonlinearity.
    pub activation: Activation,
}

/// The run spec, 176 bytes, `#[repr(C)]`, alignment 8.
///
/// | offset | size | field |
/// |---|---|---|
/// | 0 | 4 | `version: u32` ([`SPEC_VERSION`]) |
/// | 4 | 1 | `algo: u8` ([`AlgoId`] code) |
/// | 5 | 1 | `policy: u8` ([`BehaviourPolicy`] code) |
/// | 6 | 1 | `activation: u8` ([`Activation`] code) |
/// | 7 | 1 | `bias: u8` (0 or 1) |
/// | 8 | 64 | `env: [u8; 64]` (NUL-padded UTF-8) |
/// | 72 | 4 | `obs_dim: u32` |
/// | 76 | 4 | `n_actions: u32` |
/// | 80 | 1 | `n_sizes: u8` (2..=16) |
/// | 81 | 1 | `head: u8` ([`Head`] code) |
/// | 82 | 2 | `actors: u16` |
/// | 84 | 4 | `envs_per_actor: u32` |
/// | 88 | 60 | `sizes: [u32; 15]` (the first `n_sizes` used, the rest 0) |
/// | 148 | 4 | `epsilon_ladder: f32` (α of the ε ladder; 0 = every stream acts with the broadcast ε) |
/// | 152 | 4 | `batch: u32` |
/// | 156 | 4 | `n_params: u32` |
/// | 160 | 8 | `seed: u64` |
/// | 168 | 8 | `layout_hash: u64` |
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("rl::RunSpec")]
#[repr(C)]
pub struct RunSpec {
    /// Layout version, [`SPEC_VERSION`].
    pub version: u32,
    /// The learner's algorithm ([`AlgoId`] code).
    pub algo: u8,
    /// The behaviour policy ([`BehaviourPolicy`] code).
    pub policy: u8,
    /// The hidden layers' nonlinearity ([`Activation`] code).
    pub activation: u8,
    /// 1 if every layer has biases, else 0.
    pub bias: u8,
    /// The environment's name, UTF-8, NUL-padded (`acrobot-v1`).
    pub env: [u8; ENV_NAME_LEN],
    /// Observation values per step.
    pub obs_dim: u32,
    /// Actions, `0..n_actions`.
    pub n_actions: u32,
    /// Layer sizes used in `sizes`.
    pub n_sizes: u8,
    /// What the outputs are ([`Head`] code).
    pub head: u8,
    /// Actor processes the run was set up for (indices `0..actors`).
    pub actors: u16,
    /// Environments each actor must step (the learner's `--envs`).
    pub envs_per_actor: u32,
    /// Layer sizes, input (= `obs_dim`) first, output last.
    pub sizes: [u32; MAX_SIZES],
    /// α of Ape-X's ε ladder (Horgan et al., 2018): environment stream `i`
    /// of the run's `N = actors × envs_per_actor` (`i = actor ·
    /// envs_per_actor + env`) acts with `ε^(1 + α·i/(N − 1))`, ε the
    /// broadcast one ([`ValidSpec::stream_epsilon_exponent`]). 0: all with ε.
    pub epsilon_ladder: f32,
    /// Transitions per published batch the learner wants.
    pub batch: u32,
    /// Parameters of the network (the weights' payload length).
    pub n_params: u32,
    /// The run's seed (an actor's streams derive from it and its index).
    pub seed: u64,
    /// [`layout_hash`] of the sizes and the bias flag.
    pub layout_hash: u64,
}

impl Default for RunSpec {
    fn default() -> Self {
        RunSpec {
            version: 0,
            algo: 0,
            policy: 0,
            activation: 0,
            bias: 0,
            env: [0; ENV_NAME_LEN],
            obs_dim: 0,
            n_actions: 0,
            n_sizes: 0,
            head: 0,
            actors: 0,
            envs_per_actor: 0,
            sizes: [0; MAX_SIZES],
            epsilon_ladder: 0.0,
            batch: 0,
            n_params: 0,
            seed: 0,
            layout_hash: 0,
        }
    }
}

/// Why a spec was refused (by [`RunSpec::new`] or [`RunSpec::validate`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpecError {
    /// Another layout version.
    #[error("run spec version {0}, this build reads version {SPEC_VERSION}")]
    Version(u32),
    /// The environment name is empty, too long, not NUL-terminated or not UTF-8.
    #[error("the environment name is not 1 to 63 bytes of NUL-terminated UTF-8")]
    EnvName,
    /// An unknown algorithm, policy, activation, head or bias code.
    #[error("unknown {what} code {code}")]
    Code {
        /// Which field.
        what: &'static str,
        /// Its value.
        code: u64,
    },
    /// The layer sizes do not fit the environment or the head.
    #[error("layer sizes {sizes:?} do not fit {obs_dim} observations and {outputs} outputs")]
    Sizes {
        /// The sizes given.
        sizes: Vec<u64>,
        /// The environment's observation size.
        obs_dim: u64,
        /// Outputs the head needs.
        outputs: u64,
    },
    /// An ε ladder that is negative, not finite, above [`LADDER_MAX`], or
    /// given with a policy that has no ε.
    #[error("epsilon_ladder {0} is not in [0, 100], or is given with a softmax policy (which has no ε)")]
    Ladder(f32),
    /// A count that must be at least 1 (or fit its field) does not.
    #[error("{what} is {value}, out of range")]
    Range {
        /// Which field.
        what: &'static str,
        /// Its value.
        value: u64,
    },
    /// The layout hash or parameter count is not the one the sizes give.
    #[error("{what} is {got}, the layer sizes give {expected}")]
    Mismatch {
        /// Which field.
        what: &'static str,
        /// What the spec says.
        got: u64,
        /// What the sizes give.
        expected: u64,
    },
}

/// A spec that passed [`RunSpec::validate`], its fields decoded.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidSpec<'a> {
    /// The environment's name.
    pub env: &'a str,
    /// The algorithm.
    pub algo: AlgoId,
    /// The behaviour policy.
    pub policy: BehaviourPolicy,
    /// What the outputs are.
    pub head: Head,
    /// The hidden layers' nonlinearity.
    pub activation: Activation,
    /// Layer sizes, input first.
    pub sizes: Vec<usize>,
    /// Whether the layers have biases.
    pub bias: bool,
    /// α of the ε ladder (0: none).
    pub epsilon_ladder: f32,
    /// Observation values per step.
    pub obs_dim: usize,
    /// Actions.
    pub n_actions: usize,
    /// Actor processes of the run.
    pub actors: usize,
    /// Environments per actor.
    pub envs_per_actor: usize,
    /// Transitions per batch.
    pub batch: usize,
    /// The run's seed.
    pub seed: u64,
}

/// FNV-1a (64-bit) over the layout: the number of sizes, each size, then the
/// bias flag (1 or 0), each as a u64 in 8 little-endian bytes. The same value
/// as `rlcore::nn::Mlp::layout_hash`.
pub fn layout_hash(sizes: &[usize], bias: bool) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |v: u64| {
        for b in v.to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    eat(sizes.len() as u64);
    for &s in sizes {
        eat(s as u64);
    }
    eat(u64::from(bias));
    h
}

/// Parameters of a network of these sizes: per layer `in × out` weights,
/// plus `out` biases if it has them.
pub fn n_params(sizes: &[usize], bias: bool) -> usize {
    sizes.windows(2).map(|w| w[0] * w[1] + if bias { w[1] } else { 0 }).sum()
}

impl RunSpec {
    /// The spec of a run in environment `env` (its name) with `n_actions`
    /// actions given by the shape's output and head, for `(actors,
    /// envs_per_actor)`, batches of `batch` transitions, and the run `seed`.
    ///
    /// # Errors
    /// A name or size that does not fit, or a count of 0; see [`SpecError`].
    pub fn new(
        env: &str,
        algo: AlgoId,
        policy: BehaviourPolicy,
        shape: NetworkShape<'_>,
        (actors, envs_per_actor): (usize, usize),
        batch: usize,
        seed: u64,
    ) -> Result<RunSpec, SpecError> {
        let mut spec = RunSpec {
            version: SPEC_VERSION,
            algo: algo.code(),
            policy: policy as u8,
            activation: shape.activation as u8,
            bias: u8::from(shape.bias),
            head: shape.head as u8,
            seed,
            ..RunSpec::default()
        };
        if env.is_empty() || env.len() >= ENV_NAME_LEN || env.contains('\0') {
            return Err(SpecError::EnvName);
        }
        spec.env[..env.len()].copy_from_slice(env.as_bytes());
        let sizes = shape.sizes;
        if sizes.len() < 2 || sizes.len() > MAX_SIZES || sizes.iter().any(|&s| s == 0 || s > u32::MAX as usize) {
            return Err(SpecError::Sizes {
                sizes: sizes.iter().map(|&s| s as u64).collect(),
                obs_dim: sizes.first().copied().unwrap_or(0) as u64,
                outputs: sizes.last().copied().unwrap_or(0) as u64,
            });
        }
        for (slot, &s) in spec.sizes.iter_mut().zip(sizes) {
            *slot = s as u32;
        }
        spec.n_sizes = sizes.len() as u8;
        spec.obs_dim = sizes[0] as u32;
        let n_actions = sizes[sizes.len() - 1].saturating_sub(shape.head.extra_outputs());
        spec.n_actions = n_actions as u32;
        spec.actors = u16::try_from(actors).map_err(|_| SpecError::Range { what: "actors", value: actors as u64 })?;
        spec.envs_per_actor = u32::try_from(envs_per_actor)
            .map_err(|_| SpecError::Range { what: "envs_per_actor", value: envs_per_actor as u64 })?;
        spec.batch = u32::try_from(batch).map_err(|_| SpecError::Range { what: "batch", value: batch as u64 })?;
        let params = n_params(sizes, shape.bias);
        spec.n_params =
            u32::try_from(params).map_err(|_| SpecError::Range { what: "n_params", value: params as u64 })?;
        spec.layout_hash = layout_hash(sizes, shape.bias);
        spec.validate()?;
        Ok(spec)
    }

    /// Check everything a receiver relies on, and decode it: the version,
    /// every code, a NUL-terminated UTF-8 name, sizes from `obs_dim` to the
    /// head's outputs, counts of at least 1, and the layout hash and
    /// parameter count the sizes give.
    ///
    /// # Errors
    /// The first check that fails; see [`SpecError`].
    pub fn validate(&self) -> Result<ValidSpec<'_>, SpecError> {
        if self.version != SPEC_VERSION {
            return Err(SpecError::Version(self.version));
        }
        let code = |what: &'static str, code: u8| SpecError::Code { what, code: u64::from(code) };
        let algo = AlgoId::from_code(self.algo).ok_or(code("algo", self.algo))?;
        let policy = BehaviourPolicy::from_code(self.policy).ok_or(code("policy", self.policy))?;
        let head = Head::from_code(self.head).ok_or(code("head", self.head))?;
        let activation = Activation::from_code(self.activation).ok_or(code("activation", self.activation))?;
        let ladder = self.epsilon_ladder;
        if !(0.0..=LADDER_MAX).contains(&ladder) || (ladder > 0.0 && policy != BehaviourPolicy::EpsilonGreedy) {
            return Err(SpecError::Ladder(ladder));
        }
        if self.bias > 1 {
            return Err(code("bias", self.bias));
        }
        let bias = self.bias == 1;
        let len = self.env.iter().position(|&b| b == 0).ok_or(SpecError::EnvName)?;
        let env = std::str::from_utf8(&self.env[..len]).map_err(|_| SpecError::EnvName)?;
        if env.is_empty() || self.env[len..].iter().any(|&b| b != 0) {
            return Err(SpecError::EnvName);
        }
        let n = usize::from(self.n_sizes);
        let (obs_dim, n_actions) = (self.obs_dim as usize, self.n_actions as usize);
        let outputs = n_actions + head.extra_outputs();
        let sizes: Vec<usize> = self.sizes[..n.min(MAX_SIZES)].iter().map(|&s| s as usize).collect();
        let fits = (2..=MAX_SIZES).contains(&n)
            && !sizes.contains(&0)
            && self.sizes[n.min(MAX_SIZES)..].iter().all(|&s| s == 0)
            && n_actions >= 1
            && sizes[0] == obs_dim
            && sizes[n - 1] == outputs;
        if !fits {
            return Err(SpecError::Sizes {
                sizes: sizes.iter().map(|&s| s as u64).collect(),
                obs_dim: obs_dim as u64,
                outputs: outputs as u64,
            });
        }
        if obs_dim > crate::OBS_MAX {
            return Err(SpecError::Range { what: "obs_dim", value: obs_dim as u64 });
        }
        if n_actions > crate::ACTIONS_MAX {
            return Err(SpecError::Range { what: "n_actions", value: n_actions as u64 });
        }
        for (what, value) in [
            ("actors", u64::from(self.actors)),
            ("envs_per_actor", self.envs_per_actor.into()),
            ("batch", self.batch.into()),
        ] {
            if value == 0 {
                return Err(SpecError::Range { what, value });
            }
        }
        let expected = layout_hash(&sizes, bias);
        if self.layout_hash != expected {
            return Err(SpecError::Mismatch { what: "layout_hash", got: self.layout_hash, expected });
        }
        let params = n_params(&sizes, bias) as u64;
        if u64::from(self.n_params) != params {
            return Err(SpecError::Mismatch { what: "n_params", got: self.n_params.into(), expected: params });
        }
        Ok(ValidSpec {
            env,
            algo,
            policy,
            head,
            activation,
            sizes,
            bias,
            epsilon_ladder: self.epsilon_ladder,
            obs_dim,
            n_actions,
            actors: usize::from(self.actors),
            envs_per_actor: self.envs_per_actor as usize,
            batch: self.batch as usize,
            seed: self.seed,
        })
    }
}

impl RunSpec {
    /// The same spec with the ε ladder's α set.
    ///
    /// # Errors
    /// [`SpecError::Ladder`]: α out of range, or the policy has no ε.
    pub fn with_epsilon_ladder(mut self, alpha: f32) -> Result<RunSpec, SpecError> {
        self.epsilon_ladder = alpha;
        self.validate()?;
        Ok(self)
    }
}

impl ValidSpec<'_> {
    /// The exponent `1 + α·i/(N − 1)` of environment `env` of actor `actor`
    /// (`i = actor · envs_per_actor + env`, `N` the run's streams): the
    /// stream acts with `ε` to this power. 1 without a ladder or with one
    /// stream.
    pub fn stream_epsilon_exponent(&self, actor: usize, env: usize) -> f32 {
        let n = self.actors * self.envs_per_actor;
        if self.epsilon_ladder == 0.0 || n < 2 {
            return 1.0;
        }
        let i = (actor * self.envs_per_actor + env) as f32;
        1.0 + self.epsilon_ladder * i / (n - 1) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{align_of, offset_of, size_of};

    fn dqn() -> RunSpec {
        let shape =
            NetworkShape { sizes: &[6, 256, 256, 3], bias: false, head: Head::QValues, activation: Activation::Relu };
        RunSpec::new("acrobot-v1", AlgoId::Dqn, BehaviourPolicy::EpsilonGreedy, shape, (2, 4), 16, 7).unwrap()
    }

    #[test]
    fn layout_is_the_documented_one() {
        assert_eq!(size_of::<RunSpec>(), 176);
        assert_eq!(align_of::<RunSpec>(), 8);
        assert_eq!(
            [
                offset_of!(RunSpec, version),
                offset_of!(RunSpec, algo),
                offset_of!(RunSpec, policy),
                offset_of!(RunSpec, activation),
                offset_of!(RunSpec, bias),
                offset_of!(RunSpec, env),
                offset_of!(RunSpec, obs_dim),
                offset_of!(RunSpec, n_actions),
                offset_of!(RunSpec, n_sizes),
                offset_of!(RunSpec, head),
                offset_of!(RunSpec, actors),
                offset_of!(RunSpec, envs_per_actor),
                offset_of!(RunSpec, sizes),
                offset_of!(RunSpec, epsilon_ladder),
                offset_of!(RunSpec, batch),
                offset_of!(RunSpec, n_params),
                offset_of!(RunSpec, seed),
                offset_of!(RunSpec, layout_hash),
            ],
            [0, 4, 5, 6, 7, 8, 72, 76, 80, 81, 82, 84, 88, 148, 152, 156, 160, 168]
        );
    }

    #[test]
    fn a_spec_round_trips_through_validate() {
        let spec = dqn();
        let v = spec.validate().unwrap();
        assert_eq!(
            (v.env, v.algo, v.policy, v.head),
            ("acrobot-v1", AlgoId::Dqn, BehaviourPolicy::EpsilonGreedy, Head::QValues)
        );
        assert_eq!((v.obs_dim, v.n_actions, v.actors, v.envs_per_actor, v.batch, v.seed), (6, 3, 2, 4, 16, 7));
        assert_eq!(v.sizes, [6, 256, 256, 3]);
        assert!(!v.bias);
        assert_eq!(spec.n_params, 67_840);
    }

    #[test]
    fn the_value_head_is_one_more_output() {
        let shape =
            NetworkShape { sizes: &[6, 32, 4], bias: true, head: Head::LogitsAndValue, activation: Activation::Tanh };
        let spec = RunSpec::new("acrobot-v1", AlgoId::TdA2c, BehaviourPolicy::Softmax, shape, (1, 1), 1, 0).unwrap();
        assert_eq!(spec.n_actions, 3);
        assert_eq!((spec.activation, spec.validate().unwrap().activation), (2, Activation::Tanh));
        assert_eq!(spec.n_params, 6 * 32 + 32 + 32 * 4 + 4);
    }

    #[test]
    fn the_layout_hash_is_fnv1a_of_the_documented_bytes() {
        // FNV-1a written out over the bytes the README gives: u64 LE of 2, 6, 3, 0.
        let mut bytes = Vec::new();
        for v in [2u64, 6, 3, 0] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        for b in bytes {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
        assert_eq!(layout_hash(&[6, 3], false), h);
        assert_ne!(layout_hash(&[6, 3], true), h);
    }

    #[test]
    fn damaged_specs_are_refused_with_the_reason() {
        let good = dqn();
        type Damage = (fn(&mut RunSpec), &'static str);
        let damage: [Damage; 13] = [
            (|s| s.version = 1, "version"),
            (|s| s.algo = 99, "algo"),
            (|s| s.policy = 0, "policy"),
            (|s| s.activation = 3, "unknown activation code 3"),
            (|s| s.epsilon_ladder = -1.0, "epsilon_ladder -1"),
            (|s| s.epsilon_ladder = f32::NAN, "epsilon_ladder NaN"),
            (|s| (s.epsilon_ladder, s.policy) = (3.0, BehaviourPolicy::Softmax as u8), "softmax"),
            (|s| s.env = [b'x'; ENV_NAME_LEN], "name"),
            (|s| s.env[0] = 0, "name"),
            (|s| s.sizes[1] = 0, "layer sizes"),
            (|s| s.n_actions = 4, "layer sizes"),
            (|s| s.layout_hash ^= 1, "layout_hash"),
            (|s| s.envs_per_actor = 0, "envs_per_actor"),
        ];
        for (f, word) in damage {
            let mut s = good;
            f(&mut s);
            let e = s.validate().unwrap_err().to_string();
            assert!(e.contains(word) || (word == "name" && e.contains("environment name")), "{e} lacks {word}");
        }
        let mut s = good;
        s.n_params += 1;
        assert!(matches!(s.validate(), Err(SpecError::Mismatch { what: "n_params", .. })));
    }

    #[test]
    fn the_ladder_spreads_the_exponent_over_every_stream_of_the_run() {
        // 2 actors × 4 envs: stream i = actor·4 + env of N = 8, exponent 1 + 7·i/7.
        let spec = dqn().with_epsilon_ladder(7.0).unwrap();
        let v = spec.validate().unwrap();
        assert_eq!(v.epsilon_ladder, 7.0);
        assert_eq!(
            [(0, 0), (0, 3), (1, 0), (1, 3)].map(|(a, e)| v.stream_epsilon_exponent(a, e)),
            [1.0, 4.0, 5.0, 8.0]
        );
        // Without a ladder, or with one stream, every stream acts with ε itself.
        assert_eq!(dqn().validate().unwrap().stream_epsilon_exponent(1, 3), 1.0);
        let shape = NetworkShape { sizes: &[6, 3], bias: false, head: Head::QValues, activation: Activation::Relu };
        let one = RunSpec::new("e", AlgoId::Dqn, BehaviourPolicy::EpsilonGreedy, shape, (1, 1), 1, 0).unwrap();
        assert_eq!(one.with_epsilon_ladder(7.0).unwrap().validate().unwrap().stream_epsilon_exponent(0, 0), 1.0);
        assert!(matches!(dqn().with_epsilon_ladder(101.0), Err(SpecError::Ladder(_))));
    }

    #[test]
    fn new_refuses_what_does_not_fit() {
        let shape = |sizes: &'static [usize]| NetworkShape {
            sizes,
            bias: false,
            head: Head::QValues,
            activation: Activation::Relu,
        };
        let new = |env: &str, s: NetworkShape<'_>| {
            RunSpec::new(env, AlgoId::Q, BehaviourPolicy::EpsilonGreedy, s, (1, 1), 1, 0)
        };
        assert_eq!(new("", shape(&[6, 3])), Err(SpecError::EnvName));
        assert_eq!(new(&"a".repeat(64), shape(&[6, 3])), Err(SpecError::EnvName));
        assert!(new(&"a".repeat(63), shape(&[6, 3])).is_ok());
        assert!(matches!(new("e", shape(&[6])), Err(SpecError::Sizes { .. })));
        assert!(matches!(new("e", shape(&[1; 16])), Err(SpecError::Sizes { .. })));
        assert!(new("e", shape(&[1; 15])).is_ok());
        // Observations and actions as large as a transition carries, no larger.
        assert!(new("e", shape(&[1024, 256])).is_ok());
        assert!(new("e", shape(&[1025, 3])).unwrap_err().to_string().contains("obs_dim is 1025, out of range"));
        assert!(new("e", shape(&[6, 257])).unwrap_err().to_string().contains("n_actions is 257, out of range"));
    }
}
