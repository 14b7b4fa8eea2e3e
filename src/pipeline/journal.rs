//! The checkpoint journal behind `--resume` (bincode 2, in `OUTDIR/.xsect/journal.bin`).
//!
//! It holds the input's fingerprint (size, mtime, a hash of its first and
//! last 64 KiB, and an xxh3 hash of the whole file computed after pass 1 and
//! checked on `--resume` before any output is touched), the job's parameters, the slicing plan (direction, slab
//! edges, per-slice counts: a resumed run skips passes 0 and 1), how many
//! slices have been written, each sink's [`SinkState`], the hole
//! continuation's state and running totals.
//! It is replaced atomically (write a temp file, fsync, rename, fsync the
//! directory), and only after the sinks' own checkpoints are flushed and
//! synced, so the journal never points past bytes that are on disk.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use crate::output::{OutputFormat, SinkState};
use crate::{Error, Result};

/// Journal format version (3: the whole-input content hash, and where the
/// plan's extent came from; journals of version 2 are refused with a hint).
pub const VERSION: u32 = 3;
/// Bytes hashed at each end of the input for the fingerprint.
pub const HASH_BYTES: u64 = 64 * 1024;

/// Identifies the input file's content cheaply.
#[derive(Debug, Clone, PartialEq, Eq, bincode::Encode, bincode::Decode)]
pub struct Fingerprint {
    /// File size in bytes.
    pub size: u64,
    /// Modification time, nanoseconds since the Unix epoch (0 if unknown).
    pub mtime_ns: u64,
    /// FNV-1a 64 of the first and last [`HASH_BYTES`] bytes.
    pub head_hash: u64,
    /// [`content_hash`] of the whole file, once pass 1 has read it (`None`
    /// before: computing it costs a read of the whole file).
    pub content_hash: Option<u64>,
}

/// Bytes per block of [`content_hash`]: small enough that a block hashed
/// just behind pass 1's reader is still in the CPU's cache.
pub const CONTENT_BLOCK: usize = 1 << 20;

/// Hashes share `part` of `parts` of a file's [`CONTENT_BLOCK`]-byte blocks
/// (contiguous runs of blocks, like the parts of the records a pass 1
/// thread reads), a little at a time ([`ShareHasher::advance`]) so that the
/// bytes are hashed while the reader has them in cache.
#[derive(Debug)]
pub struct ShareHasher<'a> {
    bytes: &'a [u8],
    /// Block indices of this share.
    blocks: std::ops::Range<usize>,
    /// The next block to hash.
    next: usize,
    digests: Vec<u64>,
}

impl<'a> ShareHasher<'a> {
    /// The hasher of share `part` of `parts` of `bytes`.
    pub fn new(bytes: &'a [u8], part: usize, parts: usize) -> Self {
        let n = bytes.len().div_ceil(CONTENT_BLOCK);
        let parts = parts.max(1);
        let blocks = n * part / parts..n * (part + 1) / parts;
        ShareHasher {
            bytes,
            next: blocks.start,
            digests: Vec::with_capacity(blocks.len()),
            blocks,
        }
    }

    /// Hashes the share's blocks up to `fraction` (0 to 1) of it.
    pub fn advance(&mut self, fraction: f64) {
        let len = self.blocks.len() as f64;
        let upto = self.blocks.start + (len * fraction.clamp(0.0, 1.0)) as usize;
        while self.next < upto.min(self.blocks.end) {
            let a = self.next * CONTENT_BLOCK;
            let b = (a + CONTENT_BLOCK).min(self.bytes.len());
            self.digests
                .push(xxhash_rust::xxh3::xxh3_64(&self.bytes[a..b]));
            self.next += 1;
        }
    }

    /// Hashes the rest of the share; its block digests, in order.
    pub fn finish(mut self) -> Vec<u64> {
        self.advance(1.0);
        self.digests
    }
}

/// The content hash of a file of `len` bytes from its block digests, in
/// order (the shares' [`ShareHasher::finish`] concatenated): xxh3-64 of the
/// size and the digests, little-endian.
pub fn combine_digests(len: u64, digests: impl IntoIterator<Item = u64>) -> u64 {
    let mut all = len.to_le_bytes().to_vec();
    for d in digests {
        all.extend_from_slice(&d.to_le_bytes());
    }
    xxhash_rust::xxh3::xxh3_64(&all)
}

