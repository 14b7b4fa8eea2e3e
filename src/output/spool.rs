//! Append-only, resumable files, and the writers' resume state.
//!
//! DXF and IGES put tables (layers, the directory entries) before the data
//! they describe, which a streaming writer only knows at the end. Those
//! writers stream each section into a *spool* file beside the output
//! (`curves.dxf.part`, …) and assemble the final file from the spools in
//! `finish` (a sequential copy: memory stays bounded). A spool is truncated to
//! its checkpoint on resume, exactly like a direct output file.
//!
//! STEP and HTML are written front to back, but not under their final names
//! either: a [`Staged`] file streams into `curves.step.part` (…) and is
//! renamed over `curves.step` only once its trailer is written, so a failed
//! or interrupted command never leaves a truncated file under the final name
//! (nor replaces a previous good one), and [`Staged::discard`] removes the
//! temporary after an error.

use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use super::{open_output_file, SinkState};
use crate::{Error, Result};

/// A file written front to back that can be reopened at a checkpoint.
pub struct Spool {
    path: PathBuf,
    out: BufWriter<File>,
    bytes: u64,
}

impl Spool {
    /// Creates `path`, or reopens it truncated to `resume_bytes`.
    pub fn open(path: &Path, resume_bytes: Option<u64>) -> Result<Self> {
        let state = resume_bytes.map(|bytes| SinkState {
            bytes,
            state: Vec::new(),
        });
        let file = open_output_file(path, state.as_ref())?;
        Ok(Spool {
            path: path.to_path_buf(),
            out: BufWriter::with_capacity(1 << 16, file),
            bytes: resume_bytes.unwrap_or(0),
        })
    }

    /// Appends `s`.
    pub fn write(&mut self, s: &str) -> Result<()> {
        self.out
            .write_all(s.as_bytes())
            .map_err(|e| Error::io(&self.path, e))?;
        self.bytes += s.len() as u64;
        Ok(())
    }

    /// Bytes written so far (the checkpoint length after [`Spool::flush`]).
    pub fn len(&self) -> u64 {
        self.bytes
    }

    /// True when nothing has been written.
    pub fn is_empty(&self) -> bool {
        self.bytes == 0
    }

    /// Flushes buffered bytes to the file.
    pub fn flush(&mut self) -> Result<()> {
        self.out.flush().map_err(|e| Error::io(&self.path, e))
    }

    /// Flushes and syncs the file's data to disk (what a checkpoint needs).
    pub fn sync_data(&mut self) -> Result<()> {
        self.flush()?;
        self.out
            .get_ref()
            .sync_data()
            .map_err(|e| Error::io(&self.path, e))
    }

    /// Syncs the file's data and returns the writer's resume point: this
    /// file's length plus the writer's encoded `state`.
    pub fn checkpoint<T: bincode::Encode>(&mut self, state: &T) -> Result<super::SinkState> {
        self.sync_data()?;
        Ok(super::SinkState {
            bytes: self.len(),
            state: encode_state(state),
        })
    }

