//! A trained policy on disk: what `learner --save FILE` writes and
//! `launcher eval --weights FILE` plays. It holds the behaviour network
//! (the Q-network of a value agent, the policy network of a policy agent)
//! with its shape, so that it can be rebuilt and run without the config.
//!
//! ```text
//! magic "RLPOLICY" (8 bytes), version u16 LE (= 2; version 1, without the activation, is still read), length u32 LE, CRC32 u32 LE of the body,
//! body = bincode 2 (standard, fixed-width integers) of SavedPolicy
//! ```
//!
//! Written atomically by `protocol::framed` (a temporary file beside it,
//! `fsync`, rename, `fsync` of the directory): a killed or failing writer
//! leaves the previous file, or none, never a partial one.

use crate::agents::Agent;
use protocol::AlgoId;
use protocol::framed::{FrameError, FrameFormat, LengthField, write_atomic};
use rlcore::env::EnvError;
use rlcore::env::EnvId;
use rlcore::nn::{Activation, Mlp, Mode, NnError, Workspace, argmax};
use rlcore::rng::{Rng, derive_seed, seeded};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The first bytes of a policy file.
pub const MAGIC: [u8; 8] = *b"RLPOLICY";
/// The version this code writes: 2 since the body ends with the hidden
/// layers' activation. Version 1 files (ReLU networks, the body without that
/// field) are still read.
pub const VERSION: u16 = 2;

/// The largest policy body (bincode's limit too).
const MAX_BODY: usize = 256 << 20;

/// [`MAGIC`] then a version, u16 LE.
const fn magic(version: u16) -> [u8; 10] {
    let m = MAGIC;
    let v = version.to_le_bytes();
    [m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], v[0], v[1]]
}

/// A policy file is one frame: [`MAGIC`] and its version, length u32, CRC32, body.
const fn frame(magic: &'static [u8; 10]) -> FrameFormat {
    FrameFormat { magic, length: LengthField::U32, max_body: MAX_BODY }
}
const MAGIC_V1: [u8; 10] = magic(1);
const MAGIC_V2: [u8; 10] = magic(VERSION);
const FRAME: FrameFormat = frame(&MAGIC_V2);
const FRAME_V1: FrameFormat = frame(&MAGIC_V1);

/// A network's shape and parameters, and what it was trained for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedPolicy {
    /// The algorithm that trained it (`dqn`).
    pub algo: String,
    /// The environment (`acrobot-v1`).
    pub env: String,
    /// Layer sizes, input to output.
    pub layer_sizes: Vec<u32>,
    /// Whether its layers have biases.
    pub bias: bool,
    /// Actions: the first `n_actions` outputs are the Q-values or logits.
    pub n_actions: u32,
    /// The parameters in `rlcore::nn`'s layout.
    pub params: Vec<f32>,
    /// The hidden layers' nonlinearity (version 2; a version 1 file's is ReLU).
    pub activation: Activation,
}

/// A version 1 body: [`SavedPolicy`] before it carried the activation.
#[derive(Deserialize)]
struct SavedPolicyV1 {
    algo: String,
    env: String,
    layer_sizes: Vec<u32>,
    bias: bool,
    n_actions: u32,
    params: Vec<f32>,
}

/// Why a policy file cannot be written or used.
#[derive(Debug, thiserror::Error)]
pub enum PolicyFileError {
    /// Reading or writing failed.
    #[error("{path}: {cause}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        cause: std::io::Error,
    },
    /// Not a policy file, an unknown version, or damaged.
    #[error("{path}: {why}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
}

fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_fixed_int_encoding().with_limit::<MAX_BODY>()
}

impl SavedPolicy {
    /// The policy network of `agent` ([`Agent::policy_net`]: its behaviour
    /// network, or DQN's `--policy-ema` average), trained as `algo` on `env`
    /// (its name: `acrobot-v1`, `gym:CartPole-v1`).
    pub fn of(agent: &dyn Agent, algo: AlgoId, env: &str, n_actions: usize) -> Self {
        let (net, params) = agent.policy_net();
        SavedPolicy {
            algo: algo.to_string(),
            env: env.to_string(),
            layer_sizes: net.sizes().iter().map(|&s| s as u32).collect(),
            bias: net.has_bias(),
            n_actions: n_actions as u32,
            params: params.to_vec(),
            activation: net.activation(),
        }
    }

