//! The replay memory of DQN (Lin, 1992; Mnih et al., 2015): a ring buffer of
//! the last `capacity` transitions, sampled uniformly, or in proportion to
//! their priorities ([`crate::sum_tree::Priorities`], `--prioritized`).
//!
//! Storage is one array per field (structure of arrays), so a transition of
//! `d` observations costs `2·d·4` bytes of observations, 4 of reward, 1 of
//! action, 1 of flags and 1 of `k`, the steps its return spans (`--n-step`;
//! 1 otherwise) (Acrobot-v1: 55 bytes), with no per-transition
//! padding or pointer, whatever `d` (see [`ReplayBuffer::memory_bytes`]).
//! Actions are stored as bytes: a run has at most 256 (`protocol::ACTIONS_MAX`).
//!
//! ```
//! use learner::replay::{Minibatch, ReplayBuffer};
//! let mut rb = ReplayBuffer::new(100, 2);
//! rb.push(&[0.0, 1.0], 2, -1.0, &[0.5, 1.5], false);
//! let mut batch = Minibatch::new(4, 2);
//! let mut rng = rlcore::rng::seeded(0);
//! rb.sample(&mut batch, 4, &mut rng);
//! assert_eq!(batch.actions, vec![2; 4]);
//! ```

use rand::Rng as _;
use rlcore::rng::Rng;

/// A fixed-capacity ring buffer of transitions `(s, a, r, s', terminated, k)`
/// (`r` the `k`-step return and `s'` the state `k` steps on).
///
/// Truncation is not stored: a truncated transition bootstraps from `s'` like
/// any non-terminal one.
#[derive(Debug, Clone)]
pub struct ReplayBuffer {
    capacity: usize,
    obs_dim: usize,
    len: usize,
    next: usize,
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    actions: Vec<u8>,
    rewards: Vec<f32>,
    terminated: Vec<u8>,
    steps: Vec<u8>,
}

/// A sampled mini-batch, gathered into contiguous arrays (reused between
/// samples, so sampling allocates nothing).
#[derive(Debug, Clone, Default)]
pub struct Minibatch {
    /// `batch × obs_dim` observations `s`.
    pub obs: Vec<f32>,
    /// Actions `a`.
    pub actions: Vec<u8>,
    /// Rewards `r`.
    pub rewards: Vec<f32>,
    /// `batch × obs_dim` next observations `s'`.
    pub next_obs: Vec<f32>,
    /// `1.0` where `s'` is terminal, else `0.0`.
    pub terminated: Vec<f32>,
    /// `k`: the target bootstraps from `s'` with `γ^k`.
    pub steps: Vec<u8>,
    /// The memory slot each transition came from (priority updates).
    pub slots: Vec<usize>,
    /// Importance-sampling weights (prioritized sampling only; 1 otherwise).
    pub weights: Vec<f32>,
}

impl Minibatch {
    /// Make room for `n` transitions (no allocation once it has had that many).
    fn resize(&mut self, n: usize, d: usize) {
        self.obs.resize(n * d, 0.0);
        self.next_obs.resize(n * d, 0.0);
        self.actions.resize(n, 0);
        self.rewards.resize(n, 0.0);
        self.terminated.resize(n, 0.0);
        self.steps.resize(n, 1);
        self.slots.resize(n, 0);
        self.weights.resize(n, 1.0);
    }

    /// Room for `batch` transitions of `obs_dim` observations.
    pub fn new(batch: usize, obs_dim: usize) -> Self {
        Minibatch {
            obs: vec![0.0; batch * obs_dim],
            actions: vec![0; batch],
            rewards: vec![0.0; batch],
            next_obs: vec![0.0; batch * obs_dim],
            terminated: vec![0.0; batch],
            steps: vec![1; batch],
            slots: vec![0; batch],
            weights: vec![1.0; batch],
        }
    }
}

impl ReplayBuffer {
    /// An empty memory for `capacity` transitions (all storage allocated now).
    pub fn new(capacity: usize, obs_dim: usize) -> Self {
        ReplayBuffer {
            capacity,
            obs_dim,
            len: 0,
            next: 0,
            obs: vec![0.0; capacity * obs_dim],
            next_obs: vec![0.0; capacity * obs_dim],
            actions: vec![0; capacity],
            rewards: vec![0.0; capacity],
            terminated: vec![0; capacity],
            steps: vec![1; capacity],
        }
    }

