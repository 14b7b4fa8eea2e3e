//! The bundled sample is exactly what tools/make-fixtures.sh regenerates.

mod gen_common;

use gen_common::*;

#[test]
fn bundled_sample_regenerates_byte_for_byte() {
    let fixture = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/sample.las");
    let want = std::fs::read(&fixture).expect("fixtures/sample.las is committed");
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("sample.las");
    // the same arguments as tools/make-fixtures.sh
    let args = [
        "--format",
        "las",
        "--point-format",
        "1",
        "--noise",
        "0.05",
        "--outliers",
        "0",
        "--order",
        "shuffled",
        "--seed",
        "1",
    ];
    cloud(&p, "plate_holes", 100_000, &args);
    let got = std::fs::read(&p).unwrap();
    assert!(
        got == want,
        "fixtures/sample.las differs from a fresh generation: run tools/make-fixtures.sh"
    );
    let script = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/make-fixtures.sh"),
    )
    .unwrap();
    assert!(script.contains("--noise 0.05 --outliers 0 --order shuffled --seed 1"));
    let (h, pts) = read_las(&fixture);
    assert_eq!(h.number_of_points(), 100_000);
    assert_eq!(pts.len(), 100_000);
}
