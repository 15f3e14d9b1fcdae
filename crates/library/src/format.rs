//! The library file format: the only module that knows bincode.
//!
//! Layout, format version 4 (all integers little-endian):
//!
//! | bytes | field |
//! |---|---|
//! | 8  | magic `LTELIB\r\n` (a CR/LF pair catches text-mode mangling) |
//! | 4  | format version (u32) |
//! | 32 | robot fingerprint (BLAKE3 of the robot's parameters) |
//! | 8  | index length (u64) |
//! | 32 | BLAKE3 checksum of the index |
//! | .. | index: bincode 2 (standard config, size-limited) of the robot name and fingerprint, one record per entry (its [`EntryOutline`], and the offset, length and BLAKE3 checksum of its payload), the workspace constants and the robot file the library was baked from ([`RobotFile`](crate::RobotFile)) |
//! | .. | entry payloads, back to back in entry order: bincode 2 of the trajectory and the interval summaries |
//!
//! Why an index: a one-shot `deform` reads the header and the index (a few hundred bytes an
//! entry, plus the constants), chooses an entry from the outlines and then reads, verifies
//! and decodes only that entry's bytes ([`LibraryFile`]). A full read ([`read`],
//! [`from_bytes`]) verifies and decodes every entry and fails on the first damaged one.
//! The index says where each payload lies, and the payloads must tile the rest of the file
//! exactly, so truncation and trailing bytes are found from the index and the file's size.
//!
//! Version 4 adds, at the end of the index, the text of the robot file the entries were baked
//! from (planar3 TOML, or a chain's overlay and URDF), so that the library alone rebuilds its
//! robot; its rebuild must give the header's fingerprint
//! ([`RobotFile::planar3`](crate::RobotFile::planar3)). Its starts may also be of the kinds
//! [`Start::Diagonal`](crate::Start::Diagonal) and [`Start::Refined`](crate::Start::Refined)
//! (the two-round multi-start), which a build reading only version 3 could not decode.
//! Versions 2 and 3 are still read (no robot: the tools then need a robot file, and
//! `ocp-bake upgrade` attaches one).
//!
//! Version 3 adds each entry's [`Optimality`](crate::Optimality) (the second-order check and
//! the multi-start's starts) at the end of its index record. Version 2, the same layout without
//! it, is still read (its entries with `Optimality::default()`: not checked, no starts), so
//! that older libraries load; a bake writes the current version.
//!
//! Version 1 (one checksummed bincode payload of the whole [`Library`]) is refused with
//! [`LibraryError::OldVersion`]: re-bake. bincode is unmaintained upstream; keeping it
//! behind this header means a change of serialiser is a new format version here and
//! nowhere else.

use crate::{
    Entry, EntryOutline, IntervalSummary, Library, M_INV_CELLS, SampledConstants, Trajectory,
    WorkspaceConstants,
};
use serde::{Deserialize, Serialize};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;
use std::sync::Mutex;

