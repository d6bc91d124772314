//! Named choices: the one place where a setting with a fixed set of values
//! (a motion model, a likelihood, a resampler...) gets its names.
//!
//! Every such setting is a core enum implementing [`Choice`]: its values in
//! help order, the name of each, and through [`Choice::parse_name`] a
//! `FromStr` whose error lists the valid names. The CLI (clap's possible
//! values come from [`Choice::names`], so `--help` lists them) and the ROS 2
//! parameter file both parse through it, so a name means the same thing
//! everywhere.
//!
//! # Example
//! ```
//! use beaconloc::choice::Choice;
//! use beaconloc::pipeline::LikelihoodKind;
//!
//! assert_eq!("range".parse::<LikelihoodKind>().unwrap(), LikelihoodKind::Range);
//! assert_eq!(LikelihoodKind::names(), vec!["rssi", "range"]);
//! let err = "gauss".parse::<LikelihoodKind>().unwrap_err().to_string();
//! assert!(err.contains("valid: rssi, range"), "{err}");
//! ```

use crate::error::Error;

/// A setting with a fixed set of named values.
///
/// Requires `name` to be unique among [`Choice::ALL`]; `FromStr` (through
/// [`Choice::parse_name`]) accepts exactly those names.
pub trait Choice: Sized + Copy + 'static {
    /// What the setting is called in error messages ("motion model").
    const KIND: &'static str;
    /// Every value, in the order help text lists them.
    const ALL: &'static [Self];
    /// The name of this value, as `FromStr` accepts it.
    fn name(&self) -> &'static str;

    /// Every name, in help order.
    fn names() -> Vec<&'static str> {
        Self::ALL.iter().map(|c| c.name()).collect()
    }

    /// The value named `s` (surrounding white space ignored), or an
    /// [`Error::UnknownChoice`] that lists the valid names.
    fn parse_name(s: &str) -> Result<Self, Error> {
        let t = s.trim();
        Self::ALL.iter().copied().find(|c| c.name() == t).ok_or_else(|| Error::UnknownChoice {
            kind: Self::KIND,
            given: s.to_string(),
            valid: Self::names().join(", ").into(),
        })
    }
}

/// Implements `Display` (the name) and `FromStr` ([`Choice::parse_name`])
/// for a [`Choice`].
#[macro_export]
macro_rules! choice_str {
    ($t:ty) => {
        impl ::std::fmt::Display for $t {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str($crate::choice::Choice::name(self))
            }
        }
        impl ::std::str::FromStr for $t {
            type Err = $crate::Error;
            fn from_str(s: &str) -> ::std::result::Result<Self, $crate::Error> {
                <$t as $crate::choice::Choice>::parse_name(s)
            }
        }
    };
}
