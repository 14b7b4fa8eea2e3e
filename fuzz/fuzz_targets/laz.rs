//! Fuzz target: LAZ (laszip VLR and chunk-table checks, las/laz decoding).
//! Any input must give points or an error, never a panic, hang or huge allocation.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if !data.starts_with(b"LASF") {
        return;
    }
    xsect_fuzz_common(data, "fuzz.laz");
});

fn xsect_fuzz_common(data: &[u8], name: &str) {
    let bytes = xsect::source::FileBytes::from_vec(data.to_vec());
    if let Ok(src) = xsect::source::open_bytes(std::path::Path::new(name), bytes) {
        let _ = src.read(1000, &mut |_chunk| Ok(()));
        let _ = src.sample(64, 1);
    }
}
