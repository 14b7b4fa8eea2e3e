//! Bad arguments and unwritable outputs give clear errors, never a panic.

mod gen_common;

use gen_common::*;

fn fails(args: &[&str], code: i32, needle: &str) {
    let out = run(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    assert!(
        err.to_lowercase().contains(&needle.to_lowercase()),
        "{args:?}: message lacks {needle:?}: {err}"
    );
}

#[test]
fn bad_arguments_are_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().join("x.las");
    let o = o.to_str().unwrap();
    let base = |extra: &[&'static str]| {
        let shape = if extra.contains(&"--shape") {
            vec![]
        } else {
            vec!["--shape", "tube"]
        };
        let mut v = vec!["cloud", "--points", "100", "-o", o];
        v.extend(shape);
        v.extend_from_slice(extra);
        v
    };
    fails(&base(&["--shape", "teapot"]), 2, "unknown shape 'teapot'");
    fails(&base(&["--outliers", "1.5"]), 2, "not a fraction");
    fails(&base(&["--noise", "-1"]), 2, "--noise");
    fails(&base(&["--point-format", "11"]), 2, "point-format 11");
    fails(&base(&["--cell", "0"]), 2, "--cell");
    fails(&base(&["--permute"]), 2, "ordered --order");
    fails(&base(&["--gaps", "1000"]), 2, "too many");
    // tables that would not fit in memory are refused, not allocated
    fails(
        &base(&["--order", "sorted-z", "--cell", "0.01"]),
        2,
        "larger --cell",
    );
    fails(&base(&["--order", "tiles", "--tile", "0.05"]), 2, "--tile");
    fails(
        &[
            "truth",
            "--shape",
            "tube",
            "--at",
            "1",
            "--resolution",
            "0.002",
        ],
        2,
        "coarser",
    );
    fails(&base(&["--translate", "1,2"]), 2, "--translate");
    fails(&base(&["--order", "spiral"]), 2, "invalid value");
    fails(
        &["cloud", "--shape", "tube", "--points", "many", "-o", o],
        2,
        "invalid value",
    );
    // coordinates that do not fit LAS integers
    fails(&base(&["--scale", "1e-9"]), 2, "does not fit");
    // the incomplete file is removed
    assert!(
        !std::path::Path::new(o).exists(),
        "partial output left behind"
    );
    // a format the extension does not tell
    let odd = dir.path().join("x.dat");
    fails(
        &[
            "cloud",
            "--shape",
            "tube",
            "--points",
            "10",
            "-o",
            odd.to_str().unwrap(),
        ],
        2,
        "--format",
    );
    fails(
        &["truth", "--shape", "tube", "--axis", "w", "--at", "1"],
        2,
        "invalid value",
    );
    fails(
        &["truth", "--shape", "tube", "--at", "1", "--resolution", "0"],
        2,
        "resolution",
    );
}

#[test]
fn unwritable_outputs_name_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap().to_string();
    // a directory
    fails(
        &[
            "cloud", "--shape", "tube", "--points", "10", "--format", "las", "-o", &d,
        ],
        2,
        "is a directory",
    );
    // a missing parent directory
    let missing = format!("{d}/no/such/dir/x.las");
    fails(
        &["cloud", "--shape", "tube", "--points", "10", "-o", &missing],
        2,
        "does not exist",
    );
    // a read-only file (skipped when running as root, which may write anyway)
    let ro = dir.path().join("ro.ply");
    std::fs::write(&ro, b"").unwrap();
    let mut perm = std::fs::metadata(&ro).unwrap().permissions();
    perm.set_readonly(true);
    std::fs::set_permissions(&ro, perm).unwrap();
    if std::fs::OpenOptions::new().write(true).open(&ro).is_ok() {
        println!("SKIP read-only case: this user can write read-only files");
        return;
    }
    fails(
        &[
            "cloud",
            "--shape",
            "tube",
            "--points",
            "10",
            "-o",
            ro.to_str().unwrap(),
        ],
        1,
        "ro.ply",
    );
}

#[test]
fn disk_full_is_an_error_not_a_panic() {
    if !std::path::Path::new("/dev/full").exists() {
        println!("SKIP: no /dev/full");
        return;
    }
    for fmt in ["las", "ply", "xyz", "laz"] {
        let out = run(&[
            "cloud",
            "--shape",
            "sphere",
            "--points",
            "200000",
            "--format",
            fmt,
            "-o",
            "/dev/full",
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{fmt}: {err}");
        assert!(err.contains("/dev/full"), "{fmt}: {err}");
        assert!(!err.contains("panicked"), "{fmt}: {err}");
    }
}
