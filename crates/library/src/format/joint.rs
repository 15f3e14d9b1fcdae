//! The joint-space library file: `MAGIC_JOINT` (8 bytes), the format version (u32 LE), the
//! body's length (u64 LE) and BLAKE3 checksum (32 bytes), then the body, the bincode of the
//! [`JointLibrary`](crate::JointLibrary). A joint-space library is small (tens of entries of 41 nodes x n joints),
//! so it is read whole; a damaged byte anywhere fails the checksum.
//!
//! Version 2 adds, at the end of the body, the robot file the library was baked from (the
//! chain's overlay and URDF, [`RobotFile`](crate::RobotFile)), so that the library alone
//! rebuilds its chain. Version 1, the same body without it, is still read (no robot: `deform`
//! then needs --robot, and `ocp-bake upgrade` attaches one).

use super::{LibraryError, MAX_PAYLOAD, decode_section, encode, write_atomic};
use crate::joint::JointLibrary;
use std::path::Path;

/// The first bytes of a joint-space library file.
pub const MAGIC_JOINT: [u8; 8] = *b"LTEJNT\r\n";
/// The joint-space format version this build writes.
pub const JOINT_FORMAT_VERSION: u32 = 2;
/// The oldest joint-space format version this build reads (version 1: without the robot).
pub const JOINT_OLDEST_READ_VERSION: u32 = 1;

/// A version-1 body: [`JointLibrary`] without the robot.
#[derive(serde::Serialize, serde::Deserialize)]
struct JointLibraryV1 {
    robot_name: String,
    robot_fingerprint: [u8; 32],
    joint_names: Vec<String>,
    entries: Vec<crate::JointEntry>,
}
const HEADER: usize = 8 + 4 + 8 + 32;

/// Is `bytes` the start of a joint-space library (rather than a task-space one)?
pub fn is_joint_library(bytes: &[u8]) -> bool {
    bytes.len() >= 8 && bytes[..8] == MAGIC_JOINT
}

/// Does the file at `path` start like a joint-space library? (An unreadable file answers
/// `false`; the reader that is then chosen reports it.)
pub fn is_joint_library_file(path: &Path) -> bool {
    use std::io::Read;
    let mut head = [0u8; 8];
    super::regular_file(path).is_ok()
        && std::fs::File::open(path)
            .and_then(|mut f| f.read_exact(&mut head))
            .is_ok()
        && is_joint_library(&head)
}

/// The file's bytes.
pub fn to_bytes(lib: &JointLibrary) -> Vec<u8> {
    frame(JOINT_FORMAT_VERSION, &encode(lib))
}

/// The file's bytes in format version 1 (without the robot): for tests that an older library
/// still loads.
pub fn to_bytes_v1(lib: &JointLibrary) -> Vec<u8> {
    frame(
        1,
        &encode(&JointLibraryV1 {
            robot_name: lib.robot_name.clone(),
            robot_fingerprint: lib.robot_fingerprint,
            joint_names: lib.joint_names.clone(),
            entries: lib.entries.clone(),
        }),
    )
}

/// The header (magic, `version`, body length and checksum) and `body`.
fn frame(version: u32, body: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER + body.len());
    out.extend_from_slice(&MAGIC_JOINT);
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(&(body.len() as u64).to_le_bytes());
    out.extend_from_slice(blake3::hash(body).as_bytes());
    out.extend_from_slice(body);
    out
}

/// Repairs the header of a joint-space library after its body was changed: the body's length
/// and checksum are set to what follows the header, so that a decoder sees the body (for
/// fuzzing and for tests that forge a library with a valid checksum). Bytes that do not start
/// with the magic, or are shorter than the header, are returned unchanged.
pub fn reseal(bytes: &[u8]) -> Vec<u8> {
    let mut out = bytes.to_vec();
    if is_joint_library(bytes) && bytes.len() >= HEADER {
        let body = &bytes[HEADER..];
        out[12..20].copy_from_slice(&(body.len() as u64).to_le_bytes());
        out[20..52].copy_from_slice(blake3::hash(body).as_bytes());
    }
    out
}

