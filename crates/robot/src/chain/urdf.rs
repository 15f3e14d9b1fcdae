//! The robot file: a TOML overlay naming a URDF, its base and tip links, the joints to lock,
//! and what URDF lacks (armature, smooth Coulomb friction, gravity, tracking gains) or gets
//! wrong (limits). The URDF is parsed by `urdf-rs`; visual and collision geometry are ignored.

use super::{Joint, JointKind, Model};
use crate::spatial::{Inertia, Motion, Transform, V3};
use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::Deserialize;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// A robot file that could not be used: one line naming the file, the element and the problem.
#[derive(Debug, thiserror::Error)]
pub enum ChainError {
    /// A file could not be read.
    #[error("{path}: cannot read the file ({source}); check the path")]
    Io {
        /// File path.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// The TOML overlay did not parse or has an unknown key or a wrong type.
    #[error("{path}: {message}")]
    Toml {
        /// File path.
        path: String,
        /// What toml said, on one line.
        message: String,
    },
    /// The URDF did not parse.
    #[error("{path}: not a readable URDF: {message}")]
    Urdf {
        /// File path.
        path: String,
        /// What the parser said, on one line.
        message: String,
    },
    /// A structural or numeric problem in the URDF or the overlay.
    #[error("{path}: {element}: {problem}")]
    Invalid {
        /// File path (the URDF or the overlay).
        path: String,
        /// The element: `link "panda_hand"`, `joint "panda_joint1"`, `key tip`, ...
        element: String,
        /// What is wrong and how to fix it.
        problem: String,
    },
}

/// Per-joint overrides in the overlay (`[joint.NAME]`).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct JointOverlay {
    armature: Option<f64>,
    viscous: Option<f64>,
    coulomb: Option<f64>,
    q_min: Option<f64>,
    q_max: Option<f64>,
    v_max: Option<f64>,
    tau_max: Option<f64>,
    friction_smoothing: Option<f64>,
}

/// The computed-torque tracking gains of docs/method.md §2, one per joint.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackingGains {
    /// Position gains kp.
    pub kp: Vec<f64>,
    /// Velocity gains kv.
    pub kv: Vec<f64>,
}

/// The overlay as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Overlay {
    name: String,
    urdf: PathBuf,
    base: String,
    tip: String,
    gravity: [f64; 3],
    friction_smoothing: f64,
    #[serde(default)]
    locked: BTreeMap<String, f64>,
    #[serde(default)]
    joint: BTreeMap<String, JointOverlay>,
    gains: TrackingGains,
}

/// A serial arm as the joint-space pipelines see it: the chain's constants ([`Model`]), its
/// tracking gains and where it was read from (a robot file: TOML overlay + URDF).
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    /// The chain's constants.
    pub model: Model,
    /// Tracking gains, one per joint of the model.
    pub gains: TrackingGains,
    /// The URDF the overlay names, resolved against the overlay's folder.
    pub urdf_path: PathBuf,
}

/// A rigid placement: rotation (child axes in parent coordinates) and translation.
#[derive(Debug, Clone, Copy)]
struct Placement {
    rot: Matrix3<f64>,
    pos: Vector3<f64>,
}

impl Placement {
    fn identity() -> Self {
        Placement {
            rot: Matrix3::identity(),
            pos: Vector3::zeros(),
        }
    }
    /// URDF's origin: `R = Rz(yaw) Ry(pitch) Rx(roll)`.
    fn from_pose(p: &urdf_rs::Pose) -> Self {
        let [r, pi, y] = p.rpy.0;
        Placement {
            rot: *Rotation3::from_euler_angles(r, pi, y).matrix(),
            pos: Vector3::from(p.xyz.0),
        }
    }
    fn then(&self, o: &Placement) -> Placement {
        Placement {
            rot: self.rot * o.rot,
            pos: self.pos + self.rot * o.pos,
        }
    }
    /// Featherstone's `X = (E, r)` from the parent frame to this one: `E = R^T`, `r = p`.
    fn to_transform(self) -> Transform<f64> {
        let e = self.rot.transpose();
        Transform {
            e: std::array::from_fn(|i| std::array::from_fn(|j| e[(i, j)])),
            r: [self.pos[0], self.pos[1], self.pos[2]],
        }
    }
}

