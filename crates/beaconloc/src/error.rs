//! The core crate's error type.

/// Everything that can go wrong in the core algorithms.
///
/// Constructors validate their parameters and return this instead of
/// silently replacing a bad value with a default.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter is outside its valid range; `name` is the parameter, `why`
    /// says what is allowed.
    #[error("invalid parameter `{name}` = {value}: {why}")]
    InvalidParameter {
        /// The parameter's name, as in the API or the CLI flag.
        name: &'static str,
        /// The offending value, formatted.
        value: String,
        /// What the valid range is.
        why: &'static str,
    },
    /// A value that must be finite was NaN or infinite.
    #[error("non-finite value for `{0}`")]
    NonFinite(&'static str),
    /// Not enough data to do the requested computation.
    #[error("not enough data: {0}")]
    NotEnoughData(String),
    /// A fit or a solve is too badly conditioned to be trusted.
    #[error("ill-conditioned: {0}")]
    IllConditioned(String),
    /// An unknown name was given for a choice; lists the valid ones.
    #[error("unknown {kind} `{given}` (valid: {valid})")]
    UnknownChoice {
        /// What kind of choice (filter, method, resampler...).
        kind: &'static str,
        /// What was given.
        given: String,
        /// The valid names, comma separated.
        valid: std::borrow::Cow<'static, str>,
    },
}

/// Shorthand for results of the core crate.
pub type Result<T> = std::result::Result<T, Error>;

/// `Ok(v)` if `v` is finite, else [`Error::NonFinite`] naming `name`.
pub fn finite(name: &'static str, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(Error::NonFinite(name))
    }
}

/// `Ok(v)` if `v` is finite and `> 0`, else an error naming `name`.
pub fn positive(name: &'static str, v: f64) -> Result<f64> {
    finite(name, v)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(Error::InvalidParameter { name, value: v.to_string(), why: "must be > 0" })
    }
}

/// `Ok(v)` if `v` is finite and `>= 0`, else an error naming `name`.
pub fn non_negative(name: &'static str, v: f64) -> Result<f64> {
    finite(name, v)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(Error::InvalidParameter { name, value: v.to_string(), why: "must be >= 0" })
    }
}
