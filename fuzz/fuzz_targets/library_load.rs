//! Fuzzes the library loader, `library::format::from_bytes`: no input may panic, hang or make
//! it allocate more than a small multiple of the input's size.
//!
//! The BLAKE3 checksum rejects almost every mutation before bincode sees it, so each input is
//! also tried with its header repaired (a valid length and checksum over the bytes after the
//! header) or, when it has no header, as a bare payload behind a valid one. A library that
//! loads must encode and load again to the same bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use library::format::{HEADER_LEN, MAGIC, frame, from_bytes, to_bytes};

fn check(bytes: &[u8]) {
    if let Ok(lib) = from_bytes(bytes, "fuzz") {
        let again = to_bytes(&lib);
        let back = from_bytes(&again, "fuzz").expect("a re-encoded library loads");
        assert!(to_bytes(&back) == again, "encoding is not stable");
    }
}

fuzz_target!(|data: &[u8]| {
    check(data);
    let sealed = if data.len() >= HEADER_LEN && data[..8] == MAGIC {
        let fingerprint: [u8; 32] = data[12..44].try_into().expect("32 bytes");
        frame(&fingerprint, &data[HEADER_LEN..])
    } else {
        frame(&[0; 32], data)
    };
    check(&sealed);
});
