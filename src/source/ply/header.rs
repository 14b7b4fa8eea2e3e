//! The PLY header: `ply`, `format`, `comment`/`obj_info`, `element`,
//! `property` (scalar or list) and `end_header`, with CR, LF or CRLF line ends.
//!
//! The header is read as a stream of lines ([`Lines`]) straight from the
//! file's bytes, and only what the readers need is kept, so that a header
//! declaring a million properties or elements costs next to nothing
//! (issue 15): [`PlyHeader`] holds the format, where the body starts, the
//! vertex element's place and count, and the first [`NAMES_KEPT`] element
//! and vertex property names (for messages and `xsect info`), not a record
//! per element or property. The readers walk the lines again
//! ([`walk_to_vertices`]): each element before the vertices becomes a
//! record of [`Field`]s (consecutive scalars merged into one skip; one field
//! per list property), its records are skipped and the fields dropped, and
//! the vertex element becomes the record the reader keeps (x, y, z, the
//! skips between them and its lists). Elements after the vertices are only
//! checked.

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
    pub fn parse(s: &[u8]) -> Option<Scalar> {
        Some(match s {
            b"char" | b"int8" => Scalar::I8,
            b"uchar" | b"uint8" => Scalar::U8,
            b"short" | b"int16" => Scalar::I16,
            b"ushort" | b"uint16" => Scalar::U16,
            b"int" | b"int32" => Scalar::I32,
            b"uint" | b"uint32" => Scalar::U32,
            b"float" | b"float32" => Scalar::F32,
            b"double" | b"float64" => Scalar::F64,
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

/// How many element names and vertex property names a [`PlyHeader`] keeps
/// (for messages and `xsect info`); the rest are only counted.
pub const NAMES_KEPT: usize = 64;

/// Header words longer than this are cut (with `…`) where they are kept or shown.
const WORD_SHOWN: usize = 64;

/// A header word (a name, a type, a version) as text, cut to [`WORD_SHOWN`] bytes.
pub fn shown(word: &[u8]) -> String {
    if word.len() <= WORD_SHOWN {
        return String::from_utf8_lossy(word).into_owned();
    }
    let mut s = String::from_utf8_lossy(&word[..WORD_SHOWN]).into_owned();
    s.push('…');
    s
}

/// One `property` line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Property<'a> {
    /// `property TYPE NAME`
    Scalar {
        /// Name.
        name: &'a [u8],
        /// Type.
        ty: Scalar,
    },
    /// `property list COUNT_TYPE ITEM_TYPE NAME`
    List {
        /// Name.
        name: &'a [u8],
        /// Type of the item count.
        count: Scalar,
        /// Type of the items.
        item: Scalar,
    },
}

impl<'a> Property<'a> {
    /// The property's name.
    pub fn name(&self) -> &'a [u8] {
        match *self {
            Property::Scalar { name, .. } | Property::List { name, .. } => name,
        }
    }
}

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
    path: &'a Path,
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

/// The first [`NAMES_KEPT`] names of a list (each cut to 64 bytes) and how
/// many there are.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct NameList {
    /// The first names.
    pub first: Vec<String>,
    /// How many names there are.
    pub total: u64,
    /// True when a kept name was cut.
    pub cut: bool,
}

impl NameList {
    fn push(&mut self, name: &[u8]) {
        if self.first.len() < NAMES_KEPT {
            self.cut |= name.len() > WORD_SHOWN;
            self.first.push(shown(name));
        }
        self.total += 1;
    }

    /// True when every name is kept, uncut.
    pub fn is_complete(&self) -> bool {
        !self.cut && self.first.len() as u64 == self.total
    }
}

impl std::fmt::Display for NameList {
    /// `a, b, c`, or `a, b, …, and 699 998 more`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.first.join(", "))?;
        let more = self.total - self.first.len() as u64;
        if more > 0 {
            write!(f, ", … and {more} more")?;
        }
        Ok(())
    }
}

/// The `vertex` element, as the header declares it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VertexElement {
    /// Its place among the elements (0: the first).
    pub index: u64,
    /// Declared number of vertices.
    pub count: u64,
    /// Its property names.
    pub properties: NameList,
}