/// The xxh3-64 hash of the whole of `bytes` ([`combine_digests`] of its
/// [`CONTENT_BLOCK`]s), computed on up to `threads` threads; the result does
/// not depend on `threads`.
pub fn content_hash_of(bytes: &[u8], threads: usize) -> u64 {
    let threads = threads.clamp(1, bytes.len().div_ceil(CONTENT_BLOCK).max(1));
    if threads == 1 {
        return combine_digests(bytes.len() as u64, ShareHasher::new(bytes, 0, 1).finish());
    }
    let shares = on_threads(threads, |p| ShareHasher::new(bytes, p, threads).finish());
    combine_digests(bytes.len() as u64, shares.into_iter().flatten())
}

/// `share(p)` for `p` in `0..threads`, each on its own thread, in order; a
/// share whose thread did not start (or died) is computed here.
fn on_threads<T: Send>(threads: usize, share: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let share = &share;
    std::thread::scope(|s| {
        let hs: Vec<_> = (0..threads)
            .map(|p| crate::error::spawn_scoped(s, "a hashing thread", move || share(p)))
            .collect();
        hs.into_iter()
            .enumerate()
            .map(|(p, h)| {
                h.ok()
                    .and_then(|h| h.join().ok())
                    .unwrap_or_else(|| share(p))
            })
            .collect()
    })
}

/// [`content_hash_of`] the file at `path`, read a [`CONTENT_BLOCK`] at a
/// time into one buffer per thread (not mapped: the pages a mapping touched
/// would count in the process's resident set, up to the whole input, and a
/// run's peak RSS must stay under its budget plus a fixed overhead).
pub fn content_hash(path: &Path, threads: usize) -> Result<u64> {
    use std::os::unix::fs::FileExt;
    let err = |e| Error::io(path, e);
    let file = File::open(path).map_err(err)?;
    let len = file.metadata().map_err(err)?.len();
    let n = usize::try_from(len)
        .unwrap_or(usize::MAX)
        .div_ceil(CONTENT_BLOCK);
    let threads = threads.clamp(1, n.max(1));
    let file = &file;
    let share = |p: usize| -> std::io::Result<Vec<u64>> {
        let mut buf = vec![0u8; CONTENT_BLOCK];
        let blocks = n * p / threads..n * (p + 1) / threads;
        let mut out = Vec::with_capacity(blocks.len());
        for b in blocks {
            let at = (b * CONTENT_BLOCK) as u64;
            let m = (len - at).min(CONTENT_BLOCK as u64) as usize;
            file.read_exact_at(&mut buf[..m], at)?;
            out.push(xxhash_rust::xxh3::xxh3_64(&buf[..m]));
        }
        Ok(out)
    };
    let shares = on_threads(threads, share);
    let mut digests = Vec::with_capacity(n);
    for sh in shares {
        digests.extend(sh.map_err(err)?);
    }
    Ok(combine_digests(len, digests))
}

fn fnv1a(h: &mut u64, bytes: &[u8]) {
    for b in bytes {
        *h ^= *b as u64;
        *h = h.wrapping_mul(0x0000_0100_0000_01B3);
    }
}

impl Fingerprint {
    /// Fingerprints `path`.
    pub fn of(path: &Path) -> Result<Self> {
        let err = |e| Error::io(path, e);
        let mut f = File::open(path).map_err(err)?;
        let meta = f.metadata().map_err(err)?;
        let size = meta.len();
        let mtime_ns = meta
            .modified()
            .ok()
            .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
            .map_or(0, |d| d.as_nanos() as u64);
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        let mut buf = vec![0u8; HASH_BYTES.min(size) as usize];
        f.read_exact(&mut buf).map_err(err)?;
        fnv1a(&mut h, &buf);
        if size > HASH_BYTES {
            let start = (size - HASH_BYTES).max(HASH_BYTES);
            f.seek(SeekFrom::Start(start)).map_err(err)?;
            let mut tail = Vec::new();
            f.take(HASH_BYTES).read_to_end(&mut tail).map_err(err)?;
            fnv1a(&mut h, &tail);
        }
        Ok(Fingerprint {
            size,
            mtime_ns,
            head_hash: h,
            content_hash: None,
        })
    }

