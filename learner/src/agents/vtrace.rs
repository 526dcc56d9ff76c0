//! V-trace (Espeholt et al. 2018, IMPALA, §4.1): the off-policy correction
//! of the policy agents for the steps an actor played with older weights.
//!
//! A step `t` of a run with actors was chosen by the behaviour policy `μ`
//! (the weights the actor held), which gave its action the probability
//! `μ(a_t|s_t)` it sent along (`protocol::TransitionHeader::behaviour_prob`);
//! the learner's current policy `π` gives it `π(a_t|s_t)`. With the
//! truncated importance weights
//!
//! ```text
//! ρ_t = min(ρ̄, π(a_t|s_t) / μ(a_t|s_t))        c_t = min(c̄, π(a_t|s_t) / μ(a_t|s_t))
//! ```
//!
//! the V-trace target of `V(s_t)` over a trajectory `t = s … T−1` that ends in
//! `s_T` (`V(s_T) = 0` if terminal) is, backwards from `v_T = V(s_T)`,
//!
//! ```text
//! δ_t = r_t + γ V(s_{t+1}) − V(s_t)
//! v_t = V(s_t) + ρ_t δ_t + γ c_t (v_{t+1} − V(s_{t+1}))
//! ```
//!
//! and the policy gradient's advantage is `A_t = ρ_t (r_t + γ v_{t+1} − V(s_t))`.
//!
//! [`targets`] computes `v_t` in the algebraically equal form
//!
//! ```text
//! q_t = r_t + γ v_{t+1}
//! v_t = q_t − γ (1 − c_t)(v_{t+1} − V(s_{t+1})) − (1 − ρ_t) δ_t
//! ```
//!
//! so that on-policy data (`ρ_t = c_t = 1`, or no behaviour probability: one
//! process) gives exactly, bit for bit, the uncorrected Monte-Carlo return
//! `G_t = r_t + γ G_{t+1}` and advantage `G_t − V(s_t)`: every correction
//! term is a product with an exact 0.

/// The truncation levels ρ̄ and c̄ (`--vtrace-rho-bar`, `--vtrace-c-bar`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truncation {
    /// ρ̄: bounds the weights of the TD errors and of the policy gradient.
    pub rho_bar: f32,
    /// c̄: bounds the trace coefficients.
    pub c_bar: f32,
}

impl Truncation {
    /// `(ρ_t, c_t)` of a step whose action the current policy gives
    /// probability `pi` and the behaviour policy gave `mu`. A behaviour
    /// probability that is not one (not in (0, 1]) never reaches here:
    /// `learner::streams` hands such a step on without one.
    pub fn weights(&self, pi: f32, mu: f32) -> (f32, f32) {
        let ratio = pi / mu;
        (self.rho_bar.min(ratio), self.c_bar.min(ratio))
    }
}

