//! The bytes behind a source: a read-only memory mapping of the file, or an
//! owned buffer (tests, fuzzing). Shared by reference count so a source can be
//! read by several threads and handed to the `las` crate as a `Read + Seek`.

use std::fs::File;
use std::ops::Deref;
use std::path::Path;
use std::sync::Arc;

use memmap2::Mmap;

use crate::{Error, Result};

/// Where a source's bytes live.
#[derive(Debug)]
enum Backing {
    /// A read-only mapping of the whole file, watched for SIGBUS (the
    /// watch is declared first: it is dropped before the mapping is unmapped).
    Mapped {
        /// Registration with the SIGBUS handler.
        _watch: super::sigbus::Watch,
        /// The mapping.
        map: Mmap,
    },
    /// An in-memory copy.
    Owned(Vec<u8>),
    /// A zero-length file (cannot be mapped on every platform).
    Empty,
}

/// A cheaply clonable, immutable view of a whole file's bytes.
#[derive(Debug, Clone)]
pub struct FileBytes(Arc<Backing>);

impl FileBytes {
    /// Maps `path` read-only. Refuses directories and non-regular files.
    pub fn map(path: &Path) -> Result<Self> {
        let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
        if meta.is_dir() {
            return Err(Error::bad_input(
                path,
                None,
                "is a directory, not a point-cloud file",
                "pass one LAS/LAZ/PLY/XYZ file",
            ));
        }
        if !meta.is_file() {
            return Err(Error::bad_input(
                path,
                None,
                "is not a regular file (device, pipe or socket)",
                "save the cloud to a regular file first; xsect needs to read it more than once",
            ));
        }
        let file = File::open(path).map_err(|e| Error::io(path, e))?;
        if meta.len() == 0 {
            return Ok(FileBytes(Arc::new(Backing::Empty)));
        }
        // SAFETY: the mapping is read-only; xsect never writes through it. If
        // another process truncates the file while it is mapped, reads of the
        // lost pages fault (SIGBUS): `sigbus` turns that into an error
        // message naming the file and exit code 1.
        let map = unsafe { Mmap::map(&file) }.map_err(|e| Error::io(path, e))?;
        let watch = super::sigbus::register(map.as_ptr(), map.len(), path, meta.len());
        #[cfg(unix)]
        {
            let _ = map.advise(memmap2::Advice::Sequential);
        }
        Ok(FileBytes(Arc::new(Backing::Mapped { _watch: watch, map })))
    }

    /// Wraps an in-memory buffer (for tests and fuzzing).
    pub fn from_vec(bytes: Vec<u8>) -> Self {
        FileBytes(Arc::new(Backing::Owned(bytes)))
    }

    /// The length in bytes.
    pub fn len_u64(&self) -> u64 {
        self.len() as u64
    }
}

impl Deref for FileBytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match &*self.0 {
            Backing::Mapped { map, .. } => map,
            Backing::Owned(v) => v,
            Backing::Empty => &[],
        }
    }
}

impl AsRef<[u8]> for FileBytes {
    fn as_ref(&self) -> &[u8] {
        self
    }
}
