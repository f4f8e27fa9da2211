//! Proportions and their 95% Wilson score intervals.

/// z for a two-sided 95% interval.
pub const Z95: f64 = 1.959963984540054;

/// The Wilson score interval for `k` successes in `n` trials at normal quantile `z`:
/// `(p + z²/2n ± z·sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n)`. `(0, 1)` when `n == 0`.
pub fn wilson(k: u64, n: u64, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let z2 = z * z;
    let denom = 1.0 + z2 / n;
    let centre = p + z2 / (2.0 * n);
    let half = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    (
        ((centre - half) / denom).max(0.0),
        ((centre + half) / denom).min(1.0),
    )
}

/// `k/n` as a percentage (0 when `n == 0`).
pub fn percent(k: u64, n: u64) -> f64 {
    if n == 0 {
        0.0
    } else {
        100.0 * k as f64 / n as f64
    }
}

/// "63.2% [52.1, 73.1]": the rate with its 95% Wilson interval, in percent.
pub fn rate_with_interval(k: u64, n: u64) -> String {
    if n == 0 {
        return "-".into();
    }
    let (lo, hi) = wilson(k, n, Z95);
    format!(
        "{:.1}% [{:.1}, {:.1}]",
        percent(k, n),
        100.0 * lo,
        100.0 * hi
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 5e-5
    }

    #[test]
    fn wilson_matches_hand_computed_values() {
        // 6/21: z² = 3.841459, z²/n = 0.182927, p = 0.285714, centre = 0.377177,
        // p(1-p)/n = 0.009718, z²/4n² = 0.002178, half = z·sqrt(0.011896) = 0.213770,
        // denom = 1.182927 → (0.138138, 0.499563).
        let (lo, hi) = wilson(6, 21, Z95);
        assert!(close(lo, 0.138138) && close(hi, 0.499563), "{lo} {hi}");
        // 0/10: lo 0, hi = (z²/n)/(1+z²/n) = 0.384146/1.384146 = 0.277533.
        let (lo, hi) = wilson(0, 10, Z95);
        assert!(close(lo, 0.0) && close(hi, 0.277533), "{lo} {hi}");
        // 10/10: symmetric to 0/10.
        let (lo, hi) = wilson(10, 10, Z95);
        assert!(close(lo, 1.0 - 0.277533) && close(hi, 1.0), "{lo} {hi}");
        // 50/100: centre 0.5, half = 1.96·sqrt(0.0025 + 0.0000960) / 1.038415.
        let (lo, hi) = wilson(50, 100, Z95);
        assert!(close(lo, 0.403832) && close(hi, 0.596168), "{lo} {hi}");
        assert_eq!(wilson(0, 0, Z95), (0.0, 1.0));
    }

    #[test]
    fn percent_and_label() {
        assert_eq!(percent(1, 4), 25.0);
        assert_eq!(percent(0, 0), 0.0);
        assert_eq!(rate_with_interval(0, 0), "-");
        assert_eq!(rate_with_interval(50, 100), "50.0% [40.4, 59.6]");
    }
}