/// V-trace's value targets `v_t` and policy-gradient advantages `A_t` of a
/// trajectory (the module doc's recursion): `rewards` `r_t`, `values`
/// `V(s_t)`, `v_last = V(s_T)` (0 if `s_T` is terminal), the weights `rho`
/// and `c`, all of one length.
#[allow(clippy::too_many_arguments)]
pub fn targets(
    rewards: &[f32],
    values: &[f32],
    v_last: f32,
    gamma: f32,
    rho: &[f32],
    c: &[f32],
    vs: &mut Vec<f32>,
    advantages: &mut Vec<f32>,
) {
    let n = rewards.len();
    debug_assert!(values.len() == n && rho.len() == n && c.len() == n);
    vs.resize(n, 0.0);
    advantages.resize(n, 0.0);
    // v_{t+1} and V(s_{t+1}), starting at s_T.
    let (mut v_next, mut value_next) = (v_last, v_last);
    for t in (0..n).rev() {
        let q = rewards[t] + gamma * v_next;
        let delta = rewards[t] + gamma * value_next - values[t];
        let v = q - gamma * (1.0 - c[t]) * (v_next - value_next) - (1.0 - rho[t]) * delta;
        advantages[t] = rho[t] * (q - values[t]);
        vs[t] = v;
        (v_next, value_next) = (v, values[t]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    /// The uncorrected targets the agents computed before V-trace.
    fn monte_carlo(rewards: &[f32], values: &[f32], v_last: f32, gamma: f32) -> (Vec<f32>, Vec<f32>) {
        let mut g = v_last;
        let mut returns = vec![0.0; rewards.len()];
        for (g_t, &r) in returns.iter_mut().zip(rewards).rev() {
            g = r + gamma * g;
            *g_t = g;
        }
        let adv = returns.iter().zip(values).map(|(&g, &v)| g - v).collect();
        (returns, adv)
    }

    #[test]
    fn with_rho_and_c_one_the_targets_are_the_monte_carlo_returns_bit_for_bit() {
        let mut rng = rlcore::rng::seeded(7);
        let (mut vs, mut adv) = (Vec::new(), Vec::new());
        for _ in 0..200 {
            let n = rng.random_range(1..300);
            let rewards: Vec<f32> = (0..n).map(|_| rng.random_range(-2.0..1.0)).collect();
            let values: Vec<f32> = (0..n).map(|_| rng.random_range(-60.0..5.0)).collect();
            let v_last = if rng.random_bool(0.5) { 0.0 } else { rng.random_range(-50.0..0.0) };
            let ones = vec![1.0; n];
            targets(&rewards, &values, v_last, 0.99, &ones, &ones, &mut vs, &mut adv);
            let (g, a) = monte_carlo(&rewards, &values, v_last, 0.99);
            assert_eq!(
                vs.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                g.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            );
            assert_eq!(
                adv.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                a.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            );
        }
    }

    /// A hand computation on two steps, γ = 0.5: V = (1, 2), V(s_2) = 4,
    /// r = (1, 1), ρ = (0.5, 1), c = (0.25, 1).
    /// t = 1: δ = 1 + 2 − 2 = 1, v_1 = 2 + 1 + 0.5·1·(4 − 4) = 3, A_1 = 1·(1 + 2 − 2) = 1.
    /// t = 0: δ = 1 + 1 − 1 = 1, v_0 = 1 + 0.5·1 + 0.5·0.25·(3 − 2) = 1.625,
    ///        A_0 = 0.5·(1 + 0.5·3 − 1) = 0.75.
    #[test]
    fn the_recursion_matches_a_hand_computation() {
        let (mut vs, mut adv) = (Vec::new(), Vec::new());
        targets(&[1.0, 1.0], &[1.0, 2.0], 4.0, 0.5, &[0.5, 1.0], &[0.25, 1.0], &mut vs, &mut adv);
        assert_eq!(vs, [1.625, 3.0]);
        assert_eq!(adv, [0.75, 1.0]);
    }

    /// The behaviour probability an actor holding `agent`'s current weights
    /// sends for `action` at `obs`: softmax of the broadcast network's logits.
    fn actor_prob(agent: &dyn crate::agents::Agent, obs: &[f32], action: usize, tau: f32, n: usize) -> f32 {
        let (net, params) = agent.behaviour_net();
        let mut ws = rlcore::nn::Workspace::default();
        let out = net.forward(params, obs, 1, &mut ws, rlcore::nn::Mode::Eval);
        let mut p = vec![0.0; n];
        rlcore::nn::softmax(&out[..n], tau, &mut p);
        p[action]
    }

    /// One process (no behaviour probability) against a twin fed the same
    /// steps with behaviour probabilities that give `ρ = c = 1`: the
    /// on-policy ones an actor with the learner's current weights sends, and
    /// tiny ones (ratios far above ρ̄ = c̄ = 1, truncated to 1; without the
    /// trust region, which drops such steps). Every policy agent's weights
    /// stay equal bit for bit, episode after episode: on-policy data passes
    /// MC-A2C's trust region untouched too.
    #[test]
    fn on_policy_data_with_rho_and_c_one_learns_exactly_as_one_process() {
        use crate::agents::{Step, make};
        use crate::config::Config;
        use protocol::AlgoId;
        for algo in [AlgoId::Reinforce, AlgoId::McA2c, AlgoId::TdA2c] {
            for (shared, tiny) in [(false, false), (true, false), (false, true)] {
                let mut cfg = Config::defaults(algo);
                cfg.hidden = vec![16];
                cfg.shared_net = shared && algo != AlgoId::Reinforce;
                if tiny {
                    // Ratios far above 1 are V-trace's to truncate; the
                    // trust region (`pg_clip`) would rightly drop them.
                    cfg.pg_clip = 0.0;
                }
                let (mut plain, mut fed) = (make(&cfg, 6, 3).unwrap(), make(&cfg, 6, 3).unwrap());
                let mut rng = rlcore::rng::seeded(11);
                let mut mus = 0;
                for episode in 1..=6 {
                    let len = rng.random_range(2..30);
                    for t in 0..len {
                        let obs: Vec<f32> = (0..6).map(|_| rng.random_range(-1.0..1.0)).collect();
                        let next: Vec<f32> = (0..6).map(|_| rng.random_range(-1.0..1.0)).collect();
                        let action = plain.act(&obs);
                        assert_eq!(fed.act(&obs), action, "{algo}: twins act alike");
                        let mu = if tiny { 1e-30 } else { actor_prob(fed.as_ref(), &obs, action, cfg.tau, 3) };
                        mus += 1;
                        let step = Step {
                            terminated: t + 1 == len && episode % 2 == 0,
                            truncated: t + 1 == len && episode % 2 == 1,
                            ..Step::new(&obs, action, rng.random_range(-1.0..0.5), &next)
                        };
                        plain.observe(&step);
                        fed.observe(&Step { behaviour_prob: Some(mu), ..step });
                    }
                    plain.end_episode(episode);
                    fed.end_episode(episode);
                    let bits = |a: &dyn crate::agents::Agent| {
                        a.behaviour_net().1.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
                    };
                    assert_eq!(
                        bits(plain.as_ref()),
                        bits(fed.as_ref()),
                        "{algo} shared {shared} tiny {tiny}: episode {episode}"
                    );
                }
                assert!(plain.stats().updates > 0 && mus > 20);
            }
        }
    }

    /// Off-policy data does change the update: a behaviour probability
    /// twice the current one (ρ = ½) gives other weights.
    #[test]
    fn off_policy_data_changes_the_update() {
        use crate::agents::{Step, make};
        use crate::config::Config;
        use protocol::AlgoId;
        let mut cfg = Config::defaults(AlgoId::TdA2c);
        cfg.hidden = vec![16];
        let (mut plain, mut fed) = (make(&cfg, 6, 3).unwrap(), make(&cfg, 6, 3).unwrap());
        let (obs, next) = ([0.3f32; 6], [0.1f32; 6]);
        let mu = actor_prob(fed.as_ref(), &obs, 1, cfg.tau, 3);
        let step = Step::new(&obs, 1, -1.0, &next);
        plain.observe(&step);
        fed.observe(&Step { behaviour_prob: Some((2.0 * mu).min(1.0)), ..step });
        assert_ne!(plain.behaviour_net().1, fed.behaviour_net().1);
    }

    #[test]
    fn weights_are_truncated_from_above_only() {
        let t = Truncation { rho_bar: 1.0, c_bar: 0.5 };
        assert_eq!(t.weights(0.2, 0.4), (0.5, 0.5));
        assert_eq!(t.weights(0.1, 0.4), (0.25, 0.25));
        assert_eq!(t.weights(0.9, 0.3), (1.0, 0.5));
    }
}
