//! The PLY header's tests.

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
        walk(&text.replace("property float y\n", "property float y\nproperty float z\n")).unwrap();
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
