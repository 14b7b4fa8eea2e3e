//! Bounded, seeded mutation test of every reader (runs in CI in seconds):
//! truncation at every LAS header field offset (and at every header line of
//! PLY/XYZ), and random bit flips. Each mutated file must give a clear error
//! or points, never a panic, a hang or a huge allocation; a panic is turned
//! into a failure that prints the case.
//!
//! Seeds are generated in the test (LAS 1.2 PF1, LAS 1.4 PF6, LAZ, PLY
//! ascii/binary, XYZ) so it runs without ../shared; real files from
//! ../shared/data are added when present.
//!
//! Bit flips land anywhere (half of them in the first 400 bytes, where the
//! headers are). A per-case peak-memory check (Linux `VmHWM`, reset between
//! cases) turns any allocation driven by a corrupt count into a failure.
//!
//! Run more cases locally: `XSECT_MUTATION_CASES=3000 cargo test --profile release-tests
//! --test source_mutation -- --nocapture` (57 653 cases: clean at the time of
//! writing); `XSECT_MUTATION_SEED=n` changes the seed, `XSECT_MUTATION_VERBOSE=1`
//! prints each case.

mod common;

use common::las_bytes;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use glam::DVec3;
use xsect::source::{self, FileBytes};

static LAST_PANIC: Mutex<Option<String>> = Mutex::new(None);

struct SplitMix(u64);
impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

struct Seed {
    name: String,
    bytes: Vec<u8>,
    /// Offsets to truncate at.
    cuts: Vec<usize>,
    /// Bit flips land in `0..flip_limit`.
    flip_limit: usize,
}

fn line_starts(b: &[u8], max: usize) -> Vec<usize> {
    let mut v: Vec<usize> = b
        .iter()
        .enumerate()
        .filter(|(_, &c)| c == b'\n' || c == b'\r')
        .map(|(i, _)| i + 1)
        .take(max)
        .collect();
    v.push(0);
    v
}

fn seeds() -> Vec<Seed> {
    let mut out = Vec::new();
    let mut add_las = |name: &str, bytes: Vec<u8>| {
        let mut cuts: Vec<usize> = xsect::source::las::raw::FIELD_OFFSETS
            .iter()
            .map(|(o, _)| *o)
            .chain([bytes.len() / 2, bytes.len() - 1])
            .filter(|&c| c < bytes.len())
            .collect();
        if bytes.len() > 100 {
            let off = u32::from_le_bytes([bytes[96], bytes[97], bytes[98], bytes[99]]) as usize;
            let hs = u16::from_le_bytes([bytes[94], bytes[95]]) as usize;
            cuts.extend(
                [hs, hs + 30, off, off + 1, off + 7, off + 8]
                    .into_iter()
                    .filter(|&c| c < bytes.len()),
            );
        }
        let flip_limit = bytes.len();
        out.push(Seed {
            name: name.to_string(),
            bytes,
            cuts,
            flip_limit,
        });
    };
    add_las("gen-1.2-pf1.las", las_bytes((1, 2), 1, false, 300));
    add_las("gen-1.4-pf6.las", las_bytes((1, 4), 6, false, 300));
    add_las("gen-1.2-pf3.laz", las_bytes((1, 2), 3, true, 300));
    add_las("gen-1.4-pf7.laz", las_bytes((1, 4), 7, true, 300));
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    let real: &[&str] = &[
        "las/laspy/simple1_3.las",
        "las/laspy/1_4_w_evlr.las",
        "las/laspy/1_4_w_evlr.laz",
        "las/laz-rs/point-color.laz",
        "las/pdal/permutations/1.0_1.las",
        "las_edge/pdal/bad_vlr_count.las",
        "pointcloud/ply_small/happly/platonic_shelf_big_endian.ply",
        "pointcloud/ply_small/happly/platonic_shelf_ascii.ply",
        "pointcloud/ply_small/trimesh/points_ascii_with_lists.ply",
        "pointcloud/ply_small/draco/Box.ply",
        "pointcloud/xyz/points_cloudcompare.xyz",
    ];
    let mut texts: Vec<(String, Vec<u8>)> = vec![
        (
            "gen-ascii.ply".into(),
            b"ply\nformat ascii 1.0\ncomment x\nelement face 1\nproperty list uchar int vertex_indices\nelement vertex 3\nproperty float x\nproperty double y\nproperty int z\nproperty uchar red\nend_header\n3 0 1 2\n1.5 2.5 3 9\n-1 -2 -3 9\n4e2 5 6 9\n".to_vec(),
        ),
        ("gen.xyz".into(), b"x y z\n1 2 3\n4,5,6\n7;8;9 10\n".to_vec()),
    ];
    let mut bin = b"ply\r\nformat binary_big_endian 1.0\r\nelement vertex 20\r\nproperty float x\r\nproperty float y\r\nproperty float z\r\nproperty list uchar int idx\r\nelement face 2\r\nproperty list uchar int vertex_indices\r\nend_header\r\n".to_vec();
    for i in 0..20u32 {
        for v in [i as f32, 1.0, -2.5] {
            bin.extend_from_slice(&v.to_be_bytes());
        }
        bin.push(1);
        bin.extend_from_slice(&i.to_be_bytes());
    }
    bin.extend_from_slice(&[3, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 2]);
    texts.push(("gen-bin-be.ply".into(), bin));
    let mut lebin = b"ply\nformat binary_little_endian 1.0\nelement vertex 20\nproperty double x\nproperty double y\nproperty double z\nend_header\n".to_vec();
    for i in 0..60 {
        lebin.extend_from_slice(&(i as f64).to_le_bytes());
    }
    texts.push(("gen-bin-le.ply".into(), lebin));
    if data.is_dir() {
        for r in real {
            let p: PathBuf = data.join(r);
            let b = std::fs::read(&p).unwrap();
            if r.ends_with(".las") || r.ends_with(".laz") {
                add_las(r, b);
            } else {
                texts.push((r.to_string(), b));
            }
        }
    } else {
        eprintln!("NOTE: ../shared/data absent; mutating generated seeds only");
    }
    for (name, bytes) in texts {
        let mut cuts = line_starts(&bytes, 40);
        cuts.extend([bytes.len() / 2, bytes.len() - 1]);
        let flip_limit = bytes.len();
        out.push(Seed {
            name,
            bytes,
            cuts,
            flip_limit,
        });
    }
    out
}

