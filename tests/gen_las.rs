//! The generator's LAS/LAZ output: header fields, counts, bounds, determinism.

mod gen_common;

use gen_common::*;

const RECORD_LEN: [u16; 11] = [20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67];

#[test]
fn header_fields_are_right_for_every_point_format() {
    let dir = tempfile::tempdir().unwrap();
    let n = 5000u64;
    for pf in 0u8..=10 {
        let path = dir.path().join(format!("pf{pf}.las"));
        let pfs = pf.to_string();
        cloud(
            &path,
            "tube",
            n,
            &[
                "--point-format",
                &pfs,
                "--noise",
                "0.05",
                "--outliers",
                "0.01",
            ],
        );
        let b = std::fs::read(&path).unwrap();
        assert_eq!(&b[0..4], b"LASF");
        let (major, minor) = (b[24], b[25]);
        let want_minor = match pf {
            0..=3 => 2,
            4 | 5 => 3,
            _ => 4,
        };
        assert_eq!((major, minor), (1, want_minor), "pf {pf}");
        let header_size = u16_at(&b, 94);
        assert_eq!(
            header_size,
            [0, 0, 227, 235, 375][minor as usize],
            "pf {pf}"
        );
        let offset = u32_at(&b, 96) as usize;
        assert_eq!(offset, header_size as usize);
        assert_eq!(b[104], pf);
        let rec = u16_at(&b, 105);
        assert_eq!(rec, RECORD_LEN[pf as usize]);
        assert_eq!(b.len(), offset + n as usize * rec as usize, "pf {pf}");
        let legacy = u32_at(&b, 107);
        let legacy_r1 = u32_at(&b, 111);
        if pf <= 5 {
            assert_eq!(u64::from(legacy), n);
            assert_eq!(u64::from(legacy_r1), n);
        } else {
            // LAS 1.4: legacy counts are zero for formats 6-10, 64-bit counts hold n
            assert_eq!((legacy, legacy_r1), (0, 0));
            assert_eq!(u64_at(&b, 247), n);
            assert_eq!(u64_at(&b, 255), n);
            assert_eq!(u16_at(&b, 6) & (1 << 4), 1 << 4, "WKT bit for pf {pf}");
        }
        let scale = [f64_at(&b, 131), f64_at(&b, 139), f64_at(&b, 147)];
        assert_eq!(scale, [0.0001; 3]);
        let off = [f64_at(&b, 155), f64_at(&b, 163), f64_at(&b, 171)];
        // offset = floor of the outlier box (tube bbox grown 10 %)
        assert_eq!(off, [-48.0, -48.0, -10.0]);
        let maxs = [f64_at(&b, 179), f64_at(&b, 195), f64_at(&b, 211)];
        let mins = [f64_at(&b, 187), f64_at(&b, 203), f64_at(&b, 219)];

        // an independent reader agrees, and the header bounds are the scanned bounds
        let (h, pts) = read_las(&path);
        assert_eq!(h.number_of_points(), n);
        assert_eq!(pts.len() as u64, n);
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in &pts {
            for i in 0..3 {
                lo[i] = lo[i].min(p.xyz[i]);
                hi[i] = hi[i].max(p.xyz[i]);
            }
        }
        for i in 0..3 {
            assert!((lo[i] - mins[i]).abs() < 1e-9, "pf {pf} min {i}");
            assert!((hi[i] - maxs[i]).abs() < 1e-9, "pf {pf} max {i}");
        }
        // 1 % outliers, exactly
        let outliers = pts.iter().filter(|p| p.class == 7).count();
        assert_eq!(outliers, 50, "pf {pf}");
    }
}

#[test]
fn same_seed_same_bytes_other_seed_other_points() {
    let dir = tempfile::tempdir().unwrap();
    for order in ["shuffled", "sorted-z", "tiles", "scanlines"] {
        let a = dir.path().join("a.las");
        let b = dir.path().join("b.las");
        let c = dir.path().join("c.las");
        let args = |seed: &'static str| {
            vec![
                "--noise",
                "0.05",
                "--outliers",
                "0.002",
                "--order",
                order,
                "--seed",
                seed,
            ]
        };
        cloud(&a, "plate_holes", 20_000, &args("7"));
        cloud(&b, "plate_holes", 20_000, &args("7"));
        cloud(&c, "plate_holes", 20_000, &args("8"));
        let (ba, bb, bc) = (
            std::fs::read(&a).unwrap(),
            std::fs::read(&b).unwrap(),
            std::fs::read(&c).unwrap(),
        );
        assert_eq!(ba, bb, "{order}: same seed must give identical files");
        assert_eq!(ba.len(), bc.len());
        assert_ne!(
            ba[227..],
            bc[227..],
            "{order}: another seed must change the points"
        );
    }
}

