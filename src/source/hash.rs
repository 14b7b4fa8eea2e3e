//! The whole-input content hash of the resume fingerprint: xxh3-64 over
//! 1 MiB blocks, combined in order, so that it can be computed on any
//! number of threads, and by pass 1's counting threads a little behind
//! their readers while the bytes are in cache ([`ShareHasher`]).

use std::fs::File;
use std::path::Path;

use crate::{Error, Result};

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
