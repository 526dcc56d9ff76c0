//! An action-value function `Q(s, ·)` as a network with one output per
//! action, fitted by regressing `Q(s, a)` on given targets (the semi-gradient
//! step: the target is a constant of the update), and [`ValueCore`], what
//! the three value-based agents share.
//!
//! # Dueling heads (Wang et al., 2016; `--dueling`)
//! The network's last layer has `1 + n` outputs, `V(s)` and `A(s, ·)`, and
//!
//! ```text
//! Q(s, a) = V(s) + A(s, a) − (1/n) Σ_a' A(s, a')
//! ∂L/∂V = Σ_a ∂L/∂Q(s, a)        ∂L/∂A(s, b) = ∂L/∂Q(s, b) − (1/n) Σ_a ∂L/∂Q(s, a)
//! ```
//!
//! `Q` is linear in the last hidden layer `h`, so the two heads fold into one
//! plain layer of `n` outputs, `W_Q[a] = W_V + W_A[a] − mean_a' W_A[a']` (and
//! the same for the biases). The agent acts on, saves and broadcasts that
//! folded network ([`QFunction::values`], [`ValueCore`]'s `behaviour_net`),
//! refolded after every update: actors and saved policies see an ordinary
//! Q-network and need nothing new.
//!
//! # Quantile heads (Dabney et al., 2018; `--quantiles N`, QR-DQN)
//! The last layer has `n · N` outputs, the quantiles `θ_i(s, a)` at
//! `a · N + i`, and `Q(s, a) = (1/N) Σ_i θ_i(s, a)`: linear in `h` again, so
//! the heads fold the same way, `W_Q[a] = mean_i W[a · N + i]`. The
//! quantile regression step itself is the agent's ([`QFunction::fit_quantiles`]
//! takes `∂L/∂θ` from `agents::dqn::quantile`).

use super::exploration::Exploration;
use super::model::Model;
use super::{AgentStats, Core, Rngs};
use crate::config::{Config, Loss};
use rlcore::nn::{Mlp, Mode, NnError, Workspace, argmax, huber, mse};
use rlcore::rng::Rng;
use rlcore::state::{State, StateError};

/// `Q(s, ·)` and the scratch its updates need.
pub struct QFunction {
    /// The network.
    pub model: Model,
    n_actions: usize,
    loss: Loss,
    q_sa: Vec<f32>,
    grad_sa: Vec<f32>,
    d_out: Vec<f32>,
    /// The folded plain network of a dueling or a quantile one (`None`: a
    /// plain network).
    folded: Option<Folded>,
    dueling: bool,
    /// N, quantiles per action (0: a plain or dueling Q-network).
    quantiles: usize,
    /// `Q` combined from a dueling network's outputs (scratch).
    q_all: Vec<f32>,
}

/// A dueling or quantile network folded into one plain Q-network.
struct Folded {
    net: Mlp,
    params: Vec<f32>,
    ws: Workspace,
}

