//! What the fuzz targets share: each hands the fuzzer's bytes to the same
//! public entry point the `xsect` binary uses for that kind of file.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, Once, OnceLock};

use xsect::output::{OutputFormat, OutputOptions};
use xsect::source::FileBytes;

/// Opens `data` as a point-cloud file named `name` (the extension only
/// breaks ties between text formats) and, when it opens, does what `xsect
/// info` and `xsect run` do with a source: the layout facts and CRS, one
/// full read, a sample, and a read in two parts when the format splits.
pub fn read_source(data: &[u8], name: &str) {
    let bytes = FileBytes::from_vec(data.to_vec());
    let Ok(src) = xsect::source::open_bytes(Path::new(name), bytes) else {
        return;
    };
    let _ = src.details();
    let _ = src.read(1000, &mut |_chunk| Ok(()));
    let _ = src.sample(64, 1);
    if src.can_read_parts() {
        for part in 0..2 {
            let _ = src.read_part(part, 2, 1000, &mut |_chunk| Ok(()));
        }
    }
}

/// A scratch directory for this process, created once: under
/// `$XSECT_FUZZ_SCRATCH` when set (`fuzz/ci.sh` sets it), else on tmpfs
/// when there is one (the writers sync their files), else the temp dir.
pub fn scratch_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let shm = Path::new("/dev/shm");
        let base = match std::env::var_os("XSECT_FUZZ_SCRATCH") {
            Some(d) => PathBuf::from(d),
            None if shm.is_dir() => shm.to_path_buf(),
            None => std::env::temp_dir(),
        };
        let dir = base.join(format!("xsect-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("cannot create the fuzz scratch directory");
        dir
    })
}

/// The directory the `journal` target names as its journal's: where the
/// files a journal refers to beside it are looked for.
/// `$XSECT_FUZZ_JOURNAL_DIR` when set, else [`scratch_dir`].
pub fn journal_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| match std::env::var_os("XSECT_FUZZ_JOURNAL_DIR") {
        Some(d) => PathBuf::from(d),
        None => scratch_dir().to_path_buf(),
    })
}

/// Runs `xsect export` (its library function) on `data` as a
/// `curves.jsonl`, into every format, in the scratch directory.
pub fn export_curves(data: &[u8]) {
    use std::sync::atomic::{AtomicU64, Ordering};
    static RUNS: AtomicU64 = AtomicU64::new(0);
    let dir = scratch_dir();
    let input = dir.join("in.jsonl");
    let out = dir.join("out");
    // one SVG per slice index: start afresh now and then, so the drawings
    // of earlier inputs do not pile up
    if RUNS.fetch_add(1, Ordering::Relaxed) % 256 == 255 {
        let _ = std::fs::remove_dir_all(&out);
    }
    std::fs::write(&input, data).expect("cannot write the fuzz input");
    std::fs::create_dir_all(&out).expect("cannot create the fuzz output directory");
    let options = OutputOptions {
        units: "mm".into(),
        feature_polylines: true,
    };
    let _ = xsect::output::export::export(&input, &out, &OutputFormat::ALL, &options);
}

/// Lets a panic raised inside the `laz` crate's decoder pass without
/// aborting (installed once). xsect's LAZ reader runs that decoder under
/// `catch_unwind` and turns its panic into an error naming the file
/// (`src/source/las/laz.rs`: the decoder panics on some corrupt
/// compressed data, and xsect cannot check all of that before decoding);
/// each such panic site is printed the first time it is seen, so a run's
/// log lists them. Every other panic still reaches libFuzzer's hook (an
/// abort: a crash), and a decoder panic that xsect did not contain still
/// aborts in `libfuzzer-sys`'s wrapper around the target.
pub fn tolerate_contained_laz_panics() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let fuzzer_hook = std::panic::take_hook();
        let seen: Mutex<HashSet<String>> = Mutex::new(HashSet::new());
        std::panic::set_hook(Box::new(move |info| {
            let site = info
                .location()
                .map(|l| format!("{}:{}", l.file(), l.line()))
                .unwrap_or_default();
            if site.contains("/laz-") && site.contains("/src/") {
                if seen.lock().is_ok_and(|mut s| s.insert(site.clone())) {
                    let what = info
                        .payload()
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| info.payload().downcast_ref::<String>().cloned())
                        .unwrap_or_default();
                    eprintln!("fuzz: contained panic in the laz decoder at {site}: {what}");
                }
                return;
            }
            fuzzer_hook(info)
        }));
    });
}
