//! The policy-gradient machinery REINFORCE, MC-A2C and TD(0)-A2C are built
//! on: a softmax policy, an optional critic, and one gradient step given the
//! advantages an agent computed. What each agent computes (returns `G_t`,
//! advantages `G_t − V(s_t)`, the TD error `δ`) is in its own file.
//!
//! The actor is a softmax policy `π(a|s; θ) = softmax(z(s; θ)/τ)_a` over the
//! logits `z`; the critic, when there is one ([`Critic`]), a state value
//! `V(s; φ)`. For a batch of `B` steps with advantages `A_t` and value targets
//! `y_t`, [`Pass::step`] descends
//!
//! ```text
//! L_π = −(1/B) Σ_t A_t · log π(a_t | s_t; θ)        (A_t held constant)
//! L_V =  (1/B) Σ_t ℓ(V(s_t; φ) − y_t)               (with a critic)
//! ```
//!
//! with `ℓ(e) = e²` (`loss = "mse"`, the default) or Huber's (`loss =
//! "huber"`, δ = 1). The critic's targets `y_t` are constants (the
//! semi-gradient), except in [`PolicyCore::forward_with_next`]'s pass, where
//! `y = r + c·V(s')` is differentiated through `V(s')` too
//! (`critic_full_gradient`, the report's code). A critic network may use
//! only the first `critic_layers` hidden layers of `hidden` (the report's
//! code uses one of two).
//!
//! With a separate value network each loss steps its own network; with a
//! shared head one trunk ends in `n_actions` logits plus one value, and one
//! step descends `L_π + value_coef · L_V` (the report's `L_T`).
//!
//! An update is a training-mode forward pass ([`PolicyCore::forward`],
//! dropout on: the critic's masks are drawn first, then the actor's), which
//! gives the `V(s_t)` the agent forms its advantages with, then
//! [`Pass::step`].
//!
//! With actors, a step may have been chosen by older weights: its
//! behaviour probability `μ(a_t|s_t)` comes with it, and
//! [`Pass::importance_weights`] gives V-trace's truncated `ρ_t` and `c_t`
//! against the pass's own `π(a_t|s_t)` (see [`super::vtrace`]); 1 for a step
//! without one (one process) or with `--vtrace false`.

use super::model::Model;
use super::vtrace::Truncation;
use super::{AgentStats, Core, Rngs, Step};
use crate::config::{Config, Loss};
use rlcore::nn::{Mlp, NnError, argmax, policy_gradient};
use rlcore::policy::softmax_sample;
use rlcore::state::{State, StateError};

/// The state-value function `V(s; φ)`, if any.
pub enum Critic {
    /// No value function (REINFORCE).
    None,
    /// A value network of its own, with its own optimiser (boxed: a
    /// [`Model`] is large beside the other variants).
    Separate(Box<Model>),
    /// One more output of the policy network, after the logits
    /// (`--shared-net`).
    SharedHead,
}

/// A policy network, its critic, the random number generators, γ and the α
/// decay: what the policy-gradient agents share.
pub struct PolicyCore {
    /// `π(·|s; θ)`; with [`Critic::SharedHead`] its last output is `V(s)`.
    actor: Model,
    critic: Critic,
    n_actions: usize,
    tau: f32,
    value_coef: f32,
    loss: Loss,
    lr_decay: f32,
    /// Discount factor γ.
    pub gamma: f32,
    /// The agent's random number generators.
    pub(crate) rngs: Rngs,
    /// V-trace's truncation (`None`: `--vtrace false`).
    vtrace: Option<Truncation>,
    /// ε of the Monte-Carlo agents' trust region (`pg_clip`; 0: none).
    pg_clip: f32,
    probs: Vec<f32>,
    /// The actor's outputs of the last [`PolicyCore::forward`].
    out: Vec<f32>,
    /// `V(s_t)` of the last [`PolicyCore::forward`].
    values: Vec<f32>,
    d_actor: Vec<f32>,
    d_critic: Vec<f32>,
    /// `[s; s']` of a [`PolicyCore::forward_with_next`] pass.
    pair: Vec<f32>,
    /// `V(s')` of the last [`PolicyCore::forward_with_next`] (training mode).
    next_value: f32,
}

impl PolicyCore {
    /// A policy without a critic (REINFORCE).
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn without_critic(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        Self::new(cfg, obs_dim, n_actions, false)
    }

