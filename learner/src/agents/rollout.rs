//! What the batched actor-critics ([`super::a2c`], [`super::ppo`]) share:
//! the rollout storage, V-trace, and the entropy bonus's gradient.
//!
//! **Rollouts.** Steps arrive one at a time, from every environment of the
//! run interleaved (the `K` environments of one process, or `K × N` of `N`
//! actors). [`Rollouts`] keeps each environment's steps apart by
//! [`Step::stream`]; once `n_envs` environments each hold `n_steps` steps,
//! [`Rollouts::take`] lays out the batch of `B = n_steps × n_envs` steps,
//! environment after environment, each one's steps in time order (a
//! "segment"), and keeps whatever an environment played beyond `n_steps`
//! for the next rollout. A segment may span episodes: `ended[t]` marks the
//! step that ended one, after which nothing is carried back.
//!
//! **V-trace** (Espeholt et al. 2018, IMPALA, eq. 1), for steps an actor
//! played with older weights `μ` than the learner's `π`: with `ρ_t =
//! min(ρ̄, π(a_t|s_t)/μ(a_t|s_t))` and `c_t = λ · min(c̄, π/μ)`,
//!
//! ```text
//! δ_t  = ρ_t (r_t + γ V(s'_t) − V(s_t))             (V(s'_t) = 0 if s'_t is terminal)
//! v_t  = V(s_t) + δ_t + γ c_t (v_{t+1} − V(s_{t+1}))   (nothing carried past an episode's end or the segment's)
//! A_t  = ρ_t (r_t + γ v'_{t+1} − V(s_t))            (v'_{t+1} = v_{t+1} inside an episode, V(s'_t) at its end or the segment's)
//! ```
//!
//! `v_t` is the critic's target and `A_t` the policy gradient's advantage.
//! With `π = μ` (ρ = c/λ = 1) `v_t − V(s_t)` is GAE(λ)'s advantage; with λ
//! = 1 too, `v_t` is the n-step return. ρ̄ and c̄ are `--vtrace-rho-bar`
//! and `--vtrace-c-bar`; V-trace is used only on steps that all carry a
//! behaviour probability ([`Batch::off_policy`]) and not with `--vtrace
//! false`. The recursion is [`super::vtrace::targets`]'s, run on each
//! episode piece of a segment.

use super::Step;
use super::vtrace::{Truncation, targets};

/// One environment's steps not yet learned from.
#[derive(Debug, Default, Clone)]
struct Segment {
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    actions: Vec<u8>,
    rewards: Vec<f32>,
    terminated: Vec<bool>,
    ended: Vec<bool>,
    /// `μ(a_t|s_t)`, NaN where the step carried none.
    behaviour_probs: Vec<f32>,
}

impl Segment {
    fn len(&self) -> usize {
        self.actions.len()
    }
}

/// A rollout of `B = n_steps × n_envs` steps, segment after segment (see the
/// module doc).
#[derive(Debug, Default, Clone)]
pub struct Batch {
    /// `B × obs_dim` observations `s_t`.
    pub obs: Vec<f32>,
    /// `B × obs_dim` successors `s'_t`.
    pub next_obs: Vec<f32>,
    /// Actions `a_t`.
    pub actions: Vec<u8>,
    /// Rewards `r_t`.
    pub rewards: Vec<f32>,
    /// `s'_t` is terminal (value 0).
    pub terminated: Vec<bool>,
    /// The step ended its episode (terminated or truncated).
    pub ended: Vec<bool>,
    /// `μ(a_t|s_t)` of the actor that played the step, NaN in one process.
    pub behaviour_probs: Vec<f32>,
    /// Steps per segment.
    pub n_steps: usize,
}

impl Batch {
    /// Steps `B`.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// No step.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// Every step carries its behaviour probability (it was played by an
    /// actor, whose weights may be older): V-trace applies.
    pub fn off_policy(&self) -> bool {
        !self.behaviour_probs.is_empty() && self.behaviour_probs.iter().all(|p| !p.is_nan())
    }
}

/// Every environment's steps, until each of `n_envs` has `n_steps`.
#[derive(Debug, Clone)]
pub struct Rollouts {
    n_steps: usize,
    n_envs: usize,
    obs_dim: usize,
    streams: Vec<Segment>,
    batch: Batch,
}

impl Rollouts {
    /// Storage for rollouts of `n_steps` steps of `n_envs` environments.
    pub fn new(n_steps: usize, n_envs: usize, obs_dim: usize) -> Self {
        let batch = Batch { n_steps, ..Batch::default() };
        Rollouts { n_steps, n_envs, obs_dim, streams: vec![Segment::default(); n_envs], batch }
    }