/// The file's magic bytes.
pub const MAGIC: [u8; 8] = *b"LTELIB\r\n";
/// The format version this build writes.
pub const FORMAT_VERSION: u32 = 4;
/// The oldest format version this build reads (version 2: without the entries' optimality).
pub const OLDEST_READ_VERSION: u32 = 2;
/// Header length in bytes.
pub const HEADER_LEN: usize = 8 + 4 + 32 + 8 + 32;
/// Largest index, and largest entry payload, accepted (bytes): a length field beyond it is
/// refused before anything is allocated for it.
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
        /// The version this build reads.
        supported: u32,
    },
    /// Written by an older build, in a layout this one no longer reads.
    #[error(
        "{path}: library format version {found} is no longer read (this build reads versions {} to {supported}); re-bake it with `ocp-bake`",
        OLDEST_READ_VERSION
    )]
    OldVersion {
        /// File.
        path: String,
        /// Version in the file.
        found: u32,
        /// The version this build reads.
        supported: u32,
    },
    /// Shorter than the header and index say.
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
    /// Longer than the header and index say.
    #[error("{path}: library has {extra} unexpected trailing bytes; the file is damaged, re-bake it")]
    Trailing {
        /// File.
        path: String,
        /// Extra bytes.
        extra: u64,
    },
    /// The index's checksum does not match.
    #[error(
        "{path}: library checksum mismatch in its index: the file is corrupt; re-bake it or restore it from a copy"
    )]
    Checksum {
        /// File.
        path: String,
    },
    /// The index passed its checksum but does not decode (a writer bug or tampering).
    #[error("{path}: library index does not decode ({message}); re-bake it")]
    Decode {
        /// File.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// One entry's payload does not match its checksum in the index.
    #[error(
        "{path}: entry {index} `{name}` is corrupt (checksum mismatch); re-bake the library or restore it from a copy"
    )]
    EntryChecksum {
        /// File.
        path: String,
        /// 0-based index of the entry.
        index: usize,
        /// Its name (control characters escaped).
        name: String,
    },
    /// One entry's payload passed its checksum but does not decode.
    #[error("{path}: entry {index} `{name}` does not decode ({message}); re-bake the library")]
    EntryDecode {
        /// File.
        path: String,
        /// 0-based index of the entry.
        index: usize,
        /// Its name (control characters escaped).
        name: String,
        /// What is wrong.
        message: String,
    },
    /// A caller asked for an entry the library does not have (a caller's bug, not the file's).
    #[error("{path}: the library has {count} entries, no entry {index}")]
    NoEntry {
        /// File.
        path: String,
        /// Index asked for.
        index: usize,
        /// Entries in the library.
        count: usize,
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

/// One entry in the index: its outline and where its payload lies.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(from = "RecordWire", into = "RecordWire")]
struct Record {
    outline: EntryOutline,
    /// From the start of the payload area (the byte after the index).
    offset: u64,
    len: u64,
    checksum: [u8; 32],
}

/// A [`Record`] as stored: the same fields, with the two hashes as byte strings.
#[derive(Serialize, Deserialize)]
struct RecordWire {
    name: String,
    #[serde(with = "f64x6")]
    start: [f64; 6],
    #[serde(with = "f64x6")]
    end: [f64; 6],
    tf: f64,
    cost: crate::CostKind,
    intervals: usize,
    time_weight: Option<f64>,
    #[serde(with = "hash32")]
    problem_hash: [u8; 32],
    status: crate::EntryStatus,
    solve: crate::SolveRecord,
    has_trajectory: bool,
    offset: u64,
    len: u64,
    #[serde(with = "hash32")]
    checksum: [u8; 32],
    optimality: crate::Optimality,
}

/// A [`Record`] of format version 2: [`RecordWire`] without the optimality.
#[derive(Serialize, Deserialize)]
struct RecordWireV2 {
    name: String,
    #[serde(with = "f64x6")]
    start: [f64; 6],
    #[serde(with = "f64x6")]
    end: [f64; 6],
    tf: f64,
    cost: crate::CostKind,
    intervals: usize,
    time_weight: Option<f64>,
    #[serde(with = "hash32")]
    problem_hash: [u8; 32],
    status: crate::EntryStatus,
    solve: crate::SolveRecord,
    has_trajectory: bool,
    offset: u64,
    len: u64,
    #[serde(with = "hash32")]
    checksum: [u8; 32],
}

/// A [`Record`] read from (and, by [`reseal`], written back to) a version-2 index.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(from = "RecordWireV2", into = "RecordWireV2")]
struct RecordV2(Record);

impl From<RecordWireV2> for RecordV2 {
    fn from(w: RecordWireV2) -> Self {
        RecordV2(Record::from(RecordWire {
            name: w.name,
            start: w.start,
            end: w.end,
            tf: w.tf,
            cost: w.cost,
            intervals: w.intervals,
            time_weight: w.time_weight,
            problem_hash: w.problem_hash,
            status: w.status,
            solve: w.solve,
            has_trajectory: w.has_trajectory,
            offset: w.offset,
            len: w.len,
            checksum: w.checksum,
            optimality: crate::Optimality::default(),
        }))
    }
}

impl From<RecordV2> for RecordWireV2 {
    fn from(r: RecordV2) -> Self {
        let w = RecordWire::from(r.0);
        Self {
            name: w.name,
            start: w.start,
            end: w.end,
            tf: w.tf,
            cost: w.cost,
            intervals: w.intervals,
            time_weight: w.time_weight,
            problem_hash: w.problem_hash,
            status: w.status,
            solve: w.solve,
            has_trajectory: w.has_trajectory,
            offset: w.offset,
            len: w.len,
            checksum: w.checksum,
        }
    }
}

impl From<RecordWire> for Record {
    fn from(w: RecordWire) -> Self {
        Self {
            outline: EntryOutline {
                name: w.name,
                problem: crate::OcpProblem {
                    start: w.start,
                    end: w.end,
                    tf: w.tf,
                    cost: w.cost,
                    intervals: w.intervals,
                    time_weight: w.time_weight,
                },
                problem_hash: w.problem_hash,
                status: w.status,
                solve: w.solve,
                has_trajectory: w.has_trajectory,
                optimality: w.optimality,
            },
            offset: w.offset,
            len: w.len,
            checksum: w.checksum,
        }
    }
}

impl From<Record> for RecordWire {
    fn from(r: Record) -> Self {
        let o = r.outline;
        Self {
            name: o.name,
            start: o.problem.start,
            end: o.problem.end,
            tf: o.problem.tf,
            cost: o.problem.cost,
            intervals: o.problem.intervals,
            time_weight: o.problem.time_weight,
            problem_hash: o.problem_hash,
            status: o.status,
            solve: o.solve,
            has_trajectory: o.has_trajectory,
            offset: r.offset,
            len: r.len,
            checksum: r.checksum,
            optimality: o.optimality,
        }
    }
}

/// Six numbers (a boundary state) as one byte string of their little-endian bit patterns, for
/// the same reason as [`hash32`]: an index is mostly boundary states and hashes.
mod f64x6 {
    use serde::{Deserializer, Serializer, de};

    pub fn serialize<S: Serializer>(v: &[f64; 6], s: S) -> Result<S::Ok, S::Error> {
        let mut b = [0u8; 48];
        for (chunk, x) in b.chunks_exact_mut(8).zip(v) {
            chunk.copy_from_slice(&x.to_le_bytes());
        }
        s.serialize_bytes(&b)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 6], D::Error> {
        struct Bytes48;
        impl de::Visitor<'_> for Bytes48 {
            type Value = [f64; 6];
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("48 bytes")
            }
            fn visit_bytes<E: de::Error>(self, v: &[u8]) -> Result<[f64; 6], E> {
                if v.len() != 48 {
                    return Err(E::invalid_length(v.len(), &self));
                }
                Ok(std::array::from_fn(|i| {
                    f64::from_le_bytes(v[8 * i..8 * i + 8].try_into().expect("8 bytes"))
                }))
            }
        }
        d.deserialize_bytes(Bytes48)
    }
}

/// A 32-byte hash as one byte string (bincode: its length, then the bytes) rather than serde's
/// default for arrays, a tuple of 32 numbers decoded one by one: with two hashes an entry,
/// that was most of the time a 1 000-entry index took to decode.
mod hash32 {
    use serde::{Deserializer, Serializer, de};

    pub fn serialize<S: Serializer>(h: &[u8; 32], s: S) -> Result<S::Ok, S::Error> {
        s.serialize_bytes(h)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[u8; 32], D::Error> {
        struct Bytes32;
        impl de::Visitor<'_> for Bytes32 {
            type Value = [u8; 32];
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("32 bytes")
            }
            fn visit_bytes<E: de::Error>(self, v: &[u8]) -> Result<[u8; 32], E> {
                v.try_into().map_err(|_| E::invalid_length(v.len(), &self))
            }
        }
        d.deserialize_bytes(Bytes32)
    }
}