    /// A policy with a critic: a separate value network, or a shared head
    /// with `cfg.shared_net`.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn with_critic(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        Self::new(cfg, obs_dim, n_actions, true)
    }

    fn new(cfg: &Config, obs_dim: usize, n_actions: usize, with_critic: bool) -> Result<Self, NnError> {
        let mut rngs = Rngs::new(cfg.seed);
        let shared = with_critic && cfg.shared_net;
        let actor_out = if shared { n_actions + 1 } else { n_actions };
        let actor = Model::new(&cfg.layer_sizes(obs_dim, actor_out), cfg, &mut rngs.init)?;
        let critic = match (with_critic, shared) {
            (false, _) => Critic::None,
            (true, true) => Critic::SharedHead,
            (true, false) => Critic::Separate(Box::new(Model::new(&critic_sizes(cfg, obs_dim), cfg, &mut rngs.init)?)),
        };
        Ok(PolicyCore {
            actor,
            critic,
            n_actions,
            tau: cfg.tau,
            value_coef: cfg.value_coef,
            loss: cfg.loss,
            lr_decay: cfg.lr_decay,
            gamma: cfg.gamma,
            rngs,
            vtrace: cfg.vtrace.then_some(Truncation { rho_bar: cfg.vtrace_rho_bar, c_bar: cfg.vtrace_c_bar }),
            pg_clip: cfg.pg_clip,
            probs: vec![0.0; n_actions],
            out: Vec::new(),
            values: Vec::new(),
            d_actor: Vec::new(),
            d_critic: Vec::new(),
            pair: Vec::new(),
            next_value: 0.0,
        })
    }

    /// `V(s)` of one observation (no dropout); 0 without a critic.
    pub fn value(&mut self, obs: &[f32]) -> f32 {
        match &mut self.critic {
            Critic::Separate(c) => c.eval(obs, 1)[0],
            Critic::SharedHead => self.actor.eval(obs, 1)[self.n_actions],
            Critic::None => 0.0,
        }
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// Softmax temperature τ.
    pub fn tau(&self) -> f32 {
        self.tau
    }

    /// `V(s_t)` of `batch` observations (`batch × obs_dim`) without dropout,
    /// into `out`; zeros without a critic. (The batched agents' `V(s')`.)
    pub fn values_into(&mut self, obs: &[f32], batch: usize, out: &mut Vec<f32>) {
        out.resize(batch, 0.0);
        match &mut self.critic {
            Critic::Separate(c) => out.copy_from_slice(&c.eval(obs, batch)[..batch]),
            Critic::SharedHead => {
                let width = self.actor.net.output_dim();
                for (v, row) in out.iter_mut().zip(self.actor.eval(obs, batch).chunks_exact(width)) {
                    *v = row[self.n_actions];
                }
            }
            Critic::None => out.fill(0.0),
        }
    }

    /// `log π(a_t | s_t)` of `batch` observations and their `actions`
    /// without dropout, into `out`. (PPO's `log π_old`.)
    pub fn log_probs_into(&mut self, obs: &[f32], batch: usize, actions: &[u8], out: &mut Vec<f32>) {
        let (n, tau) = (self.n_actions, self.tau);
        let width = self.actor.net.output_dim();
        out.resize(batch, 0.0);
        let logits = self.actor.eval(obs, batch);
        for ((lp, row), &a) in out.iter_mut().zip(logits.chunks_exact(width)).zip(actions) {
            rlcore::nn::log_softmax(&row[..n], tau, &mut self.probs);
            *lp = self.probs[usize::from(a)];
        }
    }

    /// The training-mode forward pass of an update over `batch` observations
    /// `s_t` (`batch × obs_dim`): the critic's `V(s_t)`, then the actor's
    /// logits. Read the values from the [`Pass`], then [`Pass::step`].
    pub fn forward(&mut self, obs: &[f32], batch: usize) -> Pass<'_> {
        let width = self.actor.net.output_dim();
        self.values.resize(batch, 0.0);
        if let Critic::Separate(critic) = &mut self.critic {
            let v = critic.train(obs, batch, &mut self.rngs.act);
            self.values.copy_from_slice(&v[..batch]);
        }
        self.out.resize(batch * width, 0.0);
        self.out.copy_from_slice(&self.actor.train(obs, batch, &mut self.rngs.act)[..batch * width]);
        match self.critic {
            Critic::SharedHead => {
                for (v, row) in self.values.iter_mut().zip(self.out.chunks_exact(width)) {
                    *v = row[self.n_actions];
                }
            }
            Critic::None => self.values.fill(0.0),
            Critic::Separate(_) => {}
        }
        Pass { core: self, batch, next_coef: None }
    }

    /// The training-mode forward pass of one step's update whose critic
    /// target will be differentiated through `V(s')` too: the critic on
    /// `[s; s']` (one batch of two: `V(s)` in [`Pass::values`], `V(s')` in
    /// [`Pass::next_value`]), then the actor on `s`. Finish with
    /// [`Pass::through_next`] and [`Pass::step`].
    ///
    /// # Panics
    /// Without a separate critic network (`Config::validate` refuses
    /// `critic_full_gradient` there).
    pub fn forward_with_next(&mut self, obs: &[f32], next_obs: &[f32]) -> Pass<'_> {
        let Critic::Separate(critic) = &mut self.critic else {
            panic!("forward_with_next needs a critic network of its own");
        };
        self.pair.clear();
        self.pair.extend_from_slice(obs);
        self.pair.extend_from_slice(next_obs);
        let v = critic.train(&self.pair, 2, &mut self.rngs.act);
        self.values.resize(1, 0.0);
        self.values[0] = v[0];
        self.next_value = v[1];
        let width = self.actor.net.output_dim();
        self.out.resize(width, 0.0);
        self.out.copy_from_slice(&self.actor.train(obs, 1, &mut self.rngs.act)[..width]);
        Pass { core: self, batch: 1, next_coef: None }
    }
}

