//! Proportional prioritized replay (Schaul et al., 2016): a sum tree over the
//! replay memory's slots, and the priorities, sampling and importance-sampling
//! weights it serves.
//!
//! ```text
//! p_i = (|δ_i| + ε)^α                          (a new transition: max_j p_j so far)
//! P(i) = p_i / Σ_k p_k                         (drawn stratified: one draw per 1/B of the mass)
//! w_i = (N · P(i))^−β / max_j w_j              (max over the mini-batch; β annealed to 1)
//! ```
//!
//! The tree is a complete binary tree in one array (`tree[1]` the root, the
//! children of `k` at `2k` and `2k + 1`, slot `i`'s leaf at `size + i`), in
//! `f64`; a parent is always recomputed as the sum of its two children, so
//! the sums never drift however many updates there are.
//!
//! ```
//! use learner::sum_tree::SumTree;
//! let mut t = SumTree::new(4);
//! for (i, p) in [1.0, 2.0, 3.0, 4.0].into_iter().enumerate() {
//!     t.set(i, p);
//! }
//! assert_eq!(t.total(), 10.0);
//! assert_eq!((t.find(0.5), t.find(1.0), t.find(5.9), t.find(6.0)), (0, 1, 2, 3));
//! ```

use rand::Rng as _;
use rlcore::rng::Rng;
use rlcore::state::{State, StateError};

/// Sums of non-negative priorities over `capacity` slots, with prefix-sum search.
#[derive(Debug, Clone)]
pub struct SumTree {
    capacity: usize,
    /// Leaves: a power of two at least `capacity`.
    size: usize,
    tree: Vec<f64>,
}

impl SumTree {
    /// All priorities 0.
    pub fn new(capacity: usize) -> Self {
        let size = capacity.max(1).next_power_of_two();
        SumTree { capacity, size, tree: vec![0.0; 2 * size] }
    }

    /// Slots.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Set slot `i`'s priority to `p` (≥ 0) and update its ancestors.
    pub fn set(&mut self, i: usize, p: f64) {
        debug_assert!(i < self.capacity && p >= 0.0);
        let mut k = self.size + i;
        self.tree[k] = p;
        while k > 1 {
            k /= 2;
            self.tree[k] = self.tree[2 * k] + self.tree[2 * k + 1];
        }
    }

    /// Slot `i`'s priority.
    pub fn get(&self, i: usize) -> f64 {
        self.tree[self.size + i]
    }

    /// The sum of all priorities.
    pub fn total(&self) -> f64 {
        self.tree[1]
    }

    /// The slot `i` with `Σ_{j<i} p_j ≤ u < Σ_{j≤i} p_j`, for `0 ≤ u < total`
    /// (a `u` at or past the total, which rounding can give, finds the last
    /// slot with a priority).
    pub fn find(&self, mut u: f64) -> usize {
        let mut k = 1;
        while k < self.size {
            let left = self.tree[2 * k];
            if u < left || self.tree[2 * k + 1] == 0.0 {
                k *= 2;
            } else {
                u -= left;
                k = 2 * k + 1;
            }
        }
        (k - self.size).min(self.capacity.saturating_sub(1))
    }
}

/// The priorities of a replay memory's slots and the schedule of β.
#[derive(Debug, Clone)]
pub struct Priorities {
    tree: SumTree,
    alpha: f32,
    beta0: f32,
    beta_steps: u64,
    eps: f32,
    /// The largest `|δ| + ε` seen (before the exponent α): a new
    /// transition's priority is this to the α.
    max_raw: f64,
}

impl Priorities {
    /// Priorities for `capacity` slots with exponent `alpha`, β annealed
    /// linearly from `beta0` to 1 over `beta_steps` stored transitions, and
    /// `eps` added to every |δ|.
    pub fn new(capacity: usize, alpha: f32, beta0: f32, beta_steps: u64, eps: f32) -> Self {
        Priorities { tree: SumTree::new(capacity), alpha, beta0, beta_steps: beta_steps.max(1), eps, max_raw: 1.0 }
    }

    /// The tree (for tests and inspection).
    pub fn tree(&self) -> &SumTree {
        &self.tree
    }

    /// A transition was just written at `slot`: it gets the largest priority so far.
    pub fn insert(&mut self, slot: usize) {
        self.tree.set(slot, self.max_raw.powf(f64::from(self.alpha)));
    }

    /// The new priority of `slot` after a TD error `delta` (`|δ| + ε` to the α).
    /// A non-finite error leaves the slot's priority as it was.
    pub fn update(&mut self, slot: usize, delta: f32) {
        if !delta.is_finite() {
            return;
        }
        let raw = f64::from(delta.abs() + self.eps);
        self.max_raw = self.max_raw.max(raw);
        self.tree.set(slot, raw.powf(f64::from(self.alpha)));
    }

