//! Bad and unusual input: every real file gives points or a clear error
//! (never a panic), and each kind of damage the issue lists gets a clear
//! error naming the file, what is wrong, where, and a hint.

mod common;

use common::expect_err;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

use glam::DVec3;
use xsect::source::{self, FileBytes, PointSource};

fn data_dir() -> Option<PathBuf> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if d.is_dir() {
        Some(d)
    } else {
        eprintln!("SKIP: {} is absent", d.display());
        None
    }
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir).unwrap().flatten().collect();
    entries.sort_by_key(|e| e.path());
    for e in entries {
        let p = e.path();
        if p.is_dir() {
            walk(&p, out);
        } else {
            out.push(p);
        }
    }
}

/// Opens and fully reads `path`: Ok(points, skipped) or the error text.
fn read_all(path: &Path) -> Result<(u64, u64), String> {
    let src = source::open(path).map_err(|e| e.to_string())?;
    let s = src
        .read(1 << 12, &mut |_c: &[DVec3]| Ok(()))
        .map_err(|e| e.to_string())?;
    Ok((s.points, s.skipped_nonfinite))
}

fn read_bytes(name: &str, bytes: Vec<u8>) -> Result<(Box<dyn PointSource>, u64, u64), String> {
    let src = source::open_bytes(Path::new(name), FileBytes::from_vec(bytes))
        .map_err(|e| e.to_string())?;
    let s = src
        .read(1 << 12, &mut |_c: &[DVec3]| Ok(()))
        .map_err(|e| e.to_string())?;
    Ok((src, s.points, s.skipped_nonfinite))
}

#[test]
fn every_real_file_reads_or_fails_clearly() {
    let Some(data) = data_dir() else { return };
    let mut files = Vec::new();
    walk(&data, &mut files);
    assert!(files.len() > 150);
    let (mut ok, mut err) = (0, 0);
    for f in &files {
        let r = catch_unwind(AssertUnwindSafe(|| read_all(f)))
            .unwrap_or_else(|_| panic!("{}: reader panicked", f.display()));
        match r {
            Ok(_) => ok += 1,
            Err(m) => {
                let name = f.file_name().unwrap().to_str().unwrap();
                assert!(
                    m.contains(name) && m.contains("hint:"),
                    "{}: unclear error: {m}",
                    f.display()
                );
                err += 1;
            }
        }
    }
    eprintln!("{ok} files read, {err} refused with a clear error");
    assert!(ok > 80, "only {ok} files read");
}

fn simple_las() -> Option<Vec<u8>> {
    let d = data_dir()?;
    Some(std::fs::read(d.join("las/laspy/simple.las")).unwrap())
}

#[test]
fn las_edge_files() {
    let Some(d) = data_dir() else { return };
    let e = d.join("las_edge");
    // A VLR count of 10^9 (and 6 bytes missing at the end): clear error, no huge allocation.
    expect_err(
        read_all(&e.join("pdal/garbage_nVariableLength.las")),
        &[
            "garbage_nVariableLength.las",
            "truncated point data",
            "719 points",
            "718 complete records",
            "byte",
        ],
    );
    expect_err(
        read_all(&e.join("pdal/1.2-with-color-clipped.las")),
        &[
            "truncated point data",
            "1065 points",
            "1064 complete records",
        ],
    );
    expect_err(
        read_all(&e.join("pdal/1.2-no-points.las")),
        &["truncated point data", "holds only 0"],
    );
    // Fewer VLRs than declared: read, with a warning.
    let src = source::open(&e.join("pdal/bad_vlr_count.las")).unwrap();
    assert!(
        src.details().warnings.iter().any(|w| w.contains("VLRs")),
        "{:?}",
        src.details().warnings
    );
    assert_eq!(
        read_all(&e.join("pdal/bad_vlr_count.las")).unwrap(),
        (10, 0)
    );
    // Valid empty files read as 0 points.
    assert_eq!(read_all(&e.join("pdal/no-points.las")).unwrap(), (0, 0));
    assert_eq!(
        read_all(&e.join("laz-perf/no-points-1.3.las")).unwrap(),
        (0, 0)
    );
    // LAS 1.4 with legacy count 0: the 64-bit count is used.
    assert_eq!(
        read_all(&e.join("lasdatasets-jl/example_1_4_p0.las")).unwrap(),
        (225, 0)
    );
    assert_eq!(read_all(&e.join("pdal/lots_of_vlr.las")).unwrap(), (1, 0));
    assert_eq!(
        read_all(&e.join("laz-perf/rand1_6.las")).unwrap(),
        (50000, 0)
    );
}

#[test]
fn las_header_damage() {
    let Some(good) = simple_las() else { return };
    let patch = |at: usize, v: &[u8]| {
        let mut b = good.clone();
        b[at..at + v.len()].copy_from_slice(v);
        b
    };
    expect_err(
        read_bytes("v.las", patch(25, &[9])),
        &["v.las", "unsupported LAS version 1.9", "byte 24"],
    );
    expect_err(
        read_bytes("pf.las", patch(104, &[11])),
        &["unsupported point data format 11", "byte 104"],
    );
    expect_err(
        read_bytes("rl.las", patch(105, &10u16.to_le_bytes())),
        &["record length 10 is shorter than the 34 bytes"],
    );
    expect_err(
        read_bytes("n.las", patch(107, &1_000_000_000u32.to_le_bytes())),
        &[
            "truncated point data",
            "1000000000 points",
            "holds only 1065",
        ],
    );
    expect_err(
        read_bytes("s.las", patch(131, &0f64.to_le_bytes())),
        &["x scale factor is 0"],
    );
    expect_err(
        read_bytes("s.las", patch(171, &f64::NAN.to_le_bytes())),
        &["z scale", "overflow"],
    );
    expect_err(
        read_bytes("magic.las", patch(0, b"LASX")),
        &["unrecognized format"],
    );
    // A VLR count of 10^9 on an otherwise good file: the walk stops at the
    // point data; the points are read; a warning says so.
    let (src, n, _) = read_bytes("vlr.las", patch(100, &1_000_000_000u32.to_le_bytes())).unwrap();
    assert_eq!(n, 1065);
    assert!(src.details().warnings[0].contains("1000000000 VLRs"));
    // Truncated inside the header.
    expect_err(
        read_bytes("t.las", good[..150].to_vec()),
        &["truncated LAS header", "z scale"],
    );
    // Truncated point data.
    let cut = good.len() - 5;
    expect_err(
        read_bytes("t.las", good[..cut].to_vec()),
        &["truncated point data", "1064 complete records"],
    );
}