    /// Write it to `path` atomically.
    ///
    /// # Errors
    /// The file cannot be written.
    pub fn save(&self, path: &Path) -> Result<(), PolicyFileError> {
        let io = |cause| PolicyFileError::Io { path: path.to_path_buf(), cause };
        let mut bytes = Vec::new();
        let start = FRAME.begin(&mut bytes);
        bincode::serde::encode_into_std_write(self, &mut bytes, config())
            .map_err(|e| io(std::io::Error::other(e.to_string())))?;
        FRAME.seal(&mut bytes, start);
        write_atomic(path, &bytes).map_err(io)
    }

    /// Read and check `path`.
    ///
    /// # Errors
    /// It cannot be read, is not a policy file, or is damaged.
    pub fn load(path: &Path) -> Result<Self, PolicyFileError> {
        let invalid = |why: &str| PolicyFileError::Invalid { path: path.to_path_buf(), why: why.to_string() };
        let bytes = std::fs::read(path).map_err(|cause| PolicyFileError::Io { path: path.to_path_buf(), cause })?;
        if bytes[..bytes.len().min(8)] != MAGIC[..bytes.len().min(8)] {
            return Err(invalid("not a policy file (wrong magic bytes)"));
        }
        let Some(version) = bytes.get(8..10).map(|v| u16::from_le_bytes([v[0], v[1]])) else {
            return Err(invalid("truncated policy file"));
        };
        let format = match version {
            1 => FRAME_V1,
            VERSION => FRAME,
            _ => {
                return Err(invalid(&format!(
                    "policy file version {version}, this program reads versions 1 and {VERSION}"
                )));
            }
        };
        let body = match format.decode(&bytes) {
            Ok(frame) if frame.len != bytes.len() => {
                return Err(invalid("damaged policy file (bytes after its end)"));
            }
            Ok(frame) => frame.body,
            Err(FrameError::BadMagic) => return Err(invalid("not a policy file (wrong magic bytes)")),
            Err(FrameError::Truncated) => return Err(invalid("truncated policy file")),
            Err(FrameError::TooLong) => return Err(invalid("damaged policy file (impossible length)")),
            Err(FrameError::Crc) => return Err(invalid("damaged policy file (CRC mismatch)")),
        };
        let damaged = |_| invalid("damaged policy file");
        let (policy, used) = if version == 1 {
            let (v1, used): (SavedPolicyV1, usize) =
                bincode::serde::decode_from_slice(body, config()).map_err(damaged)?;
            let SavedPolicyV1 { algo, env, layer_sizes, bias, n_actions, params } = v1;
            (SavedPolicy { algo, env, layer_sizes, bias, n_actions, params, activation: Activation::Relu }, used)
        } else {
            bincode::serde::decode_from_slice(body, config()).map_err(damaged)?
        };
        if used != body.len() {
            return Err(invalid("damaged policy file (bytes after the policy)"));
        }
        if policy.algo.parse::<AlgoId>().is_err() {
            return Err(invalid(&format!("unknown algorithm '{}'", policy.algo)));
        }
        let net = policy.network().map_err(|e| invalid(&format!("invalid network: {e}")))?;
        if net.n_params() != policy.params.len() || policy.n_actions as usize > net.output_dim() {
            return Err(invalid("parameters do not fit the network"));
        }
        if policy.n_actions == 0 {
            return Err(invalid("a network of no actions"));
        }
        if let Ok(crate::env_name::EnvName::Builtin(id)) = policy.env.parse() {
            let (obs_dim, n_actions) = rlcore::env::spec(id);
            if net.sizes()[0] != obs_dim || policy.n_actions as usize != n_actions {
                return Err(invalid(&format!(
                    "a network of {} inputs and {} actions, but {} has {obs_dim} observations and {n_actions} actions",
                    net.sizes()[0],
                    policy.n_actions,
                    policy.env
                )));
            }
        }
        if !policy.params.iter().all(|p| p.is_finite()) {
            return Err(invalid("non-finite parameters"));
        }
        Ok(policy)
    }

    /// The network, built from the saved shape.
    ///
    /// # Errors
    /// The shape is invalid.
    pub fn network(&self) -> Result<Mlp, NnError> {
        let sizes: Vec<usize> = self.layer_sizes.iter().map(|&s| s as usize).collect();
        Ok(Mlp::new(&sizes, self.bias, 0.0)?.with_activation(self.activation))
    }

