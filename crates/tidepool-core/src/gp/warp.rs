//! Output warping: the GP models z = g(y) instead of the values y, and its predictions are
//! mapped back. For the positive, peaky mixture (plume) fields a GP on ln(y + c) fits the
//! sharp peaks and flat background better than one on y (Snelson, Rasmussen & Ghahramani
//! 2004 learn g; here g is fixed).
//!
//! Predictions map back by the **median**, exp(m) - c: the warped posterior is Gaussian, so
//! exp(m) - c is the median of the predictive distribution of y (its mean,
//! exp(m + v / 2) - c, grows with the variance v far from data and would paint spurious
//! highs there). Variances stay in warped units.

use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// The map from values to what the GP models.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Warp {
    /// The values themselves (the paper's).
    #[default]
    None,
    /// z = ln(y + offset), mapped back by the median exp(m) - offset.
    Log {
        /// c > 0, in the values' units (the study's 0..20 fields: 1 by default).
        offset: f64,
    },
}

impl Warp {
    /// A short name for tables and records (`none`, `log`).
    pub fn name(&self) -> &'static str {
        match self {
            Warp::None => "none",
            Warp::Log { .. } => "log",
        }
    }

    /// Checks the offset.
    pub fn check(&self) -> Result<()> {
        match *self {
            Warp::None => Ok(()),
            Warp::Log { offset } if offset.is_finite() && offset > 0.0 => Ok(()),
            Warp::Log { offset } => Err(Error::invalid(
                "warp.offset",
                format!("must be finite and > 0, got {offset}"),
            )),
        }
    }

    /// z = g(y) for every target; an error naming the first target the map cannot take.
    pub fn forward(&self, y: &[f64]) -> Result<Vec<f64>> {
        match *self {
            Warp::None => Ok(y.to_vec()),
            Warp::Log { offset } => y
                .iter()
                .enumerate()
                .map(|(i, &v)| {
                    if v + offset > 0.0 {
                        Ok((v + offset).ln())
                    } else {
                        Err(Error::invalid(
                            "y",
                            format!(
                                "target {i} = {v} is not above -{offset}, so ln(y + {offset}) \
                                 is undefined (raise the warp offset)"
                            ),
                        ))
                    }
                })
                .collect(),
        }
    }

    /// The value whose warp is `z` (for a Gaussian posterior in z: the median).
    #[inline]
    pub fn back(&self, z: f64) -> f64 {
        match *self {
            Warp::None => z,
            Warp::Log { offset } => z.exp() - offset,
        }
    }

    /// `z` + `shift` in warped units, mapped back: e.g. the upper quantile of a prediction
    /// from its median `y` and a multiple of its warped standard deviation.
    #[inline]
    pub fn shifted(&self, y: f64, shift: f64) -> f64 {
        match *self {
            Warp::None => y + shift,
            Warp::Log { offset } => ((y + offset).ln() + shift).exp() - offset,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_warp_round_trips_and_refuses_values_at_or_below_minus_the_offset() {
        let w = Warp::Log { offset: 1.0 };
        let z = w.forward(&[0.0, 19.0, 2.5]).unwrap();
        assert_eq!(z[0], 0.0);
        for (v, z) in [0.0, 19.0, 2.5].iter().zip(&z) {
            assert!((w.back(*z) - v).abs() < 1e-12);
        }
        let e = w.forward(&[3.0, -1.0]).unwrap_err().to_string();
        assert!(e.contains("target 1"), "{e}");
        assert!(Warp::Log { offset: 0.0 }.check().is_err());
        assert!(Warp::Log { offset: f64::NAN }.check().is_err());
        assert_eq!(Warp::None.forward(&[-5.0]).unwrap(), vec![-5.0]);
    }

    #[test]
    fn a_shift_in_warped_units_is_a_factor_on_y_plus_the_offset() {
        let w = Warp::Log { offset: 2.0 };
        // y = 3: (3 + 2) e^1 - 2.
        assert!((w.shifted(3.0, 1.0) - (5.0 * 1f64.exp() - 2.0)).abs() < 1e-12);
        assert_eq!(Warp::None.shifted(3.0, 1.5), 4.5);
    }

    #[test]
    fn warp_serialises_with_its_kind_and_defaults_to_none() {
        let s = serde_json::to_string(&Warp::Log { offset: 1.0 }).unwrap();
        assert_eq!(s, r#"{"kind":"log","offset":1.0}"#);
        assert_eq!(Warp::default(), Warp::None);
    }
}
