//! Single-shot position fixes from one moment's readings: trilateration on
//! ranges (thesis eq. 3.2-3.9) and fingerprinting in signal space
//! (section 3.1).

pub mod fingerprint;
pub mod trilat;