/// `C(critic_layers)`: the critic network's layer sizes, from `obs_dim` to
/// one value through the first `critic_layers` hidden layers (all without).
fn critic_sizes(cfg: &Config, obs_dim: usize) -> Vec<usize> {
    let n = cfg.critic_layers.unwrap_or(cfg.hidden.len()).min(cfg.hidden.len());
    let mut sizes = Vec::with_capacity(n + 2);
    sizes.push(obs_dim);
    sizes.extend_from_slice(&cfg.hidden[..n]);
    sizes.push(1);
    sizes
}

/// `ℓ'(e)`, the derivative of the critic's loss at the error `e = V − y`.
fn loss_derivative(loss: Loss, e: f32) -> f32 {
    match loss {
        Loss::Mse => 2.0 * e,
        Loss::Huber => e.clamp(-1.0, 1.0),
    }
}

/// A forward pass of [`PolicyCore::forward`] waiting for its gradient step.
pub struct Pass<'a> {
    core: &'a mut PolicyCore,
    batch: usize,
    /// `c` of a target `y = r + c·V(s')` differentiated through `V(s')`.
    next_coef: Option<f32>,
}

impl Pass<'_> {
    /// `V(s_t; φ)` of each step of the pass (training mode); zeros without a
    /// critic.
    pub fn values(&self) -> &[f32] {
        &self.core.values[..self.batch]
    }

    /// The actor's logits `z(s_t)` of step `b` of the pass.
    pub fn logits(&self, b: usize) -> &[f32] {
        let width = self.core.actor.net.output_dim();
        &self.core.out[b * width..b * width + self.core.n_actions]
    }

    /// One gradient step from derivatives the agent computed itself, for a
    /// loss other than [`Pass::step`]'s (PPO's clipped surrogate, an entropy
    /// bonus): `d_logits = ∂L/∂z(s_t)` (`batch × n_actions`) and `d_values =
    /// ∂L/∂V(s_t)` (`batch`; not read without a critic). With a separate
    /// critic each network steps on its own part; with a shared head one
    /// step takes both, through the trunk.
    pub fn step_with(self, d_logits: &[f32], d_values: &[f32]) {
        let core = self.core;
        let batch = self.batch;
        let (n, width) = (core.n_actions, core.actor.net.output_dim());
        debug_assert_eq!(d_logits.len(), batch * n);
        if let Critic::Separate(critic) = &mut core.critic {
            critic.step(&d_values[..batch]);
        }
        core.d_actor.resize(batch * width, 0.0);
        for b in 0..batch {
            let d = &mut core.d_actor[b * width..(b + 1) * width];
            d[..n].copy_from_slice(&d_logits[b * n..(b + 1) * n]);
            if let Critic::SharedHead = core.critic {
                d[n] = d_values[b];
            }
        }
        core.actor.step(&core.d_actor);
    }

    /// Discount factor γ.
    pub fn gamma(&self) -> f32 {
        self.core.gamma
    }

    /// V-trace's truncated importance weights of the pass's steps into `rho`
    /// and `c`: `min(ρ̄, π(a_t|s_t)/μ_t)` and `min(c̄, π(a_t|s_t)/μ_t)`, with
    /// `π` from this pass's logits and `μ_t = behaviour[t]`; exactly 1 for a
    /// step without a behaviour probability, and for every step with
    /// `--vtrace false`.
    pub fn importance_weights(
        &mut self,
        actions: &[u8],
        behaviour: &[Option<f32>],
        rho: &mut Vec<f32>,
        c: &mut Vec<f32>,
    ) {
        let core = &mut *self.core;
        let (n, width) = (core.n_actions, core.actor.net.output_dim());
        rho.clear();
        c.clear();
        for (b, (&a, &mu)) in actions.iter().zip(behaviour).enumerate().take(self.batch) {
            let (r, t) = match (core.vtrace, mu) {
                (Some(truncation), Some(mu)) => {
                    rlcore::nn::softmax(&core.out[b * width..b * width + n], core.tau, &mut core.probs);
                    truncation.weights(core.probs[usize::from(a)], mu)
                }
                _ => (1.0, 1.0),
            };
            rho.push(r);
            c.push(t);
        }
    }

    /// The trust region of a Monte-Carlo update from an actor's episode
    /// (`pg_clip` = ε > 0): PPO's clipped surrogate (Schulman et al. 2017),
    /// `−min(r_t A_t, clip(r_t, 1 − ε, 1 + ε) A_t)` with `r_t =
    /// π(a_t|s_t)/μ_t`, has no gradient where the clip is taken, so the
    /// advantage of a step whose action the policy already made more likely
    /// than `1 + ε` times (with `A_t > 0`), or less likely than `1 − ε`
    /// times (with `A_t < 0`), since the actor chose it is set to 0: the
    /// learner does not push further a change that the same old weights'
    /// episodes already made. A step without a behaviour probability (one
    /// process: `r_t = 1`) or with `ε = 0` keeps its advantage as it is,
    /// bit for bit. Returns the number of steps clipped.
    pub fn trust_region(&mut self, actions: &[u8], behaviour: &[Option<f32>], advantages: &mut [f32]) -> usize {
        let core = &mut *self.core;
        let eps = core.pg_clip;
        if eps <= 0.0 {
            return 0;
        }
        let (n, width) = (core.n_actions, core.actor.net.output_dim());
        let mut clipped = 0;
        for (b, ((&a, &mu), adv)) in
            actions.iter().zip(behaviour).zip(advantages.iter_mut()).enumerate().take(self.batch)
        {
            let Some(mu) = mu else { continue };
            rlcore::nn::softmax(&core.out[b * width..b * width + n], core.tau, &mut core.probs);
            let r = core.probs[usize::from(a)] / mu;
            if (*adv > 0.0 && r > 1.0 + eps) || (*adv < 0.0 && r < 1.0 - eps) {
                *adv = 0.0;
                clipped += 1;
            }
        }
        clipped
    }

    /// `V(s')` of a [`PolicyCore::forward_with_next`] pass (training mode).
    pub fn next_value(&self) -> f32 {
        self.core.next_value
    }

    /// The value target is `y = r + coef·V(s')` and its gradient flows
    /// through `V(s')` (the full gradient; `coef = 0` on a terminal step).
    /// Only after [`PolicyCore::forward_with_next`].
    pub fn through_next(mut self, coef: f32) -> Self {
        self.next_coef = Some(coef);
        self
    }

    /// One gradient step: the policy towards `advantages` `A_t` (held
    /// constant) for the `actions` `a_t`, and the critic, if any, towards
    /// `value_targets` `y_t` (see the module doc). Without a critic
    /// `value_targets` is not read (pass `&[]`).
    pub fn step(self, actions: &[u8], advantages: &[f32], value_targets: &[f32]) {
        let core = self.core;
        let batch = self.batch;
        debug_assert_eq!(actions.len(), batch);
        debug_assert_eq!(advantages.len(), batch);
        let (n, width) = (core.n_actions, core.actor.net.output_dim());
        let inv_b = 1.0 / batch as f32;

        let loss = core.loss;
        if let Critic::Separate(critic) = &mut core.critic {
            // ∂L_V/∂V(s_t)
            core.d_critic.resize(batch, 0.0);
            for ((d, &v), &y) in core.d_critic.iter_mut().zip(&core.values).zip(value_targets) {
                *d = loss_derivative(loss, v - y) * inv_b;
            }
            if let Some(c) = self.next_coef {
                // ∂L_V/∂V(s') = −c · ℓ'(V(s) − y), the second row of the pair
                let d_next = -c * core.d_critic[0];
                core.d_critic.push(d_next);
            }
            critic.step(&core.d_critic);
        }

        core.d_actor.resize(batch * width, 0.0);
        for b in 0..batch {
            let row = &core.out[b * width..(b + 1) * width];
            let d = &mut core.d_actor[b * width..(b + 1) * width];
            let a = usize::from(actions[b]);
            // ∂L_π/∂z(s_t)
            policy_gradient(&row[..n], a, advantages[b], core.tau, inv_b, &mut core.probs, &mut d[..n]);
            if let Critic::SharedHead = core.critic {
                // value_coef · ∂L_V/∂V(s_t), through the shared trunk
                d[n] = core.value_coef * loss_derivative(loss, core.values[b] - value_targets[b]) * inv_b;
            }
        }
        core.actor.step(&core.d_actor);
    }
}

