//! XYZ text (`.xyz`, `.txt`, `.pts`, `.csv`): one point per line, the first
//! three numeric columns are x, y, z; columns are separated by whitespace,
//! commas or semicolons. Blank lines and lines starting with `#` or `//` are
//! skipped. The first non-blank line may be a header (column names, or the
//! point count of a `.pts` file): it is skipped when it does not start with
//! three numbers. Any later line that does not is an error naming the line.
//! A UTF-8 byte-order mark at the start is skipped. Numbers written with
//! decimal commas (`1,5 2,25 3,0`, `1,5;2,25;3,0`) are refused with a hint,
//! not read as six columns: a comma is a column separator here.

use std::path::Path;

use glam::DVec3;

use super::{ChunkSink, Emitter, FileBytes, Format, PointSource, ReadStats, SourceInfo};
use crate::error::Location;
use crate::{Error, Result};

/// A text point file.
#[derive(Debug)]
pub struct XyzSource {
    info: SourceInfo,
    bytes: FileBytes,
}

fn is_sep(c: u8) -> bool {
    c == b',' || c == b';' || c.is_ascii_whitespace()
}

/// The first three numeric columns of `line`, if it has them.
fn parse_xyz(line: &[u8]) -> Option<DVec3> {
    let mut v = [0.0f64; 3];
    let mut it = line.split(|&c| is_sep(c)).filter(|f| !f.is_empty());
    for slot in &mut v {
        let f = it.next()?;
        *slot = std::str::from_utf8(f).ok()?.parse::<f64>().ok()?;
    }
    Some(DVec3::from_array(v))
}

/// True when `line` reads as numbers written with decimal commas: split at
/// whitespace and semicolons only it has at least three fields, each of the
/// first three is a number once its (single) comma, between two digits,
/// becomes a point, and at least one of them has such a comma. (`1,2,3` and
/// `1.5, 2.5, 3.5` are plain comma-separated columns and do not match.)
fn decimal_commas(line: &[u8]) -> bool {
    if !line.iter().any(|&c| c == b';' || c.is_ascii_whitespace()) {
        return false;
    }
    let mut fields = line
        .split(|&c| c == b';' || c.is_ascii_whitespace())
        .filter(|f| !f.is_empty());
    let mut with_comma = 0;
    for _ in 0..3 {
        let Some(f) = fields.next() else {
            return false;
        };
        let mut commas = f.iter().enumerate().filter(|(_, &c)| c == b',');
        let mut field = f.to_vec();
        if let Some((k, _)) = commas.next() {
            let digit = |i: Option<usize>| i.and_then(|i| f.get(i)).is_some_and(u8::is_ascii_digit);
            if commas.next().is_some() || !digit(k.checked_sub(1)) || !digit(Some(k + 1)) {
                return false;
            }
            field[k] = b'.';
            with_comma += 1;
        }
        let number = std::str::from_utf8(&field)
            .ok()
            .and_then(|s| s.parse::<f64>().ok());
        if number.is_none() {
            return false;
        }
    }
    with_comma > 0
}

fn is_comment(line: &[u8]) -> bool {
    line.starts_with(b"#") || line.starts_with(b"//")
}

fn trim(line: &[u8]) -> &[u8] {
    let s = line
        .iter()
        .position(|c| !c.is_ascii_whitespace())
        .unwrap_or(line.len());
    let e = line
        .iter()
        .rposition(|c| !c.is_ascii_whitespace())
        .map_or(s, |i| i + 1);
    &line[s..e.max(s)]
}

/// Lines with their 1-based numbers (LF, CRLF or CR line ends).
fn lines(bytes: &[u8]) -> impl Iterator<Item = (u64, &[u8])> {
    let cr_only = !bytes[..bytes.len().min(65536)].contains(&b'\n') && bytes.contains(&b'\r');
    let sep = if cr_only { b'\r' } else { b'\n' };
    bytes
        .split(move |&c| c == sep)
        .enumerate()
        .map(|(i, l)| (i as u64 + 1, l))
}

