//! The out-of-core run: histogram pass, binning, spilling, workers, writer, resume.
pub mod run;
