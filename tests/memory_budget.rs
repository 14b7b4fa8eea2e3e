//! Hostile budgets (issue 15, "every structure in the ledger"): per-slice
//! and per-header state must stay under `--memory` plus the documented
//! fixed overhead (32 MiB), or the run is refused early with a `--memory`
//! that, when followed, is accepted.
//!
//! * many slices, a few points each, under a small budget (the slicing
//!   plan, the binner's per-slice state, the writer's reorder buffer and
//!   the DXF layer table were one or more allocations per slice: 300 000
//!   slices of the sample took about 80 MB);
//! * a LAS file with a million VLRs (each one was kept as two strings), and
//!   a LAS 1.4 file with a million EVLRs;
//! * PLY headers declaring 700 000 properties (on an element before the
//!   vertices, on the vertices, in an ASCII file) or 700 000 elements: every
//!   property and element was kept as a record with its name (59–118 MiB
//!   under `--memory 16MiB`);
//! * a plan too big for the budget: the `--memory` of the refusal works.
//!
//! Peak anonymous memory (`RssAnon`: not the mapped input's pages, nor the
//! mapped per-slice arrays, which are page cache) is sampled from outside,
//! every millisecond, while the child runs; the run's own `summary.json`
//! figure (sampled inside every 10 ms) is taken into account too.

mod gen_common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The fixed overhead the documentation promises above `--memory`.
const OVERHEAD: u64 = 32 << 20;

fn sample() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/sample.las")
}

fn xsect() -> Command {
    Command::new(env!("CARGO_BIN_EXE_xsect"))
}

/// `RssAnon` of process `pid` in bytes, if it is still there.
fn rss_anon(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let l = s.lines().find(|l| l.starts_with("RssAnon:"))?;
    let kb: u64 = l[8..].trim().trim_end_matches("kB").trim().parse().ok()?;
    Some(kb << 10)
}

