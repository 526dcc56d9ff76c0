//! Summary statistics of a sample, the one definition every report uses.

/// Mean and population standard deviation of `xs` (NaN for an empty
/// sample): what the report plots as mean ± std over runs, and what
/// `launcher eval` prints over episodes.
///
/// ```
/// assert_eq!(rlcore::stats::mean_std(&[1.0, 3.0]), (2.0, 1.0));
/// ```
pub fn mean_std(xs: &[f64]) -> (f64, f64) {
    if xs.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    (mean, (xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_sample_has_no_mean() {
        assert!(mean_std(&[]).0.is_nan());
        assert_eq!(mean_std(&[-5.0]), (-5.0, 0.0));
    }
}
