//! The robot a library carries: the text of the robot file it was baked from (a planar3 TOML,
//! or a chain's TOML overlay and the URDF it names), stored in the library so that the library
//! alone rebuilds the exact model its entries were baked for, from any working directory.
//!
//! The text, not the model, is stored: the robot loaders stay the one definition of how a file
//! becomes a model, and the stored text rebuilds to the library's robot fingerprint, which
//! [`RobotFile::planar3`] and [`RobotFile::chain`] check. A robot file given beside such a
//! library is compared with the carried robot field by field, so that a mismatch names the
//! parameter that differs ([`planar3_difference`], [`chain_difference`]).

use robot::chain::Chain;
use robot::{Planar3, RobotSpec};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The robot file a library was baked from, verbatim.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum RobotFile {
    /// A planar3 robot file (docs/method.md §1 as TOML).
    Planar3 {
        /// The file as the bake named it (for messages only).
        file: String,
        /// Its text.
        toml: String,
    },
    /// A serial chain: the TOML overlay and the URDF it names.
    Chain {
        /// The overlay as the bake named it (for messages only).
        file: String,
        /// The overlay's text.
        overlay: String,
        /// The URDF as the overlay names it, relative to the overlay (for messages only).
        urdf_file: String,
        /// The URDF's text.
        urdf: String,
    },
}

/// Why a library's robot could not be had, or a robot file does not fit the library.
#[derive(Debug, thiserror::Error)]
pub enum RobotFileError {
    /// The robot file could not be read or is not a valid robot file.
    #[error("{0}")]
    Read(String),
    /// The carried robot no longer builds, or builds to another robot than the fingerprint.
    #[error(
        "{library}: the robot it carries (baked from {file}) {problem}; the library is damaged, re-bake it or restore it from a copy"
    )]
    Damaged {
        /// The library file.
        library: String,
        /// The robot file it was baked from.
        file: String,
        /// What is wrong.
        problem: String,
    },
    /// The robot file given is another robot than the one the library carries.
    #[error(
        "robot file {file} differs from the robot {library} was baked for in {difference}; pass the robot file it was baked for ({baked}), or no --robot to use the library's own"
    )]
    Mismatch {
        /// The robot file given.
        file: String,
        /// The library file.
        library: String,
        /// The first parameter that differs: `link 2 mass: 0.6 vs 0.5` (given vs library).
        difference: String,
        /// The robot file the library was baked from.
        baked: String,
    },
    /// The robot file given is another robot than the one an older library (which carries
    /// none) was baked for.
    #[error(
        "robot file {file} is not the robot {library} was baked for (robot `{found}`; the fingerprints differ, and the library, of format version {version}, carries no robot to compare with); pass the robot file it was baked for or re-bake"
    )]
    Foreign {
        /// The robot file given.
        file: String,
        /// The library file.
        library: String,
        /// The robot name the library stores.
        found: String,
        /// The library's format version.
        version: u32,
    },
    /// The library itself could not be read.
    #[error(transparent)]
    Library(#[from] crate::LibraryError),
    /// An older library, no robot file given and none at the default path.
    #[error(
        "{library} carries no robot (format version {version}, from before libraries carried theirs){default}; pass --robot FILE, or attach it once with `ocp-bake upgrade {library} --robot FILE -o {library}`"
    )]
    NoRobot {
        /// The library file.
        library: String,
        /// The library's format version.
        version: u32,
        /// `, and the default robot file X cannot be read (cause)`, or empty.
        default: String,
    },
}

fn read_text(path: &Path) -> Result<String, RobotFileError> {
    robot::config::read_text(path).map_err(|e| {
        RobotFileError::Read(format!(
            "{}: cannot read the file ({e}); check the path",
            path.display()
        ))
    })
}

impl RobotFile {
    /// Reads the planar3 robot file at `path`: its text and the robot it describes.
    pub fn read_planar3(path: &Path) -> Result<(Self, Planar3), RobotFileError> {
        let file = path.display().to_string();
        let toml = read_text(path)?;
        let spec = RobotSpec::from_toml(&toml, &file).map_err(|e| RobotFileError::Read(e.to_string()))?;
        Ok((RobotFile::Planar3 { file, toml }, Planar3::from_spec(&spec)))
    }

