//! Adaptive thickness (paper §3); see `docs/run.md`.

use glam::DVec3;

use crate::pipeline::progress::Progress;
use crate::slicing::Tiling;
use crate::source::PointSource;
use crate::{Error, Result};

/// Adapts `tiling`; returns the new tiling, its counts and a note.
pub fn adapt(
    _src: &dyn PointSource,
    _tiling: &Tiling,
    _counts: &[u64],
    _normal: DVec3,
    _clamp: bool,
    _progress: &Progress,
) -> Result<(Tiling, Vec<u64>, String)> {
    Err(Error::usage(
        "--adaptive is not built yet",
        "run without --adaptive",
    ))
}
