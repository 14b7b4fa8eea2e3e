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

    /// When the box is too large for f64 arithmetic: a sentence saying which
    /// coordinates overflow. The extent along each axis, and their sum (which
    /// bounds the extent along any direction, e.g. a slice plane's axes),
    /// must be finite; `None` for an empty box or one that is fine.
    pub fn overflow(&self) -> Option<String> {
        if self.is_empty() {
            return None;
        }
        let ext: Vec<f64> = (0..3).map(|i| self.max[i] - self.min[i]).collect();
        let bad = (0..3).find(|&i| !ext[i].is_finite());
        if bad.is_none() && ext.iter().sum::<f64>().is_finite() {
            return None;
        }
        let axes = ["x", "y", "z"];
        let range = |i: usize| format!("{} from {:e} to {:e}", axes[i], self.min[i], self.max[i]);
        Some(match bad {
            Some(i) => format!(
                "the coordinates' extent is not finite: {}, a span larger than the largest double ({:.1e}), so arithmetic on them overflows",
                range(i),
                f64::MAX
            ),
            None => format!(
                "the coordinates' extent overflows along oblique directions: {}, {}, {} (their spans add up to more than the largest double, {:.1e})",
                range(0),
                range(1),
                range(2),
                f64::MAX
            ),
        })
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

/// A chunk sink that several reader threads may call at once (chunks arrive
/// in no particular order).
pub type ParChunkSink<'a> = dyn Fn(&[DVec3]) -> Result<()> + Sync + 'a;

/// A uniform random sample of a source's finite points.
#[derive(Debug, Clone, Default)]
pub struct PointSample {
    /// The sampled points (at most the requested number).
    pub points: Vec<DVec3>,
    /// How many finite points the sample was drawn from (the whole cloud).
    pub population: u64,
}

/// A coordinate reference system found in the file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CrsInfo {
    /// Human-readable name (from the WKT or the GeoTIFF citation).
    pub name: Option<String>,
    /// EPSG code, when the GeoTIFF keys (or the WKT authority) give one.
    pub epsg: Option<u32>,
    /// The full OGC WKT, when the file carries it.
    pub wkt: Option<String>,
    /// Where it came from: `"wkt_vlr"`, `"geotiff_vlr"` (LAS) or `"comment"` (PLY).
    pub source: String,
}

/// Facts beyond [`SourceInfo`] that `xsect info` reports.
#[derive(Debug, Clone, Default)]
pub struct SourceDetails {
    /// Non-fatal oddities found while opening (e.g. a VLR count larger than the VLRs present).
    pub warnings: Vec<String>,
    /// The CRS in structured form (its summary is in [`SourceInfo::crs`]).
    pub crs: Option<CrsInfo>,
    /// Bytes per point record (LAS record length, binary PLY vertex stride).
    pub record_length: Option<u64>,
    /// True when points can be read by index (uncompressed LAS, binary PLY).
    pub random_access: bool,
}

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

    /// Streams every finite point using up to `threads` threads; chunks reach
    /// `sink` from several threads at once and in no particular order.
    ///
    /// Random-access formats (uncompressed LAS, binary PLY) split the records
    /// into `threads` ranges; LAZ decompresses chunks in parallel when
    /// `threads > 1`; the default reads on the calling thread.
    fn read_parallel(
        &self,
        chunk_points: usize,
        threads: usize,
        sink: &ParChunkSink<'_>,
    ) -> Result<ReadStats> {
        let _ = threads;
        let mut f = |c: &[DVec3]| sink(c);
        self.read(chunk_points, &mut f)
    }

    /// Whether [`PointSource::read_part`] really splits the records (random
    /// access: uncompressed LAS, fixed-stride binary PLY).
    fn can_read_parts(&self) -> bool {
        false
    }

    /// Streams the finite points of part `part` of `parts` contiguous parts
    /// of the records, in file order: parts `0..parts` in turn read exactly
    /// what [`PointSource::read`] reads, and the same `parts` always splits
    /// the same way (two passes can rely on it). Without
    /// [`PointSource::can_read_parts`], part 0 is the whole file and every
    /// other part is empty.
    fn read_part(
        &self,
        part: usize,
        parts: usize,
        chunk_points: usize,
        sink: &mut ChunkSink<'_>,
    ) -> Result<ReadStats> {
        let _ = parts;
        read_part_whole(self, part, chunk_points, sink)
    }

    /// Draws a uniform random sample of at most `max_points` finite points
    /// (seeded, reproducible). The default streams the whole file once
    /// (reservoir sampling); random-access formats read only the sampled records.
    fn sample(&self, max_points: usize, seed: u64) -> Result<PointSample> {
        let mut reservoir = Reservoir::new(max_points, seed);
        self.read(1 << 16, &mut |c: &[DVec3]| {
            for p in c {
                reservoir.offer(*p);
            }
            Ok(())
        })?;
        Ok(reservoir.finish())
    }

    /// The whole file's bytes, when the source reads them from a memory
    /// mapping it holds (uncompressed LAS, PLY): pass 1 hashes them as it
    /// reads (`source::hash::ShareHasher`) instead of mapping the file
    /// again for the resume fingerprint.
    fn mapped_bytes(&self) -> Option<&[u8]> {
        None
    }

    /// Warnings, structured CRS and layout facts for `xsect info`.
    fn details(&self) -> SourceDetails {
        SourceDetails::default()
    }

    /// Every per-point attribute, for `xsect info`: [`SourceInfo::attributes`]
    /// unless it holds only the first ones (a PLY vertex element of more
    /// than [`ply::header::NAMES_KEPT`] properties, whose names are read
    /// again from the header here rather than kept while a run goes).
    fn all_attributes(&self) -> Vec<String> {
        self.info().attributes.clone()
    }
}

/// [`PointSource::read_part`] of a source that cannot split its records:
/// part 0 is the whole file, every other part is empty.
pub(crate) fn read_part_whole<S: PointSource + ?Sized>(
    src: &S,
    part: usize,
    chunk_points: usize,
    sink: &mut ChunkSink<'_>,
) -> Result<ReadStats> {
    if part == 0 {
        src.read(chunk_points, sink)
    } else {
        Ok(ReadStats::default())
    }
}

/// Opens `path`, detecting the format from the file's content.
///
/// The file is memory-mapped; the returned source can be read any number of
/// times. Structural problems (bad magic, truncated point data, counts larger
/// than the file holds, unsupported versions…) are reported here, before any
/// point is read.
pub fn open(path: &Path) -> Result<Box<dyn PointSource>> {
    let bytes = FileBytes::map(path)?;
    open_bytes(path, bytes)
}

/// Opens an in-memory file (`path` only names it in messages and picks the
/// text tie-breaker by extension). Used by tests and fuzz targets.
pub fn open_bytes(path: &Path, bytes: FileBytes) -> Result<Box<dyn PointSource>> {
    match detect::detect(path, &bytes)? {
        detect::Detected::Las => las::open(path, bytes),
        detect::Detected::Ply => Ok(Box::new(ply::PlySource::open(path, bytes)?)),
        detect::Detected::Xyz => Ok(Box::new(xyz::XyzSource::open(path, bytes)?)),
    }
}

/// Points handed from the reader to the binner in one message.
pub const CHUNK_POINTS: usize = 32 * 1024;

pub mod bytes;
pub mod cache;
pub mod detect;
mod emit;
pub mod hash;
pub mod info;
mod kernels;
pub mod las;
pub mod ply;
pub mod sigbus;
pub mod spacing;
pub mod xyz;

pub use bytes::FileBytes;
pub(crate) use emit::{merge_stats, Emitter, Reservoir};
