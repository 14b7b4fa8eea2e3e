//! SIGBUS from a mapped input that shrank: a clear error, not a crash.
//!
//! The LAS/PLY/XYZ readers map their file ([`super::bytes::FileBytes`]).
//! When another process truncates the file while it is mapped, a read of a
//! page past the new end raises SIGBUS, which would kill xsect with no word
//! (exit 135). Every mapping is therefore registered here ([`register`]):
//! its address range, the file's size when it was mapped and its path. A
//! SIGBUS handler (installed once, on the first registration) that finds the
//! fault address inside a registered mapping writes
//!
//! ```text
//! xsect: error: FILE: the input FILE changed while it was read (it is N bytes now, was M): …
//! ```
//!
//! to stderr and ends the process with exit code 1 (`_exit`: the journal
//! and the sinks' spools are then what a `kill -9` leaves; a `--resume`
//! refuses the changed input). A fault anywhere else goes to the handler
//! that was installed before (the standard library's guard-page check, or
//! the default action).
//!
//! The handler is async-signal-safe: it reads fixed slots in static memory
//! (no allocation, no lock), calls `stat(2)` for the current size, formats
//! the numbers on its stack, `write(2)`s and `_exit(2)`s. Slots are claimed
//! with an atomic state, so a registration or removal on another thread
//! never hands the handler a half-written path: at worst (a mapping removed
//! while another one faults) the message names that file.

use std::cell::UnsafeCell;
use std::sync::atomic::{AtomicU8, AtomicUsize, Ordering};
use std::sync::Once;

/// How many mappings are watched at once; more are mapped unwatched.
const SLOTS: usize = 64;
/// Longest path kept (bytes, NUL included); longer paths are unwatched.
const PATH_MAX: usize = 1024;

const FREE: u8 = 0;
const BUSY: u8 = 1;
const READY: u8 = 2;

struct Slot {
    state: AtomicU8,
    start: AtomicUsize,
    len: AtomicUsize,
    was: AtomicUsize,
    path_len: AtomicUsize,
    /// NUL-terminated path; written only while `state` is BUSY.
    path: UnsafeCell<[u8; PATH_MAX]>,
}

// SAFETY: `path` is written only by the thread that moved `state` from
// FREE to BUSY, and read (by the handler) only in state READY.
unsafe impl Sync for Slot {}

#[allow(clippy::declare_interior_mutable_const)]
const EMPTY: Slot = Slot {
    state: AtomicU8::new(FREE),
    start: AtomicUsize::new(0),
    len: AtomicUsize::new(0),
    was: AtomicUsize::new(0),
    path_len: AtomicUsize::new(0),
    path: UnsafeCell::new([0; PATH_MAX]),
};

static TABLE: [Slot; SLOTS] = [EMPTY; SLOTS];

struct OldAction(UnsafeCell<std::mem::MaybeUninit<libc::sigaction>>);
// SAFETY: written once inside `INSTALL` before the handler is installed,
// only read afterwards.
unsafe impl Sync for OldAction {}
static OLD: OldAction = OldAction(UnsafeCell::new(std::mem::MaybeUninit::zeroed()));
static INSTALL: Once = Once::new();

/// A registered mapping; removes the registration when dropped (drop it
/// before the mapping is unmapped).
#[derive(Debug)]
pub struct Watch(Option<usize>);

impl Drop for Watch {
    fn drop(&mut self) {
        if let Some(i) = self.0 {
            TABLE[i].state.store(FREE, Ordering::SeqCst);
        }
    }
}

/// Watches the mapping `start..start + len` of `path` (whose size was `size`
/// bytes when it was mapped).
pub fn register(start: *const u8, len: usize, path: &std::path::Path, size: u64) -> Watch {
    use std::os::unix::ffi::OsStrExt;
    let bytes = path.as_os_str().as_bytes();
    if bytes.len() + 1 > PATH_MAX || bytes.contains(&0) || len == 0 {
        return Watch(None);
    }
    INSTALL.call_once(install);
    for (i, slot) in TABLE.iter().enumerate() {
        if slot
            .state
            .compare_exchange(FREE, BUSY, Ordering::SeqCst, Ordering::SeqCst)
            .is_err()
        {
            continue;
        }
        // SAFETY: this thread owns the slot (state BUSY)
        unsafe {
            let p = &mut *slot.path.get();
            p[..bytes.len()].copy_from_slice(bytes);
            p[bytes.len()] = 0;
        }
        slot.path_len.store(bytes.len(), Ordering::SeqCst);
        slot.start.store(start as usize, Ordering::SeqCst);
        slot.len.store(len, Ordering::SeqCst);
        slot.was.store(size as usize, Ordering::SeqCst);
        slot.state.store(READY, Ordering::SeqCst);
        return Watch(Some(i));
    }
    Watch(None)
}

