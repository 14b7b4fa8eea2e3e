//! Spilling partial slices to disk.
//!
//! When the points buffered for unfinished slices would push the run over
//! its memory budget, the binner appends the largest buffers to per-slice
//! files in a temporary directory inside OUTDIR (`.xsect/tmp/spill/`), as raw
//! records: u, v and the height t as little-endian f64 (24 bytes per point). When the
//! slice's last point arrives, [`Spill::reload_into`] reads the file back
//! (file order first, then the binner appends the resident tail), so a slice's points reach the
//! worker in file order whether or not it was spilled — outputs do not
//! depend on the budget.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::{Error, Result};

/// Per-slice spill files in one directory. How many points each file holds
/// is the caller's to remember (the binner keeps it with the slice's
/// entry, so the spill area holds no per-slice state).
#[derive(Debug)]
pub struct Spill {
    dir: PathBuf,
    /// Total bytes written.
    pub bytes_written: u64,
    /// Number of buffer writes.
    pub writes: u64,
}

const POINT_BYTES: usize = 24;

impl Spill {
    /// A spill area in `dir` (created, emptied first).
    pub fn new(dir: &Path) -> Result<Self> {
        if dir.exists() {
            std::fs::remove_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        Ok(Spill {
            dir: dir.to_path_buf(),
            bytes_written: 0,
            writes: 0,
        })
    }

    fn file(&self, slice: usize) -> PathBuf {
        self.dir.join(format!("slice-{slice:08}.bin"))
    }

    /// Appends the points of `blocks` (in order) to `slice`'s file; returns
    /// how many it appended.
    pub fn append(&mut self, slice: usize, blocks: &[Vec<DVec3>]) -> Result<u64> {
        let total: usize = blocks.iter().map(Vec::len).sum();
        if total == 0 {
            return Ok(0);
        }
        let path = self.file(slice);
        let f = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|e| Error::io(&path, e))?;
        let mut w = BufWriter::with_capacity(256 * 1024, f);
        let mut buf = [0u8; POINT_BYTES * 512];
        for block in blocks.iter().flat_map(|b| b.chunks(512)) {
            for (k, p) in block.iter().enumerate() {
                let o = k * POINT_BYTES;
                buf[o..o + 8].copy_from_slice(&p.x.to_le_bytes());
                buf[o + 8..o + 16].copy_from_slice(&p.y.to_le_bytes());
                buf[o + 16..o + 24].copy_from_slice(&p.z.to_le_bytes());
            }
            w.write_all(&buf[..block.len() * POINT_BYTES])
                .map_err(|e| Error::io(&path, e))?;
        }
        w.flush().map_err(|e| Error::io(&path, e))?;
        self.bytes_written += (total * POINT_BYTES) as u64;
        self.writes += 1;
        Ok(total as u64)
    }

    /// Appends the `on_disk` points spilled for `slice` to `out`, in the
    /// order they were written, and deletes the file.
    pub fn reload_into(&mut self, slice: usize, on_disk: u64, out: &mut Vec<DVec3>) -> Result<()> {
        let n = on_disk as usize;
        if n == 0 {
            return Ok(());
        }
        let path = self.file(slice);
        let mut f = File::open(&path).map_err(|e| Error::io(&path, e))?;
        out.reserve(n);
        let mut buf = vec![0u8; POINT_BYTES * 8192];
        let mut left = n;
        while left > 0 {
            let k = left.min(8192);
            f.read_exact(&mut buf[..k * POINT_BYTES])
                .map_err(|e| Error::io(&path, e))?;
            for r in buf[..k * POINT_BYTES].chunks_exact(POINT_BYTES) {
                let g = |o: usize| {
                    let mut a = [0u8; 8];
                    a.copy_from_slice(&r[o..o + 8]);
                    f64::from_le_bytes(a)
                };
                out.push(DVec3::new(g(0), g(8), g(16)));
            }
            left -= k;
        }
        drop(f);
        std::fs::remove_file(&path).map_err(|e| Error::io(&path, e))?;
        Ok(())
    }

    /// Removes the spill directory.
    pub fn remove(self) -> Result<()> {
        std::fs::remove_dir_all(&self.dir).map_err(|e| Error::io(&self.dir, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn append_reload_keeps_order() {
        let dir = tempfile::tempdir().unwrap();
        let sdir = dir.path().join("spill");
        let mut s = Spill::new(&sdir).unwrap();
        let a: Vec<DVec3> = (0..1000)
            .map(|i| DVec3::new(i as f64, -1.0, 0.25))
            .collect();
        let b: Vec<DVec3> = (0..20000)
            .map(|i| DVec3::new(0.5, i as f64, -3.0))
            .collect();
        let n = s.append(1, std::slice::from_ref(&a)).unwrap()
            + s.append(1, &[b.clone(), Vec::new(), a.clone()]).unwrap();
        assert_eq!(n, 22000);
        assert_eq!(s.bytes_written, 22000 * 24);
        let mut got = vec![DVec3::new(7.0, 7.0, 7.0)];
        s.reload_into(1, n, &mut got).unwrap();
        let mut want = vec![DVec3::new(7.0, 7.0, 7.0)];
        want.extend(&a);
        want.extend(&b);
        want.extend(&a);
        assert_eq!(got, want);
        assert!(std::fs::read_dir(&sdir).unwrap().next().is_none());
        let mut none = Vec::new();
        s.reload_into(2, 0, &mut none).unwrap();
        assert!(none.is_empty());
        s.remove().unwrap();
        assert!(!sdir.exists());
    }
}
