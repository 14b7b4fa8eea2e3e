//! xsect: turns huge 3D point clouds into editable CAD cross-section curves.
//!
//! The pipeline has four stages, each in its own module, meeting through one
//! narrow type each (see `ARCHITECTURE.md`):
//!
//! ```text
//! source  --PointChunk-->  pipeline (binning)  --FinishedSlice-->  workers
//!   (geometry: feature points + spline)  --SliceResult-->  output (CurveSink)
//! ```
//!
//! * [`source`]: streams world-coordinate points out of LAS/LAZ/PLY/XYZ files.
//! * [`slicing`]: slice direction, frames and the slab tiling.
//! * [`geometry`]: pure 2D geometry: feature points, loops, closed B-splines.
//! * [`pipeline`]: the out-of-core run: binning, spilling, workers, resume.
//! * [`record`]: the per-slice result and its `curves.jsonl` form.
//! * [`output`]: writers (`curves.jsonl`, DXF, STEP, IGES, SVG, HTML).
//! * [`cli`]: the commands (`xsect info|run|export|preview`) and exit codes;
//!   nothing in the library imports it.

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