    /// Reads the chain overlay at `path` and the URDF it names: their texts and the chain.
    pub fn read_chain(path: &Path) -> Result<(Self, Chain), RobotFileError> {
        let file = path.display().to_string();
        let chain_err = |e: robot::chain::ChainError| RobotFileError::Read(e.to_string().replace('\n', " "));
        let overlay = read_text(path)?;
        let urdf_rel = Chain::urdf_of(&overlay, &file).map_err(chain_err)?;
        let urdf_path = path.parent().unwrap_or(Path::new(".")).join(&urdf_rel);
        let urdf = read_text(&urdf_path)?;
        let chain = Chain::from_texts(&overlay, &file, &urdf, &urdf_path).map_err(chain_err)?;
        let robot = RobotFile::Chain {
            file,
            overlay,
            urdf_file: urdf_rel.display().to_string(),
            urdf,
        };
        Ok((robot, chain))
    }

    /// The robot file the library was baked from, as the bake named it.
    pub fn file(&self) -> &str {
        match self {
            RobotFile::Planar3 { file, .. } | RobotFile::Chain { file, .. } => file,
        }
    }

    /// The planar3 robot this text describes, checked against the library's `fingerprint`
    /// (`library` names the library in errors).
    pub fn planar3(&self, library: &str, fingerprint: &[u8; 32]) -> Result<Planar3, RobotFileError> {
        let damaged = |problem: String| RobotFileError::Damaged {
            library: library.to_string(),
            file: self.file().to_string(),
            problem,
        };
        let RobotFile::Planar3 { file, toml } = self else {
            return Err(damaged("is a serial chain, not a planar3 arm".into()));
        };
        let origin = format!("{library}: the robot baked from {file}");
        let spec =
            RobotSpec::from_toml(toml, &origin).map_err(|e| damaged(format!("does not build ({e})")))?;
        let arm = Planar3::from_spec(&spec);
        if &arm.fingerprint() != fingerprint {
            return Err(damaged("does not match the library's robot fingerprint".into()));
        }
        Ok(arm)
    }

    /// The chain this text describes, checked against the library's `fingerprint`
    /// ([`Chain::fingerprint`]; `library` names the library in errors).
    pub fn chain(&self, library: &str, fingerprint: &[u8; 32]) -> Result<Chain, RobotFileError> {
        let damaged = |problem: String| RobotFileError::Damaged {
            library: library.to_string(),
            file: self.file().to_string(),
            problem,
        };
        let RobotFile::Chain {
            file,
            overlay,
            urdf_file,
            urdf,
        } = self
        else {
            return Err(damaged("is a planar3 arm, not a serial chain".into()));
        };
        let chain = Chain::from_texts(
            overlay,
            &format!("{library}: the robot baked from {file}"),
            urdf,
            Path::new(urdf_file),
        )
        .map_err(|e| damaged(format!("does not build ({})", e.to_string().replace('\n', " "))))?;
        if &chain.fingerprint() != fingerprint {
            return Err(damaged("does not match the library's robot fingerprint".into()));
        }
        Ok(chain)
    }
}

/// `a` and `b` as a message shows them when they differ (bit patterns: -0.0 and NaN count).
fn differs(what: String, a: f64, b: f64) -> Option<String> {
    (a.to_bits() != b.to_bits()).then(|| format!("{what}: {a} vs {b}"))
}

/// The first parameter in which `given` differs from `carried`, as `link 2 mass: 0.6 vs 0.5`
/// (links 1-based, base first; the given value first), or `None` when they are the same robot.
pub fn planar3_difference(given: &Planar3, carried: &Planar3) -> Option<String> {
    if given.name != carried.name {
        return Some(format!(
            "name: `{}` vs `{}`",
            given.name.escape_debug(),
            carried.name.escape_debug()
        ));
    }
    let (g, c) = (given, carried);
    let per_link = [
        ("length", g.length, c.length),
        ("mass", g.mass, c.mass),
        ("com", g.com, c.com),
        ("inertia", g.inertia, c.inertia),
        ("viscous", g.viscous, c.viscous),
        ("coulomb", g.coulomb, c.coulomb),
        ("armature", g.armature, c.armature),
        ("tau_max", g.tau_max, c.tau_max),
    ];
    for i in 0..3 {
        for (key, a, b) in &per_link {
            if let Some(d) = differs(format!("link {} {key}", i + 1), a[i], b[i]) {
                return Some(d);
            }
        }
    }
    [
        ("friction_smoothing", g.friction_smoothing, c.friction_smoothing),
        ("gravity", g.gravity, c.gravity),
        ("workspace q2_min", g.q2_min, c.q2_min),
        ("workspace q2_max", g.q2_max, c.q2_max),
    ]
    .into_iter()
    .find_map(|(key, a, b)| differs(key.to_string(), a, b))
}

