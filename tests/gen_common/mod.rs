//! Helpers shared by the `gen_*` tests: run the built `xsect-gen`, read its
//! LAS output with the independent `las` crate.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use las::Reader;

/// The generator binary built by cargo for these tests.
pub fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_xsect-gen"))
}

/// Runs `xsect-gen` with `args`; returns the output (any exit status).
pub fn run(args: &[&str]) -> Output {
    Command::new(bin())
        .args(args)
        .output()
        .expect("spawn xsect-gen")
}

/// Runs `xsect-gen` and asserts success.
pub fn run_ok(args: &[&str]) -> Output {
    let out = run(args);
    assert!(
        out.status.success(),
        "xsect-gen {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Generates a cloud at `path` with `extra` arguments after the common ones.
pub fn cloud(path: &Path, shape: &str, points: u64, extra: &[&str]) {
    let n = points.to_string();
    let p = path.to_string_lossy().to_string();
    let mut args = vec![
        "cloud", "--shape", shape, "--points", &n, "-o", &p, "--quiet",
    ];
    args.extend_from_slice(extra);
    run_ok(&args);
}

/// One point read back from a LAS/LAZ file.
#[derive(Debug, Clone, Copy)]
pub struct Pt {
    /// World coordinates.
    pub xyz: [f64; 3],
    /// ASPRS class.
    pub class: u8,
    /// Point source id (generator patch + 1; 0 = outlier).
    pub source: u16,
}

/// Reads all points of a LAS/LAZ file with the `las` crate.
pub fn read_las(path: &Path) -> (las::Header, Vec<Pt>) {
    let mut r = Reader::from_path(path).expect("las crate opens the file");
    let header = r.header().clone();
    let data = r.read_all().expect("las crate reads the points");
    let pts = data
        .points()
        .map(|p| {
            let p = p.expect("las crate reads the point");
            Pt {
                xyz: [p.x, p.y, p.z],
                class: u8::from(p.classification),
                source: p.point_source_id,
            }
        })
        .collect();
    (header, pts)
}

/// Little-endian readers for raw header checks.
pub fn u16_at(b: &[u8], o: usize) -> u16 {
    u16::from_le_bytes([b[o], b[o + 1]])
}
/// u32 at byte `o`.
pub fn u32_at(b: &[u8], o: usize) -> u32 {
    u32::from_le_bytes(b[o..o + 4].try_into().unwrap())
}
/// u64 at byte `o`.
pub fn u64_at(b: &[u8], o: usize) -> u64 {
    u64::from_le_bytes(b[o..o + 8].try_into().unwrap())
}
/// f64 at byte `o`.
pub fn f64_at(b: &[u8], o: usize) -> f64 {
    f64::from_le_bytes(b[o..o + 8].try_into().unwrap())
}
