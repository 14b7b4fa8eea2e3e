//! The second hostile review's findings, each as a test on generated data:
//!
//! * N3: `--resume` of a finished run checks every output's content hash
//!   (a flipped byte of the same length, a truncated trailer, a changed SVG);
//! * N5: numbers in messages are short (`1e300`, not 301 digits);
//! * N6/N7/N8: a refused resume names each changed flag with its old and new
//!   value; `--formats` is a set; the same input under another spelling
//!   (`./f.las`, an absolute path, a symlink) resumes;
//! * N10: a full disk (a small tmpfs; skipped when it cannot be mounted)
//!   leaves no temporary files behind, and says which file system is full;
//! * N11/N12: LAS header bounds that are inverted, NaN or far wider than
//!   the points are not trusted (with a warning);
//! * N13: a LAZ chunk whose bytes are corrupt is refused by name even when
//!   the header's bounds cannot catch it;
//! * N14: OFF meshes without a clean `OFF` line, by keyword or extension;
//! * N15: a cloud whose coordinates lost all precision is refused;
//! * N18: `--axis 1e300,0,1` is a direction.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn xsect(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_xsect"))
        .args(args)
        .output()
        .expect("spawn xsect")
}

fn gen(path: &Path, shape: &str, points: u64, extra: &[&str]) {
    let n = points.to_string();
    let p = path.to_string_lossy().to_string();
    let mut args = vec![
        "cloud", "--shape", shape, "--points", &n, "-o", &p, "--quiet",
    ];
    args.extend_from_slice(extra);
    let out = Command::new(env!("CARGO_BIN_EXE_xsect-gen"))
        .args(&args)
        .output()
        .expect("spawn xsect-gen");
    assert!(
        out.status.success(),
        "xsect-gen {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(o: &Output) -> String {
    let e = stderr(o);
    assert!(o.status.success(), "failed: {e}");
    e
}

fn fails(o: &Output) -> String {
    let e = stderr(o);
    assert!(!o.status.success(), "succeeded: {e}");
    e
}

fn s(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

/// The longest run of ASCII digits in `text`.
fn longest_digits(text: &str) -> usize {
    text.split(|c: char| !c.is_ascii_digit())
        .map(str::len)
        .max()
        .unwrap_or(0)
}

/// Writes the six header bounds (max x, min x, max y, min y, max z, min z,
/// at byte 179 of a LAS/LAZ header).
fn set_bounds(path: &Path, b: [f64; 6]) {
    let mut bytes = std::fs::read(path).unwrap();
    for (k, v) in b.iter().enumerate() {
        bytes[179 + 8 * k..187 + 8 * k].copy_from_slice(&v.to_le_bytes());
    }
    std::fs::write(path, bytes).unwrap();
}

fn bounds(path: &Path) -> [f64; 6] {
    let bytes = std::fs::read(path).unwrap();
    std::array::from_fn(|k| f64::from_le_bytes(bytes[179 + 8 * k..187 + 8 * k].try_into().unwrap()))
}

fn flip(path: &Path, at: usize) {
    let mut b = std::fs::read(path).unwrap();
    b[at] ^= 0x01;
    std::fs::write(path, b).unwrap();
}

fn plate(dir: &Path) -> PathBuf {
    let f = dir.join("plate.las");
    gen(&f, "plate_holes", 20_000, &["--format", "las"]);
    f
}

#[test]
fn n3_a_finished_run_checks_its_outputs_content() {
    let dir = tempfile::tempdir().unwrap();
    let input = plate(dir.path());
    let out = dir.path().join("o");
    let (i, o) = (s(&input), s(&out));
    let formats = "jsonl,dxf,svg,html,iges";
    let run = |extra: &[&str]| {
        let mut a = vec!["run", &i, "-o", &o, "--formats", formats, "-q"];
        a.extend_from_slice(extra);
        xsect(&a)
    };
    ok(&run(&[]));
    assert!(ok(&run(&["--resume"])).is_empty());
    // one byte of the same length
    let jsonl = out.join("curves.jsonl");
    let good = std::fs::read(&jsonl).unwrap();
    flip(&jsonl, good.len() / 2);
    let e = fails(&run(&["--resume"]));
    assert!(
        e.contains("curves.jsonl") && e.contains("changed in content") && e.contains("--force"),
        "{e}"
    );
    std::fs::write(&jsonl, &good).unwrap();
    // a trailer cut off, the others intact
    for name in ["curves.html", "curves.igs", "curves.dxf"] {
        let p = out.join(name);
        let good = std::fs::read(&p).unwrap();
        std::fs::write(&p, &good[..good.len() - 30]).unwrap();
        let e = fails(&run(&["--resume"]));
        assert!(e.contains(name) && e.contains("bytes long"), "{e}");
        std::fs::write(&p, &good).unwrap();
    }
    // one drawing's byte
    let svg = out.join("svg").join("slice_000002.svg");
    let good = std::fs::read(&svg).unwrap();
    flip(&svg, good.len() / 2);
    let e = fails(&run(&["--resume"]));
    assert!(
        e.contains("slice_000002.svg") && e.contains("changed"),
        "{e}"
    );
    std::fs::write(&svg, &good).unwrap();
    ok(&run(&["--resume"]));
}

#[test]
fn n5_numbers_in_messages_are_short() {
    let dir = tempfile::tempdir().unwrap();
    let input = plate(dir.path());
    let i = s(&input);
    let o = s(&dir.path().join("o"));
    let cases: Vec<Vec<&str>> = vec![
        vec!["run", &i, "-o", &o, "--force", "--thickness", "1e300"],
        vec!["run", &i, "-o", &o, "--force", "--thickness", "1e-300"],
        vec!["run", &i, "-o", &o, "--force", "--range", "0..1e300"],
        vec!["preview", &i, "--at", "1e300", "-o"],
    ];
    let svg = s(&dir.path().join("p.svg"));
    for mut c in cases {
        if c[0] == "preview" {
            c.push(&svg);
        }
        let out = xsect(&c);
        let e = stderr(&out);
        assert!(longest_digits(&e) < 25, "{c:?}: {e}");
        assert!(e.contains("1e300") || e.contains("1e-300"), "{c:?}: {e}");
    }
    // a point at 1e300 in a text cloud
    let xyz = dir.path().join("far.xyz");
    let mut text = String::new();
    for k in 0..200 {
        text.push_str(&format!("{} {} {}\n", k % 10, k / 10, k % 7));
    }
    text.push_str("0 0 1e300\n");
    std::fs::write(&xyz, text).unwrap();
    let e = stderr(&xsect(&["run", &s(&xyz), "-o", &o, "--force"]));
    assert!(longest_digits(&e) < 25, "{e}");
}

#[test]
fn n6_n7_n8_resume_names_flags_takes_formats_as_a_set_and_paths_by_content() {
    let dir = tempfile::tempdir().unwrap();
    let input = plate(dir.path());
    let out = dir.path().join("o");
    let (i, o) = (s(&input), s(&out));
    ok(&xsect(&[
        "run",
        &i,
        "-o",
        &o,
        "--formats",
        "jsonl,dxf",
        "-q",
    ]));
    for (flag, extra, want) in [
        (
            "--max-slice-points",
            vec!["--max-slice-points", "5"],
            "--max-slice-points changed: 65536 → 5",
        ),
        ("--units", vec!["--units", "m"], "--units changed: mm → m"),
        (
            "--no-carry-holes",
            vec!["--no-carry-holes"],
            "--no-carry-holes changed: not given → given",
        ),
        (
            "--feature-polylines",
            vec!["--feature-polylines"],
            "--feature-polylines changed: false → true",
        ),
    ] {
        let mut a = vec!["run", &i, "-o", &o, "--formats", "jsonl,dxf", "--resume"];
        a.extend_from_slice(&extra);
        let e = fails(&xsect(&a));
        assert!(e.contains(want) && !e.contains('{'), "{flag}: {e}");
    }
    // the same formats in another order, or repeated: the same run
    for f in ["dxf,jsonl", "jsonl,dxf,jsonl"] {
        let e = ok(&xsect(&["run", &i, "-o", &o, "--formats", f, "--resume"]));
        assert!(e.contains("already finished"), "{f}: {e}");
    }
    let e = fails(&xsect(&[
        "run",
        &i,
        "-o",
        &o,
        "--formats",
        "jsonl",
        "--resume",
    ]));
    assert!(e.contains("--formats changed: jsonl,dxf → jsonl"), "{e}");
    assert!(!e.contains("Jsonl"), "{e}");
    // the same input spelled otherwise
    let link = dir.path().join("link.las");
    std::os::unix::fs::symlink(&input, &link).unwrap();
    let dot = format!("./{}", input.file_name().unwrap().to_string_lossy());
    for spelled in [s(&input.canonicalize().unwrap()), s(&link), dot] {
        let out = Command::new(env!("CARGO_BIN_EXE_xsect"))
            .current_dir(dir.path())
            .args([
                "run",
                &spelled,
                "-o",
                &o,
                "--formats",
                "dxf,jsonl",
                "--resume",
            ])
            .output()
            .unwrap();
        let e = ok(&out);
        assert!(e.contains("already finished"), "{spelled}: {e}");
    }
}

/// A tmpfs of `size` at `dir`, unmounted when dropped.
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(dir: &Path, size: &str) -> Option<Tmpfs> {
        std::fs::create_dir_all(dir).unwrap();
        let st = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(dir)
            .output()
            .ok()?;
        st.status.success().then(|| Tmpfs(dir.to_path_buf()))
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn n10_a_full_disk_leaves_no_temporary_files_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("sph.las");
    gen(&input, "sphere", 1_000_000, &["--format", "las"]);
    let Some(fs) = Tmpfs::mount(&dir.path().join("tiny"), "6M") else {
        eprintln!("skipped: cannot mount a tmpfs here (needs root)");
        return;
    };
    let out = fs.0.join("o");
    let (i, o) = (s(&input), s(&out));
    let e = fails(&xsect(&["run", &i, "-o", &o, "--memory", "8MiB", "-q"]));
    assert!(
        e.contains("No space left") && e.contains("disk is full"),
        "{e}"
    );
    assert!(e.contains(&s(&fs.0)), "names the file system: {e}");
    assert!(e.contains("--resume"), "{e}");
    let state = out.join(".xsect");
    assert!(!state.join("tmp").exists(), "spill files left behind");
    assert!(!state.join("journal.bin.tmp").exists());
    // what a killed run leaves there is cleared before anything is written
    std::fs::create_dir_all(state.join("tmp").join("spill")).unwrap();
    let junk = state.join("tmp").join("spill").join("slice-00000001.bin");
    let mut fill = 0usize;
    while std::fs::write(junk.with_extension(format!("{fill}")), vec![7u8; 1 << 20]).is_ok() {
        fill += 1;
    }
    let e = fails(&xsect(&[
        "run", &i, "-o", &o, "--memory", "8MiB", "-q", "--resume",
    ]));
    assert!(!e.contains("not writable"), "{e}");
    assert!(e.contains("disk is full"), "{e}");
    assert!(!state.join("tmp").exists(), "spill files left behind");
}

#[test]
fn n11_n12_header_bounds_that_no_point_matches_are_not_trusted() {
    let dir = tempfile::tempdir().unwrap();
    let good = plate(dir.path());
    let [mx, nx, my, ny, mz, nz] = bounds(&good);
    let o = s(&dir.path().join("o"));
    let cases = [
        ("inverted", [nx, mx, ny, my, nz, mz], "inverted"),
        ("nan", [f64::NAN; 6], "not both finite"),
        (
            "huge",
            [1e300, -1e300, 1e300, -1e300, 1e300, -1e300],
            "can store",
        ),
    ];
    for (name, b, why) in cases {
        let f = dir.path().join(format!("{name}.las"));
        std::fs::copy(&good, &f).unwrap();
        set_bounds(&f, b);
        let e = ok(&xsect(&[
            "run",
            &s(&f),
            "-o",
            &o,
            "--force",
            "--slices",
            "20",
        ]));
        assert!(
            e.contains("header's bounds are unusable") && e.contains(why),
            "{name}: {e}"
        );
        assert!(
            e.contains("20 slices") && e.contains("20000 points"),
            "{name}: {e}"
        );
        assert!(longest_digits(&e) < 25, "{e}");
    }
    // z widened to -1000..1000 around data in 0..20: planned from the points
    let f = dir.path().join("wide.las");
    std::fs::copy(&good, &f).unwrap();
    set_bounds(&f, [mx, nx, my, ny, 1000.0, -1000.0]);
    let e = ok(&xsect(&[
        "run",
        &s(&f),
        "-o",
        &o,
        "--force",
        "--slices",
        "20",
    ]));
    assert!(e.contains("much wider than the points"), "{e}");
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(Path::new(&o).join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["plan_extent"], "scanned", "{summary}");
    assert_eq!(summary["slices"], 20, "{summary}");
    assert!(summary["loops"].as_u64().unwrap() > 20, "{summary}");
    assert!(
        summary["warnings"][0]
            .as_str()
            .unwrap()
            .contains("much wider"),
        "{summary}"
    );
}

#[test]
fn n13_a_corrupt_laz_chunk_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("c.laz");
    gen(&f, "plate_holes", 150_000, &["--format", "laz"]);
    let o = s(&dir.path().join("o"));
    ok(&xsect(&["run", &s(&f), "-o", &o, "--force", "-q"]));
    // 64 pseudo-random bytes in the middle of the file (chunk 1 of 3), and
    // header bounds that cannot catch a point decoded from them
    let mut b = std::fs::read(&f).unwrap();
    let mid = b.len() / 2;
    let mut x = 0x9e37_79b9_7f4a_7c15u64;
    for byte in &mut b[mid..mid + 64] {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        *byte = x as u8;
    }
    std::fs::write(&f, &b).unwrap();
    for bounds in [[f64::NAN; 6], [1e300, -1e300, 1e300, -1e300, 1e300, -1e300]] {
        set_bounds(&f, bounds);
        let e = fails(&xsect(&["run", &s(&f), "-o", &o, "--force", "-q"]));
        assert!(e.contains("chunk 1") && e.contains("corrupt"), "{e}");
    }
}

#[test]
fn n14_off_meshes_without_a_clean_header() {
    let dir = tempfile::tempdir().unwrap();
    let o = s(&dir.path().join("o"));
    let spaced = dir.path().join("whitespace.txt");
    std::fs::write(
        &spaced,
        "\t                  OFF8 6 12 # or nah\n 1.6 0 0\n0 1 0\n0 0 1\n1 1 0\n0 1 1\n1 0 1\n1 1 1\n0 0 0\n3 0 1 2\n",
    )
    .unwrap();
    let e = fails(&xsect(&["run", &s(&spaced), "-o", &o]));
    assert!(e.contains("OFF mesh"), "{e}");
    let bare = dir.path().join("noheader.off");
    std::fs::write(&bare, "4 1 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n").unwrap();
    let e = fails(&xsect(&["run", &s(&bare), "-o", &o]));
    assert!(
        e.contains("OFF mesh") && e.contains(".off extension"),
        "{e}"
    );
}

#[test]
fn n15_coordinates_without_precision_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let o = s(&dir.path().join("o"));
    let mut far = String::new();
    let mut utm = String::new();
    for k in 0..2000 {
        let (x, y, z) = ((k % 40) as f64, (k / 40) as f64, (k % 13) as f64);
        far.push_str(&format!("{} {} {}\n", x + 1e39, y + 1e39, z + 1e39));
        utm.push_str(&format!("{} {} {}\n", x + 5e6, y + 4e6, z + 300.0));
    }
    let f = dir.path().join("far.xyz");
    std::fs::write(&f, far).unwrap();
    let e = fails(&xsect(&["run", &s(&f), "-o", &o, "--force"]));
    assert!(
        e.contains("far.xyz") && e.contains("1e39") && e.contains("shift the coordinates"),
        "{e}"
    );
    let f = dir.path().join("utm.xyz");
    std::fs::write(&f, utm).unwrap();
    ok(&xsect(&[
        "run",
        &s(&f),
        "-o",
        &o,
        "--force",
        "--slices",
        "3",
    ]));
}