    /// β after `stored` transitions: `β₀ + (1 − β₀) · min(1, stored / beta_steps)`.
    pub fn beta(&self, stored: u64) -> f32 {
        let frac = (stored as f64 / self.beta_steps as f64).min(1.0);
        (f64::from(self.beta0) + (1.0 - f64::from(self.beta0)) * frac) as f32
    }

    /// Draw `slots.len()` slots of a memory holding `len` transitions,
    /// stratified (draw `j` uniform in the `j`-th `1/B` of the total
    /// priority), and write their importance-sampling weights
    /// `(len · P(i))^−β`, divided by the batch's largest, into `weights`.
    pub fn sample(&self, len: usize, beta: f32, rng: &mut Rng, slots: &mut [usize], weights: &mut [f32]) {
        let total = self.tree.total();
        let b = slots.len();
        let seg = total / b as f64;
        let mut max_w = 0.0f64;
        for j in 0..b {
            let u = seg * (j as f64 + rng.random::<f64>());
            let i = self.tree.find(u).min(len.saturating_sub(1));
            slots[j] = i;
            let p = self.tree.get(i) / total;
            let w = (len as f64 * p).powf(-f64::from(beta));
            max_w = max_w.max(w);
            weights[j] = w as f32;
        }
        if max_w > 0.0 && max_w.is_finite() {
            for w in weights.iter_mut() {
                *w = (f64::from(*w) / max_w) as f32;
            }
        }
    }

    /// Store the leaves and the largest priority under `key`.
    pub fn save(&self, s: &mut State, key: &str) {
        let leaves: Vec<f64> = (0..self.tree.capacity).map(|i| self.tree.get(i)).collect();
        let bytes: Vec<u8> = leaves.iter().flat_map(|p| p.to_le_bytes()).collect();
        s.put_bytes(&format!("{key}.leaves"), &bytes);
        s.put_f64(&format!("{key}.max_raw"), self.max_raw);
    }