/// The workspace constants as the index stores them (the layout of format version 2, kept
/// byte for byte): the analysis version, 31 scalars in a fixed order and the M^-1 table.
/// A record of another layout (a scalar count or table size this build does not know) reads
/// as absent, so that the reader recomputes the constants, as it does for a library without
/// them; so do values that cannot be bounds ([`WorkspaceConstants::is_well_formed`]).
mod constants_wire {
    use super::{M_INV_CELLS, SampledConstants, WorkspaceConstants};
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    /// Scalars per record: 9 single values, 7 rows of 3 and the box evaluations.
    const SCALARS: usize = 9 + 7 * 3 + 1;

    #[derive(Serialize, Deserialize)]
    struct Stored {
        version: u32,
        scalars: Vec<f64>,
        table: Vec<[f64; 3]>,
    }

    fn to_stored(c: &WorkspaceConstants) -> Stored {
        let mut scalars = vec![c.s_max, c.jdot_rate, c.m_bar, c.m_inv_bar, c.c_bar];
        scalars.extend([c.g_bar, c.v_b, c.k_b, c.sampled.s_max]);
        for row in [
            c.m_bar_row,
            c.m_inv_row,
            c.c_bar_row,
            c.g_bar_row,
            c.sampled.m_bar_row,
            c.sampled.m_inv_row,
            c.sampled.c_bar_row,
        ] {
            scalars.extend(row);
        }
        scalars.push(c.box_evaluations as f64);
        Stored {
            version: c.version,
            scalars,
            table: c.m_inv_table.clone(),
        }
    }

    fn from_stored(s: Stored) -> Option<WorkspaceConstants> {
        let v = &s.scalars;
        if v.len() != SCALARS || s.table.len() != M_INV_CELLS * M_INV_CELLS {
            return None;
        }
        let row = |k: usize| -> [f64; 3] { [v[9 + 3 * k], v[10 + 3 * k], v[11 + 3 * k]] };
        let c = WorkspaceConstants {
            version: s.version,
            s_max: v[0],
            jdot_rate: v[1],
            m_bar: v[2],
            m_inv_bar: v[3],
            c_bar: v[4],
            g_bar: v[5],
            v_b: v[6],
            k_b: v[7],
            m_bar_row: row(0),
            m_inv_row: row(1),
            c_bar_row: row(2),
            g_bar_row: row(3),
            sampled: SampledConstants {
                s_max: v[8],
                m_bar_row: row(4),
                m_inv_row: row(5),
                c_bar_row: row(6),
            },
            box_evaluations: v[30] as usize,
            m_inv_table: s.table,
        };
        c.is_well_formed().then_some(c)
    }

    pub fn serialize<S: Serializer>(c: &Option<WorkspaceConstants>, s: S) -> Result<S::Ok, S::Error> {
        c.as_ref().map(to_stored).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<WorkspaceConstants>, D::Error> {
        Ok(Option::<Stored>::deserialize(d)?.and_then(from_stored))
    }
}

/// The index as decoded.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Index {
    // The robot name comes first, as in version 1's payload, so that the hostile inputs of
    // the fuzz corpus that claim a huge name still claim it as a bare index.
    robot_name: String,
    robot_fingerprint: [u8; 32],
    entries: Vec<Record>,
    #[serde(with = "constants_wire")]
    constants: Option<WorkspaceConstants>,
    robot: Option<crate::RobotFile>,
}

/// A version-3 index: [`Index`] without the robot.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct IndexV3 {
    robot_name: String,
    robot_fingerprint: [u8; 32],
    entries: Vec<Record>,
    #[serde(with = "constants_wire")]
    constants: Option<WorkspaceConstants>,
}

/// A version-2 index: [`IndexV3`] with version-2 records.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct IndexV2 {
    robot_name: String,
    robot_fingerprint: [u8; 32],
    entries: Vec<RecordV2>,
    #[serde(with = "constants_wire")]
    constants: Option<WorkspaceConstants>,
}

/// Decodes an index of format `version` (4; 3 read as 4 without a robot; 2 also with default
/// optimality).
fn decode_index(bytes: &[u8], version: u32) -> Result<Index, bincode::error::DecodeError> {
    match version {
        2 => {
            let v2: IndexV2 = decode_section(bytes)?;
            Ok(Index {
                robot_name: v2.robot_name,
                robot_fingerprint: v2.robot_fingerprint,
                entries: v2.entries.into_iter().map(|r| r.0).collect(),
                constants: v2.constants,
                robot: None,
            })
        }
        3 => {
            let v3: IndexV3 = decode_section(bytes)?;
            Ok(Index {
                robot_name: v3.robot_name,
                robot_fingerprint: v3.robot_fingerprint,
                entries: v3.entries,
                constants: v3.constants,
                robot: None,
            })
        }
        _ => decode_section(bytes),
    }
}

/// Encodes an index in the layout of format `version` (for [`reseal`], which keeps a file's
/// version).
fn encode_index(index: Index, version: u32) -> Vec<u8> {
    match version {
        2 => encode(&IndexV2 {
            robot_name: index.robot_name,
            robot_fingerprint: index.robot_fingerprint,
            entries: index.entries.into_iter().map(RecordV2).collect(),
            constants: index.constants,
        }),
        3 => encode(&IndexV3 {
            robot_name: index.robot_name,
            robot_fingerprint: index.robot_fingerprint,
            entries: index.entries,
            constants: index.constants,
        }),
        _ => encode(&index),
    }
}

/// The index as encoded: borrows the library instead of copying it.
#[derive(Serialize)]
struct IndexOut<'a> {
    robot_name: &'a str,
    robot_fingerprint: &'a [u8; 32],
    entries: &'a [Record],
    #[serde(serialize_with = "constants_wire::serialize")]
    constants: &'a Option<WorkspaceConstants>,
    robot: &'a Option<crate::RobotFile>,
}