    /// Store a one-step transition, overwriting the oldest when full.
    pub fn push(&mut self, obs: &[f32], action: u8, reward: f32, next_obs: &[f32], terminated: bool) {
        self.push_n(obs, action, reward, next_obs, terminated, 1);
    }

    /// Store a transition whose return `ret` spans `steps` steps (`s'` is
    /// `steps` on from `s`); returns the slot it was written to.
    pub fn push_n(
        &mut self,
        obs: &[f32],
        action: u8,
        ret: f32,
        next_obs: &[f32],
        terminated: bool,
        steps: u8,
    ) -> usize {
        let i = self.next;
        let d = self.obs_dim;
        self.obs[i * d..(i + 1) * d].copy_from_slice(&obs[..d]);
        self.next_obs[i * d..(i + 1) * d].copy_from_slice(&next_obs[..d]);
        self.actions[i] = action;
        self.rewards[i] = ret;
        self.terminated[i] = u8::from(terminated);
        self.steps[i] = steps;
        self.next = (i + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
        i
    }

    /// Transitions stored.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Nothing stored yet.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Maximum transitions stored.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Store the whole memory under `key` (checkpoints).
    pub fn save(&self, s: &mut rlcore::state::State, key: &str) {
        s.put_u64(&format!("{key}.len"), self.len as u64);
        s.put_u64(&format!("{key}.next"), self.next as u64);
        s.put_f32s(&format!("{key}.obs"), &self.obs);
        s.put_f32s(&format!("{key}.next_obs"), &self.next_obs);
        s.put_bytes(&format!("{key}.actions"), &self.actions);
        s.put_f32s(&format!("{key}.rewards"), &self.rewards);
        s.put_bytes(&format!("{key}.terminated"), &self.terminated);
        s.put_bytes(&format!("{key}.steps"), &self.steps);
    }

    /// Restore what [`ReplayBuffer::save`] stored (same capacity and
    /// observation size).
    ///
    /// # Errors
    /// A part is missing or of another size.
    pub fn load(&mut self, s: &rlcore::state::State, key: &str) -> Result<(), rlcore::state::StateError> {
        use rlcore::state::StateError;
        let bytes = |name: &str, out: &mut Vec<u8>| -> Result<(), StateError> {
            let k = format!("{key}.{name}");
            let v = s.get_bytes(&k)?;
            if v.len() != out.len() {
                return Err(StateError::Length { key: k, found: v.len(), expected: out.len() });
            }
            out.copy_from_slice(v);
            Ok(())
        };
        bytes("actions", &mut self.actions)?;
        bytes("terminated", &mut self.terminated)?;
        // Saved before n-step returns existed: every transition is one step.
        if s.has(&format!("{key}.steps")) {
            bytes("steps", &mut self.steps)?;
        } else {
            self.steps.fill(1);
        }
        s.get_f32s_into(&format!("{key}.obs"), &mut self.obs)?;
        s.get_f32s_into(&format!("{key}.next_obs"), &mut self.next_obs)?;
        s.get_f32s_into(&format!("{key}.rewards"), &mut self.rewards)?;
        let (len, next) = (s.get_u64(&format!("{key}.len"))? as usize, s.get_u64(&format!("{key}.next"))? as usize);
        if len > self.capacity || next >= self.capacity.max(1) {
            return Err(StateError::Length { key: format!("{key}.len"), found: len, expected: self.capacity });
        }
        (self.len, self.next) = (len, next);
        Ok(())
    }

    /// Bytes of storage the memory holds (allocated now, at its capacity).
    pub fn memory_bytes(&self) -> usize {
        self.obs.capacity() * size_of::<f32>()
            + self.next_obs.capacity() * size_of::<f32>()
            + self.actions.capacity() * size_of::<u8>()
            + self.rewards.capacity() * size_of::<f32>()
            + self.terminated.capacity() * size_of::<u8>()
            + self.steps.capacity() * size_of::<u8>()
    }

    /// Bytes of storage per transition.
    pub fn bytes_per_transition(&self) -> usize {
        2 * self.obs_dim * size_of::<f32>() + size_of::<u8>() + size_of::<f32>() + 2 * size_of::<u8>()
    }

    /// Fill `batch` with `n` transitions drawn uniformly with replacement.
    ///
    /// # Panics
    /// If the memory is empty.
    pub fn sample(&self, batch: &mut Minibatch, n: usize, rng: &mut Rng) {
        assert!(self.len > 0, "sampling an empty replay memory");
        batch.resize(n, self.obs_dim);
        batch.weights.fill(1.0);
        for b in 0..n {
            let i = rng.random_range(0..self.len);
            self.gather(batch, b, i);
        }
    }

    /// Fill `batch` with `n` transitions drawn in proportion to their
    /// priorities (stratified), with their importance-sampling weights at `beta`.
    ///
    /// # Panics
    /// If the memory is empty.
    pub fn sample_prioritized(
        &self,
        priorities: &crate::sum_tree::Priorities,
        beta: f32,
        batch: &mut Minibatch,
        n: usize,
        rng: &mut Rng,
    ) {
        assert!(self.len > 0, "sampling an empty replay memory");
        batch.resize(n, self.obs_dim);
        priorities.sample(self.len, beta, rng, &mut batch.slots, &mut batch.weights);
        for b in 0..n {
            self.gather(batch, b, batch.slots[b]);
        }
    }

    /// Copy slot `i` into row `b` of the batch.
    fn gather(&self, batch: &mut Minibatch, b: usize, i: usize) {
        let d = self.obs_dim;
        batch.obs[b * d..(b + 1) * d].copy_from_slice(&self.obs[i * d..(i + 1) * d]);
        batch.next_obs[b * d..(b + 1) * d].copy_from_slice(&self.next_obs[i * d..(i + 1) * d]);
        batch.actions[b] = self.actions[i];
        batch.rewards[b] = self.rewards[i];
        batch.terminated[b] = f32::from(self.terminated[i]);
        batch.steps[b] = self.steps[i];
        batch.slots[b] = i;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ring_overwrites_the_oldest() {
        let mut rb = ReplayBuffer::new(3, 1);
        for i in 0..5u8 {
            rb.push(&[f32::from(i)], i, f32::from(i), &[f32::from(i) + 0.5], i == 4);
        }
        assert_eq!(rb.len(), 3);
        let mut seen = std::collections::BTreeSet::new();
        let mut batch = Minibatch::new(64, 1);
        rb.sample(&mut batch, 64, &mut rlcore::rng::seeded(1));
        for b in 0..64 {
            let a = batch.actions[b];
            assert!((2..5).contains(&a), "old transition {a} still sampled");
            assert_eq!(batch.obs[b], f32::from(a));
            assert_eq!(batch.next_obs[b], f32::from(a) + 0.5);
            assert_eq!(batch.terminated[b], if a == 4 { 1.0 } else { 0.0 });
            seen.insert(a);
        }
        assert_eq!(seen.len(), 3);
    }

    #[test]
    fn an_acrobot_transition_fits_in_80_bytes_at_a_million() {
        let rb = ReplayBuffer::new(1_000_000, 6);
        assert_eq!(rb.bytes_per_transition(), 55);
        assert!(rb.memory_bytes() <= 80 * 1_000_000, "{} bytes", rb.memory_bytes());
    }

    #[test]
    fn memory_is_within_a_tenth_of_the_raw_size_for_every_observation_size() {
        let capacity = 10_000;
        for d in [1usize, 4, 6, 100, 512] {
            let mut rb = ReplayBuffer::new(capacity, d);
            // Filled past capacity: the ring reuses its storage, it never grows.
            for i in 0..capacity + 7 {
                let obs = vec![i as f32; d];
                rb.push(&obs, (i % 256) as u8, -1.0, &obs, false);
            }
            let raw = capacity * (2 * d * 4 + 4 + 1 + 1 + 1);
            let used = rb.memory_bytes();
            assert!(used * 10 <= raw * 11, "d = {d}: {used} bytes for {raw} raw");
            assert_eq!(rb.bytes_per_transition() * capacity, raw);
        }
    }
}
