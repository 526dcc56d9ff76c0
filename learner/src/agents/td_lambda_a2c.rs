//! TD(λ) advantage actor-critic: Sutton & Barto 2018, §13.6, "Actor–Critic
//! with Eligibility Traces (episodic)", with the book's names, after every
//! step `(S, A, R, S')`:
//!
//! ```text
//! δ   ← R + γ v̂(S', w) − v̂(S, w)          (v̂(S', w) = 0 if S' is terminal; a truncated S' bootstraps)
//! z^w ← γ λ^w z^w + I ∇v̂(S, w)
//! z^θ ← γ λ^θ z^θ + I ∇ln π(A | S, θ)
//! w   ← w + α^w δ z^w
//! θ   ← θ + α^θ δ z^θ
//! ```
//!
//! with `z^w = z^θ = 0` at the start of every episode, and one `λ`
//! (`--lambda`, 0.9 by default) for both, `λ^θ = λ^w = λ`. With `λ = 0` the traces are the
//! step's own gradients and this is [TD(0)-A2C](super::td_a2c); with `λ = 1`
//! it is the Monte-Carlo limit: over an episode whose weights stay put, the
//! sum of `δ_t z_t` is MC-A2C's `Σ_t (G_t − v̂(S_t)) ∇ln π(A_t|S_t)` (the TD
//! errors telescope into the return; a test pins it).
//!
//! Like [`super::td_a2c`] (and unlike the box), `I = 1`: the actor's
//! gradient is not discounted by `γ^t`, as is usual, so that `λ = 0` is this
//! project's TD(0)-A2C.
//!
//! # The optimiser: Adam on `δ·z`
//! The box steps plain SGD, `θ += α δ z`. Here each network's Adam (the
//! report's optimiser for every agent, α = 10⁻³) takes the trace-weighted
//! gradient as the gradient of a loss to descend:
//!
//! ```text
//! g^θ = −δ z^θ                     (the box's ascent direction δ z^θ)
//! g^w = ℓ'(v̂(S, w) − y) z^w        (y = δ + v̂(S, w) the TD target; MSE: −2δ z^w)
//! ```
//!
//! Why Adam: it keeps the one difference between the arms of a λ sweep λ,
//! not a step size of its own; every other policy agent here (TD(0)-A2C,
//! MC-A2C, REINFORCE) steps Adam at Table 1's α, so `λ = 0` is TD(0)-A2C's
//! update (to rounding; see below) and its figures are the baseline. Plain
//! SGD would need its own α^θ and α^w, tuned per network width, before a
//! sweep over λ said anything. The cost: Adam's per-parameter scaling is not
//! the book's, so the equivalences of §12 (the forward view, the λ-return)
//! hold only for SGD; for a nonlinear network they are approximate anyway.
//! The critic's `ℓ'` is the configured loss's derivative (`loss`): for MSE,
//! `−2δ`, the book's `δ` times a factor Adam does not see (but for its ε);
//! it is what makes `λ = 0` TD(0)-A2C's critic step too.
//!
//! **λ = 0 is TD(0)-A2C, but not bit for bit**: TD(0)-A2C backpropagates
//! `δ·∂(−ln π)/∂z` through the network, this agent backpropagates
//! `∂ln π/∂z` into the trace and multiplies the result by `−δ`; the two
//! products round differently (a relative 1e-7 per step), and a run of
//! thousands of steps lets the difference grow until a sampled action
//! differs. A test pins the first steps to 1e-5 of TD(0)-A2C's parameters.
//!
//! # With actors: a trace per environment
//! A trace follows one environment's episode, step after step. With actors
//! the steps of K × N environments arrive interleaved, so the agent keeps a
//! trace pair per environment of the run ([`Step::stream`]) and learns each
//! step as it arrives ([`Feed::Steps`]): the step moves its own
//! environment's traces and, through them, the shared weights. Only the
//! stepped environment's traces are in `z_theta` and `z_w`; the others wait
//! in `parked`, swapped in and out without a copy. A trace starts afresh
//! when its environment's episode ends, and also when a step cuts its
//! stream ([`Step::cut`]: its `S` is not the environment's last `S'`, so an
//! episode began whose end this agent never saw, as when an actor restarts
//! mid-episode). In one process there is one stream per environment and no
//! step cuts it, so nothing changes there.
//!
//! A step an actor chose with older weights `μ` carries
//! `ρ = min(ρ̄, π(A|S)/μ(A|S))` (V-trace's truncated weight,
//! [`super::vtrace`]; 1 in one process and with `--vtrace false`), which
//! enters the traces as in Degris et al. (2012)'s off-policy actor-critic,
//! `z ← ρ (γλ z + ∇)`: with `λ = 0` that is TD(0)-A2C's V-trace step, `ρδ`
//! (for the critic exactly so with MSE; with Huber TD(0)-A2C clips `ρδ`,
//! this agent `δ`).
//!
//! Dropout, `--l1`/`--l2` and the α decay apply as for the other agents
//! ([`super::model::Model`]); `V(S')` is read without dropout, `V(S)` and
//! `π(·|S)` from the update's training-mode pass (critic first, then actor, as
//! [`super::policy_gradient`] draws them). No `--shared-net`: each network has
//! a trace of its own.