impl Core for PolicyCore {
    /// Sample an action from `π(·|s)` (no dropout).
    fn act(&mut self, obs: &[f32]) -> usize {
        let out = self.actor.eval(obs, 1);
        softmax_sample(&out[..self.n_actions], self.tau, &mut self.probs, &mut self.rngs.act).0
    }

    /// The most likely action under `π(·|s)`.
    fn greedy(&mut self, obs: &[f32]) -> usize {
        argmax(&self.actor.eval(obs, 1)[..self.n_actions])
    }

    /// α ← γ_α · α for every network.
    fn end_episode(&mut self, _episode: usize) {
        self.actor.decay_lr(self.lr_decay);
        if let Critic::Separate(c) = &mut self.critic {
            c.decay_lr(self.lr_decay);
        }
    }

    fn reinitialise(&mut self) {
        self.actor.reinitialise(&mut self.rngs.init);
        if let Critic::Separate(c) = &mut self.critic {
            c.reinitialise(&mut self.rngs.init);
        }
    }

    /// The actor's updates (one per [`Pass::step`]) and learning rate.
    fn stats(&self) -> AgentStats {
        AgentStats { updates: self.actor.updates(), epsilon: None, lr: self.actor.lr(), tau: None }
    }

    /// The policy network and its parameters.
    fn behaviour_net(&self) -> (&Mlp, &[f32]) {
        (&self.actor.net, &self.actor.params)
    }

