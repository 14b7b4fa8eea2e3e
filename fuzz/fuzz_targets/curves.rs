//! Fuzz target: `curves.jsonl` as `xsect export` reads it
//! (`output::export::export`: each line through `parse_record`, the slice
//! index bounds, the B-spline checks, then every writer: jsonl, DXF, STEP,
//! IGES, SVG, HTML). Any input must give the files or an error, never a
//! panic, hang or output out of proportion to the input.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    xsect_fuzz::export_curves(data);
});
