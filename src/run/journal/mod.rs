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
use crate::plan::{Plan, PLAN_COUNTS_FILE, PLAN_EDGES_FILE};
use crate::slicing::array::{Elem, SliceArray};
use crate::{Error, Result};

/// Journal format version (3: the whole-input content hash, and where the
/// plan's extent came from; 4: the plan's per-slice arrays in files of
/// their own; 5: a content hash of every output file once the run is
/// finished, and `--formats` in a canonical order; journals of older
/// versions are refused with a hint).
pub const VERSION: u32 = 5;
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
    /// [`content_hash`](crate::source::hash::content_hash) of the whole file, once pass 1 has read it (`None`
    /// before: computing it costs a read of the whole file).
    pub content_hash: Option<u64>,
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
    /// The input path as given (informative: a resume is matched to its
    /// input by the [`Fingerprint`] and the whole file's content hash, not
    /// by how the path is spelled).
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
    /// `--formats`, in the order the sinks' states are kept (compared as a
    /// set: `--formats dxf,jsonl` resumes a run of `jsonl,dxf`).
    pub formats: Vec<OutputFormat>,
    /// The geometry parameters, as JSON.
    pub extract: String,
    /// Output options, as JSON.
    pub output: String,
    /// The hole continuation's parameters, as JSON.
    pub carry: String,
}

impl JobParams {
    /// What differs from `older`, in words (empty when equal): each flag by
    /// its command-line name with the old and the new value.
    pub fn changes(&self, older: &JobParams) -> Vec<String> {
        let mut c = Vec::new();
        let mut cmp = |name: &str, a: String, b: String| {
            if a != b {
                c.push(format!("{name} changed: {b} → {a}"));
            }
        };
        let num = crate::numfmt::num;
        let opt = |v: Option<f64>| v.map_or("unset".to_string(), num);
        cmp("--axis", self.axis.clone(), older.axis.clone());
        cmp("--thickness", opt(self.thickness), opt(older.thickness));
        cmp(
            "--slices",
            self.slices.map_or("unset".into(), |x| x.to_string()),
            older.slices.map_or("unset".into(), |x| x.to_string()),
        );
        let r = |v: Option<[f64; 2]>| {
            v.map_or("unset".to_string(), |[a, b]| {
                format!("{}..{}", num(a), num(b))
            })
        };
        cmp("--range", r(self.range), r(older.range));
        cmp(
            "--adaptive",
            self.adaptive.to_string(),
            older.adaptive.to_string(),
        );
        cmp(
            "--formats",
            format_set(&self.formats),
            format_set(&older.formats),
        );
        c.extend(json_changes(
            &self.extract,
            &older.extract,
            EXTRACT_FLAGS,
            "geometry parameter",
        ));
        c.extend(json_changes(
            &self.output,
            &older.output,
            OUTPUT_FLAGS,
            "output option",
        ));
        c.extend(json_changes(
            &self.carry,
            &older.carry,
            CARRY_FLAGS,
            "hole continuation parameter",
        ));
        c
    }
}

/// The command-line name of `f` (`jsonl`, `dxf`, …).
pub fn format_name(f: OutputFormat) -> String {
    clap::ValueEnum::to_possible_value(&f)
        .map_or_else(|| format!("{f:?}"), |v| v.get_name().to_string())
}

/// `formats` as a set, by their command-line names in a fixed order
/// (`jsonl,dxf`), for comparing and printing.
fn format_set(formats: &[OutputFormat]) -> String {
    let mut v: Vec<OutputFormat> = formats.to_vec();
    v.sort_by_key(|f| OutputFormat::ALL.iter().position(|a| a == f));
    v.dedup();
    v.into_iter().map(format_name).collect::<Vec<_>>().join(",")
}

/// How a JSON key of a parameter group is set on the command line: the
/// key, the flag, and whether the flag says the opposite of the value
/// (`--no-carry-holes` sets `enabled` to false).
type Flag = (&'static str, &'static str, bool);

