//! Inverted dropout: in training, each unit is zeroed with probability `p` and
//! the survivors are scaled by `1/(1-p)`, so evaluation needs no rescaling.

use crate::rng::Rng;
use rand::Rng as _;

/// Draw a mask for `x` (`0` or `1/(1-p)` per unit) and apply it in place.
pub(crate) fn forward_train(p: f32, x: &mut [f32], mask: &mut [f32], rng: &mut Rng) {
    let keep = 1.0 / (1.0 - p);
    for (v, m) in x.iter_mut().zip(mask.iter_mut()) {
        *m = if rng.random::<f32>() < p { 0.0 } else { keep };
        *v *= *m;
    }
}

/// `dy ← dy · mask`.
pub(crate) fn backward(mask: &[f32], dy: &mut [f32]) {
    for (d, m) in dy.iter_mut().zip(mask) {
        *d *= m;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drops_the_expected_fraction_and_keeps_the_mean() {
        let mut rng = crate::rng::seeded(5);
        let n = 100_000;
        let mut x = vec![1.0f32; n];
        let mut mask = vec![0.0f32; n];
        forward_train(0.4, &mut x, &mut mask, &mut rng);
        let dropped = x.iter().filter(|&&v| v == 0.0).count() as f64 / n as f64;
        let mean = x.iter().map(|&v| v as f64).sum::<f64>() / n as f64;
        assert!((dropped - 0.4).abs() < 0.01, "dropped {dropped}");
        assert!((mean - 1.0).abs() < 0.02, "mean {mean}");
        let mut dy = vec![2.0f32; n];
        backward(&mask, &mut dy);
        assert!(dy.iter().zip(&x).all(|(d, v)| (d - 2.0 * v).abs() < 1e-6));
    }
}