use super::model::Model;
use super::vtrace::Truncation;
use super::{Agent, AgentStats, Core, Feed, Rngs, Step, td_target};
use crate::config::{Config, Loss};
use rlcore::nn::{Mlp, NnError, argmax, policy_gradient};
use rlcore::policy::softmax_sample;
use rlcore::state::{State, StateError};

/// The two networks, π(·|s; θ) and v̂(s; w), and what acting with them needs.
pub struct ActorCritic {
    /// `π(·|s; θ)`: logits, softmax with temperature τ.
    actor: Model,
    /// `v̂(s; w)`.
    critic: Model,
    n_actions: usize,
    tau: f32,
    lr_decay: f32,
    /// The agent's random number generators.
    rngs: Rngs,
    probs: Vec<f32>,
}

impl Core for ActorCritic {
    /// Sample `A ~ π(·|s)` (no dropout).
    fn act(&mut self, obs: &[f32]) -> usize {
        let out = self.actor.eval(obs, 1);
        softmax_sample(&out[..self.n_actions], self.tau, &mut self.probs, &mut self.rngs.act).0
    }

    /// The most likely action under `π(·|s)`.
    fn greedy(&mut self, obs: &[f32]) -> usize {
        argmax(&self.actor.eval(obs, 1)[..self.n_actions])
    }

    /// α ← γ_α · α for both networks.
    fn end_episode(&mut self, _episode: usize) {
        self.actor.decay_lr(self.lr_decay);
        self.critic.decay_lr(self.lr_decay);
    }

    fn reinitialise(&mut self) {
        self.actor.reinitialise(&mut self.rngs.init);
        self.critic.reinitialise(&mut self.rngs.init);
    }

    /// The actor's updates (one per step) and learning rate.
    fn stats(&self) -> AgentStats {
        AgentStats { updates: self.actor.updates(), epsilon: None, tau: None, lr: self.actor.lr() }
    }

    fn behaviour_net(&self) -> (&Mlp, &[f32]) {
        (&self.actor.net, &self.actor.params)
    }

    /// `agent.ac.actor`, `agent.ac.critic`, `agent.rng` (as TD(0)-A2C's). The
    /// traces are not stored: in one process a checkpoint is taken between
    /// episodes, where they are 0; with actors, a resumed learner starts
    /// each environment's trace afresh at its next step.
    fn save(&self, s: &mut State) {
        self.actor.save(s, "agent.ac.actor");
        self.critic.save(s, "agent.ac.critic");
        self.rngs.save(s, "agent.rng");
    }

    fn load(&mut self, s: &State) -> Result<(), StateError> {
        self.actor.load(s, "agent.ac.actor")?;
        self.critic.load(s, "agent.ac.critic")?;
        self.rngs.load(s, "agent.rng")
    }
}

/// One environment's traces while another's are stepped.
struct Stream {
    z_theta: Vec<f32>,
    z_w: Vec<f32>,
}

impl Stream {
    fn new(n_theta: usize, n_w: usize) -> Stream {
        Stream { z_theta: vec![0.0; n_theta], z_w: vec![0.0; n_w] }
    }
}