/// [`crate::geometry::ExtractParams`]' keys that a flag sets.
const EXTRACT_FLAGS: &[Flag] = &[("max_points", "--max-slice-points", false)];
/// [`crate::output::OutputOptions`]' keys that a flag sets.
const OUTPUT_FLAGS: &[Flag] = &[
    ("units", "--units", false),
    ("feature_polylines", "--feature-polylines", false),
];
/// The hole continuation's keys that a flag sets.
const CARRY_FLAGS: &[Flag] = &[("enabled", "--no-carry-holes", true)];

/// A JSON value of a parameter, as a message shows it (numbers through
/// [`crate::numfmt::num`], strings without quotes).
fn json_value(v: Option<&serde_json::Value>) -> String {
    match v {
        None => "unset".into(),
        Some(serde_json::Value::String(s)) => s.clone(),
        Some(serde_json::Value::Number(n)) => match (n.as_u64(), n.as_i64(), n.as_f64()) {
            (Some(u), _, _) => u.to_string(),
            (_, Some(i), _) => i.to_string(),
            (_, _, Some(x)) => crate::numfmt::num(x),
            _ => n.to_string(),
        },
        Some(other) => other.to_string(),
    }
}

/// The keys of two JSON objects (`new`, `old`: one parameter group) whose
/// values differ, each as "FLAG changed: OLD → NEW" (by the flag that sets
/// it, from `flags`; else "`what` KEY changed"); a group that is not an
/// object is compared whole.
fn json_changes(new: &str, old: &str, flags: &[Flag], what: &str) -> Vec<String> {
    if new == old {
        return Vec::new();
    }
    let parse = |s: &str| serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(s);
    let (Ok(a), Ok(b)) = (parse(new), parse(old)) else {
        return vec![format!("{what}s changed: {old} → {new}")];
    };
    let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
    let mut out = Vec::new();
    for k in keys {
        let (va, vb) = (a.get(k), b.get(k));
        if va == vb {
            continue;
        }
        out.push(match flags.iter().find(|f| f.0 == k.as_str()) {
            Some(&(_, flag, true)) => {
                let given = |v: Option<&serde_json::Value>| {
                    if v == Some(&serde_json::Value::Bool(false)) {
                        "given"
                    } else {
                        "not given"
                    }
                };
                format!("{flag} changed: {} → {}", given(vb), given(va))
            }
            Some(&(_, flag, false)) => {
                format!("{flag} changed: {} → {}", json_value(vb), json_value(va))
            }
            None => format!(
                "{what} {k} changed: {} → {}",
                json_value(vb),
                json_value(va)
            ),
        });
    }
    out
}

/// The content hash of one output file, recorded when the run finished: a
/// `--resume` of the finished run checks every output against it.
#[derive(Debug, Clone, PartialEq, Eq, bincode::Encode, bincode::Decode)]
pub struct OutputHash {
    /// The file's path relative to OUTDIR (`curves.jsonl`, `svg/slice_000000.svg`).
    pub name: String,
    /// Its length in bytes.
    pub len: u64,
    /// Its [`content_hash`](crate::source::hash::content_hash).
    pub hash: u64,
}

/// [`Plan`] as the journal stores it: the arrays by length and digest.
#[derive(Debug, Clone, PartialEq, bincode::Encode, bincode::Decode)]
struct PlanHead {
    normal: [f64; 3],
    edges: (u64, u64),
    uniform: Option<(f64, f64, i64)>,
    counts: (u64, u64),
    clamp: bool,
    outside: u64,
    skipped_nonfinite: u64,
    thickness_note: String,
    extent_from: String,
    warnings: Vec<String>,
}

impl PlanHead {
    /// The plan as the journal stores it.
    fn of(p: &Plan) -> PlanHead {
        PlanHead {
            normal: p.normal,
            edges: (p.edges.len() as u64, p.edges.digest()),
            uniform: p.uniform,
            counts: (p.counts.len() as u64, p.counts.digest()),
            clamp: p.clamp,
            outside: p.outside,
            skipped_nonfinite: p.skipped_nonfinite,
            thickness_note: p.thickness_note.clone(),
            extent_from: p.extent_from.clone(),
            warnings: p.warnings.clone(),
        }
    }

