//! Point sources: stream world-coordinate points out of point-cloud files.
//!
//! Every format (LAS, LAZ, PLY, XYZ text) implements [`PointSource`]: it hands
//! points to a caller-supplied sink in chunks, in file order, and can be read
//! any number of times (the slicer makes two or three passes). No source holds
//! the whole cloud in memory.
//!
//! Non-finite coordinates (NaN, ±inf) are skipped and counted in
//! [`ReadStats::skipped_nonfinite`]; they never reach the sink.

use std::path::{Path, PathBuf};

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::Result;

/// An axis-aligned box in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    /// Smallest x, y, z.
    pub min: [f64; 3],
    /// Largest x, y, z.
    pub max: [f64; 3],
}

impl Bounds {
    /// The empty box (min = +inf, max = -inf), the identity of [`Bounds::include`].
    pub fn empty() -> Self {
        Bounds {
            min: [f64::INFINITY; 3],
            max: [f64::NEG_INFINITY; 3],
        }
    }

    /// True when no point was ever included.
    pub fn is_empty(&self) -> bool {
        (0..3).any(|i| self.min[i] > self.max[i])
    }

    /// Grows the box to hold `p`.
    pub fn include(&mut self, p: DVec3) {
        let a = p.to_array();
        for (i, v) in a.iter().enumerate() {
            self.min[i] = self.min[i].min(*v);
            self.max[i] = self.max[i].max(*v);
        }
    }

    /// Grows the box to hold `other`.
    pub fn union(&mut self, other: &Bounds) {
        for i in 0..3 {
            self.min[i] = self.min[i].min(other.min[i]);
            self.max[i] = self.max[i].max(other.max[i]);
        }
    }

    /// The length of the box's diagonal (0 for an empty box).
    pub fn diagonal(&self) -> f64 {
        if self.is_empty() {
            return 0.0;
        }
        DVec3::from_array(self.max).distance(DVec3::from_array(self.min))
    }
}

/// The point-cloud file formats xsect reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// ASPRS LAS, uncompressed.
    Las,
    /// LASzip-compressed LAS (COPC files included).
    Laz,
    /// Stanford PLY (ascii or binary).
    Ply,
    /// Whitespace- or comma-separated text.
    Xyz,
}

/// What a source knows about its file before reading the points.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SourceInfo {
    /// The file.
    pub path: PathBuf,
    /// Detected format.
    pub format: Format,
    /// Format version, e.g. "1.4" for LAS or "binary_little_endian 1.0" for PLY.
    pub version: Option<String>,
    /// LAS point data record format (0–10).
    pub point_format: Option<u8>,
    /// Point count declared by the header (None for text formats).
    pub point_count: Option<u64>,
    /// Bounds declared by the header, in world coordinates.
    pub bounds: Option<Bounds>,
    /// LAS scale factors.
    pub scale: Option<[f64; 3]>,
    /// LAS offsets.
    pub offset: Option<[f64; 3]>,
    /// Names of the per-point attributes present.
    pub attributes: Vec<String>,
    /// Coordinate reference system (name or WKT), when the file has one.
    pub crs: Option<String>,
    /// File size in bytes.
    pub file_size: u64,
}

/// What one full read of a source saw.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ReadStats {
    /// Points handed to the sink.
    pub points: u64,
    /// Points skipped because a coordinate was NaN or infinite.
    pub skipped_nonfinite: u64,
    /// Bytes of the file consumed.
    pub bytes: u64,
    /// Bounds of the points handed to the sink.
    pub bounds: Option<Bounds>,
}

/// A chunk sink: receives successive chunks of points; returning an error stops the read.
pub type ChunkSink<'a> = dyn FnMut(&[DVec3]) -> Result<()> + 'a;

/// A point-cloud file that can be streamed, any number of times.
pub trait PointSource: Send + Sync {
    /// The header-level facts about the file.
    fn info(&self) -> &SourceInfo;

    /// Streams every finite point in file order, in chunks of at most
    /// `chunk_points` points, to `sink`.
    fn read(&self, chunk_points: usize, sink: &mut ChunkSink<'_>) -> Result<ReadStats>;

    /// The file's path.
    fn path(&self) -> &Path {
        &self.info().path
    }
}

/// Opens `path`, detecting the format from the file's content.
pub fn open(path: &Path) -> Result<Box<dyn PointSource>> {
    Err(crate::Error::bad_input(
        path,
        None,
        "no point readers are built in yet",
        "this is a development build",
    ))
}
pub mod info;
