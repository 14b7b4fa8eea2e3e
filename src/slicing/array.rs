//! Per-slice arrays (one 8-byte value per slice: slab edges, point counts)
//! that stay out of the process's anonymous memory when they are large.
//!
//! A run may ask for millions of slices (`--slices 10000000`): one `u64`
//! per slice is then 80 MB, more than a small `--memory` budget. An array
//! of more than [`IN_MEMORY_MAX`] elements is therefore kept in a file under
//! the run's scratch directory (`OUTDIR/.xsect/tmp`, set with
//! [`set_scratch_dir`]) and memory-mapped shared: its pages are page cache
//! backed by that file, which the kernel writes back and drops under
//! pressure, like the pages of a memory-mapped input (they count in
//! `VmHWM`, not in `RssAnon`). The file is unlinked as soon as it is
//! mapped, so nothing is left behind, even after `kill -9`. Without a
//! scratch directory (library use, tests) every array is an ordinary
//! vector.
//!
//! Persisted arrays (the plan's counts and edges, see
//! `run::journal`) are written as little-endian 8-byte values and
//! mapped back copy-on-write by [`SliceArray::load`] (private: a value
//! changed in memory leaves the file as it is).

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Read, Write};
use std::ops::{Deref, DerefMut};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use crate::{Error, Result};

/// Arrays of at most this many elements (1 MiB) stay in memory.
pub const IN_MEMORY_MAX: usize = 128 * 1024;

static SCRATCH: Mutex<Option<PathBuf>> = Mutex::new(None);
static SERIAL: AtomicU64 = AtomicU64::new(0);

/// Sets (or with `None` clears) the directory large arrays are mapped from.
pub fn set_scratch_dir(dir: Option<&Path>) {
    *SCRATCH.lock().unwrap_or_else(|e| e.into_inner()) = dir.map(Path::to_path_buf);
}

fn scratch_dir() -> Option<PathBuf> {
    SCRATCH.lock().unwrap_or_else(|e| e.into_inner()).clone()
}

/// An element of a [`SliceArray`]: a plain 8-byte number.
pub trait Elem: Copy + Default + PartialEq + std::fmt::Debug + Send + Sync + 'static {
    /// From little-endian bytes.
    fn from_le(b: [u8; 8]) -> Self;
    /// To little-endian bytes.
    fn to_le(self) -> [u8; 8];
}

impl Elem for u64 {
    fn from_le(b: [u8; 8]) -> Self {
        u64::from_le_bytes(b)
    }
    fn to_le(self) -> [u8; 8] {
        self.to_le_bytes()
    }
}

impl Elem for f64 {
    fn from_le(b: [u8; 8]) -> Self {
        f64::from_le_bytes(b)
    }
    fn to_le(self) -> [u8; 8] {
        self.to_le_bytes()
    }
}

enum Repr<T> {
    Mem(Vec<T>),
    /// A writable mapping of `len` values: shared, of an unlinked scratch
    /// file, or private (copy-on-write), of a persisted little-endian file.
    Map(memmap2::MmapMut, usize),
}

/// A fixed-length array of 8-byte values, in memory or mapped from a file
/// (see the module doc); it dereferences to a slice.
pub struct SliceArray<T: Elem> {
    repr: Repr<T>,
}

impl<T: Elem> SliceArray<T> {
    /// An in-memory array.
    pub fn from_vec(v: Vec<T>) -> Self {
        SliceArray { repr: Repr::Mem(v) }
    }

    /// `len` default values (zeros); mapped from the scratch directory when
    /// large and one is set.
    pub fn zeros(len: usize) -> Result<Self> {
        Self::from_fn(len, |_| T::default())
    }

    /// The array `f(0), f(1), …, f(len - 1)`, mapped like [`SliceArray::zeros`].
    pub fn from_fn(len: usize, mut f: impl FnMut(usize) -> T) -> Result<Self> {
        let dir = scratch_dir().filter(|_| len > IN_MEMORY_MAX && cfg!(target_endian = "little"));
        let Some(dir) = dir else {
            return Ok(Self::from_vec((0..len).map(f).collect()));
        };
        let path = dir.join(format!(
            "slices-{}-{}.bin",
            std::process::id(),
            SERIAL.fetch_add(1, Ordering::Relaxed)
        ));
        let err = |e| {
            Error::Io {
            path: path.clone(),
            hint: "cannot create a per-slice array in the scratch directory; free disk space or choose another -o OUTDIR".into(),
            source: e,
        }
        };
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create_new(true)
            .open(&path)
            .map_err(err)?;
        let _ = std::fs::remove_file(&path);
        file.set_len((len * 8) as u64).map_err(err)?;
        // SAFETY: the file was just created by this process and unlinked;
        // nobody else can change its size while it is mapped
        let mut map = unsafe { memmap2::MmapMut::map_mut(&file) }.map_err(err)?;
        // SAFETY: the mapping is page-aligned and `len * 8` bytes long, and
        // every bit pattern is a valid `T` (u64 or f64)
        let s = unsafe { std::slice::from_raw_parts_mut(map.as_mut_ptr().cast::<T>(), len) };
        // the file reads as zeros: writing only the other values leaves the
        // pages of zeros untouched (compared as bits: -0.0 is written)
        for (i, x) in s.iter_mut().enumerate() {
            let v = f(i);
            if v.to_le() != [0; 8] {
                *x = v;
            }
        }
        Ok(SliceArray {
            repr: Repr::Map(map, len),
        })
    }

    /// A copy of `s`, mapped like [`SliceArray::zeros`].
    pub fn copy_of(s: &[T]) -> Result<Self> {
        Self::from_fn(s.len(), |i| s[i])
    }

