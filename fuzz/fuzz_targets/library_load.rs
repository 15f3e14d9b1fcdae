//! Fuzzes the library loader, `library::format::from_bytes`: no input may panic, hang or make
//! it allocate more than a small multiple of the input's size.
//!
//! The BLAKE3 checksums (of the index, and of each entry's payload) reject almost every
//! mutation before bincode sees it, so each input is also tried resealed
//! (`library::format::reseal`: the index length and checksum repaired, and each entry's
//! offset, length and checksum when the index decodes; an input without a header becomes a
//! bare index). A library that loads must encode and load again to the same bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use library::format::{from_bytes, reseal, to_bytes};

fn check(bytes: &[u8]) {
    if let Ok(lib) = from_bytes(bytes, "fuzz") {
        let again = to_bytes(&lib);
        let back = from_bytes(&again, "fuzz").expect("a re-encoded library loads");
        assert!(to_bytes(&back) == again, "encoding is not stable");
    }
}

fuzz_target!(|data: &[u8]| {
    check(data);
    check(&reseal(data));
});