/// An entry's payload as decoded.
#[derive(Deserialize)]
struct Body {
    trajectory: Option<Trajectory>,
    intervals: Vec<IntervalSummary>,
}

/// An entry's payload as encoded.
#[derive(Serialize)]
struct BodyOut<'a> {
    trajectory: &'a Option<Trajectory>,
    intervals: &'a [IntervalSummary],
}

/// The fixed header, parsed.
#[derive(Debug, Clone, Copy)]
struct Head {
    version: u32,
    fingerprint: [u8; 32],
    index_len: u64,
    index_checksum: [u8; 32],
}

fn encode<T: Serialize>(value: &T) -> Vec<u8> {
    // Encoding plain data into a Vec cannot fail except on the size limit, which a
    // library of this scale never reaches; an error here is a bug, not an input fault.
    bincode::serde::encode_to_vec(value, bincode::config::standard().with_limit::<MAX_PAYLOAD>())
        .expect("library data encodes")
}

/// Decodes one section (the index or an entry payload) with bincode's limit between 2 and 16
/// times its length (and at least 64 KiB).
///
/// bincode allocates a string's bytes (`vec![0; len]`) before it reads them, checking `len`
/// only against the limit: with a fixed limit of [`MAX_PAYLOAD`], a 9-byte payload whose
/// checksum was fixed up made the decoder allocate 1 GiB. What claims against the limit adds
/// up to about the section's length (strings their bytes, stored verbatim; sequences of
/// numbers their 8 bytes an element, as stored), and a genuine section never claims twice its
/// length: a limit of the section's length alone refused a joint library whose body, with the
/// robot's URDF, came within 1 % of its power of two. The limit is a const generic, hence the
/// tiers.
fn decode_section<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, bincode::error::DecodeError> {
    macro_rules! tiers {
        ($($shift:literal),*) => {$(
            if bytes.len() <= 1usize << ($shift - 1) {
                let cfg = bincode::config::standard().with_limit::<{ 1usize << $shift }>();
                let (value, used) = bincode::serde::decode_from_slice(bytes, cfg)?;
                if used != bytes.len() {
                    return Err(bincode::error::DecodeError::OtherString(format!(
                        "{} bytes left over after the data",
                        bytes.len() - used
                    )));
                }
                return Ok(value);
            }
        )*};
    }
    tiers!(16, 19, 22, 25, 28, 31);
    // the readers refuse sections beyond MAX_PAYLOAD = 2^30 before decoding
    Err(bincode::error::DecodeError::LimitExceeded)
}

/// bincode's message on one line.
fn one_line(e: impl std::fmt::Display) -> String {
    e.to_string().replace(['\n', '\r'], " ")
}

/// An entry name as messages show it: a name comes from the file, so it may hold anything.
fn shown(name: &str) -> String {
    name.escape_debug().to_string()
}

