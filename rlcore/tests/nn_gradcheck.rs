//! Backpropagation checked against central finite differences, for every
//! layer kind (linear with and without bias, ReLU, tanh, dropout in training
//! mode) and both losses.

use rand::Rng as _;
use rlcore::nn::{Activation, Init, Mlp, Mode, Workspace, huber, mse, policy_gradient};
use rlcore::rng::{Rng, seeded};

/// `L = Σ c_i · y_i` over the outputs, computed in f64.
fn loss(net: &Mlp, params: &[f32], x: &[f32], batch: usize, c: &[f32], mask_rng: &Rng) -> f64 {
    let mut ws = Workspace::default();
    let mut rng = mask_rng.clone();
    let y = net.forward(params, x, batch, &mut ws, Mode::Train(&mut rng));
    y.iter().zip(c).map(|(&y, &c)| f64::from(y) * f64::from(c)).sum()
}

fn check(sizes: &[usize], bias: bool, dropout: f32, batch: usize, seed: u64) {
    check_with(Activation::Relu, sizes, bias, dropout, batch, seed);
}

fn check_with(activation: Activation, sizes: &[usize], bias: bool, dropout: f32, batch: usize, seed: u64) {
    let net = Mlp::new(sizes, bias, dropout).unwrap().with_activation(activation);
    let mut rng = seeded(seed);
    let mut params = vec![0.0f32; net.n_params()];
    net.init_params(&mut params, Init::XavierNormal, &mut rng);
    if bias {
        for l in net.layers() {
            let b = l.bias.unwrap();
            for p in &mut params[b..b + l.fan_out] {
                *p = rng.random_range(-0.5..0.5);
            }
        }
    }
    let x: Vec<f32> = (0..sizes[0] * batch).map(|_| rng.random_range(-1.0..1.0)).collect();
    let c: Vec<f32> = (0..net.output_dim() * batch).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mask_rng = seeded(seed + 1000);

    let mut ws = Workspace::default();
    let mut r = mask_rng.clone();
    net.forward(&params, &x, batch, &mut ws, Mode::Train(&mut r));
    let mut grads = vec![f32::NAN; net.n_params()];
    net.backward(&params, &mut ws, &c, &mut grads);

    let eps = 1e-3f32;
    for i in 0..net.n_params() {
        let mut p = params.clone();
        p[i] = params[i] + eps;
        let up = loss(&net, &p, &x, batch, &c, &mask_rng);
        p[i] = params[i] - eps;
        let down = loss(&net, &p, &x, batch, &c, &mask_rng);
        let numeric = (up - down) / (2.0 * f64::from(eps));
        let analytic = f64::from(grads[i]);
        let err = (numeric - analytic).abs() / numeric.abs().max(analytic.abs()).max(1.0);
        assert!(
            err < 2e-3,
            "{activation:?} sizes {sizes:?} bias {bias} dropout {dropout}: param {i}: analytic {analytic} numeric {numeric}"
        );
    }
}

#[test]
fn linear_without_bias() {
    check(&[4, 3], false, 0.0, 5, 1);
}

#[test]
fn linear_with_bias() {
    check(&[4, 3], true, 0.0, 5, 2);
}

#[test]
fn relu_hidden_layers_with_bias_and_without() {
    check(&[6, 8, 7, 3], true, 0.0, 4, 3);
    check(&[6, 8, 7, 3], false, 0.0, 1, 4);
}

#[test]
fn dropout_in_training_mode() {
    check(&[5, 9, 9, 2], true, 0.4, 6, 5);
}

#[test]
fn tanh_hidden_layers_with_dropout_and_without() {
    check_with(Activation::Tanh, &[6, 8, 7, 3], true, 0.0, 4, 7);
    check_with(Activation::Tanh, &[6, 8, 7, 3], false, 0.0, 1, 8);
    check_with(Activation::Tanh, &[5, 9, 9, 2], true, 0.4, 6, 9);
}

#[test]
fn wide_layers_take_the_tiled_kernel_paths() {
    // Widths past one 16-column tile and 8-lane dot chunk, plus remainders.
    check(&[7, 20, 35], true, 0.0, 9, 6);
}

fn check_loss(f: impl Fn(&[f32], &[f32], &mut [f32]) -> f32) {
    let pred = [0.3f32, -2.0, 1.5, 0.0, 4.0];
    let target = [0.1f32, 0.5, 1.4, -3.0, 4.2];
    let mut grad = [0.0f32; 5];
    f(&pred, &target, &mut grad);
    let mut scratch = [0.0f32; 5];
    let eps = 1e-3;
    for i in 0..pred.len() {
        let mut p = pred;
        p[i] += eps;
        let up = f64::from(f(&p, &target, &mut scratch));
        p[i] -= 2.0 * eps;
        let down = f64::from(f(&p, &target, &mut scratch));
        let numeric = (up - down) / (2.0 * f64::from(eps));
        assert!((numeric - f64::from(grad[i])).abs() < 1e-3, "{i}: {numeric} vs {}", grad[i]);
    }
}

#[test]
fn mse_gradient() {
    check_loss(mse);
    let mut g = [0.0; 2];
    assert!((mse(&[1.0, 3.0], &[0.0, 1.0], &mut g) - 2.5).abs() < 1e-6);
}

#[test]
fn huber_gradient_on_both_branches() {
    check_loss(|p, t, g| huber(p, t, 1.0, g));
    let mut g = [0.0; 2];
    // |d| = 0.5 → 0.125; |d| = 3 → 2.5; mean 1.3125.
    assert!((huber(&[0.5, 3.0], &[0.0, 0.0], 1.0, &mut g) - 1.3125).abs() < 1e-6);
    assert_eq!(g, [0.25, 0.5]);
}

#[test]
fn policy_gradient_loss_gradient() {
    let logits = [0.3f32, -1.2, 2.0];
    let mut probs = [0.0f32; 3];
    for &(action, advantage, tau) in &[(0usize, 1.5f32, 1.0f32), (2, -0.7, 0.5), (1, 3.0, 2.0)] {
        let mut grad = [0.0f32; 3];
        policy_gradient(&logits, action, advantage, tau, 1.0, &mut probs, &mut grad);
        let mut scratch = [0.0f32; 3];
        let eps = 1e-3;
        for i in 0..3 {
            let mut z = logits;
            z[i] += eps;
            let up = f64::from(policy_gradient(&z, action, advantage, tau, 1.0, &mut probs, &mut scratch));
            z[i] -= 2.0 * eps;
            let down = f64::from(policy_gradient(&z, action, advantage, tau, 1.0, &mut probs, &mut scratch));
            let numeric = (up - down) / (2.0 * f64::from(eps));
            assert!((numeric - f64::from(grad[i])).abs() < 1e-3, "a={action} τ={tau} z{i}: {numeric} vs {}", grad[i]);
        }
    }
}