impl QFunction {
    /// A Q-network for `obs_dim` observations and `n_actions` actions shaped
    /// by `cfg.hidden`.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize, init_rng: &mut Rng) -> Result<Self, NnError> {
        let quantiles = if cfg.dueling { 0 } else { cfg.quantiles };
        let outputs = if cfg.dueling {
            n_actions + 1
        } else if quantiles > 0 {
            n_actions * quantiles
        } else {
            n_actions
        };
        let model = Model::new(&cfg.layer_sizes(obs_dim, outputs), cfg, init_rng)?;
        let folded = if cfg.dueling || quantiles > 0 {
            let net =
                Mlp::new(&cfg.layer_sizes(obs_dim, n_actions), cfg.bias, cfg.dropout)?.with_activation(cfg.activation);
            Some(Folded { params: vec![0.0; net.n_params()], net, ws: Workspace::default() })
        } else {
            None
        };
        let mut q = QFunction {
            model,
            n_actions,
            loss: cfg.loss,
            q_sa: Vec::new(),
            grad_sa: Vec::new(),
            d_out: Vec::new(),
            folded,
            dueling: cfg.dueling,
            quantiles,
            q_all: Vec::new(),
        };
        q.refold();
        Ok(q)
    }

    /// `Q(s, ·)` for a batch of observations (`batch × n_actions`).
    pub fn values(&mut self, obs: &[f32], batch: usize) -> &[f32] {
        match &mut self.folded {
            None => self.model.eval(obs, batch),
            Some(f) => f.net.forward(&f.params, obs, batch, &mut f.ws, Mode::Eval),
        }
    }

    /// `Q(s, ·)` (`batch × n_actions`) of the network with parameters
    /// `params` (this network's, or a target copy of them), into `out`.
    pub fn values_with(&self, params: &[f32], obs: &[f32], batch: usize, ws: &mut Workspace, out: &mut Vec<f32>) {
        let y = self.model.net.forward(params, obs, batch, ws, Mode::Eval);
        out.resize(batch * self.n_actions, 0.0);
        if self.dueling {
            combine(y, self.n_actions, out);
        } else if self.quantiles > 0 {
            mean_quantiles(y, self.quantiles, out);
        } else {
            out.copy_from_slice(y);
        }
    }

    /// Whether the network has dueling heads.
    pub fn is_dueling(&self) -> bool {
        self.dueling
    }

    /// N, the quantiles per action of a quantile network (0: not one).
    pub fn quantiles(&self) -> usize {
        self.quantiles
    }

    /// The network's raw outputs for `params` (a quantile network's
    /// `batch × n × N` quantiles), in `ws`.
    pub fn outputs_with<'w>(&self, params: &[f32], obs: &[f32], batch: usize, ws: &'w mut Workspace) -> &'w [f32] {
        self.model.net.forward(params, obs, batch, ws, Mode::Eval)
    }

    /// The network actors and saved policies see: the plain one, or the
    /// dueling one folded.
    pub fn plain(&self) -> (&Mlp, &[f32]) {
        match &self.folded {
            None => (&self.model.net, &self.model.params),
            Some(f) => (&f.net, &f.params),
        }
    }

    /// Recompute the folded network from the dueling or quantile one (after
    /// an update, a re-initialisation or a load); nothing for a plain one.
    pub fn refold(&mut self) {
        let Some(f) = &mut self.folded else { return };
        let (net, params) = (&self.model.net, &self.model.params);
        let last = *net.layers().last().unwrap_or_else(|| unreachable!("an Mlp has a layer"));
        let folded = *f.net.layers().last().unwrap_or_else(|| unreachable!("an Mlp has a layer"));
        // Every layer before the heads is shared, at the same offsets.
        f.params[..last.weight].copy_from_slice(&params[..last.weight]);
        let n = self.n_actions;
        if self.quantiles > 0 {
            // W_Q[a] = mean_i W[a·N + i], and the same for the biases.
            let (big_n, fan_out) = (self.quantiles, last.fan_out);
            for i in 0..last.fan_in {
                let col = &params[last.weight + i * fan_out..last.weight + (i + 1) * fan_out];
                mean_quantiles(col, big_n, &mut f.params[folded.weight + i * n..folded.weight + (i + 1) * n]);
            }
            if let (Some(b), Some(fb)) = (last.bias, folded.bias) {
                mean_quantiles(&params[b..b + fan_out], big_n, &mut f.params[fb..fb + n]);
            }
            return;
        }
        let (fan_out, inv_n) = (last.fan_out, 1.0 / n as f32);
        for i in 0..last.fan_in {
            let col = &params[last.weight + i * fan_out..last.weight + (i + 1) * fan_out];
            let mean_a = col[1..].iter().sum::<f32>() * inv_n;
            for a in 0..n {
                f.params[folded.weight + i * n + a] = col[0] + col[1 + a] - mean_a;
            }
        }
        if let (Some(b), Some(fb)) = (last.bias, folded.bias) {
            let col = &params[b..b + fan_out];
            let mean_a = col[1..].iter().sum::<f32>() * inv_n;
            for a in 0..n {
                f.params[fb + a] = col[0] + col[1 + a] - mean_a;
            }
        }
    }

    /// Fresh weights (and their fold).
    pub fn reinitialise(&mut self, init_rng: &mut Rng) {
        self.model.reinitialise(init_rng);
        self.refold();
    }

    /// Restore the network saved under `key` (and refold it).
    ///
    /// # Errors
    /// As [`Model::load`].
    pub fn load(&mut self, s: &State, key: &str) -> Result<(), StateError> {
        self.model.load(s, key)?;
        self.refold();
        Ok(())
    }

    /// `∂L/∂output` of the last step (tests).
    #[cfg(test)]
    pub(crate) fn d_out(&self) -> &[f32] {
        &self.d_out
    }

    /// `Q(s_b, a_b)` of the last [`QFunction::fit`], before its step.
    pub fn fitted_q(&self) -> &[f32] {
        &self.q_sa
    }

    /// One gradient step on `loss(Q(s_b, a_b), y_b)` averaged over the batch;
    /// returns the loss.
    pub fn fit(&mut self, obs: &[f32], actions: &[u8], targets: &[f32], rng: &mut Rng) -> f32 {
        self.fit_weighted(obs, actions, targets, None, rng)
    }

    /// [`QFunction::fit`] on the loss `mean_b w_b · loss(Q(s_b, a_b), y_b)`
    /// when `weights` are given (prioritized replay's importance weights);
    /// returns the unweighted mean loss.
    pub fn fit_weighted(
        &mut self,
        obs: &[f32],
        actions: &[u8],
        targets: &[f32],
        weights: Option<&[f32]>,
        rng: &mut Rng,
    ) -> f32 {
        let batch = actions.len();
        let n = self.n_actions;
        let outputs = self.model.net.output_dim();
        self.q_sa.resize(batch, 0.0);
        self.grad_sa.resize(batch, 0.0);
        self.d_out.resize(batch * outputs, 0.0);
        let y = self.model.train(obs, batch, rng);
        let q = if self.dueling {
            self.q_all.resize(batch * n, 0.0);
            combine(y, n, &mut self.q_all);
            &self.q_all[..]
        } else {
            y
        };
        for (b, (&a, q_sa)) in actions.iter().zip(self.q_sa.iter_mut()).enumerate() {
            *q_sa = q[b * n + usize::from(a)];
        }
        let loss = match self.loss {
            Loss::Mse => mse(&self.q_sa, targets, &mut self.grad_sa),
            Loss::Huber => huber(&self.q_sa, targets, 1.0, &mut self.grad_sa),
        };
        if let Some(w) = weights {
            // d/dq of mean_b w_b l_b is w_b times the unweighted one.
            for (g, &w) in self.grad_sa.iter_mut().zip(w) {
                *g *= w;
            }
        }
        self.d_out.fill(0.0);
        if self.dueling {
            // Only Q(s, a_b) has gradient g: ∂L/∂V = g, ∂L/∂A(s, c) = g (1[c = a_b] − 1/n).
            let inv_n = 1.0 / n as f32;
            for (b, (&a, &g)) in actions.iter().zip(&self.grad_sa).enumerate() {
                let row = &mut self.d_out[b * outputs..(b + 1) * outputs];
                row[0] = g;
                for (c, d) in row[1..].iter_mut().enumerate() {
                    *d = if c == usize::from(a) { g - g * inv_n } else { -g * inv_n };
                }
            }
        } else {
            // Only the taken action's output receives gradient.
            for (b, (&a, &g)) in actions.iter().zip(&self.grad_sa).enumerate() {
                self.d_out[b * n + usize::from(a)] = g;
            }
        }
        self.model.step(&self.d_out);
        self.refold();
        loss
    }

    /// One gradient step of a quantile network on the quantiles
    /// `θ_i(s_b, a_b)` of the taken actions: `gradient(b, θ(s_b, a_b), ∂L/∂θ)`
    /// writes `∂L/∂θ_i` for row `b` given its N quantiles (the caller's loss,
    /// batch mean and weights included). Records `fitted_q` as the mean
    /// quantile `Q(s_b, a_b)` before the step.
    pub fn fit_quantiles(
        &mut self,
        obs: &[f32],
        actions: &[u8],
        rng: &mut Rng,
        mut gradient: impl FnMut(usize, &[f32], &mut [f32]),
    ) {
        let (batch, big_n, n) = (actions.len(), self.quantiles, self.n_actions);
        self.q_sa.resize(batch, 0.0);
        self.d_out.resize(batch * n * big_n, 0.0);
        self.d_out.fill(0.0);
        let y = self.model.train(obs, batch, rng);
        for (b, (&a, q_sa)) in actions.iter().zip(self.q_sa.iter_mut()).enumerate() {
            let at = (b * n + usize::from(a)) * big_n;
            let theta = &y[at..at + big_n];
            *q_sa = theta.iter().sum::<f32>() / big_n as f32;
            gradient(b, theta, &mut self.d_out[at..at + big_n]);
        }
        self.model.step(&self.d_out);
        self.refold();
    }
}