    /// Flushes and syncs the file to disk.
    pub fn sync(&mut self) -> Result<()> {
        self.flush()?;
        self.out
            .get_ref()
            .sync_all()
            .map_err(|e| Error::io(&self.path, e))
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flushes, then copies the whole spool onto `dest` (sequentially, with a
    /// fixed buffer).
    pub fn copy_into(&mut self, dest: &mut Spool) -> Result<()> {
        self.flush()?;
        let mut f = File::open(&self.path).map_err(|e| Error::io(&self.path, e))?;
        let mut buf = vec![0u8; 1 << 16];
        loop {
            let n = f.read(&mut buf).map_err(|e| Error::io(&self.path, e))?;
            if n == 0 {
                break;
            }
            dest.out
                .write_all(&buf[..n])
                .map_err(|e| Error::io(&dest.path, e))?;
            dest.bytes += n as u64;
        }
        Ok(())
    }

    /// Deletes the spool file (after the final file is assembled).
    pub fn remove(self) -> Result<()> {
        let Spool { path, out, .. } = self;
        drop(out);
        std::fs::remove_file(&path).map_err(|e| Error::io(&path, e))
    }
}

/// The suffix of the temporary a [`Staged`] file streams into
/// (`curves.step` → `curves.step.part`), as DXF's entity spool.
pub const PART: &str = ".part";

/// A file streamed into a temporary beside its final name
/// (`path` + [`PART`]) and renamed into place by [`Staged::finish`]. It
/// resumes like a [`Spool`]: the temporary is reopened truncated to the
/// checkpoint.
pub struct Staged {
    path: PathBuf,
    part: Spool,
    finished: bool,
}

impl Staged {
    /// Creates `path.part`, or (with `resume_bytes`) reopens it truncated to
    /// its checkpoint. When the temporary is gone but `path` exists, the
    /// command that wrote it stopped after [`Staged::finish`] renamed it but
    /// before the run recorded that it was done (or the run was begun by an
    /// xsect that wrote `path` directly): `path` holds the checkpointed
    /// bytes followed by the trailer, so it is moved back to the temporary
    /// name and truncated there.
    pub fn open(path: &Path, resume_bytes: Option<u64>) -> Result<Self> {
        let part_path = with_suffix(path, PART);
        if resume_bytes.is_some() && !part_path.exists() && path.exists() {
            rename_into_place(path, &part_path)?;
        }
        Ok(Staged {
            path: path.to_path_buf(),
            part: Spool::open(&part_path, resume_bytes)?,
            finished: false,
        })
    }

    /// Appends `s`.
    pub fn write(&mut self, s: &str) -> Result<()> {
        self.part.write(s)
    }

    /// Syncs the temporary and returns the writer's resume point (see
    /// [`Spool::checkpoint`]).
    pub fn checkpoint<T: bincode::Encode>(&mut self, state: &T) -> Result<super::SinkState> {
        self.part.checkpoint(state)
    }

    /// The temporary while the file is written, the final path once
    /// [`Staged::finish`] has renamed it.
    pub fn path(&self) -> &Path {
        if self.finished {
            &self.path
        } else {
            self.part.path()
        }
    }

    /// Syncs the complete temporary to disk and renames it over the final
    /// path (atomic: a reader sees the old file or the whole new one), then
    /// syncs the directory (best effort).
    pub fn finish(&mut self) -> Result<()> {
        if self.finished {
            return Ok(());
        }
        self.part.sync()?;
        rename_into_place(self.part.path(), &self.path)?;
        sync_parent(&self.path);
        self.finished = true;
        Ok(())
    }

    /// Removes the temporary of an unfinished file (after an error; best
    /// effort). The final file, if any, is left as it was.
    pub fn discard(&mut self) {
        if !self.finished {
            let _ = self.part.flush();
            let _ = std::fs::remove_file(self.part.path());
        }
    }
}

/// Removes the spools and temporaries `paths` of an unfinished writer after
/// an error (best effort: a file that is already gone is fine).
pub fn discard_files(paths: &[&Path]) {
    for p in paths {
        let _ = std::fs::remove_file(p);
    }
}

/// Syncs the directory holding `path` (after a rename into it), so the new
/// name survives a crash. Best effort: a directory that cannot be opened
/// for the sync is not an error.
fn sync_parent(path: &Path) {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Encodes a writer's counters for [`SinkState::state`] (bincode 2).
pub fn encode_state<T: bincode::Encode>(state: &T) -> Vec<u8> {
    // Encoding plain integers into a Vec cannot fail.
    bincode::encode_to_vec(state, bincode::config::standard()).unwrap_or_default()
}

/// Decodes what [`encode_state`] wrote; a clear resume error otherwise.
pub fn decode_state<T: bincode::Decode<()>>(bytes: &[u8], path: &Path) -> Result<T> {
    bincode::decode_from_slice(bytes, bincode::config::standard())
        .map(|(s, _)| s)
        .map_err(|e| Error::Resume {
            what: format!("the checkpoint of {} is unreadable ({e})", path.display()),
            hint: "rerun with --force to start over".into(),
        })
}

/// Writes `tmp` as `path` atomically (rename).
pub fn rename_into_place(tmp: &Path, path: &Path) -> Result<()> {
    std::fs::rename(tmp, path).map_err(|e| Error::io(path, e))
}

/// Replaces `path` with `bytes` durably: written to `tmp`, fsynced,
/// renamed over `path`, and the directory fsynced (a directory that cannot
/// be opened for the sync is not an error), so a crash leaves either the
/// old file or the new one.
pub fn replace_durably(path: &Path, tmp: &Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write;
    let mut f = std::fs::File::create(tmp).map_err(|e| Error::io(tmp, e))?;
    f.write_all(bytes)
        .and_then(|_| f.sync_all())
        .map_err(|e| Error::io(tmp, e))?;
    drop(f);
    rename_into_place(tmp, path)?;
    sync_parent(path);
    Ok(())
}

/// `path` with `suffix` appended to the file name (`curves.dxf` → `curves.dxf.part`).
pub fn with_suffix(path: &Path, suffix: &str) -> PathBuf {
    let mut s = path.as_os_str().to_os_string();
    s.push(suffix);
    PathBuf::from(s)
}
