//! A trained policy on disk: what `learner --save FILE` writes and
//! `launcher eval --weights FILE` plays. It holds the behaviour network
//! (the Q-network of a value agent, the policy network of a policy agent)
//! with its shape, so that it can be rebuilt and run without the config.
//!
//! ```text
//! magic "RLPOLICY" (8 bytes), version u16 LE (= 1), length u32 LE, CRC32 u32 LE of the body,
//! body = bincode 2 (standard, fixed-width integers) of SavedPolicy
//! ```
//!
//! Written atomically: a temporary file beside it, `fsync`, rename.

use crate::agents::Agent;
use protocol::{AlgoId, EnvId};
use rlcore::env::EnvError;
use rlcore::nn::{Mlp, Mode, NnError, Workspace, argmax};
use rlcore::rng::{Rng, derive_seed, seeded};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The first bytes of a policy file.
pub const MAGIC: [u8; 8] = *b"RLPOLICY";
/// The version this code writes and reads.
pub const VERSION: u16 = 1;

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
}

/// Why a policy file cannot be written or used.
#[derive(Debug, thiserror::Error)]
pub enum PolicyFileError {
    /// Reading or writing failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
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
    bincode::config::standard().with_fixed_int_encoding().with_limit::<{ 256 << 20 }>()
}

impl SavedPolicy {
    /// The behaviour network of `agent`, trained as `algo` on `env`.
    pub fn of(agent: &dyn Agent, algo: AlgoId, env: EnvId, n_actions: usize) -> Self {
        let (net, params) = agent.behaviour_net();
        SavedPolicy {
            algo: algo.to_string(),
            env: env.to_string(),
            layer_sizes: net.sizes().iter().map(|&s| s as u32).collect(),
            bias: net.has_bias(),
            n_actions: n_actions as u32,
            params: params.to_vec(),
        }
    }

    /// Write it to `path` atomically.
    ///
    /// # Errors
    /// The file cannot be written.
    pub fn save(&self, path: &Path) -> Result<(), PolicyFileError> {
        let io = |source| PolicyFileError::Io { path: path.to_path_buf(), source };
        let body =
            bincode::serde::encode_to_vec(self, config()).map_err(|e| io(std::io::Error::other(e.to_string())))?;
        let mut bytes = Vec::with_capacity(18 + body.len());
        bytes.extend_from_slice(&MAGIC);
        bytes.extend_from_slice(&VERSION.to_le_bytes());
        bytes.extend_from_slice(&(body.len() as u32).to_le_bytes());
        bytes.extend_from_slice(&crc32fast::hash(&body).to_le_bytes());
        bytes.extend_from_slice(&body);
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let tmp = path.with_file_name(format!(".{name}.tmp{}", std::process::id()));
        let mut file = std::fs::File::create(&tmp).map_err(io)?;
        file.write_all(&bytes).map_err(io)?;
        file.sync_all().map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    }

    /// Read and check `path`.
    ///
    /// # Errors
    /// It cannot be read, is not a policy file, or is damaged.
    pub fn load(path: &Path) -> Result<Self, PolicyFileError> {
        let invalid = |why: &str| PolicyFileError::Invalid { path: path.to_path_buf(), why: why.to_string() };
        let bytes = std::fs::read(path).map_err(|source| PolicyFileError::Io { path: path.to_path_buf(), source })?;
        if bytes.len() < 18 {
            return Err(invalid(if MAGIC.starts_with(&bytes[..bytes.len().min(8)]) {
                "truncated policy file"
            } else {
                "not a policy file (wrong magic bytes)"
            }));
        }
        if bytes[..8] != MAGIC {
            return Err(invalid("not a policy file (wrong magic bytes)"));
        }
        let version = u16::from_le_bytes([bytes[8], bytes[9]]);
        if version != VERSION {
            return Err(invalid(&format!("policy file version {version}, this program reads version {VERSION}")));
        }
        let len = u32::from_le_bytes([bytes[10], bytes[11], bytes[12], bytes[13]]) as usize;
        let crc = u32::from_le_bytes([bytes[14], bytes[15], bytes[16], bytes[17]]);
        let body = bytes.get(18..18 + len).ok_or_else(|| invalid("truncated policy file"))?;
        if crc32fast::hash(body) != crc {
            return Err(invalid("damaged policy file (CRC mismatch)"));
        }
        let (policy, _): (SavedPolicy, usize) =
            bincode::serde::decode_from_slice(body, config()).map_err(|_| invalid("damaged policy file"))?;
        let net = policy.network().map_err(|e| invalid(&format!("invalid network: {e}")))?;
        if net.n_params() != policy.params.len() || policy.n_actions as usize > net.output_dim() {
            return Err(invalid("parameters do not fit the network"));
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
        Mlp::new(&sizes, self.bias, 0.0)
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
        let saved = SavedPolicy::of(agent.as_ref(), AlgoId::Dqn, EnvId::AcrobotV1, 3);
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
        std::fs::remove_file(&path).unwrap();
    }
}