/// Checks the fixed header. `bytes` is the start of the file (all of it when shorter than
/// the header), `file_len` its full length.
fn parse_head(bytes: &[u8], file_len: u64, path: &str) -> Result<Head, LibraryError> {
    let p = || path.to_string();
    if bytes.len() < 8 || bytes[..8] != MAGIC {
        // A prefix of the magic is a truncated library, anything else a foreign file.
        if !bytes.is_empty() && bytes.len() < 8 && MAGIC.starts_with(bytes) {
            return Err(LibraryError::Truncated {
                path: p(),
                expected: HEADER_LEN as u64,
                found: file_len,
            });
        }
        return Err(LibraryError::BadMagic { path: p() });
    }
    if bytes.len() < HEADER_LEN {
        return Err(LibraryError::Truncated {
            path: p(),
            expected: HEADER_LEN as u64,
            found: file_len,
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
    if version < OLDEST_READ_VERSION {
        return Err(LibraryError::OldVersion {
            path: p(),
            found: version,
            supported: FORMAT_VERSION,
        });
    }
    let head = Head {
        version,
        fingerprint: bytes[12..44].try_into().expect("32 bytes"),
        index_len: u64::from_le_bytes(bytes[44..52].try_into().expect("8 bytes")),
        index_checksum: bytes[52..84].try_into().expect("32 bytes"),
    };
    // before anything is allocated for the index: a length the file cannot hold
    let have = file_len.saturating_sub(HEADER_LEN as u64);
    if head.index_len > MAX_PAYLOAD as u64 || have < head.index_len {
        return Err(LibraryError::Truncated {
            path: p(),
            expected: (HEADER_LEN as u64).saturating_add(head.index_len),
            found: file_len,
        });
    }
    Ok(head)
}

/// Verifies and decodes the index, and checks that its payloads tile the rest of a file of
/// `file_len` bytes exactly.
fn parse_index(head: &Head, bytes: &[u8], file_len: u64, path: &str) -> Result<Index, LibraryError> {
    let p = || path.to_string();
    if blake3::hash(bytes).as_bytes() != &head.index_checksum {
        return Err(LibraryError::Checksum { path: p() });
    }
    let decode = |message: String| LibraryError::Decode { path: p(), message };
    let index = decode_index(bytes, head.version).map_err(|e| decode(one_line(e)))?;
    if index.robot_fingerprint != head.fingerprint {
        return Err(decode("header and index disagree on the robot".into()));
    }
    let mut end = 0u64;
    for (i, r) in index.entries.iter().enumerate() {
        if r.offset != end || r.len > MAX_PAYLOAD as u64 {
            return Err(decode(format!(
                "entry {i} `{}` claims bytes {}+{} of the payloads, expected an offset of {end} and at most {MAX_PAYLOAD} bytes",
                shown(&r.outline.name),
                r.offset,
                r.len
            )));
        }
        end = end
            .checked_add(r.len)
            .ok_or_else(|| decode("the entry lengths overflow".into()))?;
    }
    let expected = (HEADER_LEN as u64 + head.index_len)
        .checked_add(end)
        .ok_or_else(|| decode("the entry lengths overflow".into()))?;
    if file_len < expected {
        return Err(LibraryError::Truncated {
            path: p(),
            expected,
            found: file_len,
        });
    }
    if file_len > expected {
        return Err(LibraryError::Trailing {
            path: p(),
            extra: file_len - expected,
        });
    }
    Ok(index)
}

/// Verifies and decodes entry `i`'s payload `bytes` into the full entry.
fn decode_entry(path: &str, i: usize, r: &Record, bytes: &[u8]) -> Result<Entry, LibraryError> {
    let name = || shown(&r.outline.name);
    if blake3::hash(bytes).as_bytes() != &r.checksum {
        return Err(LibraryError::EntryChecksum {
            path: path.to_string(),
            index: i,
            name: name(),
        });
    }
    let fail = |message: String| LibraryError::EntryDecode {
        path: path.to_string(),
        index: i,
        name: name(),
        message,
    };
    let body: Body = decode_section(bytes).map_err(|e| fail(one_line(e)))?;
    if body.trajectory.is_some() != r.outline.has_trajectory {
        return Err(fail("index and payload disagree on the trajectory".into()));
    }
    let o = r.outline.clone();
    Ok(Entry {
        name: o.name,
        problem: o.problem,
        problem_hash: o.problem_hash,
        status: o.status,
        solve: o.solve,
        trajectory: body.trajectory,
        intervals: body.intervals,
        optimality: o.optimality,
    })
}

/// Wraps an encoded index and the entry payloads after it in a header (magic, version,
/// `fingerprint`, index length, index checksum).
///
/// [`to_bytes`] is this over a library's index and payloads; tests and the fuzz target use
/// it to build hostile indexes that pass the checksum and so reach the decoder.
pub fn frame(fingerprint: &[u8; 32], index: &[u8], payloads: &[u8]) -> Vec<u8> {
    frame_version(FORMAT_VERSION, fingerprint, index, payloads)
}

/// [`frame`] with the header's format version given.
fn frame_version(version: u32, fingerprint: &[u8; 32], index: &[u8], payloads: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_LEN + index.len() + payloads.len());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(fingerprint);
    out.extend_from_slice(&(index.len() as u64).to_le_bytes());
    out.extend_from_slice(blake3::hash(index).as_bytes());
    out.extend_from_slice(index);
    out.extend_from_slice(payloads);
    out
}

/// Repairs every checksum and length of `bytes` so that its contents reach the decoders:
/// the index length (cut to what the file holds) and checksum, and, when the index decodes,
/// each entry's offset, length (cut to what is left; the last entry takes the rest) and
/// checksum. Bytes without a header become a bare index of the current version; a header's
/// version is kept (a version-2 index is re-encoded in its own layout).
///
/// For the fuzz target and tests: checksums reject almost every mutation before a decoder
/// sees it.
pub fn reseal(bytes: &[u8]) -> Vec<u8> {
    let (version, fingerprint, index, payloads) = if bytes.len() >= HEADER_LEN && bytes[..8] == MAGIC {
        let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        let fp: [u8; 32] = bytes[12..44].try_into().expect("32 bytes");
        let claim = u64::from_le_bytes(bytes[44..52].try_into().expect("8 bytes"));
        let rest = &bytes[HEADER_LEN..];
        let len = usize::try_from(claim).unwrap_or(usize::MAX).min(rest.len());
        (version, fp, &rest[..len], &rest[len..])
    } else {
        (FORMAT_VERSION, [0; 32], bytes, &[][..])
    };
    let Ok(mut idx) = decode_index(index, version) else {
        return frame_version(version, &fingerprint, index, payloads);
    };
    let total = payloads.len() as u64;
    let mut offset = 0u64;
    let n = idx.entries.len();
    for (k, r) in idx.entries.iter_mut().enumerate() {
        let left = total - offset;
        let len = if k + 1 == n { left } else { r.len.min(left) };
        r.offset = offset;
        r.len = len;
        // offset + len <= total, which is a usize
        r.checksum = *blake3::hash(&payloads[offset as usize..(offset + len) as usize]).as_bytes();
        offset += len;
    }
    let index = encode_index(idx, version);
    frame_version(version, &fingerprint, &index, payloads)
}

/// Serialises a library to bytes (header, index, entry payloads).
pub fn to_bytes(lib: &Library) -> Vec<u8> {
    to_bytes_as(lib, FORMAT_VERSION)
}

/// Serialises a library in the layout of format `version` (from [`OLDEST_READ_VERSION`] to
/// [`FORMAT_VERSION`]; what an older layout has no field for is left out): for tests that an
/// older library still loads and re-encodes to its own bytes.
///
/// # Panics
/// On a version outside that range (a caller's bug).
pub fn to_bytes_as(lib: &Library, version: u32) -> Vec<u8> {
    assert!(
        (OLDEST_READ_VERSION..=FORMAT_VERSION).contains(&version),
        "no layout of format version {version}"
    );
    let mut payloads = Vec::new();
    let records: Vec<Record> = lib
        .entries
        .iter()
        .map(|e| {
            let body = encode(&BodyOut {
                trajectory: &e.trajectory,
                intervals: &e.intervals,
            });
            let r = Record {
                outline: EntryOutline::of(e),
                offset: payloads.len() as u64,
                len: body.len() as u64,
                checksum: *blake3::hash(&body).as_bytes(),
            };
            payloads.extend_from_slice(&body);
            r
        })
        .collect();
    let index = if version == FORMAT_VERSION {
        encode(&IndexOut {
            robot_name: &lib.robot_name,
            robot_fingerprint: &lib.robot_fingerprint,
            entries: &records,
            constants: &lib.constants,
            robot: &lib.robot,
        })
    } else {
        let index = Index {
            robot_name: lib.robot_name.clone(),
            robot_fingerprint: lib.robot_fingerprint,
            entries: records,
            constants: lib.constants.clone(),
            robot: None,
        };
        encode_index(index, version)
    };
    frame_version(version, &lib.robot_fingerprint, &index, &payloads)
}

/// Parses a whole library from bytes read from `path` (used in messages only), verifying
/// and decoding every entry: the first damaged entry fails the whole read.
pub fn from_bytes(bytes: &[u8], path: &str) -> Result<Library, LibraryError> {
    let file_len = bytes.len() as u64;
    let head = parse_head(&bytes[..bytes.len().min(HEADER_LEN)], file_len, path)?;
    // parse_head checked that the index fits in the file
    let start = HEADER_LEN + head.index_len as usize;
    let index = parse_index(&head, &bytes[HEADER_LEN..start], file_len, path)?;
    let payloads = &bytes[start..];
    let entries = decode_all(&index, payloads, path)?;
    Ok(Library {
        robot_name: index.robot_name,
        robot_fingerprint: index.robot_fingerprint,
        entries,
        constants: index.constants,
        robot: index.robot,
    })
}

/// Every entry of a verified index from the payload area.
fn decode_all(index: &Index, payloads: &[u8], path: &str) -> Result<Vec<Entry>, LibraryError> {
    // parse_index checked that the records tile `payloads` exactly
    index
        .entries
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let bytes = &payloads[r.offset as usize..(r.offset + r.len) as usize];
            decode_entry(path, i, r, bytes)
        })
        .collect()
}