    /// What differs from `older`, in words (empty when equal).
    pub fn changes(&self, older: &Fingerprint) -> Vec<String> {
        let mut c = Vec::new();
        if self.size != older.size {
            c.push(format!(
                "input size changed: {} → {} bytes",
                older.size, self.size
            ));
        }
        if self.mtime_ns != older.mtime_ns {
            c.push("input modification time changed".to_string());
        }
        if self.head_hash != older.head_hash {
            c.push("input content changed (header hash differs)".to_string());
        }
        c
    }
}

/// The parameters that determine the outputs; a resume must match them.
#[derive(Debug, Clone, PartialEq, bincode::Encode, bincode::Decode)]
pub struct JobParams {
    /// The input path as given.
    pub input: String,
    /// `--axis` as given.
    pub axis: String,
    /// `--thickness`.
    pub thickness: Option<f64>,
    /// `--slices`.
    pub slices: Option<u64>,
    /// `--range`.
    pub range: Option<[f64; 2]>,
    /// `--adaptive`.
    pub adaptive: bool,
    /// `--formats`, in order.
    pub formats: Vec<OutputFormat>,
    /// The geometry parameters, as JSON.
    pub extract: String,
    /// Output options, as JSON.
    pub output: String,
    /// The hole continuation's parameters, as JSON.
    pub carry: String,
}

impl JobParams {
    /// What differs from `older`, in words (empty when equal).
    pub fn changes(&self, older: &JobParams) -> Vec<String> {
        let mut c = Vec::new();
        let mut cmp = |name: &str, a: String, b: String| {
            if a != b {
                c.push(format!("{name} changed: {b} → {a}"));
            }
        };
        let opt = |v: Option<f64>| v.map_or("unset".to_string(), |x| x.to_string());
        cmp("--axis", self.axis.clone(), older.axis.clone());
        cmp("--thickness", opt(self.thickness), opt(older.thickness));
        cmp(
            "--slices",
            self.slices.map_or("unset".into(), |x| x.to_string()),
            older.slices.map_or("unset".into(), |x| x.to_string()),
        );
        let r = |v: Option<[f64; 2]>| v.map_or("unset".to_string(), |[a, b]| format!("{a}..{b}"));
        cmp("--range", r(self.range), r(older.range));
        cmp(
            "--adaptive",
            self.adaptive.to_string(),
            older.adaptive.to_string(),
        );
        cmp(
            "--formats",
            format!("{:?}", self.formats),
            format!("{:?}", older.formats),
        );
        cmp(
            "geometry parameters",
            self.extract.clone(),
            older.extract.clone(),
        );
        cmp("output options", self.output.clone(), older.output.clone());
        cmp("hole continuation", self.carry.clone(), older.carry.clone());
        cmp("input path", self.input.clone(), older.input.clone());
        c
    }
}

/// The slicing decided by passes 0 and 1.
#[derive(Debug, Clone, PartialEq, bincode::Encode, bincode::Decode)]
pub struct Plan {
    /// Unit slicing direction.
    pub normal: [f64; 3],
    /// Slab edges.
    pub edges: Vec<f64>,
    /// Whether the tiling was uniform: `(anchor, thickness, shift)`.
    pub uniform: Option<(f64, f64, i64)>,
    /// Points per slice.
    pub counts: Vec<u64>,
    /// Heights outside the tiling clamp to the end slabs.
    pub clamp: bool,
    /// Points outside an explicit `--range`.
    pub outside: u64,
    /// Non-finite points the source skipped.
    pub skipped_nonfinite: u64,
    /// How the thickness was chosen (printed and summarised).
    pub thickness_note: String,
    /// Where the tiled extent came from: `"header"`, `"scanned"` or `"range"`.
    pub extent_from: String,
    /// Warnings about the input found while planning (summarised).
    pub warnings: Vec<String>,
}

