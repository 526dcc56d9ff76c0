//! The one random-number generator every seeded component uses, and how seeds
//! are derived from a run's seed.
//!
//! `rand`'s `StdRng` may change its algorithm between releases, which would
//! silently change every result; [`Rng`] is ChaCha8, whose stream is fixed by
//! its specification. Each component (environment `i`, weight init, action
//! selection, replay sampling, ...) gets its own stream from [`derive_seed`],
//! so adding a random draw in one component does not shift the others.
//!
//! ```
//! use rlcore::rng::{derive_seed, seeded};
//! use rand::Rng as _;
//! let mut a = seeded(derive_seed(1, "env", 0));
//! let mut b = seeded(derive_seed(1, "env", 0));
//! assert_eq!(a.random::<u64>(), b.random::<u64>());
//! ```

use rand::{Rng as _, SeedableRng};

/// The project's random-number generator: ChaCha with 8 rounds.
pub type Rng = rand_chacha::ChaCha8Rng;

/// A generator seeded with `seed`.
pub fn seeded(seed: u64) -> Rng {
    Rng::seed_from_u64(seed)
}

/// The seed of stream `index` of component `purpose` in a run seeded with
/// `run_seed` (SplitMix64 over an FNV-1a hash of the purpose).
pub fn derive_seed(run_seed: u64, purpose: &str, index: u64) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in purpose.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    splitmix64(splitmix64(run_seed ^ h).wrapping_add(index))
}

fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A standard normal sample (Box–Muller; one of the pair is discarded so the
/// stream position does not depend on call history).
pub fn standard_normal(rng: &mut Rng) -> f64 {
    // u1 in (0, 1] so ln(u1) is finite.
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_streams_differ_by_purpose_and_index() {
        let s = derive_seed(7, "env", 0);
        assert_ne!(s, derive_seed(7, "env", 1));
        assert_ne!(s, derive_seed(7, "init", 0));
        assert_ne!(s, derive_seed(8, "env", 0));
        assert_eq!(s, derive_seed(7, "env", 0));
    }

    #[test]
    fn standard_normal_has_unit_moments() {
        let mut rng = seeded(3);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| standard_normal(&mut rng)).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "var {var}");
    }
}