    /// Keep one step; true once a rollout is ready ([`Rollouts::take`]).
    pub fn push(&mut self, t: &Step<'_>) -> bool {
        if t.stream >= self.streams.len() {
            self.streams.resize(t.stream + 1, Segment::default());
        }
        let s = &mut self.streams[t.stream];
        s.obs.extend_from_slice(t.obs);
        s.next_obs.extend_from_slice(t.next_obs);
        s.actions.push(t.action as u8);
        s.rewards.push(t.reward);
        s.terminated.push(t.terminated);
        s.ended.push(t.done());
        s.behaviour_probs.push(t.behaviour_prob.unwrap_or(f32::NAN));
        self.ready()
    }

    /// `n_envs` segments of `n_steps` steps are held (one per environment
    /// when they advance together; an environment that runs ahead holds
    /// several).
    pub fn ready(&self) -> bool {
        self.streams.iter().map(|s| s.len() / self.n_steps).sum::<usize>() >= self.n_envs
    }

    /// The rollout: `n_envs` segments, each the oldest `n_steps` steps of an
    /// environment, taken in environment order, one per environment per
    /// pass (so when the environments advance together, as in one process
    /// or `--lockstep`, every environment gives one segment; an actor that
    /// runs ahead gives more, and no environment's steps pile up); what is
    /// not taken stays.
    pub fn take(&mut self) -> &Batch {
        let (n, d) = (self.n_steps, self.obs_dim);
        let b = &mut self.batch;
        b.obs.clear();
        b.next_obs.clear();
        b.actions.clear();
        b.rewards.clear();
        b.terminated.clear();
        b.ended.clear();
        b.behaviour_probs.clear();
        let mut taken = 0;
        while taken < self.n_envs {
            let before = taken;
            for s in self.streams.iter_mut().filter(|s| s.len() >= n) {
                if taken == self.n_envs {
                    break;
                }
                b.obs.extend(s.obs.drain(..n * d));
                b.next_obs.extend(s.next_obs.drain(..n * d));
                b.actions.extend(s.actions.drain(..n));
                b.rewards.extend(s.rewards.drain(..n));
                b.terminated.extend(s.terminated.drain(..n));
                b.ended.extend(s.ended.drain(..n));
                b.behaviour_probs.extend(s.behaviour_probs.drain(..n));
                taken += 1;
            }
            if taken == before {
                break; // not ready: fewer segments than n_envs (take is called when ready)
            }
        }
        &self.batch
    }

    /// Forget every step held (a resumed agent starts its rollouts afresh:
    /// the steps before the checkpoint do not continue into the ones after).
    pub fn clear(&mut self) {
        for s in &mut self.streams {
            *s = Segment::default();
        }
    }
}

/// The importance ratio `π(a|s)/μ(a|s)` of a step from `log π(a|s)` and
/// the actor's `μ(a|s)`. A `μ` that is no probability (not in (0, 1], which
/// the receiver's checks do not yet refuse) gives 1, the on-policy ratio,
/// rather than a negative or infinite weight.
pub fn importance_ratio(log_pi: f32, mu: f32) -> f32 {
    if mu > 0.0 && mu <= 1.0 { log_pi.exp() / mu } else { 1.0 }
}

/// V-trace over a [`Batch`]'s segments (see the module doc), with the
/// truncation levels of the run and the λ of the trace coefficients; its
/// buffers are reused from rollout to rollout (no allocation once grown).
#[derive(Debug, Clone)]
pub struct Vtrace {
    truncation: Truncation,
    lambda: f32,
    /// `ρ_t`, `c_t`, `v_t`, `A_t` of one episode piece.
    rho: Vec<f32>,
    c: Vec<f32>,
    vs: Vec<f32>,
    adv: Vec<f32>,
}

impl Vtrace {
    /// V-trace with `truncation`'s ρ̄ and c̄ and `c_t = λ · min(c̄, π/μ)`.
    pub fn new(truncation: Truncation, lambda: f32) -> Self {
        Vtrace { truncation, lambda, rho: Vec::new(), c: Vec::new(), vs: Vec::new(), adv: Vec::new() }
    }

