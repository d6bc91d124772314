//! The localization pipeline around the estimators: its settings
//! ([`config`]), each beacon's path-loss model ([`models`]), the streaming
//! engine every consumer feeds ([`online`]), the offline loop over a
//! scenario ([`offline`]), accuracy against ground truth ([`metrics`]) and
//! the choice between a learned radio map and path loss ([`radio`]).

pub mod ble_model;
pub mod config;
pub mod merge;
pub mod metrics;
pub mod models;
pub mod offline;
pub mod online;
pub mod radio;

pub use ble_model::BleModel;
pub use config::{label, Calibrate, LikelihoodChoice, LikelihoodKind, LocateConfig, LocateStats, Method, MotionChoice, MotionKind, PfSettings, OUTLIER_WEIGHT, RADIO_MAP_BUDGET, RANDOM_WALK_SIGMA_M, RANGE_SIGMA_M};
pub use models::{resolve_models, ModelSource};
pub use offline::{locate, LocateObserver};
pub use online::OnlineLocator;
pub use radio::{choose_model, ModelChoice};