/// The TD(λ)-A2C agent.
pub struct TdLambdaA2c {
    core: ActorCritic,
    /// `λ = λ^θ = λ^w`.
    lambda: f32,
    /// `γ`.
    gamma: f32,
    loss: Loss,
    /// V-trace's truncation (`None`: `--vtrace false`).
    vtrace: Option<Truncation>,
    /// `z^θ`, the actor's eligibility trace (the actor's parameter layout),
    /// of the environment `current`.
    z_theta: Vec<f32>,
    /// `z^w`, the critic's eligibility trace (the critic's parameter layout),
    /// of the environment `current`.
    z_w: Vec<f32>,
    /// The stream whose traces are in `z_theta`, `z_w`.
    current: usize,
    /// Per stream: its traces while another stream's are stepped (for
    /// `current`, spare buffers), where its episode stands, and its last `S'`.
    parked: Vec<Stream>,
    /// Scratch: one step's `∇` of either network, then its `δ·z`.
    grad: Vec<f32>,
    /// Scratch: `∂ln π(A|S)/∂logits`.
    d_logits: Vec<f32>,
    /// δ of the last step (for the tests).
    delta: f32,
}

impl TdLambdaA2c {
    /// A fresh agent: the actor's weights drawn first, then the critic's, as
    /// TD(0)-A2C draws them (so one seed starts both from the same weights).
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        let mut rngs = Rngs::new(cfg.seed);
        let actor = Model::new(&cfg.layer_sizes(obs_dim, n_actions), cfg, &mut rngs.init)?;
        let critic = Model::new(&cfg.layer_sizes(obs_dim, 1), cfg, &mut rngs.init)?;
        let (n_theta, n_w) = (actor.params.len(), critic.params.len());
        Ok(TdLambdaA2c {
            core: ActorCritic {
                actor,
                critic,
                n_actions,
                tau: cfg.tau,
                lr_decay: cfg.lr_decay,
                rngs,
                probs: vec![0.0; n_actions],
            },
            lambda: cfg.lambda,
            gamma: cfg.gamma,
            loss: cfg.loss,
            vtrace: cfg.vtrace.then_some(Truncation { rho_bar: cfg.vtrace_rho_bar, c_bar: cfg.vtrace_c_bar }),
            z_theta: vec![0.0; n_theta],
            z_w: vec![0.0; n_w],
            current: 0,
            parked: vec![Stream::new(n_theta, n_w)],
            grad: vec![0.0; n_theta.max(n_w)],
            d_logits: vec![0.0; n_actions],
            delta: 0.0,
        })
    }

    /// The traces' update for one step, without touching the weights:
    /// returns `δ` and leaves `z^θ`, `z^w` updated and the training-mode
    /// pass of both networks on `S` in their workspaces.
    fn trace(&mut self, t: &Step<'_>) -> f32 {
        let ActorCritic { actor, critic, n_actions, tau, rngs, probs, .. } = &mut self.core;
        let n = *n_actions;
        // δ ← R + γ v̂(S', w) − v̂(S, w)
        let v_next = if t.terminated { 0.0 } else { critic.eval(t.next_obs, 1)[0] };
        let y = td_target(t.reward, self.gamma, t.terminated, v_next);
        let v = critic.train(t.obs, 1, &mut rngs.act)[0];
        let logits = actor.train(t.obs, 1, &mut rngs.act);
        let delta = y - v;
        // ∂ln π(A|S)/∂logits = (1[j = A] − π_j)/τ: the policy-gradient loss's
        // derivative at an advantage of −1.
        policy_gradient(&logits[..n], t.action, -1.0, *tau, 1.0, probs, &mut self.d_logits);
        // V-trace's ρ (1 without a behaviour probability or with --vtrace false).
        let rho = match (self.vtrace, t.behaviour_prob) {
            (Some(truncation), Some(mu)) => truncation.weights(probs[t.action], mu).0,
            _ => 1.0,
        };
        let decay = self.gamma * self.lambda;
        // z^w ← ρ (γλ z^w + ∇v̂(S, w))
        let g_w = &mut self.grad[..self.z_w.len()];
        critic.gradient_into(&[1.0], g_w);
        for (z, &g) in self.z_w.iter_mut().zip(g_w.iter()) {
            *z = rho * (decay * *z + g);
        }
        // z^θ ← ρ (γλ z^θ + ∇ln π(A | S, θ))
        let g_theta = &mut self.grad[..self.z_theta.len()];
        actor.gradient_into(&self.d_logits, g_theta);
        for (z, &g) in self.z_theta.iter_mut().zip(g_theta.iter()) {
            *z = rho * (decay * *z + g);
        }
        self.delta = delta;
        delta
    }

    /// `w ← w + α^w δ z^w`, `θ ← θ + α^θ δ z^θ` as Adam steps on
    /// `g^w = ℓ'(−δ) z^w` and `g^θ = −δ z^θ` (the module doc).
    fn step(&mut self, delta: f32) {
        let ActorCritic { actor, critic, .. } = &mut self.core;
        let d_w = loss_derivative(self.loss, -delta);
        let g_w = &mut self.grad[..self.z_w.len()];
        for (g, &z) in g_w.iter_mut().zip(&self.z_w) {
            *g = d_w * z;
        }
        critic.step_with_gradient(g_w);
        let g_theta = &mut self.grad[..self.z_theta.len()];
        for (g, &z) in g_theta.iter_mut().zip(&self.z_theta) {
            *g = -delta * z;
        }
        actor.step_with_gradient(g_theta);
    }

    /// `z^θ ← 0`, `z^w ← 0`: a new episode.
    fn clear_traces(&mut self) {
        self.z_theta.fill(0.0);
        self.z_w.fill(0.0);
    }

    /// Make `stream`'s traces the stepped ones (the first step of a stream
    /// allocates its buffers; every later switch swaps, without a copy),
    /// and clear them if this step cuts the stream ([`Step::cut`]; a closed
    /// episode's traces are 0 already).
    fn enter(&mut self, stream: usize, cut: bool) {
        if stream != self.current {
            if stream >= self.parked.len() {
                let (n_theta, n_w) = (self.z_theta.len(), self.z_w.len());
                self.parked.resize_with(stream + 1, || Stream::new(n_theta, n_w));
            }
            let old = &mut self.parked[self.current];
            std::mem::swap(&mut self.z_theta, &mut old.z_theta);
            std::mem::swap(&mut self.z_w, &mut old.z_w);
            let new = &mut self.parked[stream];
            std::mem::swap(&mut self.z_theta, &mut new.z_theta);
            std::mem::swap(&mut self.z_w, &mut new.z_w);
            self.current = stream;
        }
        if cut {
            self.clear_traces();
        }
    }

    /// The stepped environment's traces to 0 if step `t` ended its episode.
    fn leave(&mut self, t: &Step<'_>) {
        if t.done() {
            self.clear_traces();
        }
    }

    /// Every stream's traces to 0.
    fn clear_all_traces(&mut self) {
        self.clear_traces();
        for s in &mut self.parked {
            s.z_theta.fill(0.0);
            s.z_w.fill(0.0);
        }
    }
}