    /// The targets `v_t` (into `targets`) and policy-gradient advantages
    /// `A_t` (into `advantages`) of `b`, from `V(s_t)` (`values`), `V(s'_t)`
    /// (`next_values`) and the ratios `π(a_t|s_t)/μ(a_t|s_t)`: each piece of
    /// a segment up to an episode's end or the segment's goes through
    /// [`targets`], bootstrapping from `V(s'_t)` of its last step (0 if
    /// terminal).
    #[allow(clippy::too_many_arguments, clippy::needless_range_loop)] // t indexes the batch's columns alike
    pub fn targets(
        &mut self,
        b: &Batch,
        values: &[f32],
        next_values: &[f32],
        ratios: &[f32],
        gamma: f32,
        v_targets: &mut Vec<f32>,
        advantages: &mut Vec<f32>,
    ) {
        let n = b.n_steps;
        v_targets.resize(b.len(), 0.0);
        advantages.resize(b.len(), 0.0);
        let Truncation { rho_bar, c_bar } = self.truncation;
        for start in (0..b.len()).step_by(n) {
            let mut first = start;
            for t in start..start + n {
                if t + 1 != start + n && !b.ended[t] {
                    continue;
                }
                let end = t + 1;
                let v_last = if b.terminated[t] { 0.0 } else { next_values[t] };
                self.rho.clear();
                self.rho.extend(ratios[first..end].iter().map(|&r| rho_bar.min(r)));
                self.c.clear();
                self.c.extend(ratios[first..end].iter().map(|&r| self.lambda * c_bar.min(r)));
                targets(
                    &b.rewards[first..end],
                    &values[first..end],
                    v_last,
                    gamma,
                    &self.rho,
                    &self.c,
                    &mut self.vs,
                    &mut self.adv,
                );
                v_targets[first..end].copy_from_slice(&self.vs);
                advantages[first..end].copy_from_slice(&self.adv);
                first = end;
            }
        }
    }
}

/// Add the gradient of the entropy bonus `−coef · H(π(·|s))` (a loss term:
/// the bonus is maximised), `H = −Σ_j π_j log π_j` with `π = softmax(z/τ)`,
/// to `d = ∂L/∂z`: `∂(−coef·H)/∂z_j = coef · π_j (log π_j + H) / τ`. `probs`
/// holds `π`; returns `H`.
pub fn add_entropy_grad(probs: &[f32], tau: f32, coef: f32, d: &mut [f32]) -> f32 {
    let h: f32 = -probs.iter().map(|&p| if p > 0.0 { p * p.ln() } else { 0.0 }).sum::<f32>();
    if coef != 0.0 {
        for (g, &p) in d.iter_mut().zip(probs) {
            let log_p = if p > 0.0 { p.ln() } else { 0.0 };
            *g += coef * p * (log_p + h) / tau;
        }
    }
    h
}

