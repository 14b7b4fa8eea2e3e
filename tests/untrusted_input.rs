//! Nothing a file's header or first line says is trusted when the data can
//! contradict it (issue 15, item 5): header bounds smaller than the points
//! do not plan the slices (the scanned extent does, with a warning that
//! `summary.json` repeats); XYZ numbers with decimal commas are refused
//! instead of misread, a UTF-8 byte-order mark is skipped; meshes (OFF, STL,
//! OBJ) are refused as meshes even when their keyword is indented or follows
//! blank lines and comments.

mod common;

use common::{expect_err, las_bytes, records};

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use glam::DVec3;
use xsect::source::{self, FileBytes};

/// Reads `bytes` as the file `name`: the points, or the error text.
fn read_bytes(name: &str, bytes: &[u8]) -> Result<Vec<DVec3>, String> {
    let src = source::open_bytes(Path::new(name), FileBytes::from_vec(bytes.to_vec()))
        .map_err(|e| e.to_string())?;
    let mut pts = Vec::new();
    src.read(1 << 12, &mut |c: &[DVec3]| {
        pts.extend_from_slice(c);
        Ok(())
    })
    .map_err(|e| e.to_string())?;
    Ok(pts)
}

#[test]
fn xyz_with_decimal_commas_is_refused_with_a_hint() {
    for (name, text) in [
        ("comma.xyz", &b"1,5 2,25 3,0\n4,5 5,25 6,0\n"[..]),
        ("semi.csv", b"1,5;2,25;3,0\n4,5;5,25;6,0\n"),
        ("tabs.txt", b"45,603\t35,826\t1,131\n"),
        // after a header line and a few plain lines, too
        ("late.xyz", b"x y z\n1 2 3\n4 5 6\n7,5 8,5 9,5\n"),
    ] {
        let m = expect_err(read_bytes(name, text), &[name, "decimal commas", "sed -E"]);
        if name == "late.xyz" {
            assert!(m.contains("line 4"), "{m}");
        } else {
            assert!(m.contains("line 1"), "{m}");
        }
    }
    // comma-separated columns are still columns
    for text in [
        &b"1.5,2.25,3.0\n4,5,6\n"[..],
        b"1,2,3\n4,5,6\n",
        b"1.5, 2.25, 3.0\n4.5, 5.25, 6.0\n",
        b"1.5;2.25;3.0\n4;5;6\n",
        b"1 2 3\n4 5 6\n",
    ] {
        let p = read_bytes("plain.xyz", text).unwrap();
        assert_eq!(p.len(), 2, "{}", String::from_utf8_lossy(text));
    }
    assert_eq!(
        read_bytes("c.xyz", b"1.5, 2.25, 3.0\n").unwrap(),
        vec![DVec3::new(1.5, 2.25, 3.0)]
    );
}

#[test]
fn xyz_byte_order_mark_is_skipped() {
    let p = read_bytes("bom.xyz", b"\xEF\xBB\xBF1 2 3\n4 5 6\n").unwrap();
    assert_eq!(
        p,
        vec![DVec3::new(1.0, 2.0, 3.0), DVec3::new(4.0, 5.0, 6.0)]
    );
    // a header after the mark is still a header
    let p = read_bytes("bom.csv", b"\xEF\xBB\xBFX,Y,Z\r\n1,2,3\r\n").unwrap();
    assert_eq!(p, vec![DVec3::new(1.0, 2.0, 3.0)]);
}

