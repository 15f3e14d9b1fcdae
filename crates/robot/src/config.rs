//! The robot description file (`configs/planar3.toml`) and its validation.

use serde::Deserialize;
use std::path::Path;

/// One link of the planar chain, as written in the robot file (docs/method.md §1).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkSpec {
    /// Length l (m), joint to next joint.
    pub length: f64,
    /// Mass m (kg).
    pub mass: f64,
    /// Distance of the centre of mass from the link's joint (m).
    pub com: f64,
    /// Inertia about the centre of mass (kg m^2).
    pub inertia: f64,
    /// Viscous friction b (N m s/rad).
    pub viscous: f64,
    /// Coulomb friction k_c (N m).
    pub coulomb: f64,
    /// Reflected rotor inertia added to M's diagonal (N m s^2/rad).
    pub armature: f64,
    /// Torque limit tau_max (N m).
    pub tau_max: f64,
}

/// The workspace limits on the elbow joints (docs/method.md §1: q2 only; q1 and q3 unlimited).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkspaceSpec {
    /// Lower limit of q2 (rad); must lie in (0, pi) to stay on the elbow branch.
    pub q2_min: f64,
    /// Upper limit of q2 (rad).
    pub q2_max: f64,
}

/// A planar three-link robot as written in its TOML file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Name that identifies the robot (stored in libraries).
    pub name: String,
    /// Gravity g (m/s^2), acting along -y.
    pub gravity: f64,
    /// Velocity scale v_s of the smooth Coulomb term k_c tanh(qdot / v_s) (rad/s).
    pub friction_smoothing: f64,
    /// The links, base first; exactly three.
    pub link: Vec<LinkSpec>,
    /// Joint limits that define the workspace.
    pub workspace: WorkspaceSpec,
}

/// A robot file that could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{path}: cannot read the file ({source}); check the path")]
    Io {
        /// File path.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// The TOML did not parse or did not match the schema (unknown key, wrong type).
    #[error("{path}: {message}")]
    Parse {
        /// File path.
        path: String,
        /// What toml said, flattened to one line.
        message: String,
    },
    /// A value parsed but is not physical.
    #[error("{path}: key `{key}` = {value}: {problem}")]
    Invalid {
        /// File path.
        path: String,
        /// Dotted key.
        key: String,
        /// The offending value.
        value: f64,
        /// What is wrong and what is expected.
        problem: String,
    },
}

/// Refuses a path that exists but is neither a regular file nor a folder (a FIFO, a device, a
/// socket), without opening it: opening a FIFO blocks until a writer comes, and a device such
/// as `/dev/zero` never ends. Symlinks are followed. A missing path or a folder passes: the
/// reader that opens it then names the problem.
pub fn regular_file(path: &Path) -> std::io::Result<()> {
    let Ok(meta) = std::fs::metadata(path) else {
        return Ok(());
    };
    let kind = meta.file_type();
    if kind.is_file() || kind.is_dir() {
        return Ok(());
    }
    #[cfg(unix)]
    let what = {
        use std::os::unix::fs::FileTypeExt;
        if kind.is_fifo() {
            "a FIFO (named pipe)"
        } else if kind.is_char_device() {
            "a character device"
        } else if kind.is_block_device() {
            "a block device"
        } else if kind.is_socket() {
            "a socket"
        } else {
            "a special file"
        }
    };
    #[cfg(not(unix))]
    let what = "a special file";
    Err(std::io::Error::new(
        std::io::ErrorKind::InvalidInput,
        format!("is {what}, not a regular file"),
    ))
}

/// The text of the file at `path`, refusing a FIFO or a device first ([`regular_file`]).
pub fn read_text(path: &Path) -> std::io::Result<String> {
    regular_file(path)?;
    std::fs::read_to_string(path)
}

impl RobotSpec {
    /// Reads and validates a robot file.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let text = read_text(path).map_err(|source| ConfigError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml(&text, &path.display().to_string())
    }

    /// Parses and validates robot TOML; `origin` names the source in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let spec: RobotSpec = toml::from_str(text).map_err(|e| ConfigError::Parse {
            path: origin.to_string(),
            message: one_line(&e, text),
        })?;
        spec.validate(origin)?;
        Ok(spec)
    }

    /// Checks every field: finite, positive where physical, ordered limits.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let bad = |key: String, value: f64, problem: &str| ConfigError::Invalid {
            path: origin.to_string(),
            key,
            value,
            problem: problem.to_string(),
        };
        if self.link.len() != 3 {
            return Err(bad(
                "link".into(),
                self.link.len() as f64,
                "this robot model is a planar 3R arm: give exactly three [[link]] tables",
            ));
        }
        let positive = [
            ("gravity", self.gravity),
            ("friction_smoothing", self.friction_smoothing),
        ];
        for (k, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(k.into(), v, "must be a finite number > 0"));
            }
        }
        for (i, l) in self.link.iter().enumerate() {
            let fields = [
                ("length", l.length, true),
                ("mass", l.mass, true),
                ("com", l.com, false),
                ("inertia", l.inertia, false),
                ("viscous", l.viscous, false),
                ("coulomb", l.coulomb, false),
                ("armature", l.armature, false),
                ("tau_max", l.tau_max, true),
            ];
            for (k, v, strict) in fields {
                let ok = v.is_finite() && if strict { v > 0.0 } else { v >= 0.0 };
                if !ok {
                    let want = if strict {
                        "must be a finite number > 0"
                    } else {
                        "must be a finite number >= 0"
                    };
                    return Err(bad(format!("link[{i}].{k}"), v, want));
                }
            }
            if l.com > l.length {
                return Err(bad(
                    format!("link[{i}].com"),
                    l.com,
                    "the centre of mass must lie on the link (0 <= com <= length)",
                ));
            }
        }
        let w = &self.workspace;
        let pi = std::f64::consts::PI;
        if !(w.q2_min.is_finite() && w.q2_min > 0.0 && w.q2_min < pi) {
            return Err(bad(
                "workspace.q2_min".into(),
                w.q2_min,
                "must lie in (0, pi), the elbow branch",
            ));
        }
        if !(w.q2_max.is_finite() && w.q2_max > w.q2_min && w.q2_max < pi) {
            return Err(bad(
                "workspace.q2_max".into(),
                w.q2_max,
                "must lie in (q2_min, pi), the elbow branch",
            ));
        }
        Ok(())
    }
}

/// Flattens a toml error (which spans several lines with a source excerpt) to one line,
/// quoting the source line when the message does not name the key (a wrong type, a duplicate).
pub(crate) fn one_line(e: &toml::de::Error, text: &str) -> String {
    let msg = e.message().trim().replace('\n', " ");
    match e.span() {
        Some(span) => {
            let at = span.start.min(text.len());
            let line = text[..at].matches('\n').count() + 1;
            let begin = text[..at].rfind('\n').map_or(0, |i| i + 1);
            let end = text[at..].find('\n').map_or(text.len(), |i| at + i);
            let src = text[begin..end].trim();
            if msg.starts_with("unknown field") || src.is_empty() {
                format!("line {line}: {msg}")
            } else {
                let short: String = src.chars().take(60).collect();
                let more = if short.len() < src.len() { "..." } else { "" };
                format!("line {line}: {msg} (in `{short}{more}`)")
            }
        }
        None => msg,
    }
}