fn v3(v: &Vector3<f64>) -> V3<f64> {
    [v[0], v[1], v[2]]
}

/// A link's inertia expressed about its body frame, the link sitting at `at` in the body.
fn link_inertia(link: &urdf_rs::Link, at: &Placement, path: &str) -> Result<Inertia<f64>, ChainError> {
    let bad = |problem: String| ChainError::Invalid {
        path: path.to_string(),
        element: format!("link \"{}\" <inertial>", link.name),
        problem,
    };
    let inl = &link.inertial;
    let m = inl.mass.value;
    if !(m.is_finite() && m >= 0.0) {
        return Err(bad(format!("mass {m} must be a finite number >= 0")));
    }
    let t = &inl.inertia;
    let ic = Matrix3::new(t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz);
    if ic.iter().any(|v| !v.is_finite()) {
        return Err(bad("the inertia tensor has a non-finite entry".into()));
    }
    let eig = ic.symmetric_eigenvalues();
    let scale = ic.abs().max().max(f64::MIN_POSITIVE);
    if eig.min() < -1e-12 * scale {
        return Err(bad(format!(
            "the inertia tensor is not positive semidefinite (smallest eigenvalue {:.3e}); check ixx..izz",
            eig.min()
        )));
    }
    let frame = at.then(&Placement::from_pose(&inl.origin));
    let c = frame.pos;
    let ic_body = frame.rot * ic * frame.rot.transpose();
    // Ibar = I_c + m [c]x [c]x^T = I_c + m ((c . c) I - c c^T)  (RBDA (2.63))
    let ibar = ic_body + (Matrix3::identity() * c.dot(&c) - c * c.transpose()) * m;
    Ok(Inertia {
        m,
        h: v3(&(c * m)),
        i: std::array::from_fn(|r| std::array::from_fn(|s| ibar[(r, s)])),
    })
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

impl Chain {
    /// Number of joints n.
    pub fn dof(&self) -> usize {
        self.model.nq()
    }

    /// The joints' names, base first.
    pub fn joint_names(&self) -> Vec<String> {
        self.model.joint_names().map(str::to_string).collect()
    }

    /// Reads the overlay at `path`, the URDF it names, and builds the chain.
    pub fn from_file(path: &Path) -> Result<Self, ChainError> {
        let origin = path.display().to_string();
        let text = crate::config::read_text(path).map_err(|source| ChainError::Io {
            path: origin.clone(),
            source,
        })?;
        let urdf_path = path
            .parent()
            .unwrap_or(Path::new("."))
            .join(Self::urdf_of(&text, &origin)?);
        let xml = crate::config::read_text(&urdf_path).map_err(|source| ChainError::Io {
            path: urdf_path.display().to_string(),
            source,
        })?;
        Self::from_texts(&text, &origin, &xml, &urdf_path)
    }

    /// The URDF path an overlay's text names (relative to the overlay's folder); `origin`
    /// names the overlay in errors.
    pub fn urdf_of(overlay: &str, origin: &str) -> Result<PathBuf, ChainError> {
        let overlay: Overlay = toml::from_str(overlay).map_err(|e| ChainError::Toml {
            path: origin.to_string(),
            message: crate::config::one_line(&e, overlay),
        })?;
        Ok(overlay.urdf)
    }

    /// Builds the chain from the overlay's text and the URDF's text (what [`Chain::from_file`]
    /// reads; a library carries both, so that it rebuilds its robot anywhere). `origin` names
    /// the overlay in errors, `urdf_path` is the URDF's path as the chain records it.
    pub fn from_texts(text: &str, origin: &str, xml: &str, urdf_path: &Path) -> Result<Self, ChainError> {
        let origin = origin.to_string();
        let overlay: Overlay = toml::from_str(text).map_err(|e| ChainError::Toml {
            path: origin.clone(),
            message: crate::config::one_line(&e, text),
        })?;
        let urdf_path = urdf_path.to_path_buf();
        let upath = urdf_path.display().to_string();
        let robot = urdf_rs::read_from_string(xml).map_err(|e| ChainError::Urdf {
            path: upath.clone(),
            message: one_line(&e.to_string()),
        })?;
        let model = build(&robot, &overlay, &origin, &upath)?;
        let n = model.nq();
        let g = &overlay.gains;
        for (key, v) in [("gains.kp", &g.kp), ("gains.kv", &g.kv)] {
            if v.len() != n {
                return Err(invalid(
                    &origin,
                    &format!("key {key}"),
                    format!("has {} values, the chain {n} joints; give one per joint", v.len()),
                ));
            }
            if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
                return Err(invalid(
                    &origin,
                    &format!("key {key}"),
                    format!("value {x} must be a finite number > 0"),
                ));
            }
        }
        Ok(Chain {
            model,
            gains: overlay.gains,
            urdf_path,
        })
    }
}

