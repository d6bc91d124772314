//! Augmented MCL's recovery averages ([`RecoveryAverages`]): when the
//! measurement likelihood drops, how many random particles to inject.

use crate::error::{non_negative, Result};
use crate::Error;

/// `ln(e^a + e^b)`, either may be `-inf`.
fn log_add_exp(a: f64, b: f64) -> f64 {
    let hi = a.max(b);
    if hi == f64::NEG_INFINITY {
        return hi;
    }
    hi + (a.min(b) - hi).exp().ln_1p()
}

/// Augmented MCL's short- and long-term averages of the measurement
/// likelihood, in logs, shared by [`super::ParticleFilter`] and
/// [`crate::amcl::Amcl`].
///
/// Bias-corrected: the k-th likelihood since the last reset enters with
/// weight `max(alpha, 1/k)`, so they are plain means until `1 / alpha`
/// updates have been seen (nav2_amcl and the book start them at 0, which
/// keeps injection off for about `1 / alpha_slow` updates).
///
/// Reference: Probabilistic Robotics table 8.3, lines 10-12 (`w_slow`,
/// `w_fast`, `max(0, 1 - w_fast / w_slow)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecoveryAverages {
    /// `ln w_slow`, `-inf` before the first likelihood.
    log_w_slow: f64,
    /// `ln w_fast`.
    log_w_fast: f64,
    /// Likelihoods folded in since the last reset.
    n: u64,
}

impl Default for RecoveryAverages {
    fn default() -> Self {
        RecoveryAverages { log_w_slow: f64::NEG_INFINITY, log_w_fast: f64::NEG_INFINITY, n: 0 }
    }
}

impl RecoveryAverages {
    /// Checks decay rates: finite, `0 <= alpha_slow < alpha_fast <= 1`, or
    /// both 0 (augmentation off).
    pub fn validate_rates(alpha_slow: f64, alpha_fast: f64) -> Result<()> {
        let s = non_negative("alpha_slow", alpha_slow)?;
        let f = non_negative("alpha_fast", alpha_fast)?;
        if f > 1.0 {
            return Err(Error::InvalidParameter { name: "alpha_fast", value: f.to_string(), why: "must be <= 1" });
        }
        if !(s == 0.0 && f == 0.0) && s >= f {
            return Err(Error::InvalidParameter {
                name: "alpha_slow",
                value: s.to_string(),
                why: "must be < alpha_fast (or both 0 to disable random injection)",
            });
        }
        Ok(())
    }

    /// Folds in one update's `ln` mean likelihood with the decay rates
    /// `alpha_slow < alpha_fast`.
    pub fn push(&mut self, alpha_slow: f64, alpha_fast: f64, log_mean: f64) {
        self.n += 1;
        let k_inv = 1.0 / self.n as f64;
        let (s, f) = (alpha_slow.max(k_inv), alpha_fast.max(k_inv));
        self.log_w_slow = log_add_exp((1.0 - s).ln() + self.log_w_slow, s.ln() + log_mean);
        self.log_w_fast = log_add_exp((1.0 - f).ln() + self.log_w_fast, f.ln() + log_mean);
    }

    /// `max(0, 1 - w_fast / w_slow)`, 0 before the first likelihood.
    pub fn injection_probability(&self) -> f64 {
        if self.log_w_slow == f64::NEG_INFINITY {
            return 0.0;
        }
        (1.0 - (self.log_w_fast - self.log_w_slow).exp()).max(0.0)
    }

    /// Restarts the short-term average from the long-term one: after an
    /// injection, so recovery injects at most about `alpha_fast` of the
    /// particles per update instead of spiralling into complete
    /// randomness (nav2_amcl zeroes both, which disables recovery for about
    /// `1 / alpha_slow` updates).
    pub fn restart_fast(&mut self) {
        self.log_w_fast = self.log_w_slow;
    }

    /// `(ln w_slow, ln w_fast)`.
    pub fn logs(&self) -> (f64, f64) {
        (self.log_w_slow, self.log_w_fast)
    }
}