/// `ℓ'(e)`, the derivative of the critic's loss at the error `e = v̂(S) − y`.
fn loss_derivative(loss: Loss, e: f32) -> f32 {
    match loss {
        Loss::Mse => 2.0 * e,
        Loss::Huber => e.clamp(-1.0, 1.0),
    }
}

impl Agent for TdLambdaA2c {
    fn core(&self) -> &dyn Core {
        &self.core
    }

    fn core_mut(&mut self) -> &mut dyn Core {
        &mut self.core
    }

    fn observe(&mut self, t: &Step<'_>) {
        self.enter(t.stream, t.cut);
        let delta = self.trace(t);
        self.step(delta);
        self.leave(t);
    }

    /// The α decay. The traces are not touched: the episode's own last step
    /// cleared its environment's (with actors, other environments are
    /// mid-episode).
    fn end_episode(&mut self, episode: usize) {
        self.core.end_episode(episode);
    }

    fn reinitialise(&mut self) {
        self.clear_all_traces();
        self.core.reinitialise();
    }

    /// Each step as it arrives: every environment has its own traces.
    fn feed(&self) -> Feed {
        Feed::Steps
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agents::td_a2c::TdA2c;
    use protocol::AlgoId;

    fn cfg(lambda: f32) -> Config {
        Config { hidden: vec![4], lambda, gamma: 0.9, ..Config::defaults(AlgoId::TdLambdaA2c) }
    }

    /// Observations of a short episode, one per step (and the last `S'`).
    fn states() -> Vec<[f32; 3]> {
        vec![[0.5, -0.2, 0.1], [0.9, 0.3, -0.7], [-0.4, 0.8, 0.6], [0.2, -0.9, 0.4]]
    }

    fn step<'a>(s: &'a [[f32; 3]], t: usize, last: usize) -> Step<'a> {
        Step { terminated: t + 1 == last, ..Step::new(&s[t], t % 2, -1.0, &s[t + 1]) }
    }

    /// `ln π(a|s)` and `v̂(s)` of the current weights, in f64, for finite
    /// differences.
    fn ln_pi(agent: &mut TdLambdaA2c, s: &[f32], a: usize) -> f64 {
        let z: Vec<f64> = agent.core.actor.eval(s, 1).iter().map(|&x| f64::from(x)).collect();
        let m = z.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let lse = z.iter().map(|x| (x - m).exp()).sum::<f64>().ln() + m;
        z[a] - lse
    }

    /// `∂f/∂p_i` by central differences over every parameter of a model.
    fn numeric_gradient(agent: &mut TdLambdaA2c, actor: bool, f: &dyn Fn(&mut TdLambdaA2c) -> f64) -> Vec<f64> {
        fn p(a: &mut TdLambdaA2c, actor: bool) -> &mut Vec<f32> {
            if actor { &mut a.core.actor.params } else { &mut a.core.critic.params }
        }
        let n = p(agent, actor).len();
        let h = 1e-3f32;
        (0..n)
            .map(|i| {
                let x = p(agent, actor)[i];
                p(agent, actor)[i] = x + h;
                let up = f(agent);
                p(agent, actor)[i] = x - h;
                let down = f(agent);
                p(agent, actor)[i] = x;
                (up - down) / (2.0 * f64::from(h))
            })
            .collect()
    }

    fn close(a: &[f32], b: &[f64], tol: f64, what: &str) {
        assert_eq!(a.len(), b.len());
        for (i, (&x, &y)) in a.iter().zip(b).enumerate() {
            assert!((f64::from(x) - y).abs() <= tol * (1.0 + y.abs()), "{what}[{i}]: {x} against {y}");
        }
    }

    /// One traced update by hand: after two steps of an episode, the traces
    /// are `z = γλ ∇_0 + ∇_1` (the gradients by finite differences, each at
    /// the weights of its step) and the step Adam takes is on `−δ z^θ` and
    /// `−2δ z^w` (MSE): Adam's first step moves each parameter by
    /// `−α·sign(g)`, its second one is worked from the first two gradients.
    #[test]
    fn one_traced_update_is_the_books_by_finite_differences() {
        let lambda = 0.8;
        let mut agent = TdLambdaA2c::new(&cfg(lambda), 3, 2).unwrap();
        let s = states();
        let (s0, s1) = (s[0], s[1]);
        // Step 0: z = ∇_0.
        let grad_pi0 = numeric_gradient(&mut agent, true, &|a| ln_pi(a, &s0, 0));
        let grad_v0 = numeric_gradient(&mut agent, false, &|a| f64::from(a.core.critic.eval(&s0, 1)[0]));
        let theta0 = agent.core.actor.params.clone();
        let delta0 = agent.trace(&step(&s, 0, 9));
        close(&agent.z_theta, &grad_pi0, 2e-3, "z^θ after one step");
        close(&agent.z_w, &grad_v0, 2e-3, "z^w after one step");
        let z0 = agent.z_theta.clone();
        agent.step(delta0);
        let lr = f64::from(agent.core.actor.lr());
        for (i, ((&p, &p0), &z)) in agent.core.actor.params.iter().zip(&theta0).zip(&z0).enumerate() {
            let g = -delta0 * z;
            // Adam's first step: θ − α·g/(|g| + ε).
            let expect = f64::from(p0) - lr * f64::from(g) / (f64::from(g.abs()) + 1e-8);
            assert!((f64::from(p) - expect).abs() < 1e-6, "θ[{i}] after step 0: {p} against {expect}");
        }
        // Step 1: z = γλ z_0 + ∇_1, at the new weights.
        let grad_pi1 = numeric_gradient(&mut agent, true, &|a| ln_pi(a, &s1, 1));
        let grad_v1 = numeric_gradient(&mut agent, false, &|a| f64::from(a.core.critic.eval(&s1, 1)[0]));
        let zw0: Vec<f64> = grad_v0.clone();
        let theta1 = agent.core.actor.params.clone();
        let delta1 = agent.trace(&step(&s, 1, 9));
        let decay = 0.9 * f64::from(lambda);
        let expect_zt: Vec<f64> = z0.iter().zip(&grad_pi1).map(|(&z, &g)| decay * f64::from(z) + g).collect();
        let expect_zw: Vec<f64> = zw0.iter().zip(&grad_v1).map(|(&z, &g)| decay * z + g).collect();
        close(&agent.z_theta, &expect_zt, 2e-3, "z^θ after two steps");
        close(&agent.z_w, &expect_zw, 2e-3, "z^w after two steps");
        // δ_1 = R + γ v̂(S_2) − v̂(S_1), read at the weights after step 0.
        let z1 = agent.z_theta.clone();
        agent.step(delta1);
        // Adam's second step, from the gradients g_0 = −δ_0 z_0, g_1 = −δ_1 z_1.
        let (b1, b2) = (0.9f64, 0.999f64);
        for i in 0..z1.len() {
            let (g0, g1) = (-f64::from(delta0) * f64::from(z0[i]), -f64::from(delta1) * f64::from(z1[i]));
            let m = b1 * (1.0 - b1) * g0 + (1.0 - b1) * g1;
            let v = b2 * (1.0 - b2) * g0 * g0 + (1.0 - b2) * g1 * g1;
            let step = lr / (1.0 - b1 * b1) * m / ((v / (1.0 - b2 * b2)).sqrt() + 1e-8);
            let expect = f64::from(theta1[i]) - step;
            let got = f64::from(agent.core.actor.params[i]);
            assert!((got - expect).abs() < 1e-6, "θ[{i}] after step 1: {got} against {expect}");
        }
        assert_eq!(agent.core.stats().updates, 2);
    }

    /// λ = 1 is the Monte-Carlo limit: over a terminated episode with the
    /// weights held, `Σ_t δ_t z^θ_t = Σ_t (G_t − v̂(S_t)) ∇ln π(A_t|S_t)` and
    /// `Σ_t δ_t z^w_t = Σ_t (G_t − v̂(S_t)) ∇v̂(S_t)`: MC-A2C's directions.
    #[test]
    fn lambda_one_sums_to_the_monte_carlo_update_over_an_episode() {
        let mut agent = TdLambdaA2c::new(&cfg(1.0), 3, 2).unwrap();
        let s = states();
        let last = s.len() - 1;
        let (mut sum_t, mut sum_w) = (vec![0.0f64; agent.z_theta.len()], vec![0.0f64; agent.z_w.len()]);
        for t in 0..last {
            let delta = f64::from(agent.trace(&step(&s, t, last)));
            for (a, &z) in sum_t.iter_mut().zip(&agent.z_theta) {
                *a += delta * f64::from(z);
            }
            for (a, &z) in sum_w.iter_mut().zip(&agent.z_w) {
                *a += delta * f64::from(z);
            }
        }
        // G_t backwards from the terminal state, and the Monte-Carlo sums.
        let (mut g, mut mc_t, mut mc_w) = (0.0f64, vec![0.0f64; sum_t.len()], vec![0.0f64; sum_w.len()]);
        for t in (0..last).rev() {
            g = -1.0 + 0.9 * g;
            let advantage = g - f64::from(agent.core.critic.eval(&s[t], 1)[0]);
            let st = s[t];
            let grad_pi = numeric_gradient(&mut agent, true, &|a| ln_pi(a, &st, t % 2));
            let grad_v = numeric_gradient(&mut agent, false, &|a| f64::from(a.core.critic.eval(&st, 1)[0]));
            for (m, d) in mc_t.iter_mut().zip(grad_pi) {
                *m += advantage * d;
            }
            for (m, d) in mc_w.iter_mut().zip(grad_v) {
                *m += advantage * d;
            }
        }
        let to_f32 = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<_>>();
        close(&to_f32(&sum_t), &mc_t, 5e-3, "Σ δ z^θ");
        close(&to_f32(&sum_w), &mc_w, 5e-3, "Σ δ z^w");
        assert!(mc_t.iter().any(|x| x.abs() > 1e-3), "the check needs a non-zero update");
    }

    /// λ = 0 is TD(0)-A2C: from the same seed (the same initial weights), the
    /// same steps give the same parameters to rounding (not bit for bit:
    /// the module doc says why).
    #[test]
    fn lambda_zero_is_td0_a2c_to_rounding() {
        let c = cfg(0.0);
        let mut traced = TdLambdaA2c::new(&c, 3, 2).unwrap();
        let mut td0 = TdA2c::new(&Config { algo: AlgoId::TdA2c, ..c.clone() }, 3, 2).unwrap();
        let (actor0, critic0) = (traced.core.actor.params.clone(), traced.core.critic.params.clone());
        assert_eq!(td0.core().behaviour_net().1, &actor0[..], "the same initial weights");
        let s = states();
        for episode in 0..3 {
            for t in 0..s.len() - 1 {
                let st = step(&s, t, if episode == 1 { 2 } else { 9 });
                traced.observe(&st);
                td0.observe(&st);
                if st.done() {
                    break;
                }
            }
        }
        let mut saved = State::default();
        td0.core().save(&mut saved);
        let td0_actor = saved.get_f32s("agent.ac.actor.params").unwrap();
        let td0_critic = saved.get_f32s("agent.ac.critic.params").unwrap();
        let wide = |v: &[f32]| v.iter().map(|&x| f64::from(x)).collect::<Vec<_>>();
        close(&traced.core.actor.params, &wide(td0_actor), 1e-5, "θ");
        close(&traced.core.critic.params, &wide(td0_critic), 1e-5, "w");
        assert_ne!(traced.core.actor.params, actor0, "the actor moved");
        assert_ne!(traced.core.critic.params, critic0, "the critic moved");
    }

    /// The traces start afresh with each episode, and a truncated step
    /// bootstraps from v̂(S') while a terminal one does not.
    #[test]
    fn traces_reset_at_the_end_of_an_episode_and_truncation_bootstraps() {
        let mut agent = TdLambdaA2c::new(&cfg(0.9), 3, 2).unwrap();
        let s = states();
        let v_next = f64::from(agent.core.critic.eval(&s[1], 1)[0]);
        let v = f64::from(agent.core.critic.eval(&s[0], 1)[0]);
        assert!(v_next.abs() > 1e-6, "the check needs v̂(S') ≠ 0");
        let truncated = Step { truncated: true, ..step(&s, 0, 9) };
        let delta = agent.trace(&truncated);
        assert!((f64::from(delta) - (-1.0 + 0.9 * v_next - v)).abs() < 1e-6);
        let terminal = Step { terminated: true, ..step(&s, 0, 9) };
        let v = f64::from(agent.core.critic.eval(&s[0], 1)[0]);
        assert!((f64::from(agent.trace(&terminal)) - (-1.0 - v)).abs() < 1e-6);
        agent.clear_traces();
        agent.observe(&step(&s, 0, 9));
        assert!(agent.z_theta.iter().any(|&z| z != 0.0));
        agent.observe(&Step { truncated: true, ..step(&s, 1, 9) });
        assert!(agent.z_theta.iter().chain(&agent.z_w).all(|&z| z == 0.0), "traces left after the episode");
        assert_eq!(agent.feed(), Feed::Steps);
    }

    /// With actors every environment has its own traces: with α = 0 (the
    /// weights stay put, so a trace depends on its own steps only), a
    /// stream's traces after its two steps are the same, bit for bit, with
    /// another stream's step in between as alone, and that other stream's
    /// are those of its one step.
    #[test]
    fn each_environment_keeps_its_own_traces() {
        let frozen = Config { lr: 0.0, dropout: 0.0, ..cfg(0.9) };
        let s = states();
        let other = [[0.1f32, 0.2, 0.3], [0.4, 0.5, 0.6]];
        let other_step = Step { stream: 5, ..step(&other, 0, 9) };
        let mut alone = TdLambdaA2c::new(&frozen, 3, 2).unwrap();
        alone.observe(&step(&s, 0, 9));
        alone.observe(&step(&s, 1, 9));
        let mut mixed = TdLambdaA2c::new(&frozen, 3, 2).unwrap();
        mixed.observe(&step(&s, 0, 9));
        mixed.observe(&other_step);
        let (theta5, w5) = (mixed.z_theta.clone(), mixed.z_w.clone());
        mixed.observe(&step(&s, 1, 9));
        assert_eq!(mixed.current, 0);
        assert!(alone.z_theta.iter().any(|&z| z != 0.0));
        assert_eq!(mixed.z_theta, alone.z_theta, "stream 0's z^θ moved by stream 5's step");
        assert_eq!(mixed.z_w, alone.z_w, "stream 0's z^w moved by stream 5's step");
        let mut one = TdLambdaA2c::new(&frozen, 3, 2).unwrap();
        one.observe(&Step { stream: 0, ..other_step });
        assert_eq!((theta5, w5), (one.z_theta.clone(), one.z_w.clone()), "stream 5 did not start afresh");
        assert_eq!(mixed.parked[5].z_theta, one.z_theta, "stream 5's traces were not kept while parked");
    }

    /// A step whose `S` is not its stream's last `S'` begins an episode whose
    /// start this agent did not see end the last one (an actor restarted):
    /// its traces start afresh.
    #[test]
    fn a_step_that_does_not_continue_its_stream_starts_afresh() {
        let frozen = Config { lr: 0.0, dropout: 0.0, ..cfg(0.9) };
        let s = states();
        let mut agent = TdLambdaA2c::new(&frozen, 3, 2).unwrap();
        agent.observe(&step(&s, 0, 9));
        agent.observe(&Step { cut: true, ..step(&s, 2, 9) }); // S = s[2], but the last S' was s[1]
        let mut fresh = TdLambdaA2c::new(&frozen, 3, 2).unwrap();
        fresh.observe(&step(&s, 2, 9));
        assert_eq!(agent.z_theta, fresh.z_theta);
        assert_eq!(agent.z_w, fresh.z_w);
    }

    /// Keeps what a run reports of each episode but its wall time.
    #[derive(Default)]
    struct Keep(Vec<(usize, f64, u32, f64, u64, u64)>);

    impl crate::session::Observer for Keep {
        fn episode(&mut self, r: &crate::metrics::EpisodeRecord, a: &AgentStats) -> std::io::Result<()> {
            self.0.push((r.episode, r.ret, r.length, r.ema, r.env_steps, a.updates));
            Ok(())
        }
        fn summary(&mut self, _: &crate::metrics::Summary) -> std::io::Result<()> {
            Ok(())
        }
    }

    /// A short one-process run is reproducible: the same seed twice gives
    /// the same episodes (returns, lengths, EMA, env steps, updates), with
    /// and without `--l2`; another seed, or the penalty, other ones.
    #[test]
    fn a_one_process_run_repeats_exactly_for_a_seed() {
        let run = |seed: u64, l2: Option<f32>| {
            let cfg = Config { seed, episodes: 40, hidden: vec![32, 32], l2, ..Config::defaults(AlgoId::TdLambdaA2c) };
            let mut keep = Keep::default();
            crate::train::run(&cfg, &mut keep).unwrap();
            keep.0
        };
        let a = run(3, None);
        assert_eq!(a.len(), 40);
        assert!(a.iter().any(|e| e.1 > -500.0), "the run learned nothing to tell seeds apart by");
        assert_eq!(a, run(3, None));
        assert_ne!(a, run(4, None), "another seed, the same run");
        let l2 = run(3, Some(1e-2));
        assert_eq!(l2, run(3, Some(1e-2)));
        assert_ne!(a, l2, "the L2 penalty changed nothing");
    }

    /// On-policy, V-trace's ρ is 1 and a step with `μ = π(A|S)` is the same
    /// update as one without a behaviour probability; with `μ` twice π it is
    /// ρ = ½, and the traces are halved.
    #[test]
    fn a_behaviour_probability_weights_the_traces_by_rho() {
        let s = states();
        let mut plain = TdLambdaA2c::new(&cfg(0.5), 3, 2).unwrap();
        let mut on = TdLambdaA2c::new(&cfg(0.5), 3, 2).unwrap();
        let mut off = TdLambdaA2c::new(&cfg(0.5), 3, 2).unwrap();
        let mut probs = [0.0f32; 2];
        rlcore::nn::softmax(&plain.core.actor.eval(&s[0], 1)[..2], 1.0, &mut probs);
        plain.trace(&step(&s, 0, 9));
        on.trace(&Step { behaviour_prob: Some(probs[0]), ..step(&s, 0, 9) });
        off.trace(&Step { behaviour_prob: Some((2.0 * probs[0]).min(1.0)), ..step(&s, 0, 9) });
        for (i, (&p, &q)) in plain.z_theta.iter().zip(&on.z_theta).enumerate() {
            assert!((p - q).abs() <= 1e-6 * p.abs().max(1.0), "z^θ[{i}]: {p} against {q}");
        }
        let rho = probs[0] / (2.0 * probs[0]).min(1.0);
        assert!(rho < 1.0);
        for (&p, &q) in plain.z_w.iter().zip(&off.z_w) {
            assert!((rho * p - q).abs() <= 1e-6 * p.abs().max(1.0));
        }
    }
}
