//! The steps every scenario shares after its raw draw: bounded noise, then a linear
//! rescale to the study's value range (SPEC.md: "Noise up to 5% of the field's
//! maximum is added; each field is then scaled to 0..20").

use rand::Rng as _;

use crate::rng::Rng;
use crate::{Error, Result};

/// Smallest value of every scenario field after scaling.
pub const VALUE_MIN: f64 = 0.0;
/// Largest value of every scenario field after scaling (a stand-in for chlorophyll, ug/L).
pub const VALUE_MAX: f64 = 20.0;

/// Checks a noise fraction: finite and in [0, 1].
pub(crate) fn check_noise_frac(field: &str, v: f64) -> Result<()> {
    if !v.is_finite() || !(0.0..=1.0).contains(&v) {
        return Err(Error::invalid(
            field,
            format!("must be finite and in [0, 1], got {v}"),
        ));
    }
    Ok(())
}

/// Adds independent noise, uniform in `[-a, a]` with `a = frac * max |v|`, to every
/// value: the paper's "random noise up to 5% of the maximum data value" read as a
/// bound on its size. One `f64` is drawn from `rng` per value, in order.
pub fn add_uniform_noise(values: &mut [f64], frac: f64, rng: &mut Rng) {
    let a = frac * values.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    for v in values.iter_mut() {
        let u: f64 = rng.random();
        *v += a * (2.0 * u - 1.0);
    }
}

/// Maps values linearly so the smallest becomes exactly [`VALUE_MIN`] and the largest
/// exactly [`VALUE_MAX`]; errors on a constant or non-finite input.
pub fn scale_to_range(values: &mut [f64]) -> Result<()> {
    let (lo, hi) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    // min/max skip NaN: look for non-finite values first, so the range is the real one.
    if let Some(index) = values.iter().position(|v| !v.is_finite()) {
        return Err(Error::NonFinite {
            what: "field value",
            index,
            value: values[index],
        });
    }
    let span = hi - lo;
    if !span.is_finite() || span <= 0.0 {
        return Err(Error::Unscalable {
            lo,
            hi,
            len: values.len(),
            target_lo: VALUE_MIN,
            target_hi: VALUE_MAX,
        });
    }
    for v in values.iter_mut() {
        // (v - lo) is exactly 0 at the minimum and (hi - lo) / span is exactly 1 at
        // the maximum, so both ends land exactly on the bounds.
        *v = VALUE_MIN + (VALUE_MAX - VALUE_MIN) * ((*v - lo) / span);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream;

    #[test]
    fn noise_stays_within_its_bound_and_reaches_it() {
        let base: Vec<f64> = (0..2000).map(|i| (i as f64 * 0.01).sin() * 3.0).collect();
        let mut noisy = base.clone();
        add_uniform_noise(&mut noisy, 0.05, &mut stream(1, "noise-test", 0));
        let a = 0.05 * 3.0;
        let biggest = base
            .iter()
            .zip(&noisy)
            .map(|(b, n)| (n - b).abs())
            .fold(0.0, f64::max);
        assert!(biggest <= a * 1.0001, "{biggest} > {a}");
        // 2000 uniform draws: the largest lies within 1% of the bound with
        // probability 1 - 0.99^2000 > 0.9999 (the base's peak is within 0.1% of 3).
        assert!(biggest > 0.99 * a, "{biggest}");
    }

    #[test]
    fn scaling_hits_both_bounds_exactly() {
        let mut v = vec![-1.3, 0.7, 2.9, 0.1];
        scale_to_range(&mut v).unwrap();
        assert_eq!(v[0], VALUE_MIN);
        assert_eq!(v[2], VALUE_MAX);
        assert!(v.iter().all(|x| (VALUE_MIN..=VALUE_MAX).contains(x)));
    }

    #[test]
    fn constant_or_non_finite_values_are_typed_errors_with_the_data() {
        let err = scale_to_range(&mut [2.0, 2.0]).unwrap_err();
        assert!(
            matches!(
                err,
                Error::Unscalable {
                    lo: 2.0,
                    hi: 2.0,
                    len: 2,
                    ..
                }
            ),
            "{err:?}"
        );
        assert_eq!(
            err.to_string(),
            "cannot scale 2 values with range [2, 2] to 0..20"
        );
        // The NaN is named by index, not hidden behind the range of the others.
        let err = scale_to_range(&mut [1.0, 3.0, f64::NAN]).unwrap_err();
        assert!(
            matches!(
                err,
                Error::NonFinite {
                    what: "field value",
                    index: 2,
                    ..
                }
            ),
            "{err:?}"
        );
        assert!(matches!(
            scale_to_range(&mut [f64::NEG_INFINITY, 0.0]),
            Err(Error::NonFinite { index: 0, .. })
        ));
        assert!(matches!(
            scale_to_range(&mut []),
            Err(Error::Unscalable { len: 0, .. })
        ));
        assert!(matches!(
            scale_to_range(&mut [-1e308, 1e308]),
            Err(Error::Unscalable { .. })
        ));
    }
}
