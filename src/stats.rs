//! Order statistics of timing and error samples, in one place so every report counts the
//! same way.
//!
//! Values are ordered by [`f64::total_cmp`]: NaN sorts after +∞ (and −NaN before −∞), so a
//! NaN sample shows up in the upper quantiles instead of making the sort panic. Empty input
//! gives 0, so a report of no frames stays valid JSON.

/// The element at ⌊n/2⌋ of `v` sorted ascending: the middle one for an odd count, the upper
/// of the two middle ones for an even count (a value that was measured, not a mean of
/// two). 0 when `v` is empty. Equals `quantile(&sorted, 0.5)`.
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    quantile(&s, 0.5)
}

/// The mean of the two middle values for an even count (the textbook median), the middle
/// one for an odd count; 0 when empty. Sorts `v` in place so the caller can take
/// [`quantile`]s of it afterwards without sorting again.
pub fn midpoint_median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The `q` quantile (0..=1) of ascending `sorted`: the element at ⌊q·n⌋, the last one for
/// q = 1 (no interpolation: always a value that was measured). 0 when empty.
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    let at = ((q * sorted.len() as f64) as usize).min(sorted.len().saturating_sub(1));
    sorted.get(at).copied().unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_median_of_an_odd_count_is_the_middle_value_whatever_the_order() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[5.0]), 5.0);
    }

    #[test]
    fn the_median_of_an_even_count_is_the_upper_middle_value() {
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 3.0);
        assert_eq!(median(&[1.0, 2.0]), 2.0);
    }

    #[test]
    fn the_median_of_nothing_is_zero() {
        assert_eq!(median(&[]), 0.0);
        assert_eq!(midpoint_median(&mut []), 0.0);
        assert_eq!(quantile(&[], 0.95), 0.0);
    }

    #[test]
    fn a_nan_sample_sorts_last_and_leaves_a_lower_median_finite() {
        assert_eq!(median(&[f64::NAN, 1.0, 2.0]), 2.0);
        assert!(median(&[f64::NAN, f64::NAN, 1.0]).is_nan());
        let mut v = [f64::NAN, 3.0, 1.0];
        assert_eq!(midpoint_median(&mut v), 3.0);
        assert!(v[2].is_nan(), "{v:?}");
    }

    #[test]
    fn the_midpoint_median_averages_the_two_middle_values_and_leaves_them_sorted() {
        let mut v = [4.0, 1.0, 3.0, 2.0];
        assert_eq!(midpoint_median(&mut v), 2.5);
        assert_eq!(v, [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(midpoint_median(&mut [3.0, 1.0, 2.0]), 2.0);
    }

    #[test]
    fn a_quantile_is_the_element_at_the_floor_of_q_n_and_one_is_the_largest() {
        let s: Vec<f64> = (1..=20).map(f64::from).collect();
        assert_eq!(quantile(&s, 0.95), 20.0); // ⌊0.95·20⌋ = 19 → the 20th value
        assert_eq!(quantile(&s, 0.5), 11.0);
        assert_eq!(quantile(&s, 0.0), 1.0);
        assert_eq!(quantile(&s, 1.0), 20.0);
        assert_eq!(quantile(&s[..10], 0.95), 10.0);
    }

    #[test]
    fn the_median_is_the_half_quantile_of_the_sorted_values() {
        let v = [9.0, 2.0, 7.0, 4.0, 5.0, 1.0];
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        assert_eq!(median(&v), quantile(&s, 0.5));
    }
}
