//! Passes 0 and 1 of a run: the slicing plan.
//!
//! * [`stats`] (pass 0, only when needed): bounds, moments for `--axis pca`,
//!   a sample for the default thickness.
//! * [`histogram`] (pass 1): how many points each slice receives.

pub mod histogram;
pub mod stats;
