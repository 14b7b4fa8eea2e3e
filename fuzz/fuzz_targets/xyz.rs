//! Fuzz target: XYZ text, and format detection from content (every input
//! goes through `source::detect`: LAS/PLY magic, PCD/E57/OFF/OBJ/STL
//! refusals, text sniffing). Any input must give points or an error, never
//! a panic, hang or huge allocation.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    xsect_fuzz::read_source(data, "fuzz.xyz");
});