/// A parsed PLY header: what the readers need, whatever its size.
#[derive(Debug, Clone, PartialEq)]
pub struct PlyHeader {
    /// Body encoding.
    pub encoding: Encoding,
    /// Format version (normally "1.0"; cut to 64 bytes).
    pub version: String,
    /// The element names.
    pub elements: NameList,
    /// The first element named `vertex`.
    pub vertex: Option<VertexElement>,
    /// Byte offset of the body (just past the `end_header` line end).
    pub body_offset: usize,
    /// 1-based line number of the body's first line (ASCII bodies).
    pub body_line: u64,
}

impl PlyHeader {
    /// Parses the header at the start of `bytes`.
    pub fn parse(path: &Path, bytes: &[u8]) -> Result<PlyHeader> {
        let mut lines = Lines::new(path, bytes)?;
        let mut encoding = None;
        let mut version = String::new();
        let mut elements = NameList::default();
        let mut vertex: Option<VertexElement> = None;
        let mut in_vertex = false;
        loop {
            match lines.next_line()? {
                Line::Format {
                    encoding: e,
                    version: v,
                } => {
                    encoding = Some(e);
                    version = shown(v);
                }
                Line::Element { name, count } => {
                    in_vertex = vertex.is_none() && name == b"vertex";
                    if in_vertex {
                        vertex = Some(VertexElement {
                            index: elements.total,
                            count,
                            properties: NameList::default(),
                        });
                    }
                    elements.push(name);
                }
                Line::Property(p) => {
                    if let Some(v) = vertex.as_mut().filter(|_| in_vertex) {
                        v.properties.push(p.name());
                    }
                }
                Line::End => break,
            }
        }
        let Some(encoding) = encoding else {
            return Err(Error::bad_input(
                path,
                Some(Location::Line(2)),
                "the header has no `format` line",
                "add `format ascii 1.0` (or binary_little_endian)",
            ));
        };
        Ok(PlyHeader {
            encoding,
            version,
            elements,
            vertex,
            body_offset: lines.offset(),
            body_line: lines.line() + 1,
        })
    }

    /// All the vertex element's property names, read from the header again
    /// (for `xsect info`; [`VertexElement::properties`] keeps the first ones).
    pub fn vertex_property_names(&self, path: &Path, bytes: &[u8]) -> Result<Vec<String>> {
        let mut names = Vec::new();
        let Some(v) = &self.vertex else {
            return Ok(names);
        };
        let mut lines = Lines::new(path, bytes)?;
        let mut element = None::<u64>;
        loop {
            match lines.next_line()? {
                Line::Element { .. } => {
                    let e = element.map_or(0, |e| e + 1);
                    if e > v.index {
                        break;
                    }
                    element = Some(e);
                }
                Line::Property(p) if element == Some(v.index) => {
                    names.push(String::from_utf8_lossy(p.name()).into_owned());
                }
                Line::End => break,
                _ => {}
            }
        }
        Ok(names)
    }
}

/// What a reader does with the next value(s) of a record. The unit of a skip
/// is the body's: bytes in a binary body, values (tokens) in an ASCII one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Field {
    /// Scalar properties xsect does not read: this many bytes (binary) or values (ASCII).
    Skip(u32),
    /// A scalar xsect reads: the vertices' x (0), y (1) or z (2).
    Read {
        /// 0, 1 or 2.
        axis: u8,
        /// Its type.
        ty: Scalar,
    },
    /// A list property: a count of type `count`, then that many `item`s.
    List {
        /// Type of the item count.
        count: Scalar,
        /// Type of the items.
        item: Scalar,
    },
}

// one list property costs a reader 8 bytes, whatever its name
const _: () = assert!(std::mem::size_of::<Field>() == 8);

/// Bytes (binary) or values (ASCII) per record when it holds no list.
pub fn fixed_size(fields: &[Field], encoding: Encoding) -> Option<u64> {
    fields
        .iter()
        .map(|f| match *f {
            Field::Skip(n) => Some(u64::from(n)),
            Field::Read { .. } if encoding == Encoding::Ascii => Some(1),
            Field::Read { ty, .. } => Some(ty.size() as u64),
            Field::List { .. } => None,
        })
        .sum()
}

