//! xsect: turns huge 3D point clouds into editable CAD cross-section curves.
//!
//! A run goes through its stages, one module each, meeting through one
//! narrow type each (see `ARCHITECTURE.md`):
//!
//! ```text
//! source --&[DVec3]--> plan (passes 0-1) --Plan--> binning (pass 2) --FinishedSlice-->
//!   run::workers (geometry, record) --SliceResult--> run::writer (carry) --> output (CurveSink)
//! ```
//!
//! * [`cli`]: the commands (`xsect info|run|export|preview`) and exit codes;
//!   nothing in the library imports it.
//! * [`run`]: the out-of-core job: OUTDIR, budget, pass 2's threads,
//!   workers, writer, journal (resume), summary.
//! * [`plan`]: passes 0 and 1, the slicing plan.
//! * [`binning`]: pass 2's routing of points into slices (spilling under
//!   the budget).
//! * [`carry`]: holes an occluder hid, carried across slices.
//! * [`output`]: writers (`curves.jsonl`, DXF, STEP, IGES, SVG, HTML).
//! * [`source`]: streams world-coordinate points out of LAS/LAZ/PLY/XYZ files.
//! * [`slicing`]: slice direction, frames and the slab tiling.
//! * [`geometry`]: pure 2D geometry: feature points, loops, closed B-splines.
//! * [`record`]: the per-slice result and its `curves.jsonl` form.
//! * [`error`], [`progress`], [`signals`], [`memory`], [`numfmt`]: the base
//!   every layer uses (`tests/layers.rs` checks the layering).

pub mod binning;
pub mod carry;
pub mod cli;
pub mod error;
pub mod geometry;
mod hint;
pub mod memory;
pub mod numfmt;
pub mod output;
pub mod plan;
pub mod progress;
pub mod record;
pub mod run;
pub mod signals;
pub mod slicing;
pub mod source;

pub use error::{Error, Result};
