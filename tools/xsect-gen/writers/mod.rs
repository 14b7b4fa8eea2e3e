//! Cloud writers, one file per format, behind one narrow trait.
//!
//! Every writer streams: points arrive in chunks and go straight to disk;
//! only fixed-size header fields that depend on all points (LAS bounds) are
//! patched at the end by seeking back.

pub mod las;
pub mod laz;
pub mod ply;
pub mod xyz;

use std::fs::File;
use std::path::Path;

use xsect::{Error, Result};

use crate::sampling::GenPoint;

/// A sink for generated points.
pub trait PointWriter {
    /// Writes `points`; `first_index` is the stream index of `points[0]`.
    fn write(&mut self, points: &[GenPoint], first_index: u64) -> Result<()>;
    /// Completes the file (header patch, flush) and returns its byte size.
    fn finish(self: Box<Self>) -> Result<u64>;
}

/// Creates `path` for writing, with a clear error naming it.
pub fn create(path: &Path) -> Result<File> {
    if path.is_dir() {
        return Err(Error::usage(
            format!("{}: is a directory", path.display()),
            "give -o a file name, e.g. -o /tmp/cloud.las",
        ));
    }
    File::create(path).map_err(|e| Error::io(path, e))
}

/// Intensity from a fixed light direction (outliers are dim).
pub fn intensity(p: &GenPoint) -> u16 {
    if p.is_outlier() {
        return 100;
    }
    let l = [0.3f32, 0.5, 0.81];
    let d = (p.normal[0] * l[0] + p.normal[1] * l[1] + p.normal[2] * l[2]).abs();
    (400.0 + 3000.0 * d) as u16
}

/// ASPRS class: 1 (unclassified) for surface points, 7 (low noise) for outliers.
pub fn classification(p: &GenPoint) -> u8 {
    if p.is_outlier() {
        7
    } else {
        1
    }
}

/// Point source id: patch index + 1, 0 for outliers (lets tests tell faces apart).
pub fn source_id(p: &GenPoint) -> u16 {
    if p.is_outlier() {
        0
    } else {
        p.patch.saturating_add(1)
    }
}

/// An 8-bit colour per patch (grey for outliers).
pub fn color8(p: &GenPoint) -> [u8; 3] {
    if p.is_outlier() {
        return [128, 128, 128];
    }
    const PALETTE: [[u8; 3]; 8] = [
        [230, 25, 75],
        [60, 180, 75],
        [255, 225, 25],
        [0, 130, 200],
        [245, 130, 48],
        [145, 30, 180],
        [70, 240, 240],
        [240, 50, 230],
    ];
    PALETTE[p.patch as usize % PALETTE.len()]
}

/// GPS time: the point's stream index in microseconds (scan order).
pub fn gps_time(index: u64) -> f64 {
    index as f64 * 1e-6
}