    /// Writes the values to `path` (little-endian), synced
    /// (Through a temporary file renamed over `path`: a mapping of the old
    /// file stays valid.)
    pub fn save(&self, path: &Path) -> Result<()> {
        let tmp = path.with_extension("bin.tmp");
        let err = |e| Error::io(&tmp, e);
        let f = File::create(&tmp).map_err(err)?;
        let mut w = BufWriter::with_capacity(1 << 16, f);
        for x in self.iter() {
            w.write_all(&x.to_le()).map_err(err)?;
        }
        let f = w
            .into_inner()
            .map_err(|e| Error::io(&tmp, e.into_error()))?;
        f.sync_all().map_err(err)?;
        std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
    }

    /// Reads an array of `len` values saved by [`SliceArray::save`]: mapped
    /// copy-on-write when large (on little-endian machines), else read. A
    /// file of another size is an [`std::io::ErrorKind::InvalidData`]
    /// error; the caller says which file it is and what to do.
    pub fn load(path: &Path, len: usize) -> std::io::Result<Self> {
        let mut f = File::open(path)?;
        let size = f.metadata()?.len();
        let want = (len as u64).saturating_mul(8);
        if size != want {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!("{size} bytes, not the {want} of {len} 8-byte values"),
            ));
        }
        if len > IN_MEMORY_MAX && cfg!(target_endian = "little") {
            // SAFETY: a file in xsect's own state directory, not written
            // while the run holds the OUTDIR lock (and replaced by a rename,
            // never rewritten in place: `save`)
            let map = unsafe { memmap2::MmapOptions::new().map_copy(&f) }?;
            return Ok(SliceArray {
                repr: Repr::Map(map, len),
            });
        }
        let mut bytes = Vec::with_capacity(len * 8);
        f.read_to_end(&mut bytes)?;
        Ok(Self::from_vec(
            bytes
                .chunks_exact(8)
                .map(|c| {
                    let mut a = [0u8; 8];
                    a.copy_from_slice(c);
                    T::from_le(a)
                })
                .collect(),
        ))
    }

    /// Whether the values live in a mapped file rather than in memory.
    pub fn is_mapped(&self) -> bool {
        !matches!(self.repr, Repr::Mem(_))
    }

    /// xxh3-64 of the values (little-endian), to check a persisted copy.
    pub fn digest(&self) -> u64 {
        let mut h = xxhash_rust::xxh3::Xxh3::new();
        for c in self.chunks(4096) {
            let mut buf = [0u8; 8 * 4096];
            for (k, x) in c.iter().enumerate() {
                buf[8 * k..8 * k + 8].copy_from_slice(&x.to_le());
            }
            h.update(&buf[..8 * c.len()]);
        }
        h.digest()
    }
}

impl<T: Elem> Deref for SliceArray<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        match &self.repr {
            Repr::Mem(v) => v,
            // SAFETY: see `from_fn` / `load`: aligned, `len * 8` bytes
            Repr::Map(m, len) => unsafe {
                std::slice::from_raw_parts(m.as_ptr().cast::<T>(), *len)
            },
        }
    }
}

impl<T: Elem> DerefMut for SliceArray<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        match &mut self.repr {
            Repr::Mem(v) => v,
            // SAFETY: as in `deref`
            Repr::Map(m, len) => unsafe {
                std::slice::from_raw_parts_mut(m.as_mut_ptr().cast::<T>(), *len)
            },
        }
    }
}

/// A copy mapped like [`SliceArray::zeros`], or in memory when no scratch
/// file can be made (`clone` cannot fail): the pipeline copies with
/// [`SliceArray::copy_of`], which reports that.
impl<T: Elem> Clone for SliceArray<T> {
    fn clone(&self) -> Self {
        Self::copy_of(self).unwrap_or_else(|_| Self::from_vec(self.to_vec()))
    }
}

impl<T: Elem> PartialEq for SliceArray<T> {
    fn eq(&self, other: &Self) -> bool {
        **self == **other
    }
}

impl<T: Elem> std::fmt::Debug for SliceArray<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.len() <= 16 {
            f.debug_list().entries(self.iter()).finish()
        } else {
            write!(
                f,
                "[{} values{}]",
                self.len(),
                if self.is_mapped() { ", mapped" } else { "" }
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn large_arrays_are_mapped_and_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        set_scratch_dir(Some(dir.path()));
        let n = IN_MEMORY_MAX + 5;
        let mut a = SliceArray::<u64>::from_fn(n, |i| i as u64 * 3).unwrap();
        set_scratch_dir(None);
        assert!(a.is_mapped());
        assert_eq!(a[n - 1], (n as u64 - 1) * 3);
        a[7] = 99;
        // the scratch file is unlinked at once
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        let p = dir.path().join("saved.bin");
        a.save(&p).unwrap();
        let mut b = SliceArray::<u64>::load(&p, n).unwrap();
        assert!(b.is_mapped());
        assert_eq!(a, b);
        assert_eq!(a.digest(), b.digest());
        // a loaded array is copy-on-write: changed in memory, not in its file
        b[1] = 42;
        assert_eq!(b[1], 42);
        assert_eq!(SliceArray::<u64>::load(&p, n).unwrap(), a);
        assert!(SliceArray::<u64>::load(&p, n + 1).is_err());
        // a mapped array holds exactly the values given, -0.0 included
        set_scratch_dir(Some(dir.path()));
        let z = SliceArray::<f64>::from_fn(n, |i| if i == 3 { -0.0 } else { 1.0 }).unwrap();
        set_scratch_dir(None);
        assert!(z.is_mapped() && z[3].is_sign_negative());
        let small = SliceArray::<f64>::zeros(10).unwrap();
        assert!(!small.is_mapped());
        assert_eq!(&*small, &[0.0; 10]);
    }
}
