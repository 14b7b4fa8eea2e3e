//! The checkpoint journal behind `--resume` (bincode 2, in `OUTDIR/.xsect/journal.bin`).
//!
//! It holds the input's fingerprint (size, mtime, a hash of its first and
//! last 64 KiB), the job's parameters, the slicing plan (direction, slab
//! edges, per-slice counts: a resumed run skips passes 0 and 1), how many
//! slices have been written, each sink's [`SinkState`], the hole
//! continuation's state and running totals.
//! It is replaced atomically (write a temp file, fsync, rename, fsync the
//! directory), and only after the sinks' own checkpoints are flushed and
//! synced, so the journal never points past bytes that are on disk.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use crate::output::{OutputFormat, SinkState};
use crate::{Error, Result};

/// Journal format version.
pub const VERSION: u32 = 2;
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
        let (j, _): (Journal, usize) =
            bincode::decode_from_slice(&bytes, bincode::config::standard())
                .map_err(|e| bad(format!("cannot decode the journal: {e}")))?;
        if j.version != VERSION {
            return Err(bad(format!(
                "journal version {} is not the supported {VERSION}",
                j.version
            )));
        }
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
        let tmp = path.with_extension("bin.tmp");
        let mut f = File::create(&tmp).map_err(|e| Error::io(&tmp, e))?;
        f.write_all(&bytes)
            .and_then(|_| f.sync_all())
            .map_err(|e| Error::io(&tmp, e))?;
        drop(f);
        std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))?;
        if let Some(dir) = path.parent() {
            // make the rename durable; failure to open a dir for sync is not fatal
            if let Ok(d) = File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(())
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

        std::fs::write(&p, b"garbage").unwrap();
        let e = Journal::load(&p).err().unwrap().to_string();
        assert!(e.contains("--force"), "{e}");
    }
}
