//! Format detection from the file's content (magic bytes, header lines); the
//! extension only breaks ties between text formats, and names a mesh
//! (`.off`, `.obj`, `.stl`) whose content has no keyword to tell (a
//! headerless OFF is rows of numbers, like XYZ text) unless the content is
//! clearly a point cloud format (LAS/LAZ, PLY).
//!
//! Known formats xsect does not read (PCD, OBJ, OFF, STL, E57) are named in the
//! error, with a way to convert them.

use std::path::Path;

use crate::error::Location;
use crate::{Error, Result};

/// What a file's content says it is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Detected {
    /// `LASF` magic: LAS or LAZ (told apart by the LAS header).
    Las,
    /// `ply` magic line.
    Ply,
    /// Text whose first data line has at least three numeric columns.
    Xyz,
}

fn ext(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

fn unsupported(path: &Path, name: &str, hint: &str) -> Error {
    Error::bad_input(
        path,
        Some(Location::Byte(0)),
        format!("unsupported format: {name}"),
        hint,
    )
}

/// The first line of `bytes` (without the line end), at most 256 bytes.
fn first_line(bytes: &[u8]) -> &[u8] {
    let head = &bytes[..bytes.len().min(256)];
    let end = head
        .iter()
        .position(|&b| b == b'\n' || b == b'\r')
        .unwrap_or(head.len());
    &head[..end]
}

/// Detects the format of `bytes` (the whole file) named `path`.
pub fn detect(path: &Path, bytes: &[u8]) -> Result<Detected> {
    if bytes.is_empty() {
        return Err(Error::bad_input(
            path,
            Some(Location::Byte(0)),
            "the file is empty (0 bytes)",
            "check that the file was copied or exported completely",
        ));
    }
    if bytes.starts_with(b"LASF") {
        return Ok(Detected::Las);
    }
    let line = first_line(bytes);
    let line_trim = trim_ascii(line);
    if line_trim == b"ply" {
        return Ok(Detected::Ply);
    }
    let pcd_hint = "convert it to PLY or LAS first, e.g. `pcl_convert_pcd_ascii_binary`/`pdal translate in.pcd out.las`, or CloudCompare (File > Save as > LAS/PLY)";
    if line.starts_with(b"# .PCD") || line.starts_with(b"VERSION") || line.starts_with(b"FIELDS") {
        return Err(unsupported(path, "PCD (Point Cloud Library)", pcd_hint));
    }
    if bytes.starts_with(b"ASTM-E57") {
        return Err(unsupported(
            path,
            "E57",
            "convert it to LAS/LAZ first, e.g. `pdal translate in.e57 out.laz` or CloudCompare",
        ));
    }
    let mesh_hint = "xsect reads point clouds; export the mesh's vertices (or a dense sampling of its surface) as PLY, e.g. with MeshLab or CloudCompare";
    // meshes are recognised by their first keyword wherever it stands: after
    // a byte-order mark, blank lines, `#` comments or indentation
    let keyword = first_keyword(strip_bom(bytes));
    if keyword.is_some_and(is_off_keyword) {
        return Err(unsupported(path, "OFF mesh", mesh_hint));
    }
    if is_binary_stl(bytes) || (keyword == Some(b"solid") && looks_like_ascii_stl(bytes)) {
        return Err(unsupported(path, "STL mesh", mesh_hint));
    }
    // a mesh's extension, when the content is no point cloud format either
    // (checked last: the content's own keywords name the mesh better)
    let mesh_by_ext = || {
        let e = ext(path);
        let name = match e.as_str() {
            "off" => "OFF mesh",
            "obj" => "OBJ mesh",
            "stl" => "STL mesh",
            _ => return None,
        };
        Some(unsupported(
            path,
            &format!("{name} (by its .{e} extension: the content is not LAS, LAZ or PLY)"),
            &format!("{mesh_hint}; if the file really holds x y z text, rename it to .xyz"),
        ))
    };
    if looks_like_text(bytes) {
        let e = ext(path);
        if e == "pcd" {
            return Err(unsupported(
                path,
                "PCD (Point Cloud Library; this file has no valid PCD header)",
                pcd_hint,
            ));
        }
        if looks_like_obj(bytes) {
            return Err(unsupported(path, "OBJ mesh", mesh_hint));
        }
        if let Some(e) = mesh_by_ext() {
            return Err(e);
        }
        if super::xyz::has_numeric_data(bytes) {
            return Ok(Detected::Xyz);
        }
        if matches!(e.as_str(), "xyz" | "txt" | "pts" | "csv" | "asc") {
            // Let the XYZ reader explain which line is wrong.
            return Ok(Detected::Xyz);
        }
        return Err(Error::bad_input(
            path,
            Some(Location::Line(1)),
            "unrecognized text format: no line with three numeric columns near the start",
            "xsect reads LAS, LAZ, PLY and XYZ text (x y z per line)",
        ));
    }
    if let Some(e) = mesh_by_ext() {
        return Err(e);
    }
    Err(Error::bad_input(
        path,
        Some(Location::Byte(0)),
        format!(
            "unrecognized format (first bytes {:02x?})",
            &bytes[..bytes.len().min(8)]
        ),
        "xsect reads LAS, LAZ (magic `LASF`), PLY (first line `ply`) and XYZ text",
    ))
}

/// `bytes` without a leading UTF-8 byte-order mark.
pub(crate) fn strip_bom(bytes: &[u8]) -> &[u8] {
    bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes)
}