/// The first parameter in which chain `given` differs from `carried`, as
/// `joint 2 "panda_joint2" tau_max: 80 vs 87` (joints 1-based, base first; the given value
/// first), or `None` when they are the same robot.
pub fn chain_difference(given: &Chain, carried: &Chain) -> Option<String> {
    let (g, c) = (&given.model, &carried.model);
    for (key, a, b) in [
        ("name", &g.name, &c.name),
        ("base link", &g.base_link, &c.base_link),
        ("tip link", &g.tip_link, &c.tip_link),
    ] {
        if a != b {
            return Some(format!("{key}: `{}` vs `{}`", a.escape_debug(), b.escape_debug()));
        }
    }
    if g.nq() != c.nq() {
        return Some(format!("number of joints: {} vs {}", g.nq(), c.nq()));
    }
    let vectors = |what: &str, a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .enumerate()
            .find_map(|(k, (x, y))| differs(format!("{what}[{k}]"), *x, *y))
    };
    if let Some(d) = vectors("gravity", &g.gravity, &c.gravity) {
        return Some(d);
    }
    for (i, (a, b)) in g.joints.iter().zip(&c.joints).enumerate() {
        let at = format!("joint {} \"{}\"", i + 1, a.name.escape_debug());
        if a.name != b.name {
            return Some(format!(
                "joint {} name: `{}` vs `{}`",
                i + 1,
                a.name.escape_debug(),
                b.name.escape_debug()
            ));
        }
        if a.kind != b.kind || a.parent != b.parent {
            return Some(format!(
                "{at} kind or parent: {} vs {}",
                a.kind.name(),
                b.kind.name()
            ));
        }
        let flat = |t: &robot::spatial::Transform<f64>| -> Vec<f64> {
            t.e.iter().flatten().chain(&t.r).copied().collect()
        };
        let inertia = |j: &robot::chain::Joint| -> Vec<f64> {
            std::iter::once(j.inertia.m)
                .chain(j.inertia.h)
                .chain(j.inertia.i.iter().flatten().copied())
                .collect()
        };
        let groups: [(&str, Vec<f64>, Vec<f64>); 3] = [
            ("axis", a.axis.to_vec(), b.axis.to_vec()),
            ("placement", flat(&a.x_tree), flat(&b.x_tree)),
            ("inertia (m, h, I)", inertia(a), inertia(b)),
        ];
        for (what, x, y) in &groups {
            if let Some(d) = vectors(&format!("{at} {what}"), x, y) {
                return Some(d);
            }
        }
        for (key, x, y) in [
            ("mass", a.inertia.m, b.inertia.m),
            ("q_min", a.q_min, b.q_min),
            ("q_max", a.q_max, b.q_max),
            ("v_max", a.v_max, b.v_max),
            ("tau_max", a.tau_max, b.tau_max),
            ("armature", a.armature, b.armature),
            ("viscous", a.viscous, b.viscous),
            ("coulomb", a.coulomb, b.coulomb),
            ("friction_smoothing", a.friction_smoothing, b.friction_smoothing),
        ] {
            if let Some(d) = differs(format!("{at} {key}"), x, y) {
                return Some(d);
            }
        }
    }
    if g.tip_parent != c.tip_parent {
        return Some("the tip's parent body".into());
    }
    if let Some(d) = vectors("tip placement", &flat_tip(&g.x_tip), &flat_tip(&c.x_tip)) {
        return Some(d);
    }
    for (key, a, b) in [
        ("gains.kp", &given.gains.kp, &carried.gains.kp),
        ("gains.kv", &given.gains.kv, &carried.gains.kv),
    ] {
        if let Some(d) = vectors(key, a, b) {
            return Some(d);
        }
    }
    None
}