    /// Returns of `episodes` episodes of `env` played greedily with `net`
    /// (built by [`SavedPolicy::network`]), start states drawn from `seed`'s
    /// `"eval"` stream.
    ///
    /// # Errors
    /// The environment refused an action (a network with too many outputs).
    pub fn evaluate(&self, net: &Mlp, env: EnvId, episodes: usize, seed: u64) -> Result<Vec<f64>, EnvError> {
        self.evaluate_from(net, env, episodes, &mut seeded(derive_seed(seed, "eval", 0)))
    }

    /// [`SavedPolicy::evaluate`] with start states drawn from `rng`.
    ///
    /// # Errors
    /// The environment refused an action (a network with too many outputs).
    pub fn evaluate_from(&self, net: &Mlp, env: EnvId, episodes: usize, rng: &mut Rng) -> Result<Vec<f64>, EnvError> {
        let mut e = rlcore::env::make(env);
        let (mut obs, mut next) = (vec![0.0f32; e.obs_dim()], vec![0.0f32; e.obs_dim()]);
        let mut ws = Workspace::default();
        let mut returns = Vec::with_capacity(episodes);
        for _ in 0..episodes {
            e.reset(rng, &mut obs);
            let mut ret = 0.0;
            loop {
                let out = e.step(self.greedy(net, &obs, &mut ws), &mut next)?;
                ret += out.reward;
                if out.done() {
                    break;
                }
                std::mem::swap(&mut obs, &mut next);
            }
            returns.push(ret);
        }
        Ok(returns)
    }