/// Appends property `p` to `fields` (merging consecutive skips); with
/// `xyz`, the vertices' first scalar named x, y or z (any case) is read.
fn push_field(
    fields: &mut Vec<Field>,
    p: Property<'_>,
    encoding: Encoding,
    xyz: Option<&mut [Option<Scalar>; 3]>,
    lines: &Lines<'_>,
) -> Result<()> {
    let axis = xyz.and_then(|found| {
        let a = [b"x", b"y", b"z"]
            .iter()
            .position(|w| p.name().eq_ignore_ascii_case(*w))?;
        (found[a].is_none()).then_some((a, found))
    });
    let field = match (p, axis) {
        (Property::List { .. }, Some((a, _))) => {
            return Err(Error::bad_input(
                lines.path,
                Some(Location::Line(lines.line())),
                format!(
                    "vertex property `{}` is a list, not a number",
                    ["x", "y", "z"][a]
                ),
                "export the points with x, y and z as scalar properties",
            ))
        }
        (Property::List { count, item, .. }, None) => Field::List { count, item },
        (Property::Scalar { ty, .. }, Some((a, found))) => {
            found[a] = Some(ty);
            Field::Read { axis: a as u8, ty }
        }
        (Property::Scalar { ty, .. }, None) => {
            let n = if encoding == Encoding::Ascii {
                1
            } else {
                ty.size() as u32
            };
            if let Some(Field::Skip(m)) = fields.last_mut() {
                // at most 16 MiB of header: a run of skips fits in u32
                *m = m.saturating_add(n);
                return Ok(());
            }
            Field::Skip(n)
        }
    };
    fields.push(field);
    Ok(())
}

/// The vertex element's record as the reader keeps it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VertexRecord {
    /// Declared number of vertices.
    pub count: u64,
    /// The record's fields (reads of x, y, z, skips, lists).
    pub fields: Vec<Field>,
    /// Types of x, y, z.
    pub types: [Scalar; 3],
}

/// What [`walk_to_vertices`] hands each element before the vertices to:
/// its name, its record count and its record's fields.
pub type SkipElement<'a> = dyn FnMut(&[u8], u64, &[Field]) -> Result<()> + 'a;