fn invalid(path: &str, element: &str, problem: String) -> ChainError {
    ChainError::Invalid {
        path: path.to_string(),
        element: element.to_string(),
        problem,
    }
}

/// Builds the model: walks the URDF tree from the base, one body per moving joint on the
/// base-tip path, every fixed or locked joint merged into its parent body.
fn build(robot: &urdf_rs::Robot, ov: &Overlay, opath: &str, upath: &str) -> Result<Model, ChainError> {
    let links: HashMap<&str, &urdf_rs::Link> = robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    let mut parent_joint: HashMap<&str, usize> = HashMap::new();
    for (k, j) in robot.joints.iter().enumerate() {
        for (role, l) in [("parent", &j.parent.link), ("child", &j.child.link)] {
            if !links.contains_key(l.as_str()) {
                return Err(invalid(
                    upath,
                    &format!("joint \"{}\"", j.name),
                    format!("its {role} link \"{l}\" is not defined; add the <link> or fix the name"),
                ));
            }
        }
        if parent_joint.insert(j.child.link.as_str(), k).is_some() {
            return Err(invalid(
                upath,
                &format!("link \"{}\"", j.child.link),
                "is the child of two joints: a closed loop, which a serial chain cannot have".into(),
            ));
        }
    }
    for (key, name) in [("base", &ov.base), ("tip", &ov.tip)] {
        if !links.contains_key(name.as_str()) {
            return Err(invalid(
                opath,
                &format!("key {key}"),
                format!("link \"{name}\" is not in {upath}; name one of its <link> elements"),
            ));
        }
    }
    // The path from the tip up to the base (a cycle would walk forever: bound it).
    let mut path_joints = Vec::new();
    let mut at = ov.tip.as_str();
    while at != ov.base {
        let Some(&k) = parent_joint.get(at) else {
            return Err(invalid(
                opath,
                "key tip",
                format!(
                    "link \"{}\" is not below the base \"{}\" in the URDF tree; pick a tip that the base carries",
                    ov.tip, ov.base
                ),
            ));
        };
        path_joints.push(k);
        if path_joints.len() > robot.joints.len() {
            return Err(invalid(
                upath,
                &format!("link \"{at}\""),
                "the joints form a cycle (a closed loop), which a serial chain cannot have".into(),
            ));
        }
        at = robot.joints[k].parent.link.as_str();
    }
    path_joints.reverse();
    for name in ov.locked.keys().chain(ov.joint.keys()) {
        if !robot.joints.iter().any(|j| &j.name == name) {
            return Err(invalid(
                opath,
                &format!("joint \"{name}\""),
                format!("no such joint in {upath}; use a <joint> name"),
            ));
        }
    }
    let mut children: HashMap<&str, Vec<usize>> = HashMap::new();
    for (k, j) in robot.joints.iter().enumerate() {
        children.entry(j.parent.link.as_str()).or_default().push(k);
    }
    let on_path: std::collections::HashSet<usize> = path_joints.iter().copied().collect();

    let mut joints: Vec<Joint> = Vec::new();
    let mut tip_parent = None;
    let mut x_tip = Transform::identity();
    // Depth-first from the base: (link, body it belongs to, link placement in that body).
    let mut stack = vec![(ov.base.as_str(), None::<usize>, Placement::identity())];
    while let Some((lname, body, at)) = stack.pop() {
        let link = links[lname];
        if let Some(b) = body {
            let inl = link_inertia(link, &at, upath)?;
            joints[b].inertia = joints[b].inertia.add(&inl);
        }
        if lname == ov.tip {
            tip_parent = body;
            x_tip = at.to_transform();
        }
        for &k in children.get(lname).map(Vec::as_slice).unwrap_or(&[]) {
            let j = &robot.joints[k];
            let el = format!("joint \"{}\"", j.name);
            let origin = at.then(&Placement::from_pose(&j.origin));
            let kind = match j.joint_type {
                urdf_rs::JointType::Fixed => None,
                urdf_rs::JointType::Revolute => Some(JointKind::Revolute),
                urdf_rs::JointType::Continuous => Some(JointKind::Continuous),
                urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic),
                ref other => {
                    if ov.locked.contains_key(&j.name) {
                        return Err(invalid(
                            upath,
                            &el,
                            format!(
                                "a {other:?} joint cannot be locked at one value; only revolute, continuous and prismatic joints can"
                            ),
                        ));
                    }
                    return Err(invalid(
                        upath,
                        &el,
                        format!(
                            "type {other:?} is not supported: a serial chain takes revolute, continuous, prismatic and fixed joints"
                        ),
                    ));
                }
            };
            let axis = Vector3::from(j.axis.xyz.0);
            let unit = |el: &str| {
                let norm = axis.norm();
                if !(norm.is_finite() && norm > 0.0) {
                    return Err(invalid(
                        upath,
                        el,
                        "<axis xyz> is zero or not finite; give the joint's direction".into(),
                    ));
                }
                Ok(axis / norm)
            };
            let Some(kind) = kind else {
                stack.push((j.child.link.as_str(), body, origin));
                continue;
            };
            if let Some(&value) = ov.locked.get(&j.name) {
                let a = unit(&el)?;
                let (lo, hi) = if kind == JointKind::Continuous {
                    (f64::NEG_INFINITY, f64::INFINITY)
                } else {
                    (j.limit.lower, j.limit.upper)
                };
                if !(value.is_finite() && value >= lo && value <= hi) {
                    return Err(invalid(
                        opath,
                        &format!("key locked.{}", j.name),
                        format!("value {value} is outside the joint's limits [{lo}, {hi}]"),
                    ));
                }
                let motion = match kind {
                    JointKind::Prismatic => Placement {
                        rot: Matrix3::identity(),
                        pos: a * value,
                    },
                    _ => Placement {
                        rot: *Rotation3::new(a * value).matrix(),
                        pos: Vector3::zeros(),
                    },
                };
                stack.push((j.child.link.as_str(), body, origin.then(&motion)));
                continue;
            }
            if !on_path.contains(&k) {
                return Err(invalid(
                    upath,
                    &el,
                    format!(
                        "a moving joint that branches off the path from \"{}\" to \"{}\"; lock it in the overlay's [locked] table",
                        ov.base, ov.tip
                    ),
                ));
            }
            if j.mimic.is_some() {
                return Err(invalid(
                    upath,
                    &el,
                    "a mimic joint on the chain is not supported; lock it in the overlay's [locked] table"
                        .into(),
                ));
            }
            let a = unit(&el)?;
            let axis = v3(&a);
            let s = match kind {
                JointKind::Prismatic => Motion {
                    ang: [0.0; 3],
                    lin: axis,
                },
                _ => Motion {
                    ang: axis,
                    lin: [0.0; 3],
                },
            };
            let given = |v: f64| if v > 0.0 { v } else { f64::INFINITY };
            let (q_min, q_max) = match kind {
                JointKind::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
                _ => (j.limit.lower, j.limit.upper),
            };
            let dynamics = j.dynamics.clone().unwrap_or_default();
            let o = ov.joint.get(&j.name).cloned().unwrap_or_default();
            let jt = Joint {
                name: j.name.clone(),
                kind,
                axis,
                parent: body,
                x_tree: origin.to_transform(),
                inertia: Inertia::zero(),
                s,
                q_min: o.q_min.unwrap_or(q_min),
                q_max: o.q_max.unwrap_or(q_max),
                v_max: o.v_max.unwrap_or(given(j.limit.velocity)),
                tau_max: o.tau_max.unwrap_or(given(j.limit.effort)),
                armature: o.armature.unwrap_or(0.0),
                viscous: o.viscous.unwrap_or(dynamics.damping),
                coulomb: o.coulomb.unwrap_or(dynamics.friction),
                friction_smoothing: o.friction_smoothing.unwrap_or(ov.friction_smoothing),
            };
            check_joint(&jt, opath)?;
            joints.push(jt);
            stack.push((
                j.child.link.as_str(),
                Some(joints.len() - 1),
                Placement::identity(),
            ));
        }
    }
    let g = ov.gravity;
    if g.iter().any(|v| !v.is_finite()) {
        return Err(invalid(
            opath,
            "key gravity",
            format!("{g:?} must be three finite numbers (m/s^2, base frame)"),
        ));
    }
    if !(ov.friction_smoothing.is_finite() && ov.friction_smoothing > 0.0) {
        return Err(invalid(
            opath,
            "key friction_smoothing",
            format!("{} must be a finite number > 0 (rad/s)", ov.friction_smoothing),
        ));
    }
    let model = Model {
        name: ov.name.clone(),
        joints,
        gravity: g,
        tip_parent,
        x_tip,
        base_link: ov.base.clone(),
        tip_link: ov.tip.clone(),
    };
    if model.nq() == 0 {
        return Err(invalid(
            opath,
            "key tip",
            format!(
                "no moving joint between \"{}\" and \"{}\"; pick a tip further out",
                ov.base, ov.tip
            ),
        ));
    }
    check_mass_matrix(&model, upath)?;
    Ok(model)
}

