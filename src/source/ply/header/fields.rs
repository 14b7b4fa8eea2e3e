//! The records the readers keep: each element before the vertices as
//! [`Field`]s to skip, the vertex element as the [`VertexRecord`]
//! ([`walk_to_vertices`]).

use super::*;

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
