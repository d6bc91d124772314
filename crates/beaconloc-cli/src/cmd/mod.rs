//! The subcommands, one file each (its flags and its run function), and
//! what they share ([`common`]).

pub mod bench_dataset;
pub mod calibrate;
pub mod common;
pub mod convert;
pub mod demo;
pub mod evaluate;
pub mod experiment;
pub mod import;
pub mod locate;
pub mod mcl;
pub mod plot;
pub mod radiomap;
pub mod record;
#[cfg(feature = "ros")]
pub mod ros;
#[cfg(feature = "ros")]
pub mod ros_scan;
pub mod run;
pub mod scan;
pub mod simulate;
pub mod supervise;
pub mod view;
