//! Regression tests for what fuzzing the parsers found (fuzz/README.md):
//! each input that once crashed, hung or over-allocated must now give a
//! clear error. The inputs are also in `fuzz/corpus/TARGET/`, so every
//! fuzz run starts from them.

use std::path::Path;

use xsect::run::journal::{Journal, VERSION};

/// A journal whose first length prefix (the input path's, in the job
/// parameters) says 2^40 bytes, in a file of 20 bytes: it was decoded with
/// no allocation limit, so bincode allocated the 1 TiB the prefix declared
/// and the process aborted ("memory allocation failed") instead of
/// refusing the journal. Now the allocation limit follows the file's
/// length and the journal is refused with the `--force` hint.
#[test]
fn journal_with_a_lying_length_prefix_is_refused() {
    const { assert!(VERSION < 251, "the version is one varint byte") };
    let mut bytes = vec![VERSION as u8];
    // fingerprint: size, mtime, head hash (varints), no content hash
    bytes.extend_from_slice(&[0, 0, 0, 0]);
    // params.input: a string of 2^40 bytes (varint tag 0xfd: u64 follows)
    bytes.push(0xfd);
    bytes.extend_from_slice(&(1u64 << 40).to_le_bytes());
    bytes.extend_from_slice(b"abcdef");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("journal.bin");
    std::fs::write(&path, &bytes).unwrap();
    let e = Journal::load(&path).expect_err("refused").to_string();
    assert!(e.contains("cannot decode the journal"), "{e}");
    assert!(e.contains("--force"), "{e}");

    // the committed fuzz seed of the same shape is refused the same way
    let seed = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/corpus/journal/regression-lying-string-length.bin");
    let e = Journal::load(&seed).expect_err("refused").to_string();
    assert!(e.contains("--force"), "{e}");
}

/// The pointwise LAZ of `../shared/data` (`point-version-1-point-wise.laz`)
/// with its laszip VLR's chunk size set to 4294967295, the marker of
/// variable-size chunks (found by the `laz` target): the `laz` decoder has
/// no chunk table for the pointwise compressor and panicked ("Variable-size
/// chunks, but no chunk table"), which the reader caught and reported as a
/// decoder crash, with the panic message printed. The header check now
/// refuses the file before decoding, naming the field.
#[test]
fn pointwise_laz_with_variable_chunk_marker_is_refused_before_decoding() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/corpus/laz/regression-pointwise-variable-chunks.laz");
    let bytes = std::fs::read(&path).unwrap();
    let e = xsect::source::open_bytes(&path, xsect::source::FileBytes::from_vec(bytes))
        .err()
        .expect("refused at open")
        .to_string();
    assert!(e.contains("variable-size chunks"), "{e}");
    assert!(e.contains("pointwise"), "{e}");
}

/// An ASCII PLY (found by the `ply` target, from happly's
/// `platonic_shelf_ascii.ply`) declaring, before its vertices, an element
/// with no properties and 1209266539944873847 records: the reader skipped
/// the records of the elements before the vertices one by one, and a record
/// without properties consumes nothing, so it counted to 10^18 (a hang).
/// Records without properties are now skipped at once.
#[test]
fn ascii_ply_with_a_huge_propertyless_element_does_not_hang() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/corpus/ply/regression-propertyless-element-huge-count.ply");
    let bytes = std::fs::read(&path).unwrap();
    let t = std::time::Instant::now();
    // whatever the verdict on the rest of this mangled file, it is quick
    if let Ok(src) = xsect::source::open_bytes(&path, xsect::source::FileBytes::from_vec(bytes)) {
        let _ = src.read(1000, &mut |_| Ok(()));
    }
    assert!(t.elapsed().as_secs() < 5, "took {:?}", t.elapsed());

    // the same shape, minimal: the vertices after such an element are read
    let ply = b"ply\nformat ascii 1.0\nelement empty 1000000000000000000\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n4 5 6\n";
    let src = xsect::source::open_bytes(
        Path::new("empty-element.ply"),
        xsect::source::FileBytes::from_vec(ply.to_vec()),
    )
    .unwrap();
    let stats = src.read(1000, &mut |_| Ok(())).unwrap();
    assert_eq!(stats.points, 2);
}
