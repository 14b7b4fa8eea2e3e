//! Fuzz target: uncompressed LAS (header, VLR/EVLR walk, CRS VLRs, the
//! memory-mapped record reader). Any input must give points or an error,
//! never a panic, hang or huge allocation.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // Only inputs with the LAS magic reach the LAS reader; a compressed
    // point format (bit 7 or 6 of byte 104) is the `laz` target's.
    if !data.starts_with(b"LASF") || data.len() > 104 && data[104] & 0xc0 != 0 {
        return;
    }
    xsect_fuzz::read_source(data, "fuzz.las");
});
