//! Fuzz target: LAZ (laszip VLR and chunk-table checks, las/laz decoding).
//! Any input must give points or an error, never a panic, hang or huge
//! allocation. Panics inside the third-party `laz` decoder that xsect's
//! reader contains (`catch_unwind`, turned into an error) are listed in the
//! log, not counted as crashes (`xsect_fuzz::tolerate_contained_laz_panics`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if !data.starts_with(b"LASF") {
        return;
    }
    xsect_fuzz::tolerate_contained_laz_panics();
    xsect_fuzz::read_source(data, "fuzz.laz");
});