/// True when one of the first few data lines starts with three numbers.
pub fn has_numeric_data(bytes: &[u8]) -> bool {
    let bytes = super::detect::strip_bom(bytes);
    let head = &bytes[..bytes.len().min(65536)];
    lines(head)
        .map(|(_, l)| trim(l))
        .filter(|l| !l.is_empty() && !is_comment(l))
        .take(2)
        .any(|l| parse_xyz(l).is_some())
}

impl XyzSource {
    /// Opens a text point file.
    pub fn open(path: &Path, bytes: FileBytes) -> Result<XyzSource> {
        let info = SourceInfo {
            path: path.to_path_buf(),
            format: Format::Xyz,
            version: None,
            point_format: None,
            point_count: None,
            bounds: None,
            scale: None,
            offset: None,
            attributes: vec!["x".into(), "y".into(), "z".into()],
            crs: None,
            file_size: bytes.len_u64(),
        };
        let src = XyzSource { info, bytes };
        // Check the first lines now, so a wrong file fails at open.
        let head_len = src.bytes.len().min(4096);
        let head = &src.bytes[..head_len];
        let cut = if head_len < src.bytes.len() {
            head.iter()
                .rposition(|&c| c == b'\n' || c == b'\r')
                .unwrap_or(0)
        } else {
            head_len
        };
        src.scan(&head[..cut], &mut |_| Ok(()))?;
        Ok(src)
    }

    /// Parses `bytes` line by line, handing each point to `f`.
    fn scan(&self, bytes: &[u8], f: &mut dyn FnMut(DVec3) -> Result<()>) -> Result<()> {
        // a byte-order mark is no part of the first line (line numbers stay)
        let bytes = super::detect::strip_bom(bytes);
        let mut seen_data = false;
        for (no, raw) in lines(bytes) {
            let l = trim(raw);
            if l.is_empty() || is_comment(l) {
                continue;
            }
            match parse_xyz(l) {
                Some(_) if l.contains(&b',') && decimal_commas(l) => {
                    let shown = String::from_utf8_lossy(&l[..l.len().min(60)]).to_string();
                    return Err(Error::bad_input(
                        self.path(),
                        Some(Location::Line(no)),
                        format!("the line `{shown}` looks like numbers with decimal commas (`1,5` for 1.5); xsect reads a comma as a column separator, so it would read other coordinates"),
                        "write the numbers with decimal points, e.g. `sed -E 's/([0-9]),([0-9])/\\1.\\2/g' in.xyz > fixed.xyz`, or export the cloud again with `.` as the decimal separator",
                    ));
                }
                Some(p) => {
                    seen_data = true;
                    f(p)?;
                }
                None if !seen_data && no <= 1 + first_content_line(bytes) => {}
                None => {
                    let shown = String::from_utf8_lossy(&l[..l.len().min(60)]).to_string();
                    return Err(Error::bad_input(
                        self.path(),
                        Some(Location::Line(no)),
                        format!("malformed point line `{shown}`: expected at least three numbers (x y z)"),
                        "fix the line, or remove it; columns may be separated by spaces, tabs, commas or semicolons",
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Line number of the first non-blank, non-comment line (the header candidate).
fn first_content_line(bytes: &[u8]) -> u64 {
    lines(bytes)
        .find(|(_, l)| {
            let t = trim(l);
            !t.is_empty() && !is_comment(t)
        })
        .map_or(1, |(n, _)| n)
        .saturating_sub(1)
}

impl PointSource for XyzSource {
    fn info(&self) -> &SourceInfo {
        &self.info
    }

    fn read(&self, chunk_points: usize, sink: &mut ChunkSink<'_>) -> Result<ReadStats> {
        let mut em = Emitter::new(chunk_points, |c: &[DVec3]| sink(c));
        self.scan(&self.bytes, &mut |p| em.push(p))?;
        let mut s = em.finish(true)?;
        s.bytes = self.bytes.len_u64();
        Ok(s)
    }
}