/// Runs `c` (killed after `limit`), sampling its anonymous memory: the
/// output and the peak seen (0 where `/proc` is missing).
fn run_measured(mut c: Command, limit: Duration) -> (Output, u64) {
    let mut child = c
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let t = Instant::now();
    let mut peak = 0;
    loop {
        if let Some(a) = rss_anon(pid) {
            peak = peak.max(a);
        }
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if t.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{c:?} ran longer than {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    (child.wait_with_output().unwrap(), peak)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `xsect info --json ARGS… INPUT`, which must succeed.
fn info_json(input: &Path, args: &[&str]) -> serde_json::Value {
    let o = xsect()
        .args(["info", "--json"])
        .args(args)
        .arg(input)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}: {}", input.display(), stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// The run's own peak (`summary.json`), 0 when absent.
fn summary_peak(out: &Path) -> u64 {
    std::fs::read_to_string(out.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["peak_anon_rss_bytes"].as_u64())
        .unwrap_or(0)
}

/// Runs `xsect run INPUT -o OUT ARGS… --memory BUDGET`, which must succeed,
/// and checks its anonymous peak against the budget plus the overhead.
fn run_within(input: &Path, out: &Path, budget_mib: u64, args: &[&str]) -> u64 {
    let mut c = xsect();
    c.arg("run")
        .arg(input)
        .arg("-o")
        .arg(out)
        .args(["--progress", "never", "--force", "--memory"])
        .arg(format!("{budget_mib}MiB"))
        .args(args);
    let (o, outside) = run_measured(c, Duration::from_secs(300));
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    let peak = outside.max(summary_peak(out));
    let bound = (budget_mib << 20) + OVERHEAD;
    eprintln!(
        "{args:?} --memory {budget_mib}MiB: peak anonymous {:.1} MiB (bound {} MiB)",
        peak as f64 / 1048576.0,
        bound >> 20
    );
    assert!(
        peak <= bound,
        "{args:?} under --memory {budget_mib}MiB peaked at {:.1} MiB anonymous, more than {} MiB",
        peak as f64 / 1048576.0,
        bound >> 20
    );
    peak
}

#[test]
fn many_slices_stay_under_a_small_budget() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("many");
    // 300 000 slices of 0.07 µm over the 100 000-point sample: most empty
    run_within(
        &sample(),
        &out,
        16,
        &[
            "--slices",
            "300000",
            "--formats",
            "jsonl,dxf,html",
            "--threads",
            "2",
        ],
    );
    // every slice is in the outputs, in order
    let jsonl = std::fs::read_to_string(out.join("curves.jsonl")).unwrap();
    assert_eq!(jsonl.lines().count(), 300_000);
    let last = jsonl.lines().last().unwrap();
    assert!(last.starts_with("{\"slice\":299999,"), "{last}");
    let dxf = std::fs::read_to_string(out.join("curves.dxf")).unwrap();
    assert!(dxf.contains("SLICE_299999") && dxf.trim_end().ends_with("EOF"));
}

/// A LAS file of `points` points (the sample's first ones) with `junk`
/// empty VLRs before its own, and a WKT VLR after them.
fn many_vlr_las(path: &Path, junk: u32) {
    let src = std::fs::read(sample()).unwrap();
    let u16_at = |o: usize| u16::from_le_bytes([src[o], src[o + 1]]) as usize;
    let u32_at = |o: usize| u32::from_le_bytes([src[o], src[o + 1], src[o + 2], src[o + 3]]);
    let header_size = u16_at(94);
    let offset = u32_at(96) as usize;
    let n_vlrs = u32_at(100);
    let wkt = b"PROJCS[\"xsect test\",AUTHORITY[\"EPSG\",\"32633\"]]\0";
    let vlr = |user: &str, id: u16, data: &[u8]| {
        let mut v = vec![0u8; 54];
        v[2..2 + user.len()].copy_from_slice(user.as_bytes());
        v[18..20].copy_from_slice(&id.to_le_bytes());
        v[20..22].copy_from_slice(&(data.len() as u16).to_le_bytes());
        v.extend_from_slice(data);
        v
    };
    let junk_vlr = vlr("junk", 1, &[]);
    let wkt_vlr = vlr("LASF_Projection", 2112, wkt);
    let added = junk as usize * junk_vlr.len() + wkt_vlr.len();
    let mut b = Vec::with_capacity(src.len() + added);
    b.extend_from_slice(&src[..header_size]);
    b[96..100].copy_from_slice(&((offset + added) as u32).to_le_bytes());
    b[100..104].copy_from_slice(&(n_vlrs + junk + 1).to_le_bytes());
    for _ in 0..junk {
        b.extend_from_slice(&junk_vlr);
    }
    b.extend_from_slice(&wkt_vlr);
    b.extend_from_slice(&src[header_size..]);
    std::fs::write(path, b).unwrap();
}

/// A LAS file behind a million junk (E)VLRs is read as before (its
/// `points` points, and the CRS after the junk), and a run of it in
/// `slices` slices stays under a 16 MiB budget.
fn junk_las_reads_and_runs(input: &Path, out: &Path, points: u64, slices: &str) {
    let v = info_json(input, &[]);
    assert_eq!(v["point_count"], points, "{v}");
    assert!(v["crs"].to_string().contains("32633"), "{v}");
    run_within(input, out, 16, &["--slices", slices]);
}

#[test]
fn a_million_vlrs_stay_under_the_budget() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("vlrs.las");
    many_vlr_las(&input, 1_000_000);
    junk_las_reads_and_runs(&input, &dir.path().join("out"), 100_000, "200");
}

/// A LAS 1.4 file (point format 0) of 1 000 points with `junk` empty EVLRs
/// after them, then a WKT EVLR.
fn many_evlr_las(path: &Path, junk: u32) {
    let n = 1000u32;
    let scale = 0.001f64;
    let mut h = vec![0u8; 375];
    h[0..4].copy_from_slice(b"LASF");
    h[24] = 1;
    h[25] = 4;
    h[94..96].copy_from_slice(&375u16.to_le_bytes());
    h[96..100].copy_from_slice(&375u32.to_le_bytes());
    h[105..107].copy_from_slice(&20u16.to_le_bytes());
    h[107..111].copy_from_slice(&n.to_le_bytes());
    for (i, v) in [
        scale, scale, scale, 0.0, 0.0, 0.0, 100.0, 0.0, 80.0, 0.0, 20.0, 0.0,
    ]
    .iter()
    .enumerate()
    {
        h[131 + 8 * i..139 + 8 * i].copy_from_slice(&v.to_le_bytes());
    }
    let start = 375 + 20 * u64::from(n);
    h[235..243].copy_from_slice(&start.to_le_bytes());
    h[243..247].copy_from_slice(&(junk + 1).to_le_bytes());
    h[247..255].copy_from_slice(&u64::from(n).to_le_bytes());
    let mut b = h;
    let mut rng = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = |max: f64| {
        rng = rng
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((rng >> 11) as f64 / (1u64 << 53) as f64 * max / scale) as i32
    };
    for _ in 0..n {
        for max in [100.0, 80.0, 20.0] {
            b.extend_from_slice(&next(max).to_le_bytes());
        }
        b.extend_from_slice(&[0, 0, 0x11, 0, 0, 0, 0, 0]);
    }
    let evlr = |user: &str, id: u16, data: &[u8]| {
        let mut v = vec![0u8; 60];
        v[2..2 + user.len()].copy_from_slice(user.as_bytes());
        v[18..20].copy_from_slice(&id.to_le_bytes());
        v[20..28].copy_from_slice(&(data.len() as u64).to_le_bytes());
        v.extend_from_slice(data);
        v
    };
    let junk_evlr = evlr("junk", 1, &[]);
    for _ in 0..junk {
        b.extend_from_slice(&junk_evlr);
    }
    b.extend_from_slice(&evlr(
        "LASF_Projection",
        2112,
        b"PROJCS[\"xsect test\",AUTHORITY[\"EPSG\",\"32633\"]]\0",
    ));
    std::fs::write(path, b).unwrap();
}

#[test]
fn a_million_evlrs_stay_under_the_budget() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("evlrs.las");
    many_evlr_las(&input, 1_000_000);
    junk_las_reads_and_runs(&input, &dir.path().join("out"), 1000, "20");
}