/// `Q(s, a) = (1/N) Σ_i θ_i(s, a)` from rows of `n × N` quantiles (`a · N + i`)
/// into `q` (`n` per row).
pub fn mean_quantiles(y: &[f32], big_n: usize, q: &mut [f32]) {
    let inv = 1.0 / big_n as f32;
    for (qa, theta) in q.iter_mut().zip(y.chunks_exact(big_n)) {
        *qa = theta.iter().sum::<f32>() * inv;
    }
}

/// `Q = V + A − mean A` from a dueling network's `batch × (1 + n)` outputs
/// (`V` first) into `q` (`batch × n`).
pub fn combine(y: &[f32], n: usize, q: &mut [f32]) {
    for (row, qs) in y.chunks_exact(n + 1).zip(q.chunks_exact_mut(n)) {
        let mean_a = row[1..].iter().sum::<f32>() / n as f32;
        for (qa, &a) in qs.iter_mut().zip(&row[1..]) {
            *qa = row[0] + a - mean_a;
        }
    }
}

/// The parts of Q-learning, SARSA and DQN that are the same: a Q-network, a
/// behaviour policy over its values, the random number generators, γ and the
/// α decay.
pub struct ValueCore {
    /// `Q(s, ·; θ)`.
    pub q: QFunction,
    /// ε-greedy or softmax over `Q(s, ·)`.
    pub explore: Exploration,
    /// The agent's random number generators.
    pub(crate) rngs: Rngs,
    /// Discount factor γ.
    pub gamma: f32,
    lr_decay: f32,
}