/// Decodes and verifies a joint-space library; `path` names the file in errors.
pub fn from_bytes(bytes: &[u8], path: &str) -> Result<JointLibrary, LibraryError> {
    let p = || path.to_string();
    if !is_joint_library(bytes) {
        return Err(LibraryError::BadMagic { path: p() });
    }
    if bytes.len() < HEADER {
        return Err(LibraryError::Truncated {
            path: p(),
            expected: HEADER as u64,
            found: bytes.len() as u64,
        });
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version > JOINT_FORMAT_VERSION {
        return Err(LibraryError::NewerVersion {
            path: p(),
            found: version,
            supported: JOINT_FORMAT_VERSION,
        });
    }
    if version < JOINT_OLDEST_READ_VERSION {
        return Err(LibraryError::OldVersion {
            path: p(),
            found: version,
            supported: JOINT_FORMAT_VERSION,
        });
    }
    let len = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
    let have = (bytes.len() - HEADER) as u64;
    if len > MAX_PAYLOAD as u64 || have < len {
        return Err(LibraryError::Truncated {
            path: p(),
            expected: (HEADER as u64).saturating_add(len),
            found: bytes.len() as u64,
        });
    }
    if have > len {
        return Err(LibraryError::Trailing {
            path: p(),
            extra: have - len,
        });
    }
    let body = &bytes[HEADER..];
    if blake3::hash(body).as_bytes() != &bytes[20..52] {
        return Err(LibraryError::Checksum { path: p() });
    }
    let decode_err = |e: bincode::error::DecodeError| LibraryError::Decode {
        path: p(),
        message: e.to_string(),
    };
    let lib: JointLibrary = if version == 1 {
        let v1: JointLibraryV1 = decode_section(body).map_err(decode_err)?;
        JointLibrary {
            robot_name: v1.robot_name,
            robot_fingerprint: v1.robot_fingerprint,
            joint_names: v1.joint_names,
            entries: v1.entries,
            robot: None,
        }
    } else {
        decode_section(body).map_err(decode_err)?
    };
    if let Some((i, e)) = lib.entries.iter().enumerate().find(|(_, e)| {
        e.trajectory
            .as_ref()
            .is_some_and(|t| t.dof != lib.joint_names.len() || !t.is_well_formed())
    }) {
        return Err(LibraryError::EntryDecode {
            path: p(),
            index: i,
            name: e.name.escape_debug().to_string(),
            message: format!(
                "its trajectory is not {} joints of consistent, finite, time-ordered nodes",
                lib.joint_names.len()
            ),
        });
    }
    Ok(lib)
}

/// Reads a joint-space library file.
pub fn read(path: &Path) -> Result<JointLibrary, LibraryError> {
    let read_err = |source| LibraryError::Read {
        path: path.display().to_string(),
        source,
    };
    super::regular_file(path).map_err(read_err)?;
    // The header first: its length field and the file's size must agree before the body is
    // read, so a huge file behind these magic bytes is refused without reading it.
    use std::io::Read;
    let mut file = std::fs::File::open(path).map_err(read_err)?;
    let size = file.metadata().map_err(read_err)?.len();
    let mut head = [0u8; HEADER];
    let got = read_up_to(&mut file, &mut head).map_err(read_err)?;
    if got < HEADER {
        return from_bytes(&head[..got], &path.display().to_string());
    }
    let len = u64::from_le_bytes(head[12..20].try_into().expect("8 bytes"));
    if is_joint_library(&head) && (len > MAX_PAYLOAD as u64 || size != (HEADER as u64).saturating_add(len)) {
        // what from_bytes would say of the whole file, from its size alone
        let p = path.display().to_string();
        let expected = (HEADER as u64).saturating_add(len);
        return Err(if size < expected || len > MAX_PAYLOAD as u64 {
            LibraryError::Truncated {
                path: p,
                expected,
                found: size,
            }
        } else {
            LibraryError::Trailing {
                path: p,
                extra: size - expected,
            }
        });
    }
    let mut bytes = Vec::with_capacity(size.min(HEADER as u64 + MAX_PAYLOAD as u64) as usize);
    bytes.extend_from_slice(&head);
    // at most the declared body (and one byte more, so that growth since stat() is seen)
    file.take(len.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(read_err)?;
    from_bytes(&bytes, &path.display().to_string())
}

/// Reads until `buf` is full or the file ends; the number of bytes read.
fn read_up_to(file: &mut std::fs::File, buf: &mut [u8]) -> std::io::Result<usize> {
    use std::io::Read;
    let mut got = 0;
    while got < buf.len() {
        match file.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(k) => got += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

/// Reads a joint-space library and checks that it was baked for the robot with `fingerprint`.
pub fn read_for_robot(
    path: &Path,
    fingerprint: &[u8; 32],
    robot_name: &str,
) -> Result<JointLibrary, LibraryError> {
    let lib = read(path)?;
    if &lib.robot_fingerprint != fingerprint {
        return Err(LibraryError::ForeignRobot {
            path: path.display().to_string(),
            found: lib.robot_name,
            expected: robot_name.to_string(),
        });
    }
    Ok(lib)
}

/// Writes a joint-space library atomically (temporary file in the same folder, flushed,
/// renamed), so a crash never leaves a partial file nor loses the previous one.
pub fn write(path: &Path, lib: &JointLibrary) -> Result<(), LibraryError> {
    write_atomic(path, &to_bytes(lib))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::joint::JointEntry;
    use crate::{CostKind, EntryStatus, SolveRecord};
    use collocation::{JointProblem, JointState, JointTrajectory};

    fn library() -> JointLibrary {
        let traj = JointTrajectory {
            dof: 2,
            t: vec![0.0, 0.5, 1.0],
            q: vec![0.0, 0.1, 0.2, 0.3, 0.4, 0.5],
            qd: vec![0.0; 6],
            qdd: vec![1.0; 6],
            tau: vec![2.0; 6],
        };
        JointLibrary {
            robot_name: "two".into(),
            robot_fingerprint: [7; 32],
            joint_names: vec!["a".into(), "b".into()],
            entries: vec![JointEntry {
                name: "e0".into(),
                problem: JointProblem {
                    start: JointState::at_rest(vec![0.0, 0.1]),
                    end: JointState::at_rest(vec![0.4, 0.5]),
                    tf: 1.0,
                    cost: CostKind::EffortAboveGravity,
                    intervals: 2,
                },
                problem_hash: [3; 32],
                status: EntryStatus::Solved,
                solve: SolveRecord {
                    status: "converged".into(),
                    sqp_iterations: 4,
                    qp_iterations: 40,
                    objective: 1.25,
                    max_defect: 1e-10,
                    kkt_residual: 1e-9,
                },
                trajectory: Some(traj),
            }],
            robot: None,
        }
    }

    #[test]
    fn round_trip_and_every_damaged_byte_is_refused() {
        let lib = library();
        let bytes = to_bytes(&lib);
        assert_eq!(from_bytes(&bytes, "x").unwrap(), lib);
        for i in 0..bytes.len() {
            let mut b = bytes.clone();
            b[i] ^= 0x10;
            assert!(from_bytes(&b, "x").is_err(), "byte {i} flipped and still read");
        }
        assert!(matches!(
            from_bytes(&bytes[..bytes.len() - 1], "x"),
            Err(LibraryError::Truncated { .. })
        ));
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(matches!(
            from_bytes(&longer, "x"),
            Err(LibraryError::Trailing { .. })
        ));
    }

    /// A version-1 file (before libraries carried their robot) still loads, without a robot;
    /// written again it is the current version, with the robot it was given.
    #[test]
    fn a_version_1_file_loads_without_the_robot() {
        let lib = library();
        let v1 = to_bytes_v1(&lib);
        assert_eq!(u32::from_le_bytes(v1[8..12].try_into().unwrap()), 1);
        assert_eq!(from_bytes(&v1, "old.lib").unwrap(), lib);
        assert_eq!(lib.robot_of("old.lib").version, 1);
        let mut with = lib.clone();
        with.robot = Some(crate::RobotFile::Chain {
            file: "robots/two.toml".into(),
            overlay: "name = \"two\"".into(),
            urdf_file: "two.urdf".into(),
            urdf: "<robot name=\"two\"/>".into(),
        });
        let now = to_bytes(&with);
        assert_eq!(
            u32::from_le_bytes(now[8..12].try_into().unwrap()),
            JOINT_FORMAT_VERSION
        );
        assert_eq!(from_bytes(&now, "new.lib").unwrap(), with);
    }

    #[test]
    fn an_inconsistent_trajectory_is_refused() {
        let mut lib = library();
        lib.entries[0].trajectory.as_mut().unwrap().q.pop();
        let err = from_bytes(&to_bytes(&lib), "x").unwrap_err();
        assert!(err.to_string().contains("entry 0 `e0`"), "{err}");
    }

    #[test]
    fn write_is_atomic_and_read_for_robot_checks_the_fingerprint() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("j.lib");
        write(&path, &library()).unwrap();
        assert!(is_joint_library_file(&path));
        assert_eq!(read_for_robot(&path, &[7; 32], "two").unwrap(), library());
        assert!(matches!(
            read_for_robot(&path, &[8; 32], "two"),
            Err(LibraryError::ForeignRobot { .. })
        ));
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            1,
            "no temporary file left"
        );
    }
}