/// The format version in a library file's header, or `None` when `bytes` does not start with
/// a library header. Does not validate the rest of the file (use [`from_bytes`] for that).
pub fn file_version(bytes: &[u8]) -> Option<u32> {
    if bytes.len() < 12 || bytes[..8] != MAGIC {
        return None;
    }
    Some(u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes")))
}

pub use robot::config::regular_file;

/// An open library file whose header and index are read and verified: the entries' outlines
/// are at hand, and each entry's payload is read, verified and decoded only when asked for.
///
/// This is what a one-shot query uses: on a 1 000-entry library it reads about a third of
/// a megabyte (mostly the workspace constants) and one entry, instead of decoding all of
/// it. The file stays open, so a library replaced meanwhile (bakes write by rename) does
/// not mix two versions.
#[derive(Debug)]
pub struct LibraryFile {
    path: String,
    // a Mutex, not `&mut self`: reading an entry is a seek and a read on one cursor
    file: Mutex<std::fs::File>,
    payload_start: u64,
    version: u32,
    index: Index,
}

impl LibraryFile {
    /// Opens `path`: reads and verifies the header and the index, and checks the file's
    /// length against them. No entry payload is read.
    pub fn open(path: &Path) -> Result<Self, LibraryError> {
        let shown_path = path.display().to_string();
        let read_err = |source| LibraryError::Read {
            path: shown_path.clone(),
            source,
        };
        regular_file(path).map_err(read_err)?;
        let mut file = std::fs::File::open(path).map_err(read_err)?;
        let file_len = file.metadata().map_err(read_err)?.len();
        let mut head_bytes = Vec::with_capacity(HEADER_LEN);
        (&mut file)
            .take(HEADER_LEN as u64)
            .read_to_end(&mut head_bytes)
            .map_err(read_err)?;
        let head = parse_head(&head_bytes, file_len, &shown_path)?;
        // parse_head checked that the file holds index_len bytes after the header
        let mut index_bytes = vec![0; head.index_len as usize];
        file.read_exact(&mut index_bytes).map_err(read_err)?;
        let index = parse_index(&head, &index_bytes, file_len, &shown_path)?;
        Ok(Self {
            path: shown_path,
            file: Mutex::new(file),
            payload_start: HEADER_LEN as u64 + head.index_len,
            version: head.version,
            index,
        })
    }

    /// [`LibraryFile::open`], refusing a library baked for another robot than the one with
    /// `fingerprint` (named `robot_name` in the message).
    pub fn open_for_robot(
        path: &Path,
        fingerprint: &[u8; 32],
        robot_name: &str,
    ) -> Result<Self, LibraryError> {
        let lib = Self::open(path)?;
        if &lib.index.robot_fingerprint != fingerprint {
            return Err(LibraryError::ForeignRobot {
                path: lib.path,
                found: lib.index.robot_name,
                expected: robot_name.to_string(),
            });
        }
        Ok(lib)
    }

    /// The file, as messages name it.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// The file's format version (2 to [`FORMAT_VERSION`]).
    pub fn version(&self) -> u32 {
        self.version
    }

    /// The robot file the library carries (`None` before format version 4).
    pub fn robot(&self) -> Option<&crate::RobotFile> {
        self.index.robot.as_ref()
    }

    /// What the library says of its robot: to rebuild it, or check a robot file against it.
    pub fn robot_of(&self) -> crate::RobotOf<'_> {
        crate::RobotOf {
            library: &self.path,
            version: self.version,
            name: &self.index.robot_name,
            fingerprint: &self.index.robot_fingerprint,
            carried: self.index.robot.as_ref(),
        }
    }

    /// The robot name stored in the file.
    pub fn robot_name(&self) -> &str {
        &self.index.robot_name
    }

    /// [`robot::Planar3::fingerprint`] of the robot the entries were baked for.
    pub fn robot_fingerprint(&self) -> &[u8; 32] {
        &self.index.robot_fingerprint
    }

    /// The stored workspace constants, if the bake stored them.
    pub fn constants(&self) -> Option<&WorkspaceConstants> {
        self.index.constants.as_ref()
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.index.entries.len()
    }

    /// Whether the library has no entries.
    pub fn is_empty(&self) -> bool {
        self.index.entries.is_empty()
    }

    /// Entry `i`'s outline, from the index.
    pub fn outline(&self, i: usize) -> Option<&EntryOutline> {
        self.index.entries.get(i).map(|r| &r.outline)
    }

    /// Every entry's outline, in library order.
    pub fn outlines(&self) -> impl ExactSizeIterator<Item = &EntryOutline> {
        self.index.entries.iter().map(|r| &r.outline)
    }

    /// Where entry `i`'s payload lies in the file: (first byte, length). For diagnostics, and
    /// for tests that damage one entry.
    pub fn payload_range(&self, i: usize) -> Option<(u64, u64)> {
        let r = self.index.entries.get(i)?;
        Some((self.payload_start + r.offset, r.len))
    }

    /// Reads `len` bytes at `offset` of the payload area.
    fn read_payloads(&self, offset: u64, len: u64) -> Result<Vec<u8>, LibraryError> {
        let read_err = |source| LibraryError::Read {
            path: self.path.clone(),
            source,
        };
        // the index tiles the file's payload area, whose length open() checked
        let mut buf = vec![0; len as usize];
        let mut f = self.file.lock().unwrap_or_else(|p| p.into_inner());
        f.seek(SeekFrom::Start(self.payload_start + offset))
            .map_err(read_err)?;
        f.read_exact(&mut buf).map_err(read_err)?;
        Ok(buf)
    }

    /// Entry `i` in full: its payload read, checked against its checksum and decoded. A
    /// damaged payload is [`LibraryError::EntryChecksum`], naming the entry.
    pub fn entry(&self, i: usize) -> Result<Entry, LibraryError> {
        let r = self.index.entries.get(i).ok_or_else(|| LibraryError::NoEntry {
            path: self.path.clone(),
            index: i,
            count: self.len(),
        })?;
        let bytes = self.read_payloads(r.offset, r.len)?;
        decode_entry(&self.path, i, r, &bytes)
    }

    /// Every entry, each verified and decoded (one read of the payload area): fails on the
    /// first damaged entry.
    pub fn entries(&self) -> Result<Vec<Entry>, LibraryError> {
        let total = self.index.entries.last().map_or(0, |r| r.offset + r.len);
        let payloads = self.read_payloads(0, total)?;
        decode_all(&self.index, &payloads, &self.path)
    }

    /// The whole library, every entry verified and decoded.
    pub fn into_library(self) -> Result<Library, LibraryError> {
        let entries = self.entries()?;
        Ok(Library {
            robot_name: self.index.robot_name,
            robot_fingerprint: self.index.robot_fingerprint,
            entries,
            constants: self.index.constants,
            robot: self.index.robot,
        })
    }
}