impl ValueCore {
    /// A fresh Q-network shaped by `cfg` and its policy.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        let mut rngs = Rngs::new(cfg.seed);
        let q = QFunction::new(cfg, obs_dim, n_actions, &mut rngs.init)?;
        Ok(ValueCore { q, explore: Exploration::new(cfg, n_actions), rngs, gamma: cfg.gamma, lr_decay: cfg.lr_decay })
    }

    /// `max_a Q(s', a)` (0 for a terminal `s'`, whose value is never used).
    pub fn max_next(&mut self, next_obs: &[f32], terminated: bool) -> f32 {
        if terminated {
            return 0.0;
        }
        self.q.values(next_obs, 1).iter().fold(f32::NEG_INFINITY, |m, &v| m.max(v))
    }

    /// One semi-gradient step towards `y` for the pair `(s, a)`.
    pub fn fit_one(&mut self, obs: &[f32], action: usize, y: f32) {
        self.q.fit(obs, &[action as u8], &[y], &mut self.rngs.act);
        self.adapt_exploration(&[y]);
    }

    /// After a [`QFunction::fit`] towards `targets`: VDBE's ε update from the
    /// value difference `α · mean_b |y_b − Q(s_b, a_b)|` (nothing without VDBE).
    pub fn adapt_exploration(&mut self, targets: &[f32]) {
        if !self.explore.adapts() {
            return;
        }
        let q = self.q.fitted_q();
        let td = q.iter().zip(targets).map(|(q, y)| (y - q).abs()).sum::<f32>() / q.len().max(1) as f32;
        self.explore.observe_value_difference(self.q.model.lr() * td);
    }
}

