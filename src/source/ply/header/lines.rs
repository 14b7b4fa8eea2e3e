//! The header as a stream of meaningful lines ([`Lines`]), straight from
//! the file's bytes.

use super::*;

/// One meaningful header line (`ply`, comments, `obj_info` and blank lines
/// are passed over).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Line<'a> {
    /// `format ENCODING VERSION`
    Format {
        /// Body encoding.
        encoding: Encoding,
        /// The version word (normally `1.0`; empty when missing).
        version: &'a [u8],
    },
    /// `element NAME COUNT`
    Element {
        /// Name.
        name: &'a [u8],
        /// Declared record count.
        count: u64,
    },
    /// `property …` (always after an `element`).
    Property(Property<'a>),
    /// `end_header`
    End,
}

/// The header's lines, parsed one at a time from the file's bytes.
pub struct Lines<'a> {
    pub(super) path: &'a Path,
    bytes: &'a [u8],
    term: &'static [u8],
    limit: usize,
    pos: usize,
    line: u64,
    in_element: bool,
}

impl<'a> Lines<'a> {
    /// Checks the magic line and starts before it.
    pub fn new(path: &'a Path, bytes: &'a [u8]) -> Result<Lines<'a>> {
        if !bytes.starts_with(b"ply") {
            return Err(Error::bad_input(
                path,
                Some(Location::Byte(0)),
                "wrong magic: a PLY file starts with the line `ply`",
                "this is not a PLY file: give xsect a PLY, LAS, LAZ or XYZ file",
            ));
        }
        // The line-end style of the magic line decides the header's line end.
        let after = &bytes[3..];
        let ws = after
            .iter()
            .take_while(|&&c| c == b' ' || c == b'\t')
            .count();
        let term: &'static [u8] = match &after[ws..] {
            [b'\r', b'\n', ..] => b"\r\n",
            [b'\r', ..] => b"\r",
            [b'\n', ..] => b"\n",
            _ => {
                return Err(Error::bad_input(
                    path,
                    Some(Location::Line(1)),
                    "the first line must be exactly `ply`",
                    "this is not a PLY file: give xsect a PLY, LAS, LAZ or XYZ file",
                ));
            }
        };
        Ok(Lines {
            path,
            bytes,
            term,
            limit: bytes.len().min(MAX_HEADER_BYTES),
            pos: 0,
            line: 0,
            in_element: false,
        })
    }

    /// The 1-based number of the line last returned.
    pub fn line(&self) -> u64 {
        self.line
    }

    /// The byte offset just past the line last returned (after
    /// [`Line::End`]: the body's first byte).
    pub fn offset(&self) -> usize {
        self.pos
    }

    fn err(&self, what: String, hint: &str) -> Error {
        Error::bad_input(self.path, Some(Location::Line(self.line)), what, hint)
    }

    /// The next meaningful line; an error where a line is malformed or the
    /// header ends without `end_header`.
    pub fn next_line(&mut self) -> Result<Line<'a>> {
        loop {
            self.line += 1;
            if self.pos >= self.limit {
                return Err(self.err(
                    if self.limit == MAX_HEADER_BYTES {
                        format!("no `end_header` line within the first {MAX_HEADER_BYTES} bytes")
                    } else {
                        "the header has no `end_header` line (file ends inside the header)".into()
                    },
                    "the file is truncated or not a PLY file: copy or export it again",
                ));
            }
            let rest = &self.bytes[self.pos..self.limit];
            let tlen = self.term.len();
            let line = match rest.windows(tlen).position(|w| w == self.term) {
                Some(i) => {
                    self.pos += i + tlen;
                    &rest[..i]
                }
                None => {
                    self.pos = self.limit;
                    rest
                }
            };
            // CRLF files read as LF leave a `\r`; any whitespace separates words.
            let mut words = line
                .split(|c| c.is_ascii_whitespace())
                .filter(|w| !w.is_empty());
            let Some(key) = words.next() else { continue };
            match key {
                b"ply" if self.line == 1 => {}
                b"comment" | b"obj_info" => {}
                b"format" => {
                    let enc = words.next().unwrap_or(b"");
                    let encoding =
                        match enc {
                            b"ascii" => Encoding::Ascii,
                            b"binary_little_endian" => Encoding::BinaryLittleEndian,
                            b"binary_big_endian" => Encoding::BinaryBigEndian,
                            other => return Err(self.err(
                                format!("unknown PLY format `{}`", shown(other)),
                                "PLY formats are ascii, binary_little_endian and binary_big_endian",
                            )),
                        };
                    let version = words.next().unwrap_or(b"");
                    return Ok(Line::Format { encoding, version });
                }
                b"element" => {
                    let name = words.next().unwrap_or(b"");
                    let count = words
                        .next()
                        .and_then(|c| std::str::from_utf8(c).ok())
                        .and_then(|c| c.parse::<u64>().ok());
                    let Some(count) = count else {
                        return Err(self.err(
                            format!("element `{}` has no valid count", shown(name)),
                            "write `element NAME COUNT`",
                        ));
                    };
                    self.in_element = true;
                    return Ok(Line::Element { name, count });
                }
                b"property" => {
                    if !self.in_element {
                        return Err(self.err(
                            "`property` before any `element`".into(),
                            "the header is malformed: put each `property` line after its `element` line",
                        ));
                    }
                    let mut w: [&[u8]; 4] = [b""; 4];
                    let mut n = 0;
                    for word in words {
                        if n < w.len() {
                            w[n] = word;
                        }
                        n += 1;
                    }
                    let ty = |t: &[u8]| {
                        Scalar::parse(t).ok_or_else(|| {
                            self.err(
                                format!("unknown PLY property type `{}`", shown(t)),
                                "types are char/int8, uchar/uint8, short/int16, ushort/uint16, int/int32, uint/uint32, float/float32, double/float64",
                            )
                        })
                    };
                    let prop = match (n, w) {
                        (4, [b"list", c, i, name]) => {
                            let count = ty(c)?;
                            if !count.is_integer() {
                                return Err(self.err(
                                    format!("list count type `{}` is not an integer type", shown(c)),
                                    "use an integer count type (uchar, ushort, uint) or export the file again",
                                ));
                            }
                            Property::List {
                                name,
                                count,
                                item: ty(i)?,
                            }
                        }
                        (2, [t, name, ..]) => Property::Scalar { name, ty: ty(t)? },
                        _ => {
                            return Err(self.err(
                                format!(
                                    "malformed property line `{}`",
                                    shown(line.trim_ascii())
                                ),
                                "write `property TYPE NAME` or `property list COUNT_TYPE ITEM_TYPE NAME`",
                            ))
                        }
                    };
                    return Ok(Line::Property(prop));
                }
                b"end_header" => return Ok(Line::End),
                other => {
                    return Err(self.err(
                        format!("unexpected header keyword `{}`", shown(other)),
                        "the header is malformed (or `end_header` is missing): fix the header or export the file again",
                    ))
                }
            }
        }
    }
}
