//! Fuzz target: PLY (header grammar, ascii and binary bodies, both endians).
//! Any input must give points or an error, never a panic, hang or huge
//! allocation.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if !data.starts_with(b"ply") {
        return;
    }
    xsect_fuzz::read_source(data, "fuzz.ply");
});
