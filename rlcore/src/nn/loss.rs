//! Losses: regression losses over a vector of predictions, each returning the
//! mean loss and writing `∂loss/∂prediction` (PyTorch's `reduction="mean"`),
//! and the policy-gradient loss of one softmax policy output.

/// Mean squared error `mean((p − t)²)`; `grad[i] = 2 (p_i − t_i) / n`.
pub fn mse(pred: &[f32], target: &[f32], grad: &mut [f32]) -> f32 {
    let n = pred.len() as f32;
    let mut loss = 0.0;
    for ((g, &p), &t) in grad.iter_mut().zip(pred).zip(target) {
        let d = p - t;
        loss += d * d;
        *g = 2.0 * d / n;
    }
    loss / n
}

/// Huber loss with threshold `delta` (PyTorch's `HuberLoss`): `½d²` for
/// `|d| ≤ δ`, else `δ(|d| − ½δ)`, averaged.
pub fn huber(pred: &[f32], target: &[f32], delta: f32, grad: &mut [f32]) -> f32 {
    let n = pred.len() as f32;
    let mut loss = 0.0;
    for ((g, &p), &t) in grad.iter_mut().zip(pred).zip(target) {
        let d = p - t;
        if d.abs() <= delta {
            loss += 0.5 * d * d;
            *g = d / n;
        } else {
            loss += delta * (d.abs() - 0.5 * delta);
            *g = delta * d.signum() / n;
        }
    }
    loss / n
}

/// The policy-gradient loss of one step, `−A · log π(a)` with
/// `π = softmax(logits / τ)` and the advantage `A` held constant; writes
/// `∂loss/∂logits = −A (1[j = a] − π_j) / τ` into `grad` (scaled by `scale`,
/// e.g. `1/B` for a batch mean) and returns the unscaled loss. `probs` is
/// scratch of the same length (it holds `π` afterwards).
pub fn policy_gradient(
    logits: &[f32],
    action: usize,
    advantage: f32,
    tau: f32,
    scale: f32,
    probs: &mut [f32],
    grad: &mut [f32],
) -> f32 {
    super::softmax(logits, tau, probs);
    for (j, (g, &p)) in grad.iter_mut().zip(probs.iter()).enumerate() {
        let indicator = if j == action { 1.0 } else { 0.0 };
        *g = -advantage * (indicator - p) / tau * scale;
    }
    -advantage * probs[action].max(f32::MIN_POSITIVE).ln()
}
