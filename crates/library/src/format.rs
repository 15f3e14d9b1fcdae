//! The library file format: the only module that knows bincode.
//!
//! Layout (all integers little-endian):
//!
//! | bytes | field |
//! |---|---|
//! | 8  | magic `LTELIB\r\n` (a CR/LF pair catches text-mode mangling) |
//! | 4  | format version (u32) |
//! | 32 | robot fingerprint (BLAKE3 of the robot's parameters) |
//! | 8  | payload length (u64) |
//! | 32 | BLAKE3 checksum of the payload |
//! | .. | payload: bincode 2 (standard config, size-limited) of [`Library`] |
//!
//! bincode is unmaintained upstream; keeping it behind this header means a change of
//! serialiser is a new format version here and nowhere else.

use crate::Library;
use std::io::Write;
use std::path::Path;

/// The file's magic bytes.
pub const MAGIC: [u8; 8] = *b"LTELIB\r\n";
/// The format version this build writes and the newest it reads.
pub const FORMAT_VERSION: u32 = 1;
/// Header length in bytes.
pub const HEADER_LEN: usize = 8 + 4 + 32 + 8 + 32;
/// Largest payload accepted (bytes): also bincode's limit, so that a corrupt length field
/// inside the payload can never make the decoder allocate more than this.
pub const MAX_PAYLOAD: usize = 1 << 30;

/// Why a library file could not be read or written. Every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum LibraryError {
    /// The file could not be opened or read.
    #[error("{path}: cannot read the library ({source}); check the path, or bake one with `ocp-bake`")]
    Read {
        /// File.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// The file could not be written.
    #[error(
        "{path}: cannot write the library ({source}); check that the folder exists, is writable and has space"
    )]
    Write {
        /// File.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// The magic bytes are wrong: this is not a library file.
    #[error("{path}: not a trajectory library (wrong magic bytes); pass a file written by `ocp-bake`")]
    BadMagic {
        /// File.
        path: String,
    },
    /// Written by a newer build.
    #[error(
        "{path}: library format version {found} is newer than this build reads ({supported}); update the tools or re-bake"
    )]
    NewerVersion {
        /// File.
        path: String,
        /// Version in the file.
        found: u32,
        /// Newest version this build reads.
        supported: u32,
    },
    /// Shorter than the header says.
    #[error(
        "{path}: library is truncated ({found} of {expected} bytes); re-bake it or restore it from a copy"
    )]
    Truncated {
        /// File.
        path: String,
        /// Bytes expected.
        expected: u64,
        /// Bytes found.
        found: u64,
    },
    /// Longer than the header says.
    #[error("{path}: library has {extra} unexpected trailing bytes; the file is damaged, re-bake it")]
    Trailing {
        /// File.
        path: String,
        /// Extra bytes.
        extra: u64,
    },
    /// The payload's checksum does not match.
    #[error("{path}: library checksum mismatch: the file is corrupt; re-bake it or restore it from a copy")]
    Checksum {
        /// File.
        path: String,
    },
    /// The payload passed its checksum but does not decode (a writer bug).
    #[error("{path}: library payload does not decode ({message}); re-bake it")]
    Decode {
        /// File.
        path: String,
        /// bincode's message.
        message: String,
    },
    /// The library was baked for another robot.
    #[error(
        "{path}: library was baked for robot `{found}` with other parameters than `{expected}`; use that robot's config or re-bake"
    )]
    ForeignRobot {
        /// File.
        path: String,
        /// Robot name stored in the file.
        found: String,
        /// Robot name expected.
        expected: String,
    },
}

fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<MAX_PAYLOAD>()
}

/// Decodes a payload with bincode's limit at most 8 times its length (and at least 64 KiB).
///
/// bincode allocates a string's bytes (`vec![0; len]`) before it reads them, checking `len`
/// only against the limit: with a fixed limit of [`MAX_PAYLOAD`], a 9-byte payload whose
/// checksum was fixed up made the decoder allocate 1 GiB. Only strings claim against the
/// limit here (serde's sequences cap their preallocation at 1 MiB themselves), and their
/// bytes are stored verbatim, so a limit of the payload's length never refuses a genuine
/// library. The limit is a const generic, hence the tiers.
fn decode_payload(payload: &[u8]) -> Result<(Library, usize), bincode::error::DecodeError> {
    macro_rules! tiers {
        ($($shift:literal),*) => {$(
            if payload.len() <= 1usize << $shift {
                let cfg = bincode::config::standard().with_limit::<{ 1usize << $shift }>();
                return bincode::serde::decode_from_slice(payload, cfg);
            }
        )*};
    }
    tiers!(16, 19, 22, 25, 28, 30);
    // from_bytes refuses payloads beyond MAX_PAYLOAD = 2^30 before decoding
    Err(bincode::error::DecodeError::LimitExceeded)
}