#[test]
fn laz_truncated_and_damaged() {
    let Some(d) = data_dir() else { return };
    let good = std::fs::read(d.join("las/laspy/simple.laz")).unwrap();
    for cut in [300, 1000, good.len() / 2, good.len() - 9] {
        let r = catch_unwind(|| read_bytes("cut.laz", good[..cut].to_vec()).map(|x| x.1));
        let r = r.unwrap_or_else(|_| panic!("panic on LAZ cut at {cut}"));
        expect_err(r, &["cut.laz"]);
    }
}

#[test]
fn ply_damage() {
    expect_err(
        read_bytes(
            "h.ply",
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n1\n".to_vec(),
        ),
        &["h.ply", "end_header"],
    );
    expect_err(
        read_bytes("xy.ply", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n".to_vec()),
        &["no `z` property", "properties: [x, y]"],
    );
    expect_err(
        read_bytes(
            "num.ply",
            b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n4 5 abc\n".to_vec(),
        ),
        &["malformed number `abc`", "line 9"],
    );
    expect_err(
        read_bytes(
            "short.ply",
            b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n".to_vec(),
        ),
        &["ends early", "vertex 1 of 3"],
    );
    let mut bin = b"ply\r\nformat binary_little_endian 1.0\r\nelement vertex 1000000\r\nproperty double x\r\nproperty double y\r\nproperty double z\r\nend_header\r\n".to_vec();
    bin.extend_from_slice(&[0u8; 48]);
    expect_err(
        read_bytes("bin.ply", bin),
        &["truncated vertex data", "1000000 vertices", "holds only 2"],
    );
    expect_err(
        read_bytes(
            "fmt.ply",
            b"ply\nformat binary_middle_endian 1.0\nend_header\n".to_vec(),
        ),
        &["unknown PLY format", "line 2"],
    );
    // CR-only line ends, faces before vertices, an int8 x.
    let (_, n, _) = read_bytes(
        "cr.ply",
        b"ply\rformat ascii 1.0\relement face 1\rproperty list uchar int vertex_indices\relement vertex 2\rproperty char x\rproperty float y\rproperty double z\rend_header\r3 0 1 1\r1 2 3\r-4 5 6\r".to_vec(),
    )
    .unwrap();
    assert_eq!(n, 2);
}

#[test]
fn nonfinite_points_are_skipped_and_counted() {
    let (_, n, skipped) = read_bytes(
        "nan.ply",
        b"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\nnan 0 0\n0 inf 0\n4 5 -6\n".to_vec(),
    )
    .unwrap();
    assert_eq!((n, skipped), (2, 2));
    let (_, n, skipped) =
        read_bytes("nan.xyz", b"x y z\n1 2 3\nNaN 1 1\n4,5,6\n".to_vec()).unwrap();
    assert_eq!((n, skipped), (2, 1));
    if let Some(d) = data_dir() {
        let r = read_all(&d.join("pointcloud/ply_small/draco/float_inf_point_cloud.ply")).unwrap();
        assert_eq!(r, (13, 3));
    }
}

#[test]
fn xyz_damage() {
    expect_err(
        read_bytes("bad.xyz", b"1 2 3\n4 5 6\n7 8\n".to_vec()),
        &["bad.xyz", "line 3", "`7 8`"],
    );
    expect_err(
        read_bytes("bad.txt", b"1 2 3\n4 5 six\n".to_vec()),
        &["line 2"],
    );
    // A header line and a .pts count line are skipped.
    assert_eq!(
        read_bytes("h.xyz", b"X,Y,Z\n1,2,3\n".to_vec()).unwrap().1,
        1
    );
    assert_eq!(
        read_bytes("c.pts", b"2\n1 2 3 9\n4 5 6 9\n".to_vec())
            .unwrap()
            .1,
        2
    );
}

#[test]
fn paths_and_unknown_formats() {
    let dir = tempfile::tempdir().unwrap();
    expect_err(read_all(dir.path()), &["is a directory"]);
    expect_err(
        read_all(&dir.path().join("missing.las")),
        &["missing.las", "does not exist"],
    );
    let empty = dir.path().join("empty.las");
    std::fs::write(&empty, b"").unwrap();
    expect_err(read_all(&empty), &["empty.las", "empty (0 bytes)"]);
    let bin = dir.path().join("blob.bin");
    std::fs::write(&bin, [0u8, 1, 2, 3, 255, 254]).unwrap();
    expect_err(read_all(&bin), &["unrecognized format"]);
    let pcd = dir.path().join("c.pcd");
    std::fs::write(&pcd, b"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\n").unwrap();
    expect_err(read_all(&pcd), &["unsupported format: PCD", "convert"]);
}
