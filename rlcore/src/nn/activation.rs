//! Activation functions: ReLU (in place, with its backward pass), softmax with a
//! temperature, log-softmax and argmax over one vector of action values.

/// `x ← max(x, 0)` in place.
pub fn relu_forward(x: &mut [f32]) {
    for v in x {
        *v = v.max(0.0);
    }
}

/// `dy ← dy · 1[y > 0]`, given the ReLU's output `y`.
///
/// Written as a select with an unconditional store, so that it vectorises (a
/// conditional store compiled to a branch per element: a fifth of a small
/// DQN update's time).
pub fn relu_backward(y: &[f32], dy: &mut [f32]) {
    for (d, &v) in dy.iter_mut().zip(y) {
        *d = if v <= 0.0 { 0.0 } else { *d };
    }
}

/// `out = softmax(logits / tau)`, computed stably (max subtracted first).
pub fn softmax(logits: &[f32], tau: f32, out: &mut [f32]) {
    let max = logits.iter().fold(f32::NEG_INFINITY, |m, &v| m.max(v));
    let mut sum = 0.0;
    for (o, &l) in out.iter_mut().zip(logits) {
        *o = ((l - max) / tau).exp();
        sum += *o;
    }
    for o in out.iter_mut() {
        *o /= sum;
    }
}

/// `out = log softmax(logits / tau)`, computed stably.
pub fn log_softmax(logits: &[f32], tau: f32, out: &mut [f32]) {
    let max = logits.iter().fold(f32::NEG_INFINITY, |m, &v| m.max(v));
    let lse = logits.iter().map(|&l| ((l - max) / tau).exp()).sum::<f32>().ln();
    for (o, &l) in out.iter_mut().zip(logits) {
        *o = (l - max) / tau - lse;
    }
}

/// Index of the largest value (the first one on ties, as `torch.argmax`).
pub fn argmax(values: &[f32]) -> usize {
    let mut best = 0;
    for (i, &v) in values.iter().enumerate().skip(1) {
        if v > values[best] {
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn softmax_is_a_distribution_and_log_softmax_matches() {
        let logits = [1.0, 2.0, -3.0];
        let (mut p, mut lp) = ([0.0; 3], [0.0; 3]);
        softmax(&logits, 0.5, &mut p);
        log_softmax(&logits, 0.5, &mut lp);
        assert!((p.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        for (a, b) in p.iter().zip(&lp) {
            assert!((a.ln() - b).abs() < 1e-5);
        }
        // Large logits do not overflow.
        softmax(&[1000.0, 0.0, 0.0], 1.0, &mut p);
        assert!((p[0] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn argmax_takes_first_of_ties() {
        assert_eq!(argmax(&[1.0, 3.0, 3.0]), 1);
        assert_eq!(argmax(&[-1.0]), 0);
    }
}
