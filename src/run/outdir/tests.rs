//! The output directory's tests: ownership, the manifest, the lock.

use super::*;

#[test]
fn svg_slice_names() {
    assert!(is_svg_slice_name("slice_000012.svg"));
    assert!(is_svg_slice_name(".slice_000012.svg.tmp"));
    assert!(is_svg_slice_name("slice_1234567.svg"));
    assert!(!is_svg_slice_name("slice_.svg"));
    assert!(!is_svg_slice_name("slice_12a.svg"));
    assert!(!is_svg_slice_name("notes.svg"));
    assert!(!is_svg_slice_name(".slice_000012.svg"));
}

#[test]
fn names_cover_every_writer_file() {
    let all = all_names();
    for n in [
        "curves.jsonl",
        "curves.dxf",
        "curves.dxf.part",
        "curves.igs.d.part",
        "curves.step",
        "curves.html",
        "summary.json",
        SVG_SLICES,
    ] {
        assert!(all.contains(n), "{n}");
    }
}

#[test]
fn foreign_files_refuse_and_others_are_ignored() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    std::fs::create_dir_all(out.join("svg")).unwrap();
    std::fs::write(out.join("curves.dxf"), b"0\nSECTION\n").unwrap();
    std::fs::write(out.join("svg/slice_000001.svg"), b"<svg/>").unwrap();
    std::fs::write(out.join("svg/mine.svg"), b"<svg/>").unwrap();
    std::fs::write(out.join("notes.txt"), b"keep").unwrap();
    std::fs::write(out.join("curves.step"), b"").unwrap(); // empty: nothing to lose
    let found = scan(out, &all_names()).unwrap();
    let e = Ownership::default()
        .owned_found(out, found.clone(), None, &|_| true)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("curves.dxf") && e.contains("slice_000001.svg"),
        "{e}"
    );
    assert!(!e.contains("mine.svg") && !e.contains("notes.txt"), "{e}");
    // once listed, they are what --force deletes
    std::fs::create_dir_all(out.join(STATE_DIR)).unwrap();
    Ownership::record(out, &run_names(&[OutputFormat::Dxf, OutputFormat::Svg])).unwrap();
    let own = Ownership::load(out, None).unwrap();
    let owned = own.owned_found(out, found, None, &|_| true).unwrap();
    remove(out, &owned).unwrap();
    assert!(!out.join("curves.dxf").exists());
    assert!(!out.join("svg/slice_000001.svg").exists());
    assert!(out.join("svg/mine.svg").exists());
    assert!(out.join("notes.txt").exists());
    assert!(out.join("curves.step").exists());
}

#[test]
fn a_tampered_manifest_cannot_name_other_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    std::fs::create_dir_all(out.join(STATE_DIR)).unwrap();
    std::fs::write(
        manifest_path(out),
        format!("{MANIFEST_HEADER}\n../../etc/passwd\nnotes.txt\ncurves.jsonl\n"),
    )
    .unwrap();
    let own = Ownership::load(out, None).unwrap();
    assert_eq!(own.names().len(), 1);
    assert!(own.owns("curves.jsonl"));
}

#[test]
fn the_lock_is_exclusive_and_names_the_holder() {
    let dir = tempfile::tempdir().unwrap();
    let first = OutdirLock::acquire(dir.path(), "run").unwrap();
    let e = OutdirLock::acquire(dir.path(), "export")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&format!("PID {}", std::process::id())) && e.contains("xsect run"),
        "{e}"
    );
    drop(first);
    let again = OutdirLock::acquire(dir.path(), "run").unwrap();
    assert!(again.path().ends_with(".xsect/lock"));
}

#[test]
fn an_unused_lock_is_removed_and_a_vanished_one_is_not_trusted() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let first = OutdirLock::acquire(&out, "run").unwrap();
    let path = first.path().to_path_buf();
    // a process that opened the lock file before its creator unlinked it
    let late = File::open(&path).unwrap();
    assert!(still_at(&late, &path));
    drop(first);
    // nothing else was written: lock, state directory and OUTDIR go
    assert!(!out.exists());
    assert!(!still_at(&late, &path));
    // the unlinked file can be locked, but is no lock any more: the
    // next command creates and locks the real one, and excludes others
    assert!(try_flock(&late).unwrap());
    let second = OutdirLock::acquire(&out, "run").unwrap();
    assert!(OutdirLock::acquire(&out, "export").is_err());
    // once the state directory holds something else, the lock stays
    std::fs::write(out.join(STATE_DIR).join("journal.bin"), b"x").unwrap();
    drop(second);
    assert!(path.is_file());
    // and a lock file this process did not create is never removed
    std::fs::remove_file(out.join(STATE_DIR).join("journal.bin")).unwrap();
    drop(OutdirLock::acquire(&out, "run").unwrap());
    assert!(path.is_file());
}
