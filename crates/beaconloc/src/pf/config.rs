//! The particle filter's parameters ([`PfConfig`]).

use super::{RecoveryAverages, ResamplerKind};
use crate::error::{non_negative, Result};
use crate::Error;

/// The most particles a filter may have: 1e7, about a gigabyte with the
/// resampling buffers ([`BYTES_PER_PARTICLE`] each). `--particles 1e9`
/// must be an error that says so, not a machine swapping until the kernel
/// kills it.
pub const MAX_PARTICLES: usize = 10_000_000;

/// Memory per particle, bytes, counted generously: the state (x, y,
/// heading, weight), its resampling copy, the cumulative weights and the
/// likelihood scratch, all f64.
pub const BYTES_PER_PARTICLE: usize = 96;

/// The filter's parameters.
///
/// Requires (checked by [`PfConfig::validate`]): `n_particles >= 1`,
/// `0 <= resample_neff_frac <= 1`, `0 <= alpha_slow < alpha_fast <= 1` or both
/// 0 (augmentation off), finite jitter `>= 0`.
///
/// Reference: Probabilistic Robotics table 8.3, p. 258 (`alpha_slow`,
/// `alpha_fast`); nav2_amcl parameters `recovery_alpha_slow`,
/// `recovery_alpha_fast`, `resample_interval`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PfConfig {
    /// Number of particles.
    pub n_particles: usize,
    /// Resampling scheme.
    pub resampler: ResamplerKind,
    /// Resample when the effective sample size is below this fraction of the
    /// particle count (1: every update, 0: only when injecting).
    pub resample_neff_frac: f64,
    /// Decay rate of the long-term average likelihood (0 with `alpha_fast` 0:
    /// no random injection).
    pub alpha_slow: f64,
    /// Decay rate of the short-term average likelihood.
    pub alpha_fast: f64,
    /// Standard deviation of Gaussian noise added to x and y after
    /// resampling (roughening), m.
    pub jitter_xy_m: f64,
    /// Standard deviation of noise added to the heading after resampling, rad.
    pub jitter_theta_rad: f64,
}

impl Default for PfConfig {
    /// 1000 particles, systematic resampling below N_eff = N/2, nav2_amcl's
    /// suggested recovery rates 0.001 / 0.1, no jitter.
    fn default() -> Self {
        PfConfig {
            n_particles: 1000,
            resampler: ResamplerKind::Systematic,
            resample_neff_frac: 0.5,
            alpha_slow: 0.001,
            alpha_fast: 0.1,
            jitter_xy_m: 0.0,
            jitter_theta_rad: 0.0,
        }
    }
}

impl PfConfig {
    /// Checks every parameter (see the type's docs).
    pub fn validate(&self) -> Result<()> {
        if self.n_particles == 0 {
            return Err(Error::InvalidParameter { name: "n_particles", value: "0".into(), why: "must be >= 1" });
        }
        if self.n_particles > MAX_PARTICLES {
            let gb = (self.n_particles as f64) * BYTES_PER_PARTICLE as f64 / 1e9;
            return Err(Error::InvalidParameter {
                name: "n_particles",
                value: format!("{} (about {gb:.1} GB of memory)", self.n_particles),
                why: "must be <= 10000000 (about 1 GB)",
            });
        }
        let frac = non_negative("resample_neff_frac", self.resample_neff_frac)?;
        if frac > 1.0 {
            return Err(Error::InvalidParameter { name: "resample_neff_frac", value: frac.to_string(), why: "must be <= 1" });
        }
        RecoveryAverages::validate_rates(self.alpha_slow, self.alpha_fast)?;
        non_negative("jitter_xy_m", self.jitter_xy_m)?;
        non_negative("jitter_theta_rad", self.jitter_theta_rad)?;
        Ok(())
    }

    pub(crate) fn augmented(&self) -> bool {
        self.alpha_fast > 0.0
    }
}