fn flat_tip(t: &robot::spatial::Transform<f64>) -> Vec<f64> {
    t.e.iter().flatten().chain(&t.r).copied().collect()
}

/// What a library says of its robot: enough to rebuild it, or to check a robot file against it.
#[derive(Debug, Clone, Copy)]
pub struct RobotOf<'a> {
    /// The library file, as messages name it.
    pub library: &'a str,
    /// Its format version.
    pub version: u32,
    /// The robot name it stores.
    pub name: &'a str,
    /// The robot fingerprint it stores.
    pub fingerprint: &'a [u8; 32],
    /// The robot it carries (`None`: an older format).
    pub carried: Option<&'a RobotFile>,
}

impl RobotOf<'_> {
    fn foreign(&self, path: &Path) -> RobotFileError {
        RobotFileError::Foreign {
            file: path.display().to_string(),
            library: self.library.to_string(),
            found: self.name.escape_debug().to_string(),
            version: self.version,
        }
    }

    fn mismatch(&self, path: &Path, carried: &RobotFile, difference: Option<String>) -> RobotFileError {
        RobotFileError::Mismatch {
            file: path.display().to_string(),
            library: self.library.to_string(),
            difference: difference.unwrap_or_else(|| "a parameter the comparison does not name".into()),
            baked: carried.file().to_string(),
        }
    }

    /// The planar3 robot of the library, with the robot file `given` (--robot) if any, else
    /// for an older library the robot file at `default`. Returns the robot and how messages
    /// name its source (the file given, or the library's own).
    ///
    /// A given file must be the carried robot (a mismatch names the parameter that differs);
    /// beside an older library it must match the fingerprint.
    pub fn planar3(&self, given: Option<&Path>, default: &Path) -> Result<(Planar3, String), RobotFileError> {
        let path = match (given, self.carried) {
            (None, None) if !default.is_file() => {
                return Err(RobotFileError::NoRobot {
                    library: self.library.to_string(),
                    version: self.version,
                    default: format!(
                        ", and there is no default robot file {} in the working directory",
                        default.display()
                    ),
                });
            }
            (None, None) => Some(default),
            _ => given,
        };
        self.resolve(
            path,
            |p| RobotFile::read_planar3(p).map(|(_, arm)| arm),
            Planar3::fingerprint,
            |c| c.planar3(self.library, self.fingerprint),
            planar3_difference,
        )
    }

    /// The chain of a joint-space library, with the robot file `given` (--robot) if any: as
    /// [`RobotOf::planar3`], without a default (an older joint library needs --robot).
    pub fn chain(&self, given: Option<&Path>) -> Result<(Chain, String), RobotFileError> {
        self.resolve(
            given,
            |p| RobotFile::read_chain(p).map(|(_, chain)| chain),
            Chain::fingerprint,
            |c| c.chain(self.library, self.fingerprint),
            chain_difference,
        )
    }

    /// The robot of either kind: the carried one, or the file `given` checked against the
    /// carried robot (`difference` names what differs) or, beside an older library, against
    /// the stored fingerprint.
    fn resolve<R>(
        &self,
        given: Option<&Path>,
        read: impl Fn(&Path) -> Result<R, RobotFileError>,
        fingerprint: fn(&R) -> [u8; 32],
        rebuild: impl Fn(&RobotFile) -> Result<R, RobotFileError>,
        difference: fn(&R, &R) -> Option<String>,
    ) -> Result<(R, String), RobotFileError> {
        let Some(carried) = self.carried else {
            let Some(path) = given else {
                return Err(RobotFileError::NoRobot {
                    library: self.library.to_string(),
                    version: self.version,
                    default: String::new(),
                });
            };
            let robot = read(path)?;
            if &fingerprint(&robot) != self.fingerprint {
                return Err(self.foreign(path));
            }
            return Ok((robot, path.display().to_string()));
        };
        let own = rebuild(carried)?;
        match given {
            None => Ok((
                own,
                format!("carried by the library, baked from {}", carried.file()),
            )),
            Some(path) => {
                let robot = read(path)?;
                if &fingerprint(&robot) != self.fingerprint {
                    return Err(self.mismatch(path, carried, difference(&robot, &own)));
                }
                Ok((robot, path.display().to_string()))
            }
        }
    }
}