#[test]
fn meshes_are_refused_when_indented_or_after_blank_lines_and_comments() {
    let off_body =
        "8 6 12\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n4 0 1 2 3\n4 4 5 6 7\n";
    for head in [
        "\n\n   OFF\n",
        "# written by a mesh tool\n# another comment\nOFF\n",
        "\t COFF\n",
        "\n  # comment\n\tNOFF\n",
        "\u{feff}OFF\n",
    ] {
        let text = format!("{head}{off_body}");
        for name in ["mesh.xyz", "mesh.off", "mesh.txt"] {
            expect_err(
                read_bytes(name, text.as_bytes()),
                &[name, "unsupported format: OFF mesh", "vertices"],
            );
        }
    }
    // OFF with its counts on the keyword's line
    expect_err(
        read_bytes("m.xyz", format!("\n  OFF 8 6 12\n{off_body}").as_bytes()),
        &["OFF mesh"],
    );
    let stl = "\n\n  solid part\n  facet normal 0 0 1\n    outer loop\n      vertex 0 0 0\n      vertex 1 0 0\n      vertex 0 1 0\n    endloop\n  endfacet\nendsolid part\n";
    for name in ["part.stl", "part.txt", "part.xyz"] {
        expect_err(read_bytes(name, stl.as_bytes()), &[name, "STL mesh"]);
    }
    let obj = "# exported\n\n\tv\t1 2 3\n\tv\t4 5 6\n\tv\t7 8 9\n\tf 1 2 3\n";
    for name in ["m.obj", "m.xyz"] {
        expect_err(read_bytes(name, obj.as_bytes()), &[name, "OBJ mesh"]);
    }
}

fn xsect() -> Command {
    Command::new(env!("CARGO_BIN_EXE_xsect"))
}