fn install() {
    // SAFETY: sigaction with a handler that is async-signal-safe; the old
    // action is saved first, for faults that are not ours
    unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = on_sigbus
            as extern "C" fn(libc::c_int, *mut libc::siginfo_t, *mut libc::c_void)
            as usize;
        sa.sa_flags = libc::SA_SIGINFO | libc::SA_ONSTACK;
        libc::sigemptyset(&mut sa.sa_mask);
        libc::sigaction(libc::SIGBUS, &sa, (*OLD.0.get()).as_mut_ptr());
    }
}

/// Writes all of `b` to stderr (async-signal-safe).
fn put(b: &[u8]) {
    let mut b = b;
    while !b.is_empty() {
        // SAFETY: write(2) on a valid buffer
        let n = unsafe { libc::write(2, b.as_ptr().cast(), b.len()) };
        if n <= 0 {
            return;
        }
        b = &b[n as usize..];
    }
}

/// Writes `v` in decimal (async-signal-safe: no allocation).
fn put_u64(mut v: u64) {
    let mut buf = [0u8; 20];
    let mut i = buf.len();
    loop {
        i -= 1;
        buf[i] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    put(&buf[i..]);
}

extern "C" fn on_sigbus(sig: libc::c_int, info: *mut libc::siginfo_t, ctx: *mut libc::c_void) {
    // SAFETY: the kernel hands a valid siginfo to an SA_SIGINFO handler
    let addr = unsafe { (*info).si_addr() } as usize;
    for slot in TABLE.iter() {
        if slot.state.load(Ordering::SeqCst) != READY {
            continue;
        }
        let start = slot.start.load(Ordering::SeqCst);
        let len = slot.len.load(Ordering::SeqCst);
        if addr < start || addr - start >= len {
            continue;
        }
        let n = slot.path_len.load(Ordering::SeqCst).min(PATH_MAX - 1);
        // SAFETY: READY slots are not written (see `Slot`)
        let buf: &[u8; PATH_MAX] = unsafe { &*slot.path.get() };
        let path = &buf[..n];
        // SAFETY: stat(2) is async-signal-safe; the path is NUL-terminated
        let now = unsafe {
            let mut st: libc::stat = std::mem::zeroed();
            (libc::stat(buf.as_ptr().cast(), &mut st) == 0).then_some(st.st_size)
        };
        put(b"xsect: error: ");
        put(path);
        put(b": the input ");
        put(path);
        put(b" changed while it was read (");
        match now {
            Some(size) => {
                put(b"it is ");
                put_u64(size.max(0) as u64);
                put(b" bytes now, was ");
            }
            None => put(b"it is gone now, was "),
        }
        put_u64(slot.was.load(Ordering::SeqCst) as u64);
        put(b"): another process truncated or rewrote it while xsect read its mapping\n  hint: do not modify the input while xsect runs; restore it and rerun (a run's --resume refuses a changed input: use --force)\n");
        // SAFETY: _exit is async-signal-safe
        unsafe { libc::_exit(1) };
    }
    // not ours: hand the fault to the previous action
    // SAFETY: OLD was filled before this handler was installed
    unsafe {
        let old = (*OLD.0.get()).assume_init_ref();
        if old.sa_flags & libc::SA_SIGINFO != 0 && old.sa_sigaction > libc::SIG_IGN {
            let f: extern "C" fn(libc::c_int, *mut libc::siginfo_t, *mut libc::c_void) =
                std::mem::transmute(old.sa_sigaction);
            f(sig, info, ctx);
        } else if old.sa_flags & libc::SA_SIGINFO == 0 && old.sa_sigaction > libc::SIG_IGN {
            let f: extern "C" fn(libc::c_int) = std::mem::transmute(old.sa_sigaction);
            f(sig);
        } else {
            // default action: reinstall it; the access faults again and
            // the process ends as it would have without this handler
            libc::signal(libc::SIGBUS, libc::SIG_DFL);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slots_are_claimed_and_freed() {
        let data = [0u8; 16];
        let path = std::path::Path::new("/tmp/some-input.las");
        let w = register(data.as_ptr(), data.len(), path, 16);
        let i = w.0.expect("a free slot");
        assert_eq!(TABLE[i].state.load(Ordering::SeqCst), READY);
        assert_eq!(
            TABLE[i].path_len.load(Ordering::SeqCst),
            path.as_os_str().len()
        );
        drop(w);
        assert_eq!(TABLE[i].state.load(Ordering::SeqCst), FREE);
        // a path too long to keep is mapped unwatched
        let long = "x".repeat(PATH_MAX);
        assert!(register(data.as_ptr(), 16, std::path::Path::new(&long), 16)
            .0
            .is_none());
    }
}