    /// The plan, with its arrays loaded from `state_dir` and checked.
    fn load(self, state_dir: &Path) -> Result<Plan> {
        let edges = load_array::<f64>(&state_dir.join(PLAN_EDGES_FILE), self.edges)?;
        let counts = load_array::<u64>(&state_dir.join(PLAN_COUNTS_FILE), self.counts)?;
        Ok(Plan {
            normal: self.normal,
            edges,
            uniform: self.uniform,
            counts,
            clamp: self.clamp,
            outside: self.outside,
            skipped_nonfinite: self.skipped_nonfinite,
            thickness_note: self.thickness_note,
            extent_from: self.extent_from,
            warnings: self.warnings,
        })
    }
}

/// One of the plan's arrays from `path` (beside the journal), checked
/// against the `(length, digest)` the journal recorded. Whatever is wrong
/// with it (missing, another size, other values) makes the checkpoint
/// unusable.
fn load_array<T: Elem>(path: &Path, (len, digest): (u64, u64)) -> Result<SliceArray<T>> {
    let unusable = |what: String| Error::Resume {
        what: format!("{}: {what}", path.display()),
        hint: "the checkpoint is unusable; rerun with --force to start over".into(),
    };
    let Some(len) = usize::try_from(len).ok().filter(|&n| n >= 1) else {
        return Err(unusable("the journal's plan is damaged".into()));
    };
    let a = SliceArray::<T>::load(path, len).map_err(|e| {
        unusable(format!(
            "cannot read the slicing plan saved beside the journal: {e}"
        ))
    })?;
    if a.digest() != digest {
        return Err(unusable(
            "the slicing plan saved there is not the one the journal recorded (its digest differs)"
                .into(),
        ));
    }
    Ok(a)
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
    /// Of which carried over from an earlier slice (`carry`).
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
#[derive(Debug, Clone, PartialEq)]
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
    /// ([`HoleCarry::state`](crate::carry::HoleCarry::state)).
    pub carry_state: Vec<u8>,
    /// True once every sink is finished.
    pub finished: bool,
    /// Every output file's hash, recorded once the run is finished (empty
    /// before, and after a crash between the last checkpoint and the
    /// hashing: the first `--resume` then records them).
    pub outputs: Vec<OutputHash>,
}

/// [`Journal`] as stored: the plan by its head only.
#[derive(bincode::Encode, bincode::Decode)]
struct JournalDisk {
    version: u32,
    fingerprint: Fingerprint,
    params: JobParams,
    plan: Option<PlanHead>,
    written: u64,
    sinks: Vec<SinkState>,
    totals: Totals,
    carry_state: Vec<u8>,
    finished: bool,
    outputs: Vec<OutputHash>,
}

/// The journal's location inside `OUTDIR`.
pub fn journal_path(outdir: &Path) -> PathBuf {
    outdir.join(".xsect").join("journal.bin")
}

/// At most this many bytes of memory per byte of a journal's encoding are
/// given to its decoding (bincode's allocation limit, [`decode_bounded`]).
/// No field of a [`Journal`] takes more than 24 bytes of memory per byte
/// it is encoded in (an empty `String` in a `Vec`: one length byte); the
/// limit keeps a length prefix that lies (a few bytes saying 2^60
/// elements) from sizing an allocation.
pub const DECODED_BYTES_PER_BYTE: u64 = 64;

/// Decodes `bytes` as a `T` (bincode 2, standard configuration) with an
/// allocation limit of [`DECODED_BYTES_PER_BYTE`] × `bytes.len()` (at
/// least 64 KiB), rounded up to a power of 4: a container whose length
/// prefix claims more than that is an error, not an allocation.
fn decode_bounded<T: bincode::Decode<()>>(
    bytes: &[u8],
) -> std::result::Result<T, bincode::error::DecodeError> {
    let need = (bytes.len() as u64)
        .saturating_mul(DECODED_BYTES_PER_BYTE)
        .max(1 << 16);
    macro_rules! limited {
        ($($k:literal)*) => {$(
            if need <= 1u64 << $k {
                let config = bincode::config::standard().with_limit::<{ 1usize << $k }>();
                return bincode::decode_from_slice(bytes, config).map(|(v, _)| v);
            }
        )*};
    }
    limited!(16 18 20 22 24 26 28 30 32 34 36 38 40 42 44 46 48 50 52 54 56 58 60 62);
    Err(bincode::error::DecodeError::LimitExceeded)
}