    /// `agent.ac.actor`, `agent.ac.critic` (a separate critic only) and
    /// `agent.rng`.
    fn save(&self, s: &mut State) {
        self.actor.save(s, "agent.ac.actor");
        if let Critic::Separate(c) = &self.critic {
            c.save(s, "agent.ac.critic");
        }
        self.rngs.save(s, "agent.rng");
    }

    fn load(&mut self, s: &State) -> Result<(), StateError> {
        self.actor.load(s, "agent.ac.actor")?;
        if let Critic::Separate(c) = &mut self.critic {
            c.load(s, "agent.ac.critic")?;
        }
        self.rngs.load(s, "agent.rng")
    }
}

/// Observations, actions and rewards of the episode so far, for the
/// Monte-Carlo agents.
#[derive(Debug, Default, Clone)]
pub struct EpisodeBuffer {
    /// `T × obs_dim` observations `s_0 … s_{T−1}`.
    pub obs: Vec<f32>,
    /// Actions `a_0 … a_{T−1}`.
    pub actions: Vec<u8>,
    /// Rewards `r_0 … r_{T−1}` (`r_t` follows `a_t`).
    pub rewards: Vec<f32>,
    /// Behaviour probabilities `μ(a_t|s_t)`, where the steps carry them.
    pub behaviour: Vec<Option<f32>>,
}

impl EpisodeBuffer {
    /// Append one step.
    pub fn push(&mut self, t: &Step<'_>) {
        self.obs.extend_from_slice(t.obs);
        self.actions.push(t.action as u8);
        self.rewards.push(t.reward);
        self.behaviour.push(t.behaviour_prob);
    }

