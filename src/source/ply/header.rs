//! The PLY header: `ply`, `format`, `comment`/`obj_info`, `element`,
//! `property` (scalar or list) and `end_header`, with CR, LF or CRLF line ends.

use std::path::Path;

use crate::error::Location;
use crate::{Error, Result};

/// The largest header xsect will look through for `end_header`.
pub const MAX_HEADER_BYTES: usize = 16 << 20;

/// Body encodings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// Whitespace-separated text.
    Ascii,
    /// Binary, little-endian.
    BinaryLittleEndian,
    /// Binary, big-endian.
    BinaryBigEndian,
}

impl Encoding {
    /// The keyword as written in the header.
    pub fn keyword(self) -> &'static str {
        match self {
            Encoding::Ascii => "ascii",
            Encoding::BinaryLittleEndian => "binary_little_endian",
            Encoding::BinaryBigEndian => "binary_big_endian",
        }
    }
}

/// PLY scalar types.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scalar {
    /// int8 / char
    I8,
    /// uint8 / uchar
    U8,
    /// int16 / short
    I16,
    /// uint16 / ushort
    U16,
    /// int32 / int
    I32,
    /// uint32 / uint
    U32,
    /// float32 / float
    F32,
    /// float64 / double
    F64,
}

impl Scalar {
    /// Parses a type name, aliases included.
    pub fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    /// Size in bytes in a binary body.
    pub fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    /// True for the integer types.
    pub fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }

    /// Decodes one value from the start of `b` (at least `size()` bytes).
    #[inline]
    pub fn decode(self, b: &[u8], big_endian: bool) -> f64 {
        macro_rules! get {
            ($t:ty, $n:expr) => {{
                let mut a = [0u8; $n];
                a.copy_from_slice(&b[..$n]);
                if big_endian {
                    <$t>::from_be_bytes(a) as f64
                } else {
                    <$t>::from_le_bytes(a) as f64
                }
            }};
        }
        match self {
            Scalar::I8 => f64::from(b[0] as i8),
            Scalar::U8 => f64::from(b[0]),
            Scalar::I16 => get!(i16, 2),
            Scalar::U16 => get!(u16, 2),
            Scalar::I32 => get!(i32, 4),
            Scalar::U32 => get!(u32, 4),
            Scalar::F32 => get!(f32, 4),
            Scalar::F64 => get!(f64, 8),
        }
    }
}

/// One property of an element.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Property {
    /// `property TYPE NAME`
    Scalar {
        /// Name.
        name: String,
        /// Type.
        ty: Scalar,
    },
    /// `property list COUNT_TYPE ITEM_TYPE NAME`
    List {
        /// Name.
        name: String,
        /// Type of the item count.
        count: Scalar,
        /// Type of the items.
        item: Scalar,
    },
}

impl Property {
    /// The property's name.
    pub fn name(&self) -> &str {
        match self {
            Property::Scalar { name, .. } | Property::List { name, .. } => name,
        }
    }
}

/// One `element` with its properties.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Element {
    /// Name (`vertex`, `face`, …).
    pub name: String,
    /// Declared record count.
    pub count: u64,
    /// Properties in record order.
    pub properties: Vec<Property>,
}

impl Element {
    /// Bytes per record in a binary body, if no property is a list.
    pub fn fixed_size(&self) -> Option<usize> {
        self.properties
            .iter()
            .map(|p| match p {
                Property::Scalar { ty, .. } => Some(ty.size()),
                Property::List { .. } => None,
            })
            .sum()
    }
}

/// A parsed PLY header.
#[derive(Debug, Clone, PartialEq)]
pub struct PlyHeader {
    /// Body encoding.
    pub encoding: Encoding,
    /// Format version (normally "1.0").
    pub version: String,
    /// Elements in body order.
    pub elements: Vec<Element>,
    /// `comment` lines.
    pub comments: Vec<String>,
    /// Byte offset of the body (just past the `end_header` line end).
    pub body_offset: usize,
    /// 1-based line number of the body's first line (ASCII bodies).
    pub body_line: u64,
}