impl Core for ValueCore {
    /// The behaviour policy's action over `Q(s, ·)`.
    fn act(&mut self, obs: &[f32]) -> usize {
        let q = self.q.values(obs, 1);
        self.explore.select(q, &mut self.rngs.act)
    }

    /// `argmax_a Q(s, a)`.
    fn greedy(&mut self, obs: &[f32]) -> usize {
        argmax(self.q.values(obs, 1))
    }

    /// Advance ε's (or τ's) and α's schedules.
    fn end_episode(&mut self, episode: usize) {
        self.explore.end_episode(episode);
        self.q.model.decay_lr(self.lr_decay);
    }

    fn reinitialise(&mut self) {
        self.q.reinitialise(&mut self.rngs.init);
    }

    fn stats(&self) -> AgentStats {
        AgentStats {
            updates: self.q.model.updates(),
            epsilon: self.explore.epsilon(),
            lr: self.q.model.lr(),
            tau: self.explore.tau(),
        }
    }

    /// The Q-network and its parameters (a dueling one folded into a plain one).
    fn behaviour_net(&self) -> (&Mlp, &[f32]) {
        self.q.plain()
    }

    /// `agent.q`, `agent.explore` and `agent.rng`.
    fn save(&self, s: &mut State) {
        self.q.model.save(s, "agent.q");
        self.explore.save(s, "agent.explore");
        self.rngs.save(s, "agent.rng");
    }