/// Wraps an encoded payload in a header (magic, version, `fingerprint`, length, checksum).
///
/// [`to_bytes`] is this over the bincode payload of a library; tests and the fuzz target use
/// it to build hostile payloads that pass the checksum and so reach the decoder.
pub fn frame(fingerprint: &[u8; 32], payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(fingerprint);
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(blake3::hash(payload).as_bytes());
    out.extend_from_slice(payload);
    out
}

/// Serialises a library to bytes (header + payload).
pub fn to_bytes(lib: &Library) -> Vec<u8> {
    // Encoding plain data into a Vec cannot fail except on the size limit, which a
    // library of this scale never reaches; an error here is a bug, not an input fault.
    let payload = bincode::serde::encode_to_vec(lib, config()).expect("library payload encodes");
    frame(&lib.robot_fingerprint, &payload)
}

/// Parses bytes read from `path` (used in messages only).
pub fn from_bytes(bytes: &[u8], path: &str) -> Result<Library, LibraryError> {
    let p = || path.to_string();
    if bytes.len() < 8 || bytes[..8] != MAGIC {
        // A prefix of the magic is a truncated library, anything else a foreign file.
        if !bytes.is_empty() && bytes.len() < 8 && MAGIC.starts_with(bytes) {
            return Err(LibraryError::Truncated {
                path: p(),
                expected: HEADER_LEN as u64,
                found: bytes.len() as u64,
            });
        }
        return Err(LibraryError::BadMagic { path: p() });
    }
    if bytes.len() < HEADER_LEN {
        return Err(LibraryError::Truncated {
            path: p(),
            expected: HEADER_LEN as u64,
            found: bytes.len() as u64,
        });
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version > FORMAT_VERSION {
        return Err(LibraryError::NewerVersion {
            path: p(),
            found: version,
            supported: FORMAT_VERSION,
        });
    }
    let fingerprint: [u8; 32] = bytes[12..44].try_into().expect("32 bytes");
    let len = u64::from_le_bytes(bytes[44..52].try_into().expect("8 bytes"));
    let checksum: [u8; 32] = bytes[52..84].try_into().expect("32 bytes");
    let have = (bytes.len() - HEADER_LEN) as u64;
    if len > MAX_PAYLOAD as u64 || have < len {
        return Err(LibraryError::Truncated {
            path: p(),
            expected: (HEADER_LEN as u64).saturating_add(len),
            found: bytes.len() as u64,
        });
    }
    if have > len {
        return Err(LibraryError::Trailing {
            path: p(),
            extra: have - len,
        });
    }
    let payload = &bytes[HEADER_LEN..];
    if blake3::hash(payload).as_bytes() != &checksum {
        return Err(LibraryError::Checksum { path: p() });
    }
    let (lib, used) = decode_payload(payload).map_err(|e| LibraryError::Decode {
        path: p(),
        message: e.to_string().replace('\n', " "),
    })?;
    if used != payload.len() || lib.robot_fingerprint != fingerprint {
        return Err(LibraryError::Decode {
            path: p(),
            message: "header and payload disagree".into(),
        });
    }
    Ok(lib)
}

/// The format version in a library file's header, or `None` when `bytes` does not start with
/// a library header. Does not validate the rest of the file (use [`from_bytes`] for that).
pub fn file_version(bytes: &[u8]) -> Option<u32> {
    if bytes.len() < 12 || bytes[..8] != MAGIC {
        return None;
    }
    Some(u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes")))
}

/// Reads a library file.
pub fn read(path: &Path) -> Result<Library, LibraryError> {
    let bytes = std::fs::read(path).map_err(|source| LibraryError::Read {
        path: path.display().to_string(),
        source,
    })?;
    from_bytes(&bytes, &path.display().to_string())
}

/// Writes a library atomically: to a temporary file in the same folder, flushed to disk,
/// then renamed over `path`, so a crash or a full disk never leaves a partial library and
/// never loses the previous one.
pub fn write(path: &Path, lib: &Library) -> Result<(), LibraryError> {
    let err = |source| LibraryError::Write {
        path: path.display().to_string(),
        source,
    };
    let bytes = to_bytes(lib);
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| err(std::io::Error::other("the path names no file")))?;
    let tmp = dir.join(format!(".{}.{}.tmp", name.to_string_lossy(), std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(&bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(err(e));
    }
    Ok(())
}

/// Reads a library and checks that it was baked for the robot with `fingerprint`.
pub fn read_for_robot(
    path: &Path,
    fingerprint: &[u8; 32],
    robot_name: &str,
) -> Result<Library, LibraryError> {
    let lib = read(path)?;
    if &lib.robot_fingerprint != fingerprint {
        return Err(LibraryError::ForeignRobot {
            path: path.display().to_string(),
            found: lib.robot_name.clone(),
            expected: robot_name.to_string(),
        });
    }
    Ok(lib)
}