/// Walks the header's lines again up to the vertex element: hands each
/// element before it to `skip` (name, count, record fields; the fields are
/// dropped afterwards) and returns the vertex record. Errors when x, y or z
/// is missing or a list.
pub fn walk_to_vertices(
    path: &Path,
    bytes: &[u8],
    h: &PlyHeader,
    skip: &mut SkipElement<'_>,
) -> Result<VertexRecord> {
    let Some(v) = &h.vertex else {
        return Err(Error::bad_input(
            path,
            Some(Location::Line(1)),
            format!(
                "the PLY header has no `vertex` element (elements: [{}])",
                h.elements
            ),
            "xsect reads the x, y, z of the `vertex` element; export the points as PLY vertices",
        ));
    };
    let mut lines = Lines::new(path, bytes)?;
    let mut fields: Vec<Field> = Vec::new();
    // the element being read: its index, name and count
    let mut current: Option<(u64, &[u8], u64)> = None;
    let mut found = [None; 3];
    loop {
        let line = lines.next_line()?;
        if let Line::Element { .. } | Line::End = line {
            match current {
                Some((i, _, _)) if i == v.index => break,
                Some((_, name, count)) => skip(name, count, &fields)?,
                None => {}
            }
            fields.clear();
        }
        match line {
            Line::Element { name, count } => {
                let i = current.map_or(0, |c| c.0 + 1);
                current = Some((i, name, count));
            }
            Line::Property(p) => {
                let is_vertex = current.is_some_and(|c| c.0 == v.index);
                push_field(
                    &mut fields,
                    p,
                    h.encoding,
                    is_vertex.then_some(&mut found),
                    &lines,
                )?;
            }
            Line::End => break,
            Line::Format { .. } => {}
        }
    }
    let mut types = [Scalar::F32; 3];
    for (axis, want) in ["x", "y", "z"].iter().enumerate() {
        match found[axis] {
            Some(ty) => types[axis] = ty,
            None => {
                return Err(Error::bad_input(
                    path,
                    None,
                    format!(
                        "the vertex element has no `{want}` property (properties: [{}])",
                        v.properties
                    ),
                    "export the points with x, y and z vertex properties",
                ))
            }
        }
    }
    fields.shrink_to_fit();
    Ok(VertexRecord {
        count: v.count,
        fields,
        types,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An element before the vertices: name, count, fields.
    type Skipped = (String, u64, Vec<Field>);

    fn walk(text: &str) -> Result<(PlyHeader, Vec<Skipped>, VertexRecord)> {
        let path = Path::new("t.ply");
        let h = PlyHeader::parse(path, text.as_bytes())?;
        let mut before = Vec::new();
        let rec = walk_to_vertices(path, text.as_bytes(), &h, &mut |name, count, fields| {
            before.push((shown(name), count, fields.to_vec()));
            Ok(())
        })?;
        Ok((h, before, rec))
    }

    #[test]
    fn records_merge_the_scalars_xsect_skips() {
        let text = "ply\nformat binary_little_endian 1.0\ncomment c\n\
            element face 3\nproperty uchar a\nproperty int b\nproperty list uchar int v\nproperty short c\n\
            element empty 9\n\
            element vertex 5\nproperty double nx\nproperty float X\nproperty uchar q\nproperty ushort r\n\
            property float y\nproperty list uchar float l\nproperty float z\nproperty float x\n\
            element after 1\nproperty list int int w\nend_header\n";
        let (h, before, rec) = walk(text).unwrap();
        assert_eq!(h.elements.total, 4);
        assert!(h.elements.is_complete());
        let v = h.vertex.as_ref().unwrap();
        assert_eq!((v.index, v.count, v.properties.total), (2, 5, 8));
        assert_eq!(h.body_offset, text.len());
        let list = |count, item| Field::List { count, item };
        assert_eq!(
            before,
            [
                (
                    "face".to_string(),
                    3,
                    vec![
                        Field::Skip(5),
                        list(Scalar::U8, Scalar::I32),
                        Field::Skip(2)
                    ]
                ),
                ("empty".to_string(), 9, vec![]),
            ]
        );
        // the first x of any case is read; the later `x` is skipped
        let read = |axis, ty| Field::Read { axis, ty };
        assert_eq!(
            rec.fields,
            [
                Field::Skip(8),
                read(0, Scalar::F32),
                Field::Skip(3),
                read(1, Scalar::F32),
                list(Scalar::U8, Scalar::F32),
                read(2, Scalar::F32),
                Field::Skip(4),
            ]
        );
        assert_eq!(fixed_size(&rec.fields, Encoding::BinaryLittleEndian), None);
        // ASCII skips count values
        let (_, before, _) = walk(&text.replace("binary_little_endian", "ascii")).unwrap();
        assert_eq!(before[0].2[0], Field::Skip(2));
    }

    #[test]
    fn many_names_are_counted_not_kept() {
        let mut text = String::from("ply\nformat ascii 1.0\n");
        for i in 0..1000 {
            text.push_str(&format!("element e{i} 0\n"));
        }
        text.push_str("element vertex 1\nproperty float x\nproperty float y\nend_header\n");
        let (h, ..) =
            walk(&text.replace("property float y\n", "property float y\nproperty float z\n"))
                .unwrap();
        assert_eq!(h.elements.total, 1001);
        assert_eq!(h.elements.first.len(), NAMES_KEPT);
        assert!(h.elements.to_string().ends_with("e63, … and 937 more"));
        let e = walk(&text).unwrap_err().to_string();
        assert!(e.contains("no `z` property (properties: [x, y])"), "{e}");
        let e = walk(&text.replace("element vertex", "element points"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("no `vertex` element (elements: [e0, e1,"), "{e}");
        assert!(e.contains("… and 937 more"), "{e}");
    }

    #[test]
    fn a_list_x_is_refused() {
        let e = walk("ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar float x\nproperty float y\nproperty float z\nend_header\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`x` is a list") && e.contains("line 4"), "{e}");
    }
}