    /// Steps `T` so far.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// No step yet.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// Forget the episode (keeping the storage).
    pub fn clear(&mut self) {
        self.obs.clear();
        self.actions.clear();
        self.rewards.clear();
        self.behaviour.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::AlgoId;

    fn cfg(algo: AlgoId, shared: bool) -> Config {
        let mut cfg = Config::defaults(algo);
        cfg.hidden = vec![8];
        cfg.shared_net = shared;
        cfg
    }

    /// The critic the enum names is the one that is built and saved.
    #[test]
    fn critic_layout_follows_the_agent_and_shared_net() {
        let obs = [0.3f32; 6];
        let mut none = PolicyCore::without_critic(&cfg(AlgoId::Reinforce, true), 6, 3).unwrap();
        assert!(matches!(none.critic, Critic::None));
        assert_eq!(none.behaviour_net().0.output_dim(), 3);
        assert_eq!(none.value(&obs), 0.0);
        let mut shared = PolicyCore::with_critic(&cfg(AlgoId::McA2c, true), 6, 3).unwrap();
        assert!(matches!(shared.critic, Critic::SharedHead));
        assert_eq!(shared.behaviour_net().0.output_dim(), 4);
        let v = shared.value(&obs);
        assert_eq!(v, shared.forward(&obs, 1).values()[0], "no dropout: train and eval values agree");
        let separate = PolicyCore::with_critic(&cfg(AlgoId::McA2c, false), 6, 3).unwrap();
        assert!(matches!(separate.critic, Critic::Separate(_)));
        let mut s = State::default();
        separate.save(&mut s);
        assert!(s.has("agent.ac.critic.params"));
        let mut s = State::default();
        shared.save(&mut s);
        assert!(!s.has("agent.ac.critic.params"));
    }

    /// The trust region (`pg_clip`): a step without a behaviour probability
    /// (one process) or with `ε = 0` keeps its advantage bit for bit; an
    /// actor's step loses it only where `π/μ` left `[1 − ε, 1 + ε]` in the
    /// advantage's direction.
    #[test]
    fn the_trust_region_clips_only_actor_steps_the_policy_moved_past() {
        let mut c = cfg(AlgoId::McA2c, false);
        assert_eq!(c.pg_clip, 0.2, "mc-a2c's default");
        let obs = [0.5f32, -0.2, 0.1, 0.9, -1.0, 0.3, 0.5, -0.2, 0.1, 0.9, -1.0, 0.3];
        let actions = [1u8, 1];
        let pi = {
            let mut core = PolicyCore::with_critic(&c, 6, 3).unwrap();
            let z = core.actor.eval(&obs[..6], 1)[..3].to_vec();
            let mut p = [0.0; 3];
            rlcore::nn::softmax(&z, core.tau, &mut p);
            p[1]
        };
        let advantages = [0.75f32, -1.25];
        let clipped = |c: &Config, mu: [Option<f32>; 2]| {
            let mut core = PolicyCore::with_critic(c, 6, 3).unwrap();
            let mut pass = core.forward(&obs, 2);
            let mut a = advantages;
            let n = pass.trust_region(&actions, &mu, &mut a);
            (n, a)
        };
        // One process: no behaviour probability, nothing clipped.
        assert_eq!(clipped(&c, [None, None]), (0, advantages));
        // π/μ = 1.5 > 1.2: clipped where A > 0 (step 0), kept where A < 0 (step 1).
        let mu = Some(pi / 1.5);
        assert_eq!(clipped(&c, [mu, mu]), (1, [0.0, -1.25]));
        // π/μ = 0.5 < 0.8: clipped where A < 0 only.
        let mu = (pi / 0.5).min(1.0);
        assert!(pi / mu < 0.8);
        assert_eq!(clipped(&c, [Some(mu), Some(mu)]), (1, [0.75, 0.0]));
        // Within [0.8, 1.2]: kept.
        let mu = Some(pi / 1.1);
        assert_eq!(clipped(&c, [mu, mu]), (0, advantages));
        // ε = 0: no trust region.
        c.pg_clip = 0.0;
        let mu = Some(pi / 1.5);
        assert_eq!(clipped(&c, [mu, mu]), (0, advantages));
    }

    /// A step with positive advantage makes the taken action more likely, and
    /// the critic moves towards its target.
    #[test]
    fn a_step_follows_the_advantage_and_the_value_target() {
        for shared in [false, true] {
            let mut core = PolicyCore::with_critic(&cfg(AlgoId::TdA2c, shared), 6, 3).unwrap();
            let obs = [0.5f32, -0.2, 0.1, 0.9, -1.0, 0.3];
            let prob = |core: &mut PolicyCore| {
                let z = core.actor.eval(&obs, 1)[..3].to_vec();
                let mut p = [0.0; 3];
                rlcore::nn::softmax(&z, core.tau, &mut p);
                p[1]
            };
            let (p0, v0) = (prob(&mut core), core.value(&obs));
            let y = v0 + 10.0;
            core.forward(&obs, 1).step(&[1], &[1.0], &[y]);
            assert!(prob(&mut core) > p0, "shared {shared}: π(a|s) did not grow");
            assert!((core.value(&obs) - y).abs() < (v0 - y).abs(), "shared {shared}: V(s) did not move to y");
            assert_eq!(core.stats().updates, 1);
        }
    }

    /// `critic_layers = 1` (the report's code): the critic goes through the
    /// first hidden layer only; the actor keeps both.
    #[test]
    fn the_critic_can_use_the_first_hidden_layers_only() {
        let mut c = cfg(AlgoId::McA2c, false);
        c.hidden = vec![8, 5];
        c.critic_layers = Some(1);
        let core = PolicyCore::with_critic(&c, 6, 3).unwrap();
        let Critic::Separate(critic) = &core.critic else { panic!("no critic network") };
        assert_eq!(critic.net.sizes(), &[6, 8, 1]);
        assert_eq!(core.actor.net.sizes(), &[6, 8, 5, 3]);
        c.critic_layers = None;
        let core = PolicyCore::with_critic(&c, 6, 3).unwrap();
        let Critic::Separate(critic) = &core.critic else { panic!("no critic network") };
        assert_eq!(critic.net.sizes(), &[6, 8, 5, 1]);
    }

    /// The critic's gradient at `V(s)` is `ℓ'(V − y)`: `2e` for MSE, Huber's
    /// clipped `e` (the report's `smooth_l1_loss`), whatever the loss key says.
    #[test]
    fn the_critic_descends_the_configured_loss() {
        for loss in [Loss::Mse, Loss::Huber] {
            let expect = |e: f32| if loss == Loss::Mse { 2.0 * e } else { e.clamp(-1.0, 1.0) };
            let mut c = cfg(AlgoId::TdA2c, false);
            c.loss = loss;
            let mut core = PolicyCore::with_critic(&c, 6, 3).unwrap();
            let obs = [0.2f32; 6];
            for dy in [0.25f32, 30.0] {
                let pass = core.forward(&obs, 1);
                let y = pass.values()[0] + dy;
                pass.step(&[0], &[0.0], &[y]);
                assert!(
                    (core.d_critic[0] - expect(-dy)).abs() < 1e-5,
                    "{loss:?}: {} for e = {}",
                    core.d_critic[0],
                    -dy
                );
            }
        }
    }

    /// With the full gradient the critic's pass is `[s; s']` and the gradient
    /// at `V(s')` is `−c · ℓ'(V(s) − y)`; the semi-gradient has none there.
    #[test]
    fn the_full_gradient_flows_through_the_next_value() {
        let mut core = PolicyCore::with_critic(&cfg(AlgoId::TdA2c, false), 6, 3).unwrap();
        let (obs, next) = ([0.1f32; 6], [0.7f32, -0.2, 0.4, 0.9, 1.5, -2.0]);
        let v_next = core.value(&next);
        let pass = core.forward_with_next(&obs, &next);
        assert_eq!(pass.next_value(), v_next, "no dropout: the pass's V(s') is V(s')");
        let y = -1.0 + 0.99 * pass.next_value();
        let v = pass.values()[0];
        pass.through_next(0.99).step(&[1], &[y - v], &[y]);
        assert_eq!(core.d_critic.len(), 2);
        assert_eq!(core.d_critic[0], 2.0 * (v - y));
        assert_eq!(core.d_critic[1], -0.99 * core.d_critic[0]);
        let pass = core.forward(&obs, 1);
        pass.step(&[1], &[0.0], &[0.0]);
        assert_eq!(core.d_critic.len(), 1, "the semi-gradient steps V(s) only");
    }
}