    fn load(&mut self, s: &State) -> Result<(), StateError> {
        self.q.load(s, "agent.q")?;
        self.explore.load(s, "agent.explore")?;
        self.rngs.load(s, "agent.rng")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::AlgoId;

    fn dueling_q(bias: bool) -> (QFunction, Rng) {
        let mut cfg = Config::tuned(AlgoId::Dqn);
        (cfg.hidden, cfg.bias, cfg.dueling, cfg.loss) = (vec![5, 4], bias, true, Loss::Mse);
        let mut rng = rlcore::rng::seeded(7);
        let q = QFunction::new(&cfg, 3, 3, &mut rng).unwrap();
        (q, rng)
    }

    #[test]
    fn dueling_combines_v_plus_a_minus_mean_a_by_hand() {
        // V = 2; A = 1, 4, −2 (mean 1): Q = 2, 5, −1. Then V = −1, A = 0, 0, 3 (mean 1): Q = −2, −2, 1.
        let y = [2.0, 1.0, 4.0, -2.0, -1.0, 0.0, 0.0, 3.0];
        let mut q = [0.0; 6];
        combine(&y, 3, &mut q);
        assert_eq!(q, [2.0, 5.0, -1.0, -2.0, -2.0, 1.0]);
    }

    #[test]
    fn the_folded_plain_network_gives_the_dueling_q_and_follows_every_update() {
        for bias in [false, true] {
            let (mut q, mut rng) = dueling_q(bias);
            assert!(q.is_dueling());
            let obs = [0.3, -1.2, 0.8, 1.5, 0.1, -0.4];
            for round in 0..3 {
                let (mut ws, mut combined) = (Workspace::default(), Vec::new());
                q.values_with(&q.model.params.clone(), &obs, 2, &mut ws, &mut combined);
                let (net, _) = q.plain();
                assert_eq!((net.output_dim(), q.model.net.output_dim()), (3, 4), "actors see n outputs");
                let folded = q.values(&obs, 2).to_vec();
                for (a, b) in folded.iter().zip(&combined) {
                    assert!((a - b).abs() < 1e-5, "bias {bias} round {round}: {folded:?} vs {combined:?}");
                }
                q.fit(&obs, &[0, 2], &[1.0, -3.0], &mut rng);
            }
        }
    }

    #[test]
    fn the_dueling_gradient_matches_finite_differences_of_the_heads() {
        let (mut q, mut rng) = dueling_q(true);
        let obs = [0.5, -0.7, 1.1];
        let (action, target) = (1u8, 2.5f32);
        let y: Vec<f32> = q.model.eval(&obs, 1).to_vec();
        let loss_of = |y: &[f32]| {
            let mut qs = [0.0; 3];
            combine(y, 3, &mut qs);
            let d = qs[usize::from(action)] - target;
            d * d
        };
        q.fit(&obs, &[action], &[target], &mut rng);
        let h = 1e-3;
        for k in 0..4 {
            let (mut up, mut down) = (y.clone(), y.clone());
            up[k] += h;
            down[k] -= h;
            let numeric = (loss_of(&up) - loss_of(&down)) / (2.0 * h);
            assert!((q.d_out[k] - numeric).abs() < 1e-2, "output {k}: {} vs {numeric}", q.d_out[k]);
        }
        // By hand: g = 2(Q − y) on V, g(1 − 1/3) on A(a), −g/3 on the others.
        let g = q.d_out[0];
        assert!(g.abs() > 1e-3);
        assert!((q.d_out[2] - g * 2.0 / 3.0).abs() < 1e-6 && (q.d_out[1] + g / 3.0).abs() < 1e-6);
        assert!((q.d_out[1..].iter().sum::<f32>()).abs() < 1e-6, "A's gradient sums to 0");
    }

    #[test]
    fn the_current_tau_and_vdbe_epsilon_are_what_the_agent_reports_for_its_actors() {
        let cfg = Config {
            policy: rlcore::policy::PolicyKind::Softmax,
            tau: 2.0,
            tau_decay: 0.5,
            ..Config::defaults(AlgoId::Sarsa)
        };
        let mut core = ValueCore::new(&cfg, 6, 3).unwrap();
        assert_eq!((core.stats().tau, core.stats().epsilon), (Some(2.0), None));
        core.end_episode(1);
        assert_eq!(core.stats().tau, Some(1.0), "the broadcast τ is the decayed one");
        // VDBE: one step with target y moves ε by δ·f(α·|y − Q(s, a)|) + (1 − δ)·ε, by hand.
        let cfg = Config { vdbe_sigma: Some(1e-3), ..Config::defaults(AlgoId::Q) };
        let mut core = ValueCore::new(&cfg, 6, 3).unwrap();
        let obs = [1.0, 0.0, 1.0, 0.0, 0.1, -0.2];
        let (lr, y) = (core.q.model.lr(), -5.0f32);
        core.fit_one(&obs, 1, y);
        let td = y - core.q.fitted_q()[0];
        let e = (-(lr * td).abs() / 1e-3).exp();
        let expect = (1.0 - e) / (1.0 + e) / 3.0 + 0.3 * 2.0 / 3.0;
        assert!(td.abs() > 1.0);
        assert!((core.stats().epsilon.unwrap() - expect).abs() < 1e-6, "{:?} vs {expect}", core.stats().epsilon);
        assert_eq!(core.stats().tau, None);
    }

    #[test]
    fn importance_weights_scale_each_gradient() {
        let mut cfg = Config::tuned(AlgoId::Dqn);
        (cfg.hidden, cfg.loss) = (vec![4], Loss::Huber);
        let mut rng = rlcore::rng::seeded(2);
        let mut q = QFunction::new(&cfg, 2, 2, &mut rng).unwrap();
        let obs = [0.2, 0.4, -0.3, 0.9];
        let mut probe = QFunction::new(&cfg, 2, 2, &mut rlcore::rng::seeded(2)).unwrap();
        probe.fit(&obs, &[0, 1], &[5.0, 0.1], &mut rlcore::rng::seeded(0));
        let unweighted = probe.d_out.clone();
        q.fit_weighted(&obs, &[0, 1], &[5.0, 0.1], Some(&[0.5, 0.25]), &mut rng);
        assert!((q.d_out[0] - 0.5 * unweighted[0]).abs() < 1e-7 && (q.d_out[3] - 0.25 * unweighted[3]).abs() < 1e-7);
        assert_eq!((q.d_out[1], q.d_out[2]), (0.0, 0.0));
    }
}