    /// The greedy action for `obs` (the largest Q-value or logit).
    pub fn greedy(&self, net: &Mlp, obs: &[f32], ws: &mut Workspace) -> usize {
        let out = net.forward(&self.params, obs, 1, ws, Mode::Eval);
        argmax(&out[..self.n_actions as usize])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    #[test]
    fn a_saved_policy_loads_back_and_damage_is_named() {
        let mut cfg = Config::defaults(AlgoId::Dqn);
        cfg.hidden = vec![8];
        let agent = crate::agents::make(&cfg, 6, 3).unwrap();
        let saved = SavedPolicy::of(agent.as_ref(), AlgoId::Dqn, "acrobot-v1", 3);
        let path = std::env::temp_dir().join(format!("policy-test-{}.rlp", std::process::id()));
        saved.save(&path).unwrap();
        assert_eq!(SavedPolicy::load(&path).unwrap(), saved);
        let mut bytes = std::fs::read(&path).unwrap();
        let n = bytes.len();
        bytes[n - 3] ^= 1;
        std::fs::write(&path, &bytes).unwrap();
        assert!(SavedPolicy::load(&path).unwrap_err().to_string().contains("CRC mismatch"));
        std::fs::write(&path, b"RLTDAT01 something else").unwrap();
        assert!(SavedPolicy::load(&path).unwrap_err().to_string().contains("wrong magic"));
        std::fs::write(&path, b"RLPOLI").unwrap();
        assert!(SavedPolicy::load(&path).unwrap_err().to_string().contains("truncated policy file"));
        std::fs::write(&path, b"RLPOLICY\x03\x00").unwrap();
        assert!(SavedPolicy::load(&path).unwrap_err().to_string().contains("policy file version 3"));
        std::fs::remove_file(&path).unwrap();
    }

    /// Files whose CRC holds but whose policy cannot be what was trained:
    /// a shape its environment does not have, no actions, an unknown
    /// algorithm, bytes after the policy (a newer body under an older version).
    #[test]
    fn a_sound_file_of_an_impossible_policy_is_refused() {
        let mut cfg = Config::defaults(AlgoId::Dqn);
        cfg.hidden = vec![4];
        let agent = crate::agents::make(&cfg, 6, 3).unwrap();
        let saved = SavedPolicy::of(agent.as_ref(), AlgoId::Dqn, "acrobot-v1", 3);
        let path = std::env::temp_dir().join(format!("policy-shape-{}.rlp", std::process::id()));
        let refused = |p: &SavedPolicy| {
            p.save(&path).unwrap();
            SavedPolicy::load(&path).unwrap_err().to_string()
        };
        let on_cartpole = SavedPolicy { env: "cartpole-v1".into(), ..saved.clone() };
        let err = refused(&on_cartpole);
        assert!(err.contains("a network of 6 inputs and 3 actions, but cartpole-v1 has 4 observations and 2"), "{err}");
        assert!(refused(&SavedPolicy { n_actions: 0, ..saved.clone() }).contains("a network of no actions"));
        assert!(refused(&SavedPolicy { algo: "zzz".into(), ..saved.clone() }).contains("unknown algorithm 'zzz'"));
        // A version-2 body framed as version 1: its activation is left over.
        let body = bincode::serde::encode_to_vec(&saved, config()).unwrap();
        let v1 = [
            &MAGIC[..],
            &1u16.to_le_bytes(),
            &(body.len() as u32).to_le_bytes(),
            &crc32fast::hash(&body).to_le_bytes(),
            &body,
        ]
        .concat();
        std::fs::write(&path, v1).unwrap();
        let err = SavedPolicy::load(&path).unwrap_err().to_string();
        assert!(err.contains("bytes after the policy"), "{err}");
        // Bytes appended to a sound file.
        saved.save(&path).unwrap();
        let mut bytes = std::fs::read(&path).unwrap();
        bytes.extend_from_slice(b"junk");
        std::fs::write(&path, bytes).unwrap();
        assert!(SavedPolicy::load(&path).unwrap_err().to_string().contains("bytes after its end"));
        // A gym: env's shape is not known here, so only the file is checked.
        let gym = SavedPolicy { env: "gym:Foo-v0".into(), ..saved.clone() };
        gym.save(&path).unwrap();
        assert_eq!(SavedPolicy::load(&path).unwrap(), gym);
        std::fs::remove_file(&path).unwrap();
    }

    /// The bytes are magic, version, u32 length, CRC32, bincode body (as
    /// before the writer was shared); a save whose rename fails leaves no
    /// file under the final name and no temporary file.
    #[test]
    fn the_format_is_pinned_and_a_failed_save_leaves_nothing() {
        let mut cfg = Config::defaults(AlgoId::Dqn);
        cfg.hidden = vec![4];
        let agent = crate::agents::make(&cfg, 6, 3).unwrap();
        let saved = SavedPolicy::of(agent.as_ref(), AlgoId::Dqn, "acrobot-v1", 3);
        let dir = std::env::temp_dir().join(format!("policy-fail-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("p.rlp").join("x")).unwrap();
        let err = saved.save(&dir.join("p.rlp")).unwrap_err().to_string();
        assert!(err.contains("p.rlp"), "{err}");
        let names: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().map(|e| e.file_name()).collect();
        assert_eq!(names, ["p.rlp"], "only the directory in the way");
        assert!(dir.join("p.rlp").is_dir());
        let path = dir.join("q.rlp");
        saved.save(&path).unwrap();
        let body = bincode::serde::encode_to_vec(&saved, config()).unwrap();
        let expected = [
            &MAGIC[..],
            &VERSION.to_le_bytes(),
            &(body.len() as u32).to_le_bytes(),
            &crc32fast::hash(&body).to_le_bytes(),
            &body,
        ]
        .concat();
        assert_eq!(std::fs::read(&path).unwrap(), expected);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A version 1 file (written as the code before activations wrote it: the
    /// body without the trailing field) loads as a ReLU network; a tanh
    /// policy keeps its activation through a save.
    #[test]
    fn version_1_files_load_as_relu_and_tanh_survives_a_save() {
        let mut cfg = Config::defaults(AlgoId::Reinforce);
        (cfg.hidden, cfg.activation) = (vec![4], Activation::Tanh);
        let agent = crate::agents::make(&cfg, 6, 3).unwrap();
        let saved = SavedPolicy::of(agent.as_ref(), AlgoId::Reinforce, "acrobot-v1", 3);
        assert_eq!(saved.activation, Activation::Tanh);
        let dir = std::env::temp_dir().join(format!("policy-v1-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        saved.save(&dir.join("tanh.rlp")).unwrap();
        let back = SavedPolicy::load(&dir.join("tanh.rlp")).unwrap();
        assert_eq!(back.network().unwrap().activation(), Activation::Tanh);
        let full = bincode::serde::encode_to_vec(&saved, config()).unwrap();
        let body = &full[..full.len() - 4]; // the activation: a u32 variant index
        let v1 = [&MAGIC[..], &[1, 0], &(body.len() as u32).to_le_bytes(), &crc32fast::hash(body).to_le_bytes(), body]
            .concat();
        std::fs::write(dir.join("v1.rlp"), v1).unwrap();
        let old = SavedPolicy::load(&dir.join("v1.rlp")).unwrap();
        assert_eq!(
            (old.activation, &old.params, &old.layer_sizes),
            (Activation::Relu, &saved.params, &saved.layer_sizes)
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