fn check_joint(j: &Joint, opath: &str) -> Result<(), ChainError> {
    let el = format!("joint \"{}\"", j.name);
    let bad = |what: &str, v: f64, want: &str| Err(invalid(opath, &el, format!("{what} = {v} {want}")));
    if j.q_min.is_nan() || j.q_max.is_nan() || j.q_min > j.q_max {
        return Err(invalid(
            opath,
            &el,
            format!(
                "position limits [{}, {}] are not an interval; give q_min <= q_max",
                j.q_min, j.q_max
            ),
        ));
    }
    for (what, v) in [("v_max", j.v_max), ("tau_max", j.tau_max)] {
        if v.is_nan() || v <= 0.0 {
            return bad(what, v, "must be > 0 (infinite for no limit)");
        }
    }
    if !(j.friction_smoothing.is_finite() && j.friction_smoothing > 0.0) {
        return bad(
            "friction_smoothing",
            j.friction_smoothing,
            "must be a finite number > 0 (rad/s or m/s)",
        );
    }
    for (what, v) in [
        ("armature", j.armature),
        ("viscous", j.viscous),
        ("coulomb", j.coulomb),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return bad(what, v, "must be a finite number >= 0");
        }
    }
    Ok(())
}

/// M must be positive definite for the forward dynamics: a Cholesky factorisation of M at a
/// configuration inside the limits (0 clamped into them) names the first joint that moves no
/// inertia.
fn check_mass_matrix(model: &Model, upath: &str) -> Result<(), ChainError> {
    let n = model.nq();
    let q: Vec<f64> = model
        .joints
        .iter()
        .map(|j| 0.0f64.clamp(j.q_min, j.q_max))
        .collect();
    let mut data = super::Data::<f64>::new(model);
    super::crba(model, &mut data, &q);
    let m = nalgebra::DMatrix::from_row_slice(n, n, &data.m);
    if m.iter().any(|v| !v.is_finite()) {
        return Err(invalid(
            upath,
            "the chain",
            "M(q) has a non-finite entry; check the <inertial> values".into(),
        ));
    }
    // Pivots of an LDL^T elimination: the first non-positive one names its joint.
    let mut a = m.clone();
    let scale = m.diagonal().max().max(f64::MIN_POSITIVE);
    for k in 0..n {
        let d = a[(k, k)];
        if d.is_nan() || d <= 1e-12 * scale {
            return Err(invalid(
                upath,
                &format!("joint \"{}\"", model.joints[k].name),
                "moves no inertia about its axis (M(q) is not positive definite); give its link an <inertial> or the joint an armature".into(),
            ));
        }
        for r in k + 1..n {
            let f = a[(r, k)] / d;
            for c in k..n {
                a[(r, c)] -= f * a[(k, c)];
            }
        }
    }
    Ok(())
}