impl PlyHeader {
    /// Parses the header at the start of `bytes`.
    pub fn parse(path: &Path, bytes: &[u8]) -> Result<PlyHeader> {
        let line_err = |line: u64, what: String, hint: &str| {
            Error::bad_input(path, Some(Location::Line(line)), what, hint)
        };
        if !bytes.starts_with(b"ply") {
            return Err(Error::bad_input(
                path,
                Some(Location::Byte(0)),
                "wrong magic: a PLY file starts with the line `ply`",
                "this is not a PLY file",
            ));
        }
        // The line-end style of the magic line decides the header's line end.
        let (term, tlen): (&[u8], usize) = {
            let after = &bytes[3..];
            let ws = after
                .iter()
                .take_while(|&&c| c == b' ' || c == b'\t')
                .count();
            match &after[ws..] {
                [b'\r', b'\n', ..] => (b"\r\n", 2),
                [b'\r', ..] => (b"\r", 1),
                [b'\n', ..] => (b"\n", 1),
                _ => {
                    return Err(line_err(
                        1,
                        "the first line must be exactly `ply`".into(),
                        "this is not a PLY file",
                    ));
                }
            }
        };
        let limit = bytes.len().min(MAX_HEADER_BYTES);
        let mut pos = 0usize;
        let mut line_no = 0u64;
        let mut encoding = None;
        let mut version = String::new();
        let mut elements: Vec<Element> = Vec::new();
        let mut comments = Vec::new();
        loop {
            line_no += 1;
            if pos >= limit {
                return Err(line_err(
                    line_no,
                    if limit == MAX_HEADER_BYTES {
                        format!("no `end_header` line within the first {MAX_HEADER_BYTES} bytes")
                    } else {
                        "the header has no `end_header` line (file ends inside the header)".into()
                    },
                    "the file is truncated or not a PLY file",
                ));
            }
            let rest = &bytes[pos..limit];
            let (line, next) = match rest.windows(tlen).position(|w| w == term) {
                Some(i) => (&rest[..i], pos + i + tlen),
                None => (rest, limit),
            };
            pos = next;
            let text = String::from_utf8_lossy(line);
            // CRLF files read as LF leave a `\r`; any whitespace separates words.
            let mut words = text.split_ascii_whitespace();
            let Some(key) = words.next() else { continue };
            match key {
                "ply" if line_no == 1 => {}
                "format" => {
                    let enc = words.next().unwrap_or("");
                    encoding =
                        Some(match enc {
                            "ascii" => Encoding::Ascii,
                            "binary_little_endian" => Encoding::BinaryLittleEndian,
                            "binary_big_endian" => Encoding::BinaryBigEndian,
                            other => return Err(line_err(
                                line_no,
                                format!("unknown PLY format `{other}`"),
                                "PLY formats are ascii, binary_little_endian and binary_big_endian",
                            )),
                        });
                    version = words.next().unwrap_or("").to_string();
                }
                "comment" | "obj_info" => {
                    if key == "comment" {
                        comments.push(text.trim_start()[7..].trim().to_string());
                    }
                }
                "element" => {
                    let name = words.next().unwrap_or("").to_string();
                    let count = words
                        .next()
                        .and_then(|c| c.parse::<u64>().ok())
                        .ok_or_else(|| {
                            line_err(
                                line_no,
                                format!("element `{name}` has no valid count"),
                                "write `element NAME COUNT`",
                            )
                        })?;
                    elements.push(Element {
                        name,
                        count,
                        properties: Vec::new(),
                    });
                }
                "property" => {
                    let Some(el) = elements.last_mut() else {
                        return Err(line_err(
                            line_no,
                            "`property` before any `element`".into(),
                            "the header is malformed",
                        ));
                    };
                    let w: Vec<&str> = words.collect();
                    let bad_ty = |t: &str| {
                        line_err(
                            line_no,
                            format!("unknown PLY property type `{t}`"),
                            "types are char/int8, uchar/uint8, short/int16, ushort/uint16, int/int32, uint/uint32, float/float32, double/float64",
                        )
                    };
                    let prop = match w.as_slice() {
                        ["list", c, i, name] => {
                            let count = Scalar::parse(c).ok_or_else(|| bad_ty(c))?;
                            if !count.is_integer() {
                                return Err(line_err(line_no, format!("list count type `{c}` is not an integer type"), "the header is malformed"));
                            }
                            Property::List {
                                name: name.to_string(),
                                count,
                                item: Scalar::parse(i).ok_or_else(|| bad_ty(i))?,
                            }
                        }
                        [t, name] => Property::Scalar {
                            name: name.to_string(),
                            ty: Scalar::parse(t).ok_or_else(|| bad_ty(t))?,
                        },
                        _ => {
                            return Err(line_err(line_no, format!("malformed property line `{}`", text.trim()), "write `property TYPE NAME` or `property list COUNT_TYPE ITEM_TYPE NAME`"))
                        }
                    };
                    el.properties.push(prop);
                }
                "end_header" => break,
                other => {
                    return Err(line_err(
                        line_no,
                        format!("unexpected header keyword `{other}`"),
                        "the header is malformed (or `end_header` is missing)",
                    ))
                }
            }
        }
        let Some(encoding) = encoding else {
            return Err(line_err(
                2,
                "the header has no `format` line".into(),
                "add `format ascii 1.0` (or binary_little_endian)",
            ));
        };
        Ok(PlyHeader {
            encoding,
            version,
            elements,
            comments,
            body_offset: pos,
            body_line: line_no + 1,
        })
    }
}
