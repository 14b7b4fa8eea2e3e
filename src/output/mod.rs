//! Writers: `curves.jsonl` and the CAD / visual formats.
//!
//! All writers implement [`CurveSink`]: the pipeline pushes finished slice
//! records into it in slice order, one at a time, so memory does not grow with
//! the number of slices. After each record the pipeline may ask for a
//! [`CurveSink::checkpoint`], the byte offset up to which the output is final;
//! a resumed run truncates the file there and goes on, which makes resumed
//! outputs byte-identical to uninterrupted ones.

use crate::record::SliceRecord;
use crate::Result;

/// A destination for finished slices, fed in slice order.
pub trait CurveSink {
    /// Writes one slice's record.
    fn write_slice(&mut self, record: &SliceRecord) -> Result<()>;

    /// Flushes and returns the byte offset up to which the output is complete.
    fn checkpoint(&mut self) -> Result<u64>;

    /// Writes any trailer and flushes; called once after the last slice.
    fn finish(&mut self) -> Result<()> {
        self.checkpoint().map(|_| ())
    }
}
pub mod export;
pub mod preview;