#[test]
fn n18_a_huge_axis_vector_is_a_direction() {
    let dir = tempfile::tempdir().unwrap();
    let input = plate(dir.path());
    let o = s(&dir.path().join("o"));
    let e = ok(&xsect(&[
        "run",
        &s(&input),
        "-o",
        &o,
        "--axis",
        "1e300,0,1",
        "--slices",
        "3",
    ]));
    assert!(
        e.contains("slicing along (1.000000, 0.000000, 0.000000)"),
        "{e}"
    );
}

#[test]
fn n9_the_memory_hint_can_be_followed() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("p.las");
    gen(&input, "plate_holes", 1_000_000, &["--format", "las"]);
    let (i, o) = (s(&input), s(&dir.path().join("o")));
    let e = fails(&xsect(&["run", &i, "-o", &o, "--memory", "8MiB"]));
    // the top and bottom faces fill their slices: no thinner slices offered
    assert!(
        e.contains("would not help") && !e.contains("e.g. --thickness"),
        "{e}"
    );
    let hint = e.lines().find(|l| l.contains("hint:")).unwrap_or_default();
    assert!(!hint.contains("0.0000"), "{e}");
    let mib = e
        .split("use --memory ")
        .nth(1)
        .and_then(|r| r.split("MiB").next())
        .unwrap_or_else(|| panic!("no --memory in {e}"));
    ok(&xsect(&[
        "run",
        &i,
        "-o",
        &o,
        "--force",
        "--memory",
        &format!("{mib}MiB"),
        "-q",
    ]));
}