impl Journal {
    /// Reads the journal at `path`; `Ok(None)` when there is none.
    pub fn load(path: &Path) -> Result<Option<Journal>> {
        let bytes = match std::fs::read(path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(Error::io(path, e)),
        };
        Journal::from_bytes(&bytes, path).map(Some)
    }

    /// Decodes the content of a journal file (`path` only names it in
    /// messages), as [`Journal::load`] does: the version first (another
    /// version is refused by name, not misdecoded), then the whole journal
    /// under an allocation limit proportional to its length, then the
    /// checks that its parts agree (a plan's counts, one per slab of its
    /// edges; no more slices written than planned). Any other content is a
    /// [`Error::Resume`] that says to rerun with `--force`; never a panic or
    /// an allocation sized by a length the bytes declare.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Journal> {
        let bad = |what: String| Error::Resume {
            what: format!("{}: {what}", path.display()),
            hint: "the checkpoint is unusable; rerun with --force to start over".into(),
        };
        // the version leads: an older layout is named, not misdecoded
        let version = bincode::decode_from_slice::<u32, _>(bytes, bincode::config::standard())
            .map_err(|e| bad(format!("cannot decode the journal: {e}")))?
            .0;
        if version != VERSION {
            return Err(Error::Resume {
                what: format!(
                    "{}: the checkpoint was written by {} version of xsect (journal version {version}; this one reads version {VERSION}{})",
                    path.display(),
                    if version < VERSION { "an older" } else { "another" },
                    if version < 3 {
                        ", which also records a hash of the whole input"
                    } else {
                        ""
                    }
                ),
                hint: "that run cannot be resumed by this xsect: rerun with --force to start over (it deletes only the files xsect wrote), or finish it with the xsect that began it".into(),
            });
        }
        let j: JournalDisk =
            decode_bounded(bytes).map_err(|e| bad(format!("cannot decode the journal: {e}")))?;
        let slices = match &j.plan {
            Some(p) => {
                if p.edges.0 != p.counts.0.saturating_add(1) {
                    return Err(bad(format!(
                        "the slicing plan has {} slab edges for {} slices (there must be one more edge than slices)",
                        p.edges.0, p.counts.0
                    )));
                }
                p.counts.0
            }
            None => 0,
        };
        if j.written > slices {
            return Err(bad(format!(
                "{} slices are recorded as written, but the plan has {slices}",
                j.written
            )));
        }
        // the plan's arrays lie beside the journal (their sizes are checked
        // against the lengths above before anything is read)
        let dir = path.parent().unwrap_or(Path::new("."));
        Ok(Journal {
            version: j.version,
            fingerprint: j.fingerprint,
            params: j.params,
            plan: j.plan.map(|p| p.load(dir)).transpose()?,
            written: j.written,
            sinks: j.sinks,
            totals: j.totals,
            carry_state: j.carry_state,
            finished: j.finished,
            outputs: j.outputs,
        })
    }

    /// Replaces the journal at `path` atomically (temp + fsync + rename + dir fsync).
    /// The plan's arrays must already be beside it ([`Plan::save_arrays`]).
    pub fn save(&self, path: &Path) -> Result<()> {
        let disk = JournalDisk {
            version: self.version,
            fingerprint: self.fingerprint.clone(),
            params: self.params.clone(),
            plan: self.plan.as_ref().map(PlanHead::of),
            written: self.written,
            sinks: self.sinks.clone(),
            totals: self.totals.clone(),
            carry_state: self.carry_state.clone(),
            finished: self.finished,
            outputs: self.outputs.clone(),
        };
        let bytes = bincode::encode_to_vec(&disk, bincode::config::standard()).map_err(|e| {
            Error::Resume {
                what: format!("cannot encode the journal: {e}"),
                hint: "this is a bug; please report it".into(),
            }
        })?;
        crate::output::spool::replace_durably(path, &path.with_extension("bin.tmp"), &bytes)
    }
}

#[cfg(test)]
mod tests;