/// The non-blank lines of the first 64 KiB, trimmed, `#` comments left out.
fn content_lines(bytes: &[u8]) -> impl Iterator<Item = &[u8]> {
    bytes[..bytes.len().min(65536)]
        .split(|&b| b == b'\n' || b == b'\r')
        .map(trim_ascii)
        .filter(|l| !l.is_empty() && !l.starts_with(b"#"))
}

/// The first whitespace-separated word of the first content line.
fn first_keyword(bytes: &[u8]) -> Option<&[u8]> {
    content_lines(bytes)
        .next()
        .and_then(|l| l.split(|b| b.is_ascii_whitespace()).next())
}

/// `OFF` and its variants (`COFF`, `NOFF`, `STCNOFF`, `4OFF`, `nOFF`, …),
/// also run together with the counts that follow (`OFF8`, as in `OFF8 6 12`).
fn is_off_keyword(word: &[u8]) -> bool {
    let Some(at) = word.windows(3).position(|w| w == b"OFF") else {
        return false;
    };
    let (pre, post) = (&word[..at], &word[at + 3..]);
    pre.len() <= 6
        && pre.iter().all(|b| b"STCN4n".contains(b))
        && post.iter().all(u8::is_ascii_digit)
}

fn trim_ascii(s: &[u8]) -> &[u8] {
    let start = s
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .unwrap_or(s.len());
    let end = s
        .iter()
        .rposition(|b| !b.is_ascii_whitespace())
        .map_or(start, |i| i + 1);
    &s[start..end.max(start)]
}

/// Binary STL: 80-byte header, u32 facet count, 50 bytes per facet, exactly.
fn is_binary_stl(bytes: &[u8]) -> bool {
    if bytes.len() < 84 {
        return false;
    }
    let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
    84 + 50 * n == bytes.len() as u64
}

fn looks_like_ascii_stl(bytes: &[u8]) -> bool {
    let head = &bytes[..bytes.len().min(4096)];
    head.windows(5).any(|w| w == b"facet") || head.windows(8).any(|w| w == b"endsolid")
}

/// No NUL bytes and mostly printable in the first 4 KiB.
fn looks_like_text(bytes: &[u8]) -> bool {
    let head = &bytes[..bytes.len().min(4096)];
    !head.contains(&0)
        && head
            .iter()
            .filter(|&&b| b < 0x09 || (b > 0x0d && b < 0x20))
            .count()
            == 0
}

/// An OBJ file: one of the first 50 content lines (indented or not, after
/// any comments) starts with the word `v`, `vn`, `vt`, `mtllib` or `usemtl`.
fn looks_like_obj(bytes: &[u8]) -> bool {
    content_lines(strip_bom(bytes)).take(50).any(|l| {
        let word = l.split(|b| b.is_ascii_whitespace()).next().unwrap_or(b"");
        matches!(word, b"v" | b"vn" | b"vt" | b"mtllib" | b"usemtl")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detects_by_content_not_extension() {
        let p = Path::new("cloud.las");
        assert_eq!(
            detect(p, b"ply\nformat ascii 1.0\n").unwrap(),
            Detected::Ply
        );
        assert_eq!(detect(p, b"1 2 3\n4 5 6\n").unwrap(), Detected::Xyz);
        assert_eq!(
            detect(Path::new("a.ply"), b"LASF....").unwrap(),
            Detected::Las
        );
        let e = detect(Path::new("x.txt"), b"# .PCD v0.7\nVERSION 0.7\n").unwrap_err();
        assert!(e.to_string().contains("unsupported format: PCD"), "{e}");
        let e = detect(Path::new("x.bin"), &[1u8, 2, 3, 0, 0]).unwrap_err();
        assert!(e.to_string().contains("unrecognized format"), "{e}");
        let e = detect(Path::new("m.obj"), b"# obj\nv 1 2 3\nf 1 2 3\n").unwrap_err();
        assert!(e.to_string().contains("OBJ"), "{e}");
        let e = detect(Path::new("m.off"), b"OFF\n3 1 0\n0 0 0\n").unwrap_err();
        assert!(e.to_string().contains("OFF"), "{e}");
        // the keyword run into the counts, after indentation
        let e = detect(Path::new("m.txt"), b"\t   OFF8 6 12 # x\n1 2 3\n").unwrap_err();
        assert!(e.to_string().contains("OFF mesh"), "{e}");
        assert!(!is_off_keyword(b"OFFSET") && !is_off_keyword(b"XOFF"));
        // a headerless OFF (numbers only) by its extension; a cloud by its magic
        for name in ["m.off", "m.OBJ", "m.stl"] {
            let e = detect(Path::new(name), b"4 1 0\n0 0 0\n1 0 0\n").unwrap_err();
            assert!(e.to_string().contains("mesh (by its"), "{e}");
        }
        assert_eq!(
            detect(Path::new("m.off"), b"LASF....").unwrap(),
            Detected::Las
        );
    }
}