/// Opens and reads one mutated file; Err(description) on a panic or a hang.
fn run_case(name: &str, bytes: Vec<u8>, case: &str) -> Result<(), String> {
    if std::env::var_os("XSECT_MUTATION_VERBOSE").is_some() {
        eprintln!("case: {name} {case}");
    }
    let start = Instant::now();
    let r = catch_unwind(AssertUnwindSafe(|| {
        let src = source::open_bytes(Path::new(name), FileBytes::from_vec(bytes))?;
        let declared = src.info().point_count;
        let s = src.read(997, &mut |c: &[DVec3]| {
            assert!(c.iter().all(|p| p.is_finite()));
            Ok(())
        })?;
        if let Some(n) = declared {
            assert!(
                s.points + s.skipped_nonfinite <= n,
                "read more points than declared"
            );
        }
        src.sample(100, 1)?;
        Ok::<_, xsect::Error>(s.points)
    }));
    let took = start.elapsed();
    if took > Duration::from_secs(10) {
        return Err(format!("{name} {case}: took {took:?}"));
    }
    if let Some(kib) = vm_hwm_kib() {
        if kib > MAX_RSS_KIB {
            // Reset the high-water mark so the next case is measured alone.
            let _ = std::fs::write("/proc/self/clear_refs", "5");
            return Err(format!("{name} {case}: peak RSS {} MiB", kib / 1024));
        }
    }
    match r {
        Ok(Ok(_)) => Ok(()),
        Ok(Err(e)) => {
            let m = e.to_string();
            if m.contains(name) && m.contains("hint:") {
                Ok(())
            } else {
                Err(format!("{name} {case}: unclear error: {m}"))
            }
        }
        Err(_) => Err(format!(
            "{name} {case}: PANIC: {}",
            LAST_PANIC.lock().unwrap().take().unwrap_or_default()
        )),
    }
}

/// Peak memory allowed for one case (the seeds are at most a few MB).
const MAX_RSS_KIB: u64 = 512 * 1024;

fn vm_hwm_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let l = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    l.split_whitespace().nth(1)?.parse().ok()
}

#[test]
fn truncations_and_bit_flips_never_panic() {
    let seeds = seeds();
    std::panic::set_hook(Box::new(|info| {
        *LAST_PANIC.lock().unwrap() = Some(info.to_string());
    }));
    let mut failures = Vec::new();
    let mut cases = 0;
    let seed: u64 = std::env::var("XSECT_MUTATION_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20261212);
    let mut rng = SplitMix(seed);
    let flips_per_seed: usize = std::env::var("XSECT_MUTATION_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100);
    for seed in seeds {
        if let Err(f) = run_case(&seed.name, seed.bytes.clone(), "unmodified") {
            let _ = std::panic::take_hook();
            panic!("seed must read unmodified: {f}");
        }
        for &cut in &seed.cuts {
            cases += 1;
            if let Err(f) = run_case(
                &seed.name,
                seed.bytes[..cut].to_vec(),
                &format!("truncated at byte {cut}"),
            ) {
                failures.push(f);
            }
        }
        for _ in 0..flips_per_seed {
            let mut b = seed.bytes.clone();
            let k = 1 + rng.below(4);
            let mut flips = Vec::new();
            for _ in 0..k {
                let pos = if rng.below(2) == 0 {
                    rng.below(seed.flip_limit.min(400))
                } else {
                    rng.below(seed.flip_limit)
                };
                let bit = rng.below(8);
                b[pos] ^= 1 << bit;
                flips.push((pos, bit));
            }
            cases += 1;
            if let Err(f) = run_case(&seed.name, b, &format!("bit flips (byte, bit) {flips:?}")) {
                failures.push(f);
            }
        }
    }
    let _ = std::panic::take_hook();
    eprintln!("{cases} mutated files tried");
    if let Some(kib) = vm_hwm_kib() {
        eprintln!("peak RSS {} MiB", kib / 1024);
        assert!(
            kib < MAX_RSS_KIB,
            "peak RSS {} MiB: an allocation followed a corrupt count",
            kib / 1024
        );
    }
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
