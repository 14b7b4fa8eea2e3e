//! ASCII PLY bodies: a stream of whitespace-separated tokens (records are
//! normally one per line, but only the token order matters), with the line
//! number kept for error messages. CR, LF and CRLF line ends are accepted.

use std::path::Path;

use glam::DVec3;

use super::header::{shown, walk_to_vertices, Field, PlyHeader, Scalar};
use super::VertexLayout;
use crate::error::Location;
use crate::source::{Emitter, ReadStats};
use crate::{Error, Result};

/// A token reader over a text body.
pub(crate) struct Tokens<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: u64,
}

impl<'a> Tokens<'a> {
    pub(crate) fn new(bytes: &'a [u8], pos: usize, line: u64) -> Self {
        Tokens { bytes, pos, line }
    }

    /// The next token, or None at the end of the file.
    #[inline]
    pub(crate) fn next_token(&mut self) -> Option<&'a [u8]> {
        let b = self.bytes;
        while self.pos < b.len() {
            match b[self.pos] {
                b'\n' => self.line += 1,
                b'\r' => {
                    if b.get(self.pos + 1) != Some(&b'\n') {
                        self.line += 1;
                    }
                }
                b' ' | b'\t' | 0x0b | 0x0c => {}
                _ => break,
            }
            self.pos += 1;
        }
        if self.pos >= b.len() {
            return None;
        }
        let start = self.pos;
        while self.pos < b.len() && !b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        Some(&b[start..self.pos])
    }

    /// The current 1-based line number.
    pub(crate) fn line(&self) -> u64 {
        self.line
    }
}

fn err_at(path: &Path, line: u64, what: String) -> Error {
    Error::bad_input(
        path,
        Some(Location::Line(line)),
        what,
        "fix or re-export the file; ASCII PLY records are whitespace-separated numbers, one record per line",
    )
}

/// Parses a token of PLY type `ty` as f64 (integers must be integers;
/// `float` values are rounded to f32 like a binary body would store them).
#[inline]
fn parse_value(tok: &[u8], ty: Scalar) -> Option<f64> {
    let s = std::str::from_utf8(tok).ok()?;
    match ty {
        // Honour the declared precision, as binary bodies do.
        Scalar::F32 => s.parse::<f32>().ok().map(f64::from),
        Scalar::F64 => s.parse::<f64>().ok(),
        _ => s.parse::<i64>().ok().map(|v| v as f64),
    }
}

#[inline]
fn next_or_eof<'a>(path: &Path, t: &mut Tokens<'a>, what: &dyn Fn() -> String) -> Result<&'a [u8]> {
    let line = t.line();
    t.next_token()
        .ok_or_else(|| err_at(path, line, format!("the file ends early: {}", what())))
}

/// Skips one list at the tokens: its length, then that many values.
/// `record` names the record (for a bad length), `what` says what is
/// missing at the end of the file.
fn skip_list(
    path: &Path,
    t: &mut Tokens<'_>,
    count: Scalar,
    record: &dyn Fn() -> String,
    what: &dyn Fn() -> String,
) -> Result<()> {
    let line = t.line();
    let tok = next_or_eof(path, t, what)?;
    let n = parse_value(tok, count)
        .filter(|n| *n >= 0.0)
        .ok_or_else(|| {
            err_at(
                path,
                line,
                format!(
                    "list length `{}` in {} is not a non-negative integer",
                    String::from_utf8_lossy(&tok[..tok.len().min(40)]),
                    record()
                ),
            )
        })?;
    for _ in 0..n as u64 {
        next_or_eof(path, t, what)?;
    }
    Ok(())
}

/// Walks record `rec` of `fields` at the tokens: parses the x, y, z it reads
/// into `vals` (only vertex records read any) and skips the other values.
/// `record` names the record (for a bad list length), `what` says what is
/// missing at the end of the file.
#[inline]
fn walk_record(
    path: &Path,
    t: &mut Tokens<'_>,
    fields: &[Field],
    vals: &mut [f64; 3],
    rec: u64,
    record: &dyn Fn() -> String,
    what: &dyn Fn() -> String,
) -> Result<()> {
    for f in fields {
        match *f {
            Field::Skip(n) => {
                for _ in 0..n {
                    next_or_eof(path, t, what)?;
                }
            }
            Field::Read { axis, ty } => {
                let line = t.line();
                let tok = next_or_eof(path, t, what)?;
                let axis = usize::from(axis);
                vals[axis] = parse_value(tok, ty).ok_or_else(|| {
                    err_at(
                        path,
                        t.line().max(line),
                        format!(
                            "malformed number `{}` for `{}` ({ty:?}) in vertex {rec}",
                            String::from_utf8_lossy(&tok[..tok.len().min(40)]),
                            ["x", "y", "z"][axis]
                        ),
                    )
                })?;
            }
            Field::List { count, .. } => skip_list(path, t, count, record, what)?,
        }
    }
    Ok(())
}

/// Skips the records of the elements before the vertices; returns the
/// vertex layout, starting where the vertices do.
pub fn locate_vertices(path: &Path, bytes: &[u8], h: &PlyHeader) -> Result<VertexLayout> {
    let mut t = Tokens::new(bytes, h.body_offset, h.body_line);
    let rec = walk_to_vertices(path, bytes, h, &mut |name, count, fields| {
        // an element without properties has empty records: nothing to
        // skip, however many it declares (counting them one by one would
        // take as long as a count of 10^18 says)
        if fields.is_empty() {
            return Ok(());
        }
        for rec in 0..count {
            let record = || format!("`{}` record {rec} of {count}", shown(name));
            let what = || format!("missing values in {}", record());
            walk_record(path, &mut t, fields, &mut [0.0; 3], rec, &record, &what)?;
        }
        Ok(())
    })?;
    // Position just before the first vertex token (keep the line count right).
    Ok(VertexLayout {
        count: rec.count,
        types: rec.types,
        start: t.pos,
        start_line: t.line,
        stride: None,
        offsets: [0; 3],
        fields: rec.fields,
    })
}

/// Reads all vertices to `sink`.
pub fn read_vertices(
    path: &Path,
    bytes: &[u8],
    v: &VertexLayout,
    chunk_points: usize,
    sink: &mut dyn FnMut(&[DVec3]) -> Result<()>,
) -> Result<ReadStats> {
    let mut t = Tokens::new(bytes, v.start, v.start_line);
    let mut em = Emitter::new(chunk_points, |c: &[DVec3]| sink(c));
    let mut vals = [0.0f64; 3];
    for rec in 0..v.count {
        let record = || format!("vertex {rec} of {}", v.count);
        let what = || format!("{} is incomplete", record());
        walk_record(path, &mut t, &v.fields, &mut vals, rec, &record, &what)?;
        em.push(DVec3::from_array(vals))?;
    }
    let mut s = em.finish(true)?;
    s.bytes = (t.pos - v.start) as u64;
    Ok(s)
}