/// Reads the joint-space library at `path` and its chain: the one it carries, or the robot file
/// `robot` when given (which must be that chain, [`RobotOf::chain`]). Returns the library, the
/// chain and how messages name the chain's source.
pub fn open_joint(
    path: &Path,
    robot: Option<&Path>,
) -> Result<(crate::JointLibrary, Chain, String), RobotFileError> {
    if let Some(r) = robot.filter(|r| !robot::chain::is_chain_file(r)) {
        return Err(RobotFileError::Read(format!(
            "--robot {}: a joint-space library needs the chain's robot file (a TOML overlay naming a URDF, e.g. robots/panda.toml), not a planar3 file",
            r.display()
        )));
    }
    let lib = crate::format::joint::read(path)?;
    let shown = path.display().to_string();
    let (chain, source) = lib.robot_of(&shown).chain(robot)?;
    Ok((lib, chain, source))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn repo(rel: &str) -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(rel)
    }

    #[test]
    fn a_carried_planar3_rebuilds_and_a_changed_file_is_named_by_its_parameter() {
        let (carried, arm) = RobotFile::read_planar3(&repo("configs/planar3.toml")).unwrap();
        let fp = arm.fingerprint();
        assert_eq!(carried.planar3("x.lib", &fp).unwrap(), arm);
        let of = RobotOf {
            library: "x.lib",
            version: 4,
            name: "planar3",
            fingerprint: &fp,
            carried: Some(&carried),
        };
        let (own, source) = of.planar3(None, Path::new("/nonexistent")).unwrap();
        assert_eq!(own, arm);
        assert!(source.contains("carried by the library"), "{source}");
        let dir = tempfile::tempdir().unwrap();
        let RobotFile::Planar3 { toml, .. } = &carried else {
            unreachable!()
        };
        let other = dir.path().join("x.toml");
        std::fs::write(&other, toml.replace("mass = 1.5", "mass = 1.6")).unwrap();
        let e = of
            .planar3(Some(&other), Path::new("/nonexistent"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("in link 2 mass: 1.6 vs 1.5"), "{e}");
        // a forged text that builds another robot is refused as damage
        let forged = RobotFile::Planar3 {
            file: "f".into(),
            toml: toml.replace("mass = 1.5", "mass = 1.6"),
        };
        let e = forged.planar3("x.lib", &fp).unwrap_err().to_string();
        assert!(
            e.contains("does not match the library's robot fingerprint"),
            "{e}"
        );
    }

    #[test]
    fn an_older_library_needs_a_robot_file_and_says_so() {
        let (_, arm) = RobotFile::read_planar3(&repo("configs/planar3.toml")).unwrap();
        let fp = arm.fingerprint();
        let of = RobotOf {
            library: "old.lib",
            version: 3,
            name: "planar3",
            fingerprint: &fp,
            carried: None,
        };
        let e = of
            .planar3(None, Path::new("/nonexistent/planar3.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("carries no robot (format version 3") && e.contains("ocp-bake upgrade"),
            "{e}"
        );
        let (found, _) = of.planar3(None, &repo("configs/planar3.toml")).unwrap();
        assert_eq!(found, arm);
    }

    #[test]
    fn a_carried_chain_rebuilds_and_a_changed_limit_is_named() {
        let (carried, chain) = RobotFile::read_chain(&repo("robots/panda.toml")).unwrap();
        let fp = chain.fingerprint();
        let own = carried.chain("p.lib", &fp).unwrap();
        assert_eq!(own.model, chain.model);
        assert_eq!(own.gains, chain.gains);
        let mut other = chain.clone();
        other.model.joints[1].tau_max = 80.0;
        assert_eq!(
            chain_difference(&other, &own).as_deref(),
            Some("joint 2 \"panda_joint2\" tau_max: 80 vs 87")
        );
        other = chain.clone();
        other.gains.kv[6] = 41.0;
        assert_eq!(
            chain_difference(&other, &own).as_deref(),
            Some("gains.kv[6]: 41 vs 40")
        );
        assert_eq!(chain_difference(&chain, &own), None);
    }
}