/// Standardise `x` in place: `(x − mean) / (std + 1e-8)`, with the sample
/// standard deviation (PyTorch's `std()`, as SB3 normalises advantages);
/// fewer than two values are left as they are.
pub fn standardise(x: &mut [f32]) {
    if x.len() < 2 {
        return;
    }
    let n = x.len() as f32;
    let mean = x.iter().sum::<f32>() / n;
    let var = x.iter().map(|&v| (v - mean) * (v - mean)).sum::<f32>() / (n - 1.0);
    let std = var.sqrt();
    for v in x.iter_mut() {
        *v = (*v - mean) / (std + 1e-8);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ρ̄ = c̄ = 1.
    const ONE: Truncation = Truncation { rho_bar: 1.0, c_bar: 1.0 };

    fn step<'a>(obs: &'a [f32], stream: usize, reward: f32, done: bool) -> Step<'a> {
        Step { terminated: done, stream, ..Step::new(obs, 1, reward, obs) }
    }

    /// Interleaved environments come out as segments in environment order;
    /// what one played beyond `n_steps` waits for the next rollout.
    #[test]
    fn rollouts_keep_environments_apart_and_carry_the_surplus() {
        let mut r = Rollouts::new(2, 2, 1);
        let o = |x: f32| [x];
        assert!(!r.push(&step(&o(0.0), 0, 0.0, false)));
        assert!(!r.push(&step(&o(10.0), 1, 10.0, false)));
        assert!(!r.push(&step(&o(1.0), 0, 1.0, false)));
        assert!(!r.push(&step(&o(2.0), 0, 2.0, true)), "env 1 has one step only");
        assert!(r.push(&step(&o(11.0), 1, 11.0, false)));
        let b = r.take();
        assert_eq!(b.rewards, [0.0, 1.0, 10.0, 11.0]);
        assert_eq!(b.obs, [0.0, 1.0, 10.0, 11.0]);
        assert!(!b.off_policy());
        assert!(!r.ready());
        assert!(!r.push(&step(&o(12.0), 1, 12.0, false)));
        assert!(!r.push(&step(&o(13.0), 1, 13.0, false)), "env 0 has one step only");
        assert!(r.push(&step(&o(3.0), 0, 3.0, false)));
        let b = r.take();
        assert_eq!((b.rewards.clone(), b.ended.clone()), (vec![2.0, 3.0, 12.0, 13.0], vec![true, false, false, false]));
        // An environment that runs ahead gives two segments, oldest first,
        // and the slow one's step waits.
        for x in [20.0, 21.0, 22.0, 23.0] {
            assert_eq!(r.push(&step(&o(x), 1, x, false)), x == 23.0);
        }
        assert!(r.push(&step(&o(4.0), 0, 4.0, false)), "still the two segments of env 1");
        assert_eq!(r.take().rewards, [20.0, 21.0, 22.0, 23.0]);
        assert!(!r.ready());
    }

    /// A hand computation: one segment of three steps, the second ending its
    /// episode by truncation, γ = 0.5, λ = 1, with ρ = 1 and with ρ < 1.
    #[test]
    fn vtrace_against_a_hand_computation() {
        let b = Batch {
            obs: vec![0.0; 3],
            next_obs: vec![0.0; 3],
            actions: vec![0; 3],
            rewards: vec![1.0, 2.0, 3.0],
            terminated: vec![false, false, false],
            ended: vec![false, true, false],
            behaviour_probs: vec![0.5; 3],
            n_steps: 3,
        };
        let values = [1.0, 2.0, 4.0];
        let next_values = [2.0, 8.0, 6.0];
        let (mut v, mut a) = (Vec::new(), Vec::new());
        Vtrace::new(ONE, 1.0).targets(&b, &values, &next_values, &[1.0; 3], 0.5, &mut v, &mut a);
        // t=2: δ = 3 + 3 − 4 = 2, v = 6; A = 2.
        // t=1 (end of episode): δ = 2 + 4 − 2 = 4, v = 6; A = 4.
        // t=0: δ = 1 + 1 − 1 = 1, v = 1 + 1 + 0.5·(6 − 2) = 4; A = 1 + 0.5·6 − 1 = 3.
        assert_eq!(v, [4.0, 6.0, 6.0]);
        assert_eq!(a, [3.0, 4.0, 2.0]);
        // ρ = c = 0.5 at t = 0 only: δ_0 = 0.5, v_0 = 1 + 0.5 + 0.5·0.5·4 = 2.5; A_0 = 0.5·(1 + 3 − 1) = 1.5.
        Vtrace::new(ONE, 1.0).targets(&b, &values, &next_values, &[0.5, 1.0, 1.0], 0.5, &mut v, &mut a);
        assert_eq!((v[0], a[0]), (2.5, 1.5));
        // Ratios above ρ̄ = c̄ = 1 are truncated to 1.
        Vtrace::new(ONE, 1.0).targets(&b, &values, &next_values, &[3.0, 3.0, 3.0], 0.5, &mut v, &mut a);
        assert_eq!(v, [4.0, 6.0, 6.0]);
    }

    /// The entropy gradient against a finite difference of `−coef·H`.
    #[test]
    fn the_entropy_gradient_is_the_derivative_of_the_bonus() {
        let (z, tau, coef) = ([0.3f32, -0.7, 1.1], 0.8f32, 0.25f32);
        let mut p = [0.0f32; 3];
        rlcore::nn::softmax(&z, tau, &mut p);
        let mut d = [0.0f32; 3];
        let h = add_entropy_grad(&p, tau, coef, &mut d);
        let ent = |z: &[f32]| {
            let mut p = [0.0f64; 3];
            let m: Vec<f64> = z.iter().map(|&x| (f64::from(x) / f64::from(tau)).exp()).collect();
            let s: f64 = m.iter().sum();
            for (p, m) in p.iter_mut().zip(&m) {
                *p = m / s;
            }
            -p.iter().map(|p| p * p.ln()).sum::<f64>()
        };
        assert!((f64::from(h) - ent(&z)).abs() < 1e-6);
        for j in 0..3 {
            let (mut up, mut down) = (z, z);
            up[j] += 1e-3;
            down[j] -= 1e-3;
            let fd = -f64::from(coef) * (ent(&up) - ent(&down)) / 2e-3;
            assert!((fd - f64::from(d[j])).abs() < 1e-4, "j {j}: {fd} vs {}", d[j]);
        }
    }

    #[test]
    fn a_behaviour_probability_that_is_none_weighs_one() {
        assert!((importance_ratio(0.5f32.ln(), 0.25) - 2.0).abs() < 1e-6);
        for mu in [0.0, -0.5, 1.5, f32::NAN, f32::INFINITY] {
            assert_eq!(importance_ratio(0.5f32.ln(), mu), 1.0, "μ = {mu}");
        }
    }

    #[test]
    fn standardise_uses_the_sample_deviation() {
        let mut x = [1.0f32, 2.0, 3.0];
        standardise(&mut x);
        assert!((x[0] + 1.0).abs() < 1e-6 && x[1].abs() < 1e-7 && (x[2] - 1.0).abs() < 1e-6, "{x:?}");
        let mut one = [5.0f32];
        standardise(&mut one);
        assert_eq!(one, [5.0]);
    }
}