/// The four heavy PLY headers: 700 000 properties on an element before the
/// vertices (binary and ASCII), on the vertices themselves, or 700 000
/// elements; 1 000 vertices (10 for the heavy vertex, whose records are
/// 700 012 bytes) in a 100 × 80 × 20 box.
fn heavy_ply(path: &Path, kind: &str) {
    const N: usize = 700_000;
    let ascii = kind == "ascii";
    let vertices = if kind == "vertex" { 10 } else { 1000 };
    let mut h = format!(
        "ply\nformat {} 1.0\n",
        if ascii {
            "ascii"
        } else {
            "binary_little_endian"
        }
    );
    let props = |h: &mut String| {
        for i in 0..N {
            h.push_str(&format!("property uchar p{i}\n"));
        }
    };
    match kind {
        "element" | "ascii" => {
            h.push_str("element junk 0\n");
            props(&mut h);
        }
        "elements" => (0..N).for_each(|i| h.push_str(&format!("element e{i} 0\n"))),
        _ => {}
    }
    h.push_str(&format!(
        "element vertex {vertices}\nproperty float x\nproperty float y\nproperty float z\n"
    ));
    if kind == "vertex" {
        props(&mut h);
    }
    h.push_str("end_header\n");
    let mut b = h.into_bytes();
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut next = |max: f32| {
        rng = rng
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (rng >> 40) as f32 / (1u64 << 24) as f32 * max
    };
    for _ in 0..vertices {
        let p = [next(100.0), next(80.0), next(20.0)];
        if ascii {
            b.extend_from_slice(format!("{} {} {}\n", p[0], p[1], p[2]).as_bytes());
        } else {
            p.iter().for_each(|c| b.extend_from_slice(&c.to_le_bytes()));
        }
        if kind == "vertex" {
            b.resize(b.len() + N, 7);
        }
    }
    std::fs::write(path, b).unwrap();
}

#[test]
fn ply_headers_of_700k_properties_or_elements_stay_under_the_budget() {
    let dir = tempfile::tempdir().unwrap();
    for kind in ["element", "vertex", "ascii", "elements"] {
        let input = dir.path().join(format!("{kind}.ply"));
        heavy_ply(&input, kind);
        // read as before: the vertices, and (info) every vertex property
        let v = info_json(&input, &["--scan"]);
        let n = if kind == "vertex" { 10 } else { 1000 };
        assert_eq!(v["points_read"], n, "{kind}");
        let attrs = v["attributes"].as_array().unwrap();
        assert_eq!(attrs.len(), if kind == "vertex" { 700_003 } else { 3 });
        assert_eq!(attrs[..3], ["x", "y", "z"], "{kind}");
        let out = dir.path().join(kind);
        eprintln!("{kind}:");
        run_within(&input, &out, 16, &["--slices", "20"]);
        let _ = std::fs::remove_file(&input);
    }
}

/// The `--memory NMiB` a refusal suggests, in MiB.
fn suggested_memory(message: &str) -> u64 {
    let at = message
        .find("use --memory ")
        .unwrap_or_else(|| panic!("no --memory suggestion in: {message}"));
    let rest = &message[at + "use --memory ".len()..];
    let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
    assert!(rest[digits.len()..].starts_with("MiB"), "{message}");
    digits.parse().unwrap()
}

#[test]
fn a_refused_budget_names_a_memory_that_is_accepted() {
    let dir = tempfile::tempdir().unwrap();
    let cloud = dir.path().join("plate.las");
    gen_common::cloud(&cloud, "plate", 20000, &["--seed", "3"]);
    // one too-large slice; and the bookkeeping of 100 000 slices
    for (input, args, budget) in [
        (sample(), vec!["--slices", "4"], 2u64),
        (cloud.clone(), vec!["--slices", "100000"], 3),
    ] {
        let out = dir.path().join(format!("o{budget}"));
        let o = xsect()
            .arg("run")
            .arg(&input)
            .arg("-o")
            .arg(&out)
            .args(["--progress", "never", "--memory"])
            .arg(format!("{budget}MiB"))
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let msg = stderr(&o);
        assert!(msg.contains("--memory"), "{msg}");
        assert!(
            !out.join("curves.jsonl").exists(),
            "refused, yet wrote curves"
        );
        let enough = suggested_memory(&msg);
        assert!(enough > budget, "{msg}");
        // followed, the hint is accepted, and the run stays within it
        run_within(&input, &out, enough, &args);
    }
}