fn run(input: &Path, out: &Path, args: &[&str]) -> Output {
    let o = xsect()
        .arg("run")
        .arg(input)
        .arg("-o")
        .arg(out)
        .args(["--progress", "never", "--threads", "2"])
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

/// The bundled plate (100k points, z from -0.24 to 20.19) with its header's
/// bounds (max x, min x, max y, min y, max z, min z at byte 179) replaced.
fn plate_with_bounds(dir: &Path, name: &str, bounds: Option<[f64; 6]>) -> PathBuf {
    let mut b =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/sample.las")).unwrap();
    if let Some(v) = bounds {
        for (k, x) in v.iter().enumerate() {
            b[179 + 8 * k..187 + 8 * k].copy_from_slice(&x.to_le_bytes());
        }
    }
    let p = dir.join(name);
    std::fs::write(&p, b).unwrap();
    p
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn las_header_bounds_smaller_than_the_points_do_not_plan_the_slices() {
    let dir = tempfile::tempdir().unwrap();
    let intact = plate_with_bounds(dir.path(), "intact.las", None);
    let zeroed = plate_with_bounds(dir.path(), "zeroed.las", Some([0.0; 6]));
    let shrunk = plate_with_bounds(
        dir.path(),
        "shrunk.las",
        Some([50.2, -50.2, 40.2, -40.2, 12.0, 8.0]),
    );
    for args in [&["--thickness", "1"][..], &["--slices", "20"]] {
        let base = dir.path().join("base");
        let o = run(&intact, &base, &[&["--force"][..], args].concat());
        let err = String::from_utf8_lossy(&o.stderr);
        let want = records(&base);
        assert!(want.len() >= 20, "{} slices", want.len());
        assert!(!err.contains("warning"), "{err}");
        assert_eq!(summary(&base)["plan_extent"], "header");
        assert_eq!(summary(&base)["warnings"], serde_json::json!([]));
        for lying in [&zeroed, &shrunk] {
            let out = dir.path().join("lying");
            let o = run(lying, &out, &[&["--force"][..], args].concat());
            let err = String::from_utf8_lossy(&o.stderr);
            let name = lying.file_name().unwrap().to_str().unwrap();
            // every point binned, into the slabs the true extent gives
            let got = records(&out);
            let points: u64 = got.iter().map(|r| r["points"].as_u64().unwrap()).sum();
            assert_eq!(points, 100_000, "{name} {args:?}");
            assert_eq!(got.len(), want.len(), "{name} {args:?}: slice count");
            for (g, w) in got.iter().zip(&want) {
                assert_eq!(g["range"], w["range"], "{name} {args:?}");
                assert_eq!(g["points"], w["points"], "{name} {args:?}");
            }
            assert_eq!(
                std::fs::read(out.join("curves.jsonl")).unwrap(),
                std::fs::read(base.join("curves.jsonl")).unwrap(),
                "{name} {args:?}: the curves differ from the intact file's"
            );
            // said on stderr and in summary.json
            assert!(
                err.contains(&format!("warning: {}", lying.display()))
                    && err.contains("points lie outside the header's bounds")
                    && err.contains("planned from the scanned extent"),
                "{name} {args:?}: {err}"
            );
            let s = summary(&out);
            assert_eq!(s["points"], 100_000);
            assert_eq!(s["plan_extent"], "scanned", "{name}");
            let w = s["warnings"][0].as_str().unwrap_or_default();
            assert!(w.contains("outside the header's bounds"), "{name}: {s}");
        }
    }
}

/// Adds `d` to the header's point counts (legacy at 107 when set, 64-bit at 247).
fn bump_count(b: &mut [u8], d: i64) {
    let legacy = u32::from_le_bytes(b[107..111].try_into().unwrap());
    if legacy != 0 {
        b[107..111].copy_from_slice(&((legacy as i64 + d) as u32).to_le_bytes());
    }
    let n = u64::from_le_bytes(b[247..255].try_into().unwrap());
    b[247..255].copy_from_slice(&((n as i64 + d) as u64).to_le_bytes());
}

#[test]
fn laz_chunks_that_contradict_the_header_are_errors_naming_the_chunk() {
    let n = 120_000;
    // intact files read whole
    for pf in [1u8, 6] {
        assert_eq!(
            read_bytes("ok.laz", &las_bytes((1, 4), pf, true, n))
                .unwrap()
                .len(),
            n
        );
    }
    // a layered chunk (point formats 6-10) holding another count than the
    // header leaves for it: the last chunk holds 20,000 points
    for (d, want) in [(1i64, 20_001u64), (-1, 19_999)] {
        let mut b = las_bytes((1, 4), 6, true, n);
        bump_count(&mut b, d);
        expect_err(
            read_bytes("count.laz", &b),
            &[
                "count.laz",
                &format!("LAZ chunk 2 holds 20000 points, but the header's point count and the chunk table give it {want}"),
            ],
        );
    }
    // a point-wise file declaring one point more than its chunks hold: the
    // extra point, decoded from past the last chunk, is garbage
    let mut b = las_bytes((1, 4), 1, true, n);
    bump_count(&mut b, 1);
    expect_err(
        read_bytes("plus1.laz", &b),
        &[
            "plus1.laz",
            "chunk 2 (points 100000 to 120001)",
            "outside the header's bounds",
        ],
    );
    // random bytes written into chunk 1 of a point-wise file (point format
    // 1): its points decode outside the header's bounds
    let clean = las_bytes((1, 4), 1, true, n);
    let point_offset = u32::from_le_bytes(clean[96..100].try_into().unwrap()) as usize;
    let table =
        u64::from_le_bytes(clean[point_offset..point_offset + 8].try_into().unwrap()) as usize;
    let mut s = 0x2545_f491_4f6c_dd1du64;
    let mut named = 0;
    for k in 0..8 {
        let mut b = clean.clone();
        // chunk 1 lies in the middle of the compressed data (3 chunks)
        let at = point_offset + (table - point_offset) * (45 + k) / 100;
        for byte in &mut b[at..at + 64] {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            *byte = s as u8;
        }
        let m = expect_err(
            read_bytes("noise.laz", &b),
            &["noise.laz", "LAZ decoding failed in chunk"],
        );
        if m.contains("chunk 1 ") && m.contains("outside the header's bounds") {
            named += 1;
        }
    }
    assert!(
        named >= 4,
        "only {named} of 8 corruptions named as points outside the bounds"
    );
}