    /// Restore what [`Priorities::save`] stored, rebuilding the sums.
    ///
    /// # Errors
    /// A part is missing, of another capacity, or a priority is negative or not finite.
    pub fn load(&mut self, s: &State, key: &str) -> Result<(), StateError> {
        let k = format!("{key}.leaves");
        let bytes = s.get_bytes(&k)?;
        if bytes.len() != self.tree.capacity * 8 {
            return Err(StateError::Length { key: k, found: bytes.len() / 8, expected: self.tree.capacity });
        }
        let max_raw = s.get_f64(&format!("{key}.max_raw"))?;
        let mut tree = SumTree::new(self.tree.capacity);
        for (i, c) in bytes.chunks_exact(8).enumerate() {
            let p = f64::from_le_bytes(c.try_into().unwrap_or([0; 8]));
            if !(p.is_finite() && p >= 0.0) {
                return Err(StateError::Length { key: k, found: i, expected: self.tree.capacity });
            }
            tree.set(i, p);
        }
        self.tree = tree;
        self.max_raw = if max_raw.is_finite() && max_raw > 0.0 { max_raw } else { 1.0 };
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sums_and_prefix_search_by_hand() {
        let mut t = SumTree::new(5); // 8 leaves, 3 unused
        for (i, p) in [0.5, 0.0, 2.0, 1.5, 1.0].into_iter().enumerate() {
            t.set(i, p);
        }
        assert_eq!(t.total(), 5.0);
        // Prefix sums: [0, 0.5) → 0, slot 1 has none, [0.5, 2.5) → 2, [2.5, 4) → 3, [4, 5) → 4.
        for (u, want) in [(0.0, 0), (0.49, 0), (0.5, 2), (2.49, 2), (2.5, 3), (3.99, 3), (4.0, 4), (4.99, 4)] {
            assert_eq!(t.find(u), want, "u = {u}");
        }
        // Rounding past the total finds the last slot with a priority, never an empty leaf.
        assert_eq!(t.find(5.0), 4);
        assert_eq!(t.find(7.0), 4);
        t.set(2, 0.25);
        assert_eq!((t.total(), t.get(2)), (3.25, 0.25));
        assert_eq!(t.find(0.6), 2);
        assert_eq!(t.find(0.75), 3);
    }

    #[test]
    fn a_million_updates_do_not_drift() {
        let mut t = SumTree::new(1000);
        let mut rng = rlcore::rng::seeded(3);
        for _ in 0..1_000_000 {
            t.set(rng.random_range(0..1000), rng.random::<f64>());
        }
        let exact: f64 = (0..1000).map(|i| t.get(i)).sum();
        assert!((t.total() - exact).abs() < 1e-9 * exact, "{} vs {exact}", t.total());
    }

    #[test]
    fn sampling_proportions_follow_the_priorities() {
        // p = (|δ| + ε)^α with α = 0.5: δ = 0, 3, 8, 15 (ε = 1) give p = 1, 2, 3, 4.
        let mut p = Priorities::new(4, 0.5, 0.4, 100, 1.0);
        for (i, d) in [0.0f32, 3.0, 8.0, 15.0].into_iter().enumerate() {
            p.insert(i);
            p.update(i, -d);
        }
        for (i, want) in [1.0, 2.0, 3.0, 4.0].into_iter().enumerate() {
            assert!((p.tree().get(i) - want).abs() < 1e-12, "slot {i}: {}", p.tree().get(i));
        }
        let (mut slots, mut weights) = (vec![0; 10], vec![0.0; 10]);
        let mut counts = [0usize; 4];
        let mut rng = rlcore::rng::seeded(9);
        let draws = 20_000;
        for _ in 0..draws {
            p.sample(4, 1.0, &mut rng, &mut slots, &mut weights);
            for &s in &slots {
                counts[s] += 1;
            }
        }
        let n = (draws * 10) as f64;
        for (i, want) in [0.1, 0.2, 0.3, 0.4].into_iter().enumerate() {
            let got = counts[i] as f64 / n;
            assert!((got - want).abs() < 0.005, "slot {i}: {got} vs {want}");
        }
    }

    #[test]
    fn importance_weights_by_hand() {
        // Priorities 1, 2, 3, 4 (α = 1, ε = 0 on |δ| = 1..4); P = 0.1..0.4, N = 4.
        let mut p = Priorities::new(4, 1.0, 0.4, 100, 0.0);
        for i in 0..4 {
            p.insert(i);
            p.update(i, (i + 1) as f32);
        }
        // Four strata of mass 2.5 each: [0, 2.5) holds slots 0 and 1 → whatever
        // the draw, stratum 3 ([7.5, 10)) is slot 3.
        let (mut slots, mut weights) = (vec![0; 4], vec![0.0; 4]);
        let beta = 0.5;
        p.sample(4, beta, &mut rlcore::rng::seeded(1), &mut slots, &mut weights);
        assert_eq!(slots[3], 3);
        let w = |i: usize| (4.0 * (i + 1) as f64 / 10.0).powf(-beta as f64);
        let max_w = slots.iter().map(|&i| w(i)).fold(0.0, f64::max);
        for (j, &i) in slots.iter().enumerate() {
            assert!((f64::from(weights[j]) - w(i) / max_w).abs() < 1e-6, "draw {j} slot {i}: {}", weights[j]);
        }
        // The least likely slot drawn has weight 1.
        assert!(weights.contains(&1.0));
    }

    #[test]
    fn new_transitions_get_the_largest_priority_and_beta_anneals() {
        let mut p = Priorities::new(3, 0.6, 0.4, 100, 0.01);
        p.insert(0);
        assert_eq!(p.tree().get(0), 1.0, "max priority starts at 1");
        p.update(0, 4.99);
        p.insert(1);
        assert!((p.tree().get(1) - 5.0f64.powf(0.6)).abs() < 1e-5);
        p.update(1, 0.0);
        assert!((p.tree().get(1) - 0.01f64.powf(0.6)).abs() < 1e-7);
        p.update(1, f32::NAN);
        assert!((p.tree().get(1) - 0.01f64.powf(0.6)).abs() < 1e-7, "NaN leaves the priority");
        assert_eq!(p.beta(0), 0.4);
        assert!((p.beta(50) - 0.7).abs() < 1e-6);
        assert_eq!((p.beta(100), p.beta(10_000)), (1.0, 1.0));
    }

    #[test]
    fn priorities_round_trip_and_bad_ones_are_refused() {
        let mut p = Priorities::new(3, 0.6, 0.4, 100, 0.01);
        for i in 0..3 {
            p.insert(i);
            p.update(i, i as f32 * 2.0);
        }
        let mut s = State::default();
        p.save(&mut s, "per");
        let mut q = Priorities::new(3, 0.6, 0.4, 100, 0.01);
        q.load(&s, "per").unwrap();
        assert_eq!((q.tree().total(), q.max_raw), (p.tree().total(), p.max_raw));
        let mut other = Priorities::new(4, 0.6, 0.4, 100, 0.01);
        assert!(other.load(&s, "per").is_err());
        let mut bad = State::default();
        bad.put_bytes("per.leaves", &[f64::NAN.to_le_bytes(), 1f64.to_le_bytes(), 1f64.to_le_bytes()].concat());
        bad.put_f64("per.max_raw", 1.0);
        assert!(q.load(&bad, "per").is_err());
    }
}
