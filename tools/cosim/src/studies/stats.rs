//! The report's statistics: bootstrap confidence intervals of means, Wilson intervals of shares
//! and the exact sign test of paired comparisons.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The arithmetic mean (NaN for no values).
pub fn mean(values: &[f64]) -> f64 {
    if values.is_empty() {
        f64::NAN
    } else {
        values.iter().sum::<f64>() / values.len() as f64
    }
}

/// The 95 % percentile-bootstrap confidence interval of the mean of `values`: `resamples`
/// resamples with replacement drawn by a generator seeded with `seed`, and the 2.5 % and 97.5 %
/// quantiles of their means (B. Efron, R. Tibshirani, *An Introduction to the Bootstrap*, 1993,
/// ch. 13). NaN for no values.
pub fn bootstrap_mean_ci(values: &[f64], resamples: usize, seed: u64) -> (f64, f64) {
    let n = values.len();
    if n == 0 || resamples == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut means: Vec<f64> = (0..resamples)
        .map(|_| (0..n).map(|_| values[rng.gen_range(0..n)]).sum::<f64>() / n as f64)
        .collect();
    means.sort_by(f64::total_cmp);
    let at = |q: f64| means[((q * resamples as f64).floor() as usize).min(resamples - 1)];
    (at(0.025), at(0.975))
}

/// The median (the mean of the two middle values for an even count, as NumPy's; NaN for no
/// values).
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => v[n / 2],
        _ => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// The 95 % percentile-bootstrap confidence interval of the median of `values`, resampled as
/// [`bootstrap_mean_ci`] resamples. NaN for no values.
pub fn bootstrap_median_ci(values: &[f64], resamples: usize, seed: u64) -> (f64, f64) {
    let n = values.len();
    if n == 0 || resamples == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut resample = vec![0.0; n];
    let mut medians: Vec<f64> = (0..resamples)
        .map(|_| {
            for x in resample.iter_mut() {
                *x = values[rng.gen_range(0..n)];
            }
            median(&resample)
        })
        .collect();
    medians.sort_by(f64::total_cmp);
    let at = |q: f64| medians[((q * resamples as f64).floor() as usize).min(resamples - 1)];
    (at(0.025), at(0.975))
}

/// The 95 % Wilson score interval of a share of `k` successes in `n` trials (E. B. Wilson,
/// *Probable inference, the law of succession, and statistical inference*, JASA 1927). NaN for
/// no trials.
pub fn wilson(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let z = 1.959_963_984_540_054;
    let (nf, p) = (n as f64, k as f64 / n as f64);
    let centre = (p + z * z / (2.0 * nf)) / (1.0 + z * z / nf);
    let half = z / (1.0 + z * z / nf) * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// The two-sided p-value of the exact sign test for `wins` against `losses` (ties left out):
/// `min(1, 2 P(X <= min(wins, losses)))` for `X ~ Binomial(wins + losses, 1/2)`. 1 for no
/// untied pairs.
pub fn sign_test(wins: usize, losses: usize) -> f64 {
    let n = wins + losses;
    if n == 0 {
        return 1.0;
    }
    let k = wins.min(losses);
    // ln C(n, j) - n ln 2, summed in log space (0.5^n underflows beyond n = 1074).
    let ln2 = std::f64::consts::LN_2;
    let mut ln_choose = 0.0;
    let mut tail = 0.0;
    for j in 0..=k {
        if j > 0 {
            ln_choose += ((n - j + 1) as f64).ln() - (j as f64).ln();
        }
        tail += (ln_choose - n as f64 * ln2).exp();
    }
    (2.0 * tail).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_the_published_formula_values() {
        // 85 of 100: 0.767164 .. 0.906940 (the score interval evaluated separately in Python).
        let (lo, hi) = wilson(85, 100);
        assert!(
            (lo - 0.767_164).abs() < 1e-6 && (hi - 0.906_940).abs() < 1e-6,
            "{lo} {hi}"
        );
        // All successes: the upper end is 1, the lower end n / (n + z^2).
        let (lo, hi) = wilson(20, 20);
        assert_eq!(hi, 1.0);
        assert!(
            (lo - 20.0 / (20.0 + 1.959_964f64.powi(2))).abs() < 1e-6,
            "{lo}"
        );
    }

    #[test]
    fn the_sign_test_is_the_binomial_tail() {
        assert!((sign_test(10, 0) - 2.0 / 1024.0).abs() < 1e-15);
        assert!((sign_test(2, 8) - 2.0 * 56.0 / 1024.0).abs() < 1e-15);
        assert_eq!(sign_test(5, 5), 1.0);
        // Large n stays finite: 600 of 1000 has p about 2.7e-10.
        let p = sign_test(600, 400);
        assert!(p > 1e-10 && p < 1e-9, "{p}");
    }

    #[test]
    fn the_bootstrap_interval_has_the_normal_width_for_a_large_sample() {
        // Uniform [0, 1): sd 1/sqrt(12); the 95 % interval of the mean of 2000 is about
        // +-1.96 sd / sqrt(n).
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let values: Vec<f64> = (0..2000).map(|_| rng.gen::<f64>()).collect();
        let (lo, hi) = bootstrap_mean_ci(&values, 2000, 11);
        let m = mean(&values);
        let expected = 2.0 * 1.96 / 12f64.sqrt() / 2000f64.sqrt();
        assert!(lo < m && m < hi);
        assert!(
            ((hi - lo) / expected - 1.0).abs() < 0.1,
            "{} vs {expected}",
            hi - lo
        );
    }

    #[test]
    fn the_median_interval_has_the_asymptotic_width() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&[]).is_nan());
        // Standard normal: the median's sd is sqrt(pi / 2) / sqrt(n) (1 / (2 f(0) sqrt(n))).
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let values: Vec<f64> = (0..2001)
            .map(|_| rng.sample::<f64, _>(rand_distr::StandardNormal))
            .collect();
        let (lo, hi) = bootstrap_median_ci(&values, 2000, 11);
        let m = median(&values);
        let expected = 2.0 * 1.96 * (std::f64::consts::PI / 2.0).sqrt() / 2001f64.sqrt();
        assert!(lo < m && m < hi);
        assert!(
            ((hi - lo) / expected - 1.0).abs() < 0.2,
            "{} vs {expected}",
            hi - lo
        );
    }
}