#[test]
fn laz_holds_the_same_points_as_las() {
    let dir = tempfile::tempdir().unwrap();
    for pf in ["1", "3", "6", "7"] {
        let las = dir.path().join("x.las");
        let laz = dir.path().join("x.laz");
        let args = ["--point-format", pf, "--noise", "0.05", "--seed", "3"];
        cloud(&las, "two_posts", 30_000, &args);
        cloud(&laz, "two_posts", 30_000, &args);
        let (h1, p1) = read_las(&las);
        let (h2, p2) = read_las(&laz);
        assert!(h2.point_format().is_compressed);
        assert_eq!(
            h1.point_format().to_u8().unwrap(),
            h2.point_format().to_u8().unwrap()
        );
        assert_eq!(p1.len(), p2.len());
        for (a, b) in p1.iter().zip(&p2) {
            assert_eq!(a.xyz, b.xyz);
            assert_eq!((a.class, a.source), (b.class, b.source));
        }
        // header bounds are exactly the stored points' bounds in both
        for (h, p) in [(&h1, &p1), (&h2, &p2)] {
            let b = h.bounds();
            let min_x = p.iter().map(|q| q.xyz[0]).fold(f64::INFINITY, f64::min);
            let min_y = p.iter().map(|q| q.xyz[1]).fold(f64::INFINITY, f64::min);
            let max_z = p.iter().map(|q| q.xyz[2]).fold(f64::NEG_INFINITY, f64::max);
            assert!(
                (b.min.x - min_x).abs() < 1e-9,
                "pf {pf}: {} vs {min_x}",
                b.min.x
            );
            assert!(
                (b.min.y - min_y).abs() < 1e-9,
                "pf {pf}: {} vs {min_y}",
                b.min.y
            );
            assert!(
                (b.max.z - max_z).abs() < 1e-9,
                "pf {pf}: {} vs {max_z}",
                b.max.z
            );
        }
        assert!(std::fs::metadata(&laz).unwrap().len() < std::fs::metadata(&las).unwrap().len());
    }
}

#[test]
fn point_records_match_the_las_crate_writer() {
    // the same points written through the `las` crate give byte-identical
    // point records (headers differ only in date and the crate's bounds rounding)
    let dir = tempfile::tempdir().unwrap();
    for pf in 0u8..=10 {
        let a = dir.path().join("own.las");
        let b = dir.path().join("crate.las");
        let pfs = pf.to_string();
        let args = [
            "--point-format",
            &pfs,
            "--noise",
            "0.05",
            "--outliers",
            "0.01",
        ];
        cloud(&a, "l_bracket", 3000, &args);
        let mut args_crate = args.to_vec();
        args_crate.push("--las-crate");
        cloud(&b, "l_bracket", 3000, &args_crate);
        let (ba, bb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
        let (oa, ob) = (u32_at(&ba, 96) as usize, u32_at(&bb, 96) as usize);
        assert_eq!(oa, u16_at(&ba, 94) as usize);
        assert_eq!(
            ba[104..107],
            bb[104..107],
            "pf {pf}: format and record length"
        );
        assert!(ba[oa..] == bb[ob..], "pf {pf}: point records differ");
        // bounds were patched to the exact values in the crate-written file too
        assert_eq!(ba[179..227], bb[179..227], "pf {pf}: bounds");
    }
}

#[test]
fn empty_cloud_is_a_valid_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("e.las");
    cloud(&p, "sphere", 0, &[]);
    let (h, pts) = read_las(&p);
    assert_eq!(h.number_of_points(), 0);
    assert!(pts.is_empty());
}