/// Running totals over the written slices.
#[derive(Debug, Clone, Default, PartialEq, Eq, bincode::Encode, bincode::Decode)]
pub struct Totals {
    /// Points in written slices.
    pub points: u64,
    /// Loops found.
    pub loops: u64,
    /// Of which holes.
    pub holes: u64,
    /// Outlier points dropped.
    pub outliers: u64,
    /// Of which carried over from an earlier slice (`pipeline::carry`).
    pub carried: u64,
    /// Slices whose extraction failed.
    pub failed: u64,
    /// The first failed slice indices (at most 1000 kept).
    pub failed_slices: Vec<u64>,
}

impl Totals {
    /// Adds one written record.
    pub fn add(&mut self, r: &crate::record::SliceRecord) {
        self.points += r.points;
        self.loops += r.loops.len() as u64;
        self.holes += r.loops.iter().filter(|l| l.hole).count() as u64;
        self.carried += r.loops.iter().filter(|l| l.carried.is_some()).count() as u64;
        self.outliers += r.outliers as u64;
        if r.error.is_some() {
            self.failed += 1;
            if self.failed_slices.len() < 1000 {
                self.failed_slices.push(r.slice);
            }
        }
    }
}

/// The journal's content.
#[derive(Debug, Clone, PartialEq, bincode::Encode, bincode::Decode)]
pub struct Journal {
    /// [`VERSION`].
    pub version: u32,
    /// The input's fingerprint.
    pub fingerprint: Fingerprint,
    /// The job's parameters.
    pub params: JobParams,
    /// The slicing plan, once passes 0/1 are done.
    pub plan: Option<Plan>,
    /// Slices `0..written` are in every sink.
    pub written: u64,
    /// Each sink's state after slice `written - 1`, in `params.formats` order.
    pub sinks: Vec<SinkState>,
    /// Totals over the written slices.
    pub totals: Totals,
    /// The hole continuation's state after the last written slice
    /// ([`HoleCarry::state`](super::carry::HoleCarry::state)).
    pub carry_state: Vec<u8>,
    /// True once every sink is finished.
    pub finished: bool,
}

/// The journal's location inside `OUTDIR`.
pub fn journal_path(outdir: &Path) -> PathBuf {
    outdir.join(".xsect").join("journal.bin")
}

impl Journal {
    /// Reads the journal at `path`; `Ok(None)` when there is none.
    pub fn load(path: &Path) -> Result<Option<Journal>> {
        let bytes = match std::fs::read(path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(Error::io(path, e)),
        };
        let bad = |what: String| Error::Resume {
            what: format!("{}: {what}", path.display()),
            hint: "the checkpoint is unusable; rerun with --force to start over".into(),
        };
        // the version leads: an older layout is named, not misdecoded
        let version = bincode::decode_from_slice::<u32, _>(&bytes, bincode::config::standard())
            .map_err(|e| bad(format!("cannot decode the journal: {e}")))?
            .0;
        if version != VERSION {
            return Err(Error::Resume {
                what: format!(
                    "{}: the checkpoint was written by {} version of xsect (journal version {version}; this one reads version {VERSION}{})",
                    path.display(),
                    if version < VERSION { "an older" } else { "another" },
                    if version < VERSION {
                        ", which also records a hash of the whole input"
                    } else {
                        ""
                    }
                ),
                hint: "that run cannot be resumed by this xsect: rerun with --force to start over (it deletes only the files xsect wrote), or finish it with the xsect that began it".into(),
            });
        }
        let (j, _): (Journal, usize) =
            bincode::decode_from_slice(&bytes, bincode::config::standard())
                .map_err(|e| bad(format!("cannot decode the journal: {e}")))?;
        Ok(Some(j))
    }