/// Reads a whole library file, every entry verified and decoded: the first damaged entry
/// fails the read. (A query that needs one entry opens a [`LibraryFile`] instead.)
pub fn read(path: &Path) -> Result<Library, LibraryError> {
    LibraryFile::open(path)?.into_library()
}

/// Writes a library atomically: to a temporary file in the same folder, flushed to disk,
/// then renamed over `path`, so a crash or a full disk never leaves a partial library and
/// never loses the previous one.
pub fn write(path: &Path, lib: &Library) -> Result<(), LibraryError> {
    write_atomic(path, &to_bytes(lib))
}

/// `bytes` to `path` through a temporary file in the same folder, flushed, then renamed.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), LibraryError> {
    let err = |source| LibraryError::Write {
        path: path.display().to_string(),
        source,
    };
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
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(err(e));
    }
    Ok(())
}

/// Reads a whole library and checks that it was baked for the robot with `fingerprint`.
pub fn read_for_robot(
    path: &Path,
    fingerprint: &[u8; 32],
    robot_name: &str,
) -> Result<Library, LibraryError> {
    LibraryFile::open_for_robot(path, fingerprint, robot_name)?.into_library()
}

/// Indexes that pass their checksum but lie about the payloads: built from the private
/// types, which is why these tests live here and not in `tests/`.
pub mod joint;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{CostKind, EntryStatus, OcpProblem, SolveRecord};

    fn entry(name: &str, nodes: usize) -> Entry {
        Entry {
            name: name.into(),
            problem: OcpProblem {
                start: [0.0; 6],
                end: [0.1; 6],
                tf: 1.0,
                cost: CostKind::Effort,
                intervals: nodes.saturating_sub(1),
                time_weight: None,
            },
            problem_hash: [5; 32],
            status: EntryStatus::Solved,
            solve: SolveRecord {
                status: "converged".into(),
                sqp_iterations: 3,
                qp_iterations: 30,
                objective: 1.5,
                max_defect: 1e-9,
                kkt_residual: 1e-8,
            },
            trajectory: Some(Trajectory {
                t: vec![0.5; nodes],
                x: vec![[0.25; 3]; nodes],
                xd: vec![[0.0; 3]; nodes],
                xdd: vec![[0.0; 3]; nodes],
                tau: vec![[1.0; 3]; nodes],
            }),
            intervals: Vec::new(),
            optimality: crate::Optimality::default(),
        }
    }

    fn library() -> Library {
        Library {
            robot_name: "planar3".into(),
            robot_fingerprint: [3; 32],
            entries: vec![entry("a", 3), entry("b", 4), entry("c", 2)],
            constants: None,
            robot: None,
        }
    }

    /// `lib`'s file with its index changed by `edit` (and resealed: a valid index checksum).
    fn tampered(lib: &Library, edit: impl FnOnce(&mut Index)) -> Vec<u8> {
        let good = to_bytes(lib);
        let start = HEADER_LEN + u64::from_le_bytes(good[44..52].try_into().unwrap()) as usize;
        let mut index: Index = decode_section(&good[HEADER_LEN..start]).unwrap();
        edit(&mut index);
        frame(&lib.robot_fingerprint, &encode(&index), &good[start..])
    }

    fn index_error(bytes: &[u8]) -> String {
        match from_bytes(bytes, "t.lib") {
            Err(LibraryError::Decode { message, .. }) => message,
            other => panic!("expected an index decode error, got {other:?}"),
        }
    }

    #[test]
    fn payloads_that_overlap_leave_gaps_or_lie_about_their_length_are_refused() {
        let lib = library();
        let m = index_error(&tampered(&lib, |i| i.entries[1].offset += 1));
        assert!(m.contains("entry 1 `b` claims bytes"), "{m}");
        let m = index_error(&tampered(&lib, |i| i.entries[0].offset = 1));
        assert!(m.contains("entry 0 `a`"), "{m}");
        // one entry longer and the next shorter: the tiling breaks at the next one
        let m = index_error(&tampered(&lib, |i| {
            i.entries[0].len += 1;
            i.entries[1].len -= 1;
        }));
        assert!(m.contains("entry 1"), "{m}");
        // the last entry claims more than the file holds: truncated, nothing allocated
        for claim in [1 << 20, 1 << 40, u64::MAX - 64] {
            let b = tampered(&lib, |i| i.entries[2].len = claim);
            assert!(
                matches!(
                    from_bytes(&b, "t.lib"),
                    Err(LibraryError::Truncated { .. }) | Err(LibraryError::Decode { .. })
                ),
                "claim {claim}"
            );
        }
        // lengths that overflow u64 when added
        let m = index_error(&tampered(&lib, |i| {
            i.entries[0].len = MAX_PAYLOAD as u64;
            i.entries[1].offset = MAX_PAYLOAD as u64;
            i.entries[1].len = MAX_PAYLOAD as u64;
            i.entries[2].offset = u64::MAX;
        }));
        assert!(m.contains("entry 2"), "{m}");
        // a shorter last entry: the file has trailing bytes
        let b = tampered(&lib, |i| i.entries[2].len -= 1);
        assert!(matches!(
            from_bytes(&b, "t.lib"),
            Err(LibraryError::Trailing { extra: 1, .. })
        ));
    }

    #[test]
    fn an_index_that_disagrees_with_the_header_or_its_payload_is_refused() {
        let lib = library();
        let m = index_error(&tampered(&lib, |i| i.robot_fingerprint = [4; 32]));
        assert!(m.contains("header and index disagree"), "{m}");
        let b = tampered(&lib, |i| i.entries[1].outline.has_trajectory = false);
        match from_bytes(&b, "t.lib") {
            Err(LibraryError::EntryDecode {
                index: 1, message, ..
            }) => {
                assert!(message.contains("disagree on the trajectory"), "{message}")
            }
            other => panic!("{other:?}"),
        }
        // a checksum copied from another entry
        let b = tampered(&lib, |i| i.entries[2].checksum = i.entries[0].checksum);
        assert!(matches!(
            from_bytes(&b, "t.lib"),
            Err(LibraryError::EntryChecksum { index: 2, .. })
        ));
    }

    /// A version-2 file (the layout before the optimality records) still loads, its entries
    /// with the default optimality (not checked, no starts), and `reseal` keeps its version.
    #[test]
    fn a_version_2_file_loads_without_the_optimality() {
        let mut lib = library();
        lib.entries[0].optimality = crate::Optimality {
            second_order: crate::SecondOrder::LocalMinimum,
            starts: Vec::new(),
            winner: None,
        };
        let v3 = to_bytes(&lib);
        let head = parse_head(&v3, v3.len() as u64, "x").unwrap();
        let start = HEADER_LEN + head.index_len as usize;
        let index = parse_index(&head, &v3[HEADER_LEN..start], v3.len() as u64, "x").unwrap();
        let v2 = frame_version(2, &lib.robot_fingerprint, &encode_index(index, 2), &v3[start..]);
        assert!(v2.len() < v3.len());
        let back = from_bytes(&v2, "old.lib").unwrap();
        let mut expected = lib.clone();
        expected.entries[0].optimality = crate::Optimality::default();
        assert_eq!(back, expected);
        assert_eq!(file_version(&reseal(&v2)), Some(2));
        assert_eq!(reseal(&v2), v2, "a sound version-2 file reseals to itself");
        // written again, it is the current version
        assert_eq!(file_version(&to_bytes(&back)), Some(FORMAT_VERSION));
    }

    #[test]
    fn an_entry_name_with_control_characters_stays_on_one_line() {
        let mut lib = library();
        lib.entries[1].name = "b\nc\r".into();
        lib.entries[2] = entry("c", 0); // a payload of 7 bytes
        let mut b = to_bytes(&lib);
        let last = b.len() - 1;
        b[last - 10] ^= 1; // inside entry 1
        let e = from_bytes(&b, "t.lib").unwrap_err().to_string();
        assert!(!e.contains('\n') && !e.contains('\r'), "{e}");
        assert!(e.contains(r"entry 1 `b\nc\r` is corrupt"), "{e}");
    }

    #[test]
    fn reseal_makes_a_mutated_file_reach_the_decoders() {
        let lib = library();
        let good = to_bytes(&lib);
        assert_eq!(reseal(&good), good, "a valid file is its own reseal");
        // a payload byte changed: the checksum is fixed, the entry decodes to other values
        let mut b = good.clone();
        let last = b.len() - 1;
        b[last - 3] ^= 0x10;
        assert!(matches!(
            from_bytes(&b, "t"),
            Err(LibraryError::EntryChecksum { .. })
        ));
        let back = from_bytes(&reseal(&b), "t").unwrap();
        assert_ne!(back, lib);
        assert_eq!(back.entries[..2], lib.entries[..2]);
        // cut and extended files: the last entry takes what is there
        assert!(from_bytes(&reseal(&good[..good.len() - 5]), "t").is_err());
        let mut long = good.clone();
        long.push(0);
        assert!(matches!(
            from_bytes(&reseal(&long), "t"),
            Err(LibraryError::EntryDecode { index: 2, .. })
        ));
    }
}