#[test]
fn laspy_reads_every_point_format() {
    let python = std::env::var("XSECT_PYTHON").unwrap_or_else(|_| "python3".into());
    let ok = std::process::Command::new(&python)
        .args(["-c", "import laspy, lazrs, numpy"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !ok {
        println!("SKIP: {python} lacks laspy/lazrs/numpy (set XSECT_PYTHON)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    for pf in 0u8..=10 {
        for ext in ["las", "laz"] {
            let path = dir.path().join(format!("pf{pf}.{ext}"));
            let pfs = pf.to_string();
            let args = [
                "--point-format",
                &pfs,
                "--noise",
                "0.05",
                "--outliers",
                "0.01",
            ];
            cloud(&path, "torus", 4000, &args);
            let script = format!(
                "import laspy, numpy as np, warnings\n\
                 warnings.simplefilter('error')\n\
                 l = laspy.read({:?}); h = l.header\n\
                 x = np.asarray(l.x)\n\
                 print(h.point_format.id, h.point_count, repr(float(x.sum())), \
                 int((np.asarray(l.classification) == 7).sum()), \
                 bool(np.isclose(x.min(), h.mins[0]) and np.isclose(x.max(), h.maxs[0])))",
                path.to_string_lossy()
            );
            let out = std::process::Command::new(&python)
                .args(["-c", &script])
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "laspy on pf {pf} {ext}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
            let s = String::from_utf8(out.stdout).unwrap();
            let w: Vec<&str> = s.split_whitespace().collect();
            let (_, pts) = read_las(&path);
            let sum_x: f64 = pts.iter().map(|p| p.xyz[0]).sum();
            assert_eq!(w[0], pfs);
            assert_eq!(w[1], "4000");
            assert!(
                (w[2].parse::<f64>().unwrap() - sum_x).abs() < 1e-6,
                "pf {pf} {ext}"
            );
            assert_eq!(w[3], "40");
            assert_eq!(w[4], "True", "pf {pf} {ext}: laspy bounds");
        }
    }
}

/// A LAZ file of several chunks: `read` hands the points over in file order
/// (decoded on every core, in order through the channels), exactly as the
/// `las` crate reads them; `read_parallel` on one thread does too, and on two
/// or three threads (each thread decoding whole chunks and calling the sink
/// itself) hands over the same points in some order, with the same
/// statistics. A sink that fails stops the read with its error (no decoding
/// thread hangs).
#[test]
fn laz_chunks_decode_to_the_same_points_on_any_thread_count() {
    use std::sync::Mutex;
    let dir = tempfile::tempdir().unwrap();
    let laz = dir.path().join("c.laz");
    // 230k points: 5 chunks of laszip's default 50 000, the last one short
    cloud(
        &laz,
        "plate_holes",
        230_000,
        &["--format", "laz", "--order", "shuffled"],
    );
    let src = xsect::source::open(&laz).unwrap();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if cores < 2 {
        eprintln!("note: one core: `read` decodes on one thread, its threaded in-order path is not exercised");
    }
    let mut ordered = Vec::new();
    let ordered_stats = src
        .read(4096, &mut |c: &[glam::DVec3]| {
            assert!(c.len() <= 4096);
            ordered.extend_from_slice(c);
            Ok(())
        })
        .unwrap();
    assert_eq!(ordered_stats.points, 230_000);
    let read = |threads: usize| {
        let pts = Mutex::new(Vec::new());
        let stats = src
            .read_parallel(4096, threads, &|c: &[glam::DVec3]| {
                assert!(c.len() <= 4096);
                pts.lock().unwrap().extend_from_slice(c);
                Ok(())
            })
            .unwrap();
        assert_eq!(stats.points, 230_000);
        assert_eq!(stats.bounds, ordered_stats.bounds, "{threads} threads");
        assert_eq!(stats.bytes, ordered_stats.bytes, "{threads} threads");
        pts.into_inner().unwrap()
    };
    let one = read(1);
    assert!(
        one == ordered,
        "one decoding thread changed the points or their order"
    );
    let key = |p: &glam::DVec3| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
    let mut sorted = ordered.clone();
    sorted.sort_by_key(key);
    for threads in [2, 3] {
        let mut got = read(threads);
        assert_eq!(got.len(), 230_000);
        got.sort_by_key(key);
        assert!(
            got == sorted,
            "{threads} decoding threads changed the points"
        );
    }
    // the `las` crate's own reader agrees, point by point
    let (las_h, las_p) = read_las(&laz);
    assert_eq!(las_h.number_of_points(), 230_000);
    assert_eq!(las_p.len(), ordered.len());
    for (a, b) in las_p.iter().zip(&ordered) {
        assert_eq!(glam::DVec3::from(a.xyz), *b);
    }
    // a sink that fails on its third chunk
    let path = laz.as_path();
    let failing = || {
        let calls = Mutex::new(0);
        move |_c: &[glam::DVec3]| {
            let mut n = calls.lock().unwrap();
            *n += 1;
            if *n == 3 {
                return Err(xsect::Error::bad_input(path, None, "stop", "test"));
            }
            Ok(())
        }
    };
    let err = src.read(4096, &mut failing()).unwrap_err();
    assert!(err.to_string().contains("stop"), "{err}");
    for threads in [1, 2, 3] {
        let err = src.read_parallel(4096, threads, &failing()).unwrap_err();
        assert!(err.to_string().contains("stop"), "{err}");
    }
}