    /// Replaces the journal at `path` atomically (temp + fsync + rename + dir fsync).
    pub fn save(&self, path: &Path) -> Result<()> {
        let bytes = bincode::encode_to_vec(self, bincode::config::standard()).map_err(|e| {
            Error::Resume {
                what: format!("cannot encode the journal: {e}"),
                hint: "this is a bug; please report it".into(),
            }
        })?;
        crate::output::spool::replace_durably(path, &path.with_extension("bin.tmp"), &bytes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> JobParams {
        JobParams {
            input: "a.las".into(),
            axis: "z".into(),
            thickness: Some(1.0),
            slices: None,
            range: None,
            adaptive: false,
            formats: vec![OutputFormat::Jsonl],
            extract: "{}".into(),
            output: "{}".into(),
            carry: "{}".into(),
        }
    }

    #[test]
    fn save_load_round_trip_and_changes() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("in.bin");
        std::fs::write(&input, vec![7u8; 200_000]).unwrap();
        let fp = Fingerprint::of(&input).unwrap();
        let j = Journal {
            version: VERSION,
            fingerprint: fp.clone(),
            params: params(),
            plan: Some(Plan {
                normal: [0.0, 0.0, 1.0],
                edges: vec![0.0, 1.0, 2.0],
                uniform: Some((0.0, 1.0, 0)),
                counts: vec![3, 4],
                clamp: true,
                outside: 0,
                skipped_nonfinite: 2,
                thickness_note: "given".into(),
                extent_from: "header".into(),
                warnings: Vec::new(),
            }),
            written: 1,
            sinks: vec![SinkState {
                bytes: 12,
                state: vec![1, 2],
            }],
            totals: Totals::default(),
            carry_state: Vec::new(),
            finished: false,
        };
        let p = dir.path().join("journal.bin");
        assert_eq!(Journal::load(&p).unwrap(), None);
        j.save(&p).unwrap();
        assert_eq!(Journal::load(&p).unwrap(), Some(j.clone()));
        assert!(!dir.path().join("journal.bin.tmp").exists());

        // the whole-file hash does not depend on the thread count, and sees
        // a change in the middle that the head/tail hash does not
        let big: Vec<u8> = (0..9_000_000u32)
            .map(|i| (i.wrapping_mul(2654435761) >> 24) as u8)
            .collect();
        let h1 = content_hash_of(&big, 1);
        assert_eq!(h1, content_hash_of(&big, 3));
        let mut changed = big.clone();
        changed[4_500_000] ^= 1;
        assert_ne!(h1, content_hash_of(&changed, 2));
        assert_ne!(h1, content_hash_of(&big[..8_999_999], 1));
        // pass 1's threads hash their shares a little at a time: same hash
        for parts in [1, 2, 3, 7] {
            let mut digests = Vec::new();
            for p in 0..parts {
                let mut sh = ShareHasher::new(&big, p, parts);
                for k in 0..13 {
                    sh.advance(k as f64 / 11.0);
                }
                digests.extend(sh.finish());
            }
            assert_eq!(
                combine_digests(big.len() as u64, digests),
                h1,
                "{parts} parts"
            );
        }
        assert_eq!(content_hash_of(&[], 2), combine_digests(0, []));
        // read from the file block by block: the same hash
        let big_file = dir.path().join("big.bin");
        std::fs::write(&big_file, &big).unwrap();
        for threads in [1, 2, 5] {
            assert_eq!(content_hash(&big_file, threads).unwrap(), h1);
        }
        std::fs::write(&big_file, []).unwrap();
        assert_eq!(content_hash(&big_file, 2).unwrap(), combine_digests(0, []));

        // a change in the tail of the file changes the hash
        let mut bytes = std::fs::read(&input).unwrap();
        bytes[199_999] = 8;
        std::fs::write(&input, &bytes).unwrap();
        let fp2 = Fingerprint::of(&input).unwrap();
        assert!(fp2.changes(&fp).iter().any(|c| c.contains("content")));

        let mut q = params();
        q.thickness = Some(0.5);
        let c = q.changes(&params());
        assert_eq!(c, vec!["--thickness changed: 1 → 0.5".to_string()]);

        // a journal of another version is refused by name, not misread
        let mut old = bincode::encode_to_vec(2u32, bincode::config::standard()).unwrap();
        old.extend_from_slice(&[0u8; 64]);
        std::fs::write(&p, &old).unwrap();
        let e = Journal::load(&p).err().unwrap().to_string();
        assert!(
            e.contains("older version of xsect") && e.contains("journal version 2"),
            "{e}"
        );
        assert!(e.contains("--force"), "{e}");

        std::fs::write(&p, b"garbage").unwrap();
        let e = Journal::load(&p).err().unwrap().to_string();
        assert!(e.contains("--force"), "{e}");
    }
}
