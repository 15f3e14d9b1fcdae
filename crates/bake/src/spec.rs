//! The bake spec: one TOML schema for a single problem and for a batch.
//!
//! ```toml
//! robot = "planar3.toml"            # robot file, relative to this spec
//!
//! [solver]                           # optional
//! max_iter = 200                     # SQP iteration limit
//!
//! [defaults]                         # optional: fills what a [[problem]] or [[grid]] leaves out
//! tf = 1.0                           # motion time (s), > 0
//! intervals = 40                     # collocation intervals N, >= 2 (default 40)
//! cost = "effort-above-gravity"      # or "effort" (default effort-above-gravity)
//! time_weight = 0.5                  # optional: free tf with cost J + w tf
//! start = { position = [0.0, 0.30, 0.7853981633974483] }            # velocity defaults to rest
//! end = { position = [-0.18, 0.46, 0.785], velocity = [-0.4, 0.4, 0.08] }
//!
//! [[problem]]                        # one entry; any key of [defaults] may be given here
//! name = "paper"
//!
//! [[grid]]                           # the product of its lists, around the centre `end`
//! name = "around-paper"              # entry names are "<name>/tf=../<cost>/dx=../..."
//! tf = [0.8, 1.0]                    # lists; each defaults to the single [defaults] value
//! cost = ["effort-above-gravity", "effort"]
//! end_dx = [-0.04, 0.0, 0.04]        # offsets of the end position (m, m, rad)
//! end_dy = [0.0]
//! end_dphi = [0.0]
//! end_velocity_scale = [0.5, 1.0]    # factors of the centre end velocity
//! ```
//!
//! Entry order (the library's order) is every `[[problem]]` in file order, then every
//! `[[grid]]` in file order, each grid expanded with `tf` outermost, then `cost`, `end_dx`,
//! `end_dy`, `end_dphi`, `end_velocity_scale` innermost.
//!
//! Two entries of one grid are *neighbours* when they differ by one step along one list (the
//! previous or next value of `tf`, `cost`, `end_dx`, ...) or by one step along each of two
//! (a diagonal): the bake's multi-start solves each entry also from its neighbours' solutions
//! ([`SpecEntry::neighbours`], in spec order), and then from its one-axis neighbours'
//! multi-start results ([`SpecEntry::axis_neighbours`]).
//!
//! Parsing uses serde with `deny_unknown_fields` everywhere and `toml::Spanned` values, so that
//! every error is one line naming the file, the line and the key.

use crate::BakeError;
use crate::limits::{MAX_ENTRIES, Position, Velocity, grid_size};
use collocation::{CostKind, OcpProblem};
use library::{GridAxis, Start};
use robot::Planar3;
use serde::{Deserialize, Serialize};
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// The SQP iteration limit when `[solver] max_iter` is not given.
pub const DEFAULT_MAX_ITER: usize = 200;
/// Smallest grid accepted: N = 1 has no interior node, so no path constraint is ever checked.
pub const MIN_INTERVALS: i64 = 2;
/// Largest grid accepted: beyond this a typo (4000 for 40) would run for hours.
pub const MAX_INTERVALS: i64 = 2000;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    robot: Spanned<String>,
    #[serde(default)]
    solver: RawSolver,
    #[serde(default)]
    defaults: RawDefaults,
    #[serde(default)]
    problem: Vec<RawProblem>,
    #[serde(default)]
    grid: Vec<RawGrid>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSolver {
    max_iter: Option<Spanned<i64>>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawState {
    position: Spanned<Position>,
    velocity: Option<Spanned<Velocity>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDefaults {
    start: Option<Spanned<RawState>>,
    end: Option<Spanned<RawState>>,
    tf: Option<Spanned<f64>>,
    intervals: Option<Spanned<i64>>,
    cost: Option<Spanned<CostKind>>,
    time_weight: Option<Spanned<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawProblem {
    name: Spanned<String>,
    start: Option<Spanned<RawState>>,
    end: Option<Spanned<RawState>>,
    tf: Option<Spanned<f64>>,
    intervals: Option<Spanned<i64>>,
    cost: Option<Spanned<CostKind>>,
    time_weight: Option<Spanned<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGrid {
    name: Spanned<String>,
    start: Option<Spanned<RawState>>,
    end: Option<Spanned<RawState>>,
    tf: Option<Spanned<Vec<f64>>>,
    cost: Option<Spanned<Vec<CostKind>>>,
    intervals: Option<Spanned<i64>>,
    time_weight: Option<Spanned<f64>>,
    end_dx: Option<Spanned<Vec<f64>>>,
    end_dy: Option<Spanned<Vec<f64>>>,
    end_dphi: Option<Spanned<Vec<f64>>>,
    end_velocity_scale: Option<Spanned<Vec<f64>>>,
}

/// The largest `[solver] max_iter` (and `--max-iter`) accepted.
pub const MAX_ITER_LIMIT: usize = 100_000;

/// Settings of the SQP of a bake.
#[derive(Debug, Clone, PartialEq)]
pub struct SolverConfig {
    /// SQP iteration limit (enters the problem hash).
    pub max_iter: usize,
    /// Wall-clock limit of one entry's solve (`--max-time`; `None`, the default: unlimited).
    /// Not part of the problem hash: an entry that converges within it is the same result as
    /// without it, while one it stops is a failure that depends on the machine and its load.
    pub max_time: Option<std::time::Duration>,
}

impl SolverConfig {
    /// The SQP settings of a bake: docs/method.md §3's tolerances, this iteration limit and the
    /// optional wall-clock limit.
    pub fn settings(&self) -> sqp::SqpSettings {
        sqp::SqpSettings::default()
            .max_iter(self.max_iter)
            .tol_feas(1e-8)
            .tol_opt(1e-6)
            .max_time(self.max_time)
    }
}

/// What a problem hash covers of the solver: every setting of the SQP and the tolerances that
/// decide "solved".
#[derive(Serialize)]
pub(crate) struct HashedSolver {
    pub(crate) sqp: sqp::SqpSettings,
    pub(crate) tol_defect: f64,
    pub(crate) tol_kkt: f64,
}

impl HashedSolver {
    /// Every setting of `solver` that can change a result: all but the wall-clock limit.
    pub(crate) fn of(solver: &SolverConfig) -> Self {
        let mut sqp = solver.settings();
        sqp.max_time = None;
        HashedSolver {
            sqp,
            tol_defect: crate::solve::TOL_DEFECT,
            tol_kkt: crate::solve::TOL_KKT,
        }
    }
}

/// The identity of one solve: BLAKE3 over the JSON of the robot's fingerprint, the problem
/// and every solver setting that can change a result. A task-space entry's stored
/// [`library::Entry::problem_hash`] is [`entry_hash`] of this and its neighbours'. Two entries
/// with equal hashes are the same computation, which resume, merge and check rely on; the
/// entry's name is not part of it.
///
/// The settings enter through their serde form, so a setting added to [`sqp::SqpSettings`]
/// is covered without anyone remembering it here. The only one left out is `max_time`, the
/// wall-clock limit: an entry that converges within it is the same result as without it,
/// and one it stops is stored as a time-limit failure that a resume solves again, so it
/// never identifies a result. JSON is a stable encoding here: field names in declaration
/// order, and every float in its shortest round-trip form (the problem and the settings are
/// validated finite, so no NaN collapses to `null`).
pub fn problem_hash(problem: &OcpProblem, robot_fingerprint: &[u8; 32], solver: &SolverConfig) -> [u8; 32] {
    hash_with(problem, robot_fingerprint, solver.settings())
}

/// [`problem_hash`] with the SQP settings given in full.
fn hash_with(problem: &OcpProblem, robot_fingerprint: &[u8; 32], mut sqp: sqp::SqpSettings) -> [u8; 32] {
    #[derive(Serialize)]
    struct Hashed<'a> {
        robot: &'a [u8; 32],
        problem: &'a OcpProblem,
        solver: HashedSolver,
    }
    sqp.max_time = None;
    let hashed = Hashed {
        robot: robot_fingerprint,
        problem,
        solver: HashedSolver {
            sqp,
            tol_defect: crate::solve::TOL_DEFECT,
            tol_kkt: crate::solve::TOL_KKT,
        },
    };
    let json = serde_json::to_vec(&hashed).expect("plain data serialises");
    let mut h = blake3::Hasher::new();
    h.update(b"lte-motion problem v2\n");
    h.update(&json);
    *h.finalize().as_bytes()
}

/// The `[solver]` table: `max_iter` checked in [1, MAX_ITER_LIMIT].
pub(crate) fn solver_config(ctx: &Ctx, max_iter: &Option<Spanned<i64>>) -> Result<SolverConfig, BakeError> {
    let max_iter = match max_iter {
        None => DEFAULT_MAX_ITER,
        Some(v) if (1..=MAX_ITER_LIMIT as i64).contains(v.get_ref()) => *v.get_ref() as usize,
        Some(v) => {
            return Err(ctx.err(
                &v.span(),
                "solver.max_iter",
                format!("{} must be in [1, {MAX_ITER_LIMIT}]", v.get_ref()),
            ));
        }
    };
    Ok(SolverConfig {
        max_iter,
        max_time: None,
    })
}

/// A grid neighbour of a spec entry: another entry of the same `[[grid]]` one step along one
/// of its lists, or one step along each of two, whose solution from docs/method.md §3's guess
/// is one start of the multi-start.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Neighbour {
    /// Its index in the spec's entries.
    pub index: usize,
    /// The axis and step that lead to it (what the entry's start records).
    pub start: Start,
}

impl SpecEntry {
    /// Its one-axis grid neighbours ([`Start::Neighbour`]), in spec order: the multi-start's
    /// second round starts from their first-round results.
    pub fn axis_neighbours(&self) -> impl Iterator<Item = &Neighbour> {
        self.neighbours
            .iter()
            .filter(|n| matches!(n.start, Start::Neighbour { .. }))
    }
}

/// One problem of the spec, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct SpecEntry {
    /// Entry name (unique in the spec).
    pub name: String,
    /// The problem.
    pub problem: OcpProblem,
    /// The identity of the entry's computation: [`problem_hash`] of the problem on the
    /// spec's robot and solver, combined with its neighbours' (see [`entry_hash`]).
    pub hash: [u8; 32],
    /// Line of the spec that defines it (for messages).
    pub line: usize,
    /// Its grid neighbours in spec order (empty for a `[[problem]]`).
    pub neighbours: Vec<Neighbour>,
}

/// The index of a grid entry in each of its grid's lists (tf, cost, dx, dy, dphi, vs).
type GridCoords = (usize, [usize; 6]);

const AXES: [GridAxis; 6] = [
    GridAxis::Tf,
    GridAxis::Cost,
    GridAxis::Dx,
    GridAxis::Dy,
    GridAxis::Dphi,
    GridAxis::Vs,
];

/// Every entry's grid neighbours (in spec order) from its grid coordinates: one step along one
/// axis ([`Start::Neighbour`]) or along each of two axes ([`Start::Diagonal`]).
fn neighbours_of(coords: &[Option<GridCoords>]) -> Vec<Vec<Neighbour>> {
    let at: std::collections::HashMap<GridCoords, usize> = coords
        .iter()
        .enumerate()
        .filter_map(|(i, c)| c.map(|c| (c, i)))
        .collect();
    let step_to = |k: &[usize; 6], a: usize, step: i8| -> Option<[usize; 6]> {
        let mut kn = *k;
        kn[a] = k[a].checked_add_signed(isize::from(step))?;
        Some(kn)
    };
    coords
        .iter()
        .map(|c| {
            let Some((grid, k)) = c else {
                return Vec::new();
            };
            let mut v: Vec<Neighbour> = Vec::new();
            let mut push = |kn: [usize; 6], start: Start| {
                if let Some(&index) = at.get(&(*grid, kn)) {
                    v.push(Neighbour { index, start });
                }
            };
            for (a, axis) in AXES.iter().enumerate() {
                for step in [-1i8, 1] {
                    if let Some(kn) = step_to(k, a, step) {
                        push(kn, Start::Neighbour { axis: *axis, step });
                    }
                }
            }
            for (a, axis_a) in AXES.iter().enumerate() {
                for (b, axis_b) in AXES.iter().enumerate().skip(a + 1) {
                    for sa in [-1i8, 1] {
                        for sb in [-1i8, 1] {
                            if let Some(kn) = step_to(k, a, sa).and_then(|kn| step_to(&kn, b, sb)) {
                                push(
                                    kn,
                                    Start::Diagonal {
                                        axes: [*axis_a, *axis_b],
                                        steps: [sa, sb],
                                    },
                                );
                            }
                        }
                    }
                }
            }
            v.sort_by_key(|n| n.index);
            v
        })
        .collect()
}

/// The identity of a task-space entry's computation (stored as its `problem_hash`). The
/// multi-start's first round solves an entry from docs/method.md §3's guess and from the
/// first-pass solutions of its neighbours (one- and two-axis steps); its second round also from
/// the first-round results of its one-axis neighbours. So the hash is BLAKE3 of the entry's
/// first-round hash ([`round_hash`] of its own [`problem_hash`] and its neighbours') and its
/// one-axis neighbours' first-round hashes in spec order: a spec change that moves any problem
/// the result depends on changes it, so that resume, merge and check never keep a result
/// computed from other starts.
pub fn entry_hash(own_round: &[u8; 32], axis_neighbours_round: &[[u8; 32]]) -> [u8; 32] {
    let mut h = blake3::Hasher::new();
    h.update(b"lte-motion entry v4: two rounds of the multi-start\n");
    h.update(own_round);
    for n in axis_neighbours_round {
        h.update(n);
    }
    *h.finalize().as_bytes()
}

/// The first round's part of [`entry_hash`]: BLAKE3 of an entry's own [`problem_hash`] and
/// its neighbours' in spec order.
pub fn round_hash(own: &[u8; 32], neighbours: &[[u8; 32]]) -> [u8; 32] {
    let mut h = blake3::Hasher::new();
    h.update(b"lte-motion entry v3: spec guess + grid neighbours, lowest objective\n");
    h.update(own);
    for n in neighbours {
        h.update(n);
    }
    *h.finalize().as_bytes()
}

/// Sets every entry's hash from its problem and its neighbours' (see [`entry_hash`]).
fn set_hashes(entries: &mut [SpecEntry], fingerprint: &[u8; 32], solver: &SolverConfig) {
    let own: Vec<[u8; 32]> = entries
        .iter()
        .map(|e| problem_hash(&e.problem, fingerprint, solver))
        .collect();
    let round: Vec<[u8; 32]> = entries
        .iter()
        .enumerate()
        .map(|(i, e)| {
            let nb: Vec<[u8; 32]> = e.neighbours.iter().map(|n| own[n.index]).collect();
            round_hash(&own[i], &nb)
        })
        .collect();
    for (i, e) in entries.iter_mut().enumerate() {
        let nb: Vec<[u8; 32]> = e.axis_neighbours().map(|n| round[n.index]).collect();
        e.hash = entry_hash(&round[i], &nb);
    }
}

/// A validated bake spec.
#[derive(Debug, Clone)]
pub struct BakeSpec {
    /// The spec file.
    pub path: PathBuf,
    /// The robot file it names.
    pub robot_path: PathBuf,
    /// The robot.
    pub arm: Planar3,
    /// The robot file's text, which the library carries.
    pub robot_file: library::RobotFile,
    /// The robot's fingerprint.
    pub fingerprint: [u8; 32],
    /// Solver settings.
    pub solver: SolverConfig,
    /// Every entry, in spec order.
    pub entries: Vec<SpecEntry>,
}

/// Where a value came from, for one-line errors `file:line: key: message`.
pub(crate) struct Ctx<'a> {
    pub(crate) file: String,
    pub(crate) text: &'a str,
}

impl Ctx<'_> {
    pub(crate) fn line(&self, span: &Range<usize>) -> usize {
        self.text[..span.start.min(self.text.len())].matches('\n').count() + 1
    }

    /// ` (in `line`)`: the source line of a parse error, which names the key for the errors
    /// whose message does not (a wrong type, a duplicate key); empty for the others.
    fn excerpt(&self, span: &Range<usize>, msg: &str) -> String {
        if msg.starts_with("unknown field") || msg.starts_with("unknown variant") {
            return String::new();
        }
        let at = span.start.min(self.text.len());
        let begin = self.text[..at].rfind('\n').map_or(0, |i| i + 1);
        let end = self.text[at..].find('\n').map_or(self.text.len(), |i| at + i);
        let line = self.text[begin..end].trim();
        if line.is_empty() {
            return String::new();
        }
        let short: String = line.chars().take(60).collect();
        let more = if short.len() < line.len() { "..." } else { "" };
        format!(" (in `{short}{more}`)")
    }

    /// The one-line error of a TOML that does not parse into the spec's schema.
    pub(crate) fn parse_error(&self, e: &toml::de::Error) -> BakeError {
        let msg = e.message().trim().replace('\n', " ");
        match e.span() {
            Some(s) => BakeError::Spec(format!(
                "{}:{}: {msg}{}",
                self.file,
                self.line(&s),
                self.excerpt(&s, &msg)
            )),
            None => BakeError::Spec(format!("{}: {msg}", self.file)),
        }
    }

    pub(crate) fn err(&self, span: &Range<usize>, key: &str, msg: impl std::fmt::Display) -> BakeError {
        BakeError::Spec(format!("{}:{}: `{key}`: {msg}", self.file, self.line(span)))
    }
}

/// A value together with its key path and span, resolved from a problem, grid or [defaults].
pub(crate) struct Val<T> {
    pub(crate) value: T,
    pub(crate) key: String,
    pub(crate) span: Range<usize>,
}

pub(crate) fn pick<T: Clone>(
    own: &Option<Spanned<T>>,
    own_key: &str,
    def: &Option<Spanned<T>>,
    def_key: &str,
) -> Option<Val<T>> {
    match (own, def) {
        (Some(v), _) => Some(Val {
            value: v.get_ref().clone(),
            key: own_key.into(),
            span: v.span(),
        }),
        (None, Some(v)) => Some(Val {
            value: v.get_ref().clone(),
            key: def_key.into(),
            span: v.span(),
        }),
        (None, None) => None,
    }
}

fn finite3(ctx: &Ctx, a: [f64; 3], span: Range<usize>, key: &str) -> Result<[f64; 3], BakeError> {
    if let Some(i) = a.iter().position(|x| !x.is_finite()) {
        return Err(ctx.err(
            &span,
            key,
            format!("component {} is {}; give finite numbers", i + 1, a[i]),
        ));
    }
    Ok(a)
}

/// A boundary state, checked finite and reachable (robot IK on the elbow branch, inside the
/// workspace).
fn state(ctx: &Ctx, arm: &Planar3, s: &Val<RawState>, what: &str) -> Result<[f64; 6], BakeError> {
    let raw = &s.value;
    let pkey = format!("{}.position", s.key);
    let p = finite3(ctx, raw.position.get_ref().0, raw.position.span(), &pkey)?;
    let v = match &raw.velocity {
        Some(v) => finite3(ctx, v.get_ref().0, v.span(), &format!("{}.velocity", s.key))?,
        None => [0.0; 3],
    };
    arm.inverse_kinematics(&p).map_err(|e| {
        let fix = match e {
            robot::IkError::Unreachable { .. } => "move it within the arm's reach",
            robot::IkError::OutsideWorkspace { .. } => "move it so that the elbow stays inside the workspace",
        };
        ctx.err(
            &raw.position.span(),
            &pkey,
            format!("{what} pose ({}, {}, {}): {e}; {fix}", p[0], p[1], p[2]),
        )
    })?;
    Ok([p[0], p[1], p[2], v[0], v[1], v[2]])
}

pub(crate) fn check_tf(ctx: &Ctx, v: f64, key: &str, span: &Range<usize>) -> Result<f64, BakeError> {
    if !(v.is_finite() && v > 0.0) {
        return Err(ctx.err(
            span,
            key,
            format!("motion time tf = {v} must be a finite number > 0"),
        ));
    }
    Ok(v)
}

pub(crate) fn check_intervals(ctx: &Ctx, v: Option<Val<i64>>) -> Result<usize, BakeError> {
    match v {
        None => Ok(collocation::DEFAULT_INTERVALS),
        Some(v) if (MIN_INTERVALS..=MAX_INTERVALS).contains(&v.value) => Ok(v.value as usize),
        Some(v) => Err(ctx.err(
            &v.span,
            &v.key,
            format!(
                "intervals N = {} must be in [{MIN_INTERVALS}, {MAX_INTERVALS}]",
                v.value
            ),
        )),
    }
}

fn check_weight(ctx: &Ctx, v: Option<Val<f64>>) -> Result<Option<f64>, BakeError> {
    match v {
        None => Ok(None),
        Some(v) if v.value.is_finite() && v.value >= 0.0 => Ok(Some(v.value)),
        Some(v) => Err(ctx.err(
            &v.span,
            &v.key,
            format!("time_weight = {} must be a finite number >= 0", v.value),
        )),
    }
}

pub(crate) fn check_name(ctx: &Ctx, name: &Spanned<String>, key: &str) -> Result<String, BakeError> {
    let n = name.get_ref();
    if n.trim().is_empty() || n.chars().any(char::is_control) || n.trim() != n {
        return Err(ctx.err(
            &name.span(),
            key,
            format!("name {n:?} must be non-empty, without control characters or surrounding blanks"),
        ));
    }
    Ok(n.clone())
}

pub(crate) fn required<T>(ctx: &Ctx, v: Option<T>, key: &str, span: &Range<usize>) -> Result<T, BakeError> {
    v.ok_or_else(|| ctx.err(span, key, "missing; set it here or in [defaults]"))
}

pub(crate) fn list(
    ctx: &Ctx,
    v: &Option<Spanned<Vec<f64>>>,
    key: &str,
    default: f64,
) -> Result<(Vec<f64>, bool), BakeError> {
    match v {
        None => Ok((vec![default], false)),
        Some(s) => {
            let l = s.get_ref();
            if l.is_empty() {
                return Err(ctx.err(&s.span(), key, "the list is empty; give at least one value"));
            }
            if let Some(x) = l.iter().find(|x| !x.is_finite()) {
                return Err(ctx.err(&s.span(), key, format!("{x} is not finite; give finite numbers")));
            }
            Ok((l.clone(), true))
        }
    }
}

/// Refuses a spec that defines more than [`MAX_ENTRIES`] entries, counted from the lengths of
/// the grids' lists before any entry is built (a grid's product can be astronomically large).
fn count_entries(ctx: &Ctx, raw: &RawSpec) -> Result<u64, BakeError> {
    let len = |l: &Option<Spanned<Vec<f64>>>| l.as_ref().map_or(1, |v| v.get_ref().len());
    let mut total = raw.problem.len() as u64;
    for (i, g) in raw.grid.iter().enumerate() {
        let n = grid_size(&[
            g.tf.as_ref().map_or(1, |v| v.get_ref().len()),
            g.cost.as_ref().map_or(1, |v| v.get_ref().len()),
            len(&g.end_dx),
            len(&g.end_dy),
            len(&g.end_dphi),
            len(&g.end_velocity_scale),
        ]);
        let sum = n.and_then(|n| total.checked_add(n));
        match sum {
            Some(t) if t <= MAX_ENTRIES => total = t,
            _ => {
                let count = n.map_or_else(|| "more than 2^64".to_string(), |n| n.to_string());
                return Err(ctx.err(
                    &g.name.span(),
                    &format!("grid[{i}]"),
                    format!(
                        "this grid expands to {count} entries (the product of its lists' lengths), {} with the entries before it; a spec may define at most {MAX_ENTRIES}: shorten the lists or split the bake into several specs",
                        sum.map_or_else(|| "more than 2^64".to_string(), |t| t.to_string())
                    ),
                ));
            }
        }
    }
    Ok(total)
}

/// How many entries the spec at `path` defines, counted from its lists' lengths without
/// building any (so that a caller can say how many before a long expansion), with the same
/// refusal as [`BakeSpec::from_file`] beyond [`MAX_ENTRIES`]; any other error of the spec is
/// left to `from_file`, which names it.
pub fn entry_count(path: &Path) -> Result<u64, BakeError> {
    let text = robot::config::read_text(path).map_err(|e| BakeError::Spec(e.to_string()))?;
    let ctx = Ctx {
        file: path.display().to_string(),
        text: &text,
    };
    let raw: RawSpec = toml::from_str(&text).map_err(|e| BakeError::Spec(e.to_string()))?;
    count_entries(&ctx, &raw)
}

impl BakeSpec {
    /// Reads and validates a spec file.
    pub fn from_file(path: &Path) -> Result<BakeSpec, BakeError> {
        let text = robot::config::read_text(path).map_err(|e| {
            BakeError::Spec(format!(
                "{}: cannot read the spec ({e}); check the path",
                path.display()
            ))
        })?;
        Self::from_toml(&text, path)
    }

    /// Parses and validates spec TOML read from `path` (the robot path is relative to it).
    pub fn from_toml(text: &str, path: &Path) -> Result<BakeSpec, BakeError> {
        let ctx = Ctx {
            file: path.display().to_string(),
            text,
        };
        let raw: RawSpec = toml::from_str(text).map_err(|e| ctx.parse_error(&e))?;

        let robot_path = path.parent().unwrap_or(Path::new("")).join(raw.robot.get_ref());
        // read once: the model and the text the library carries come from the same bytes
        let (robot_file, arm) = library::RobotFile::read_planar3(&robot_path)
            .map_err(|e| ctx.err(&raw.robot.span(), "robot", e.to_string().replace('\n', " ")))?;
        let fingerprint = arm.fingerprint();

        let solver = solver_config(&ctx, &raw.solver.max_iter)?;
        let d = &raw.defaults;
        if let Some(tf) = &d.tf {
            check_tf(&ctx, *tf.get_ref(), "defaults.tf", &tf.span())?;
        }

        count_entries(&ctx, &raw)?;
        let mut entries: Vec<SpecEntry> = Vec::new();
        let mut coords: Vec<Option<GridCoords>> = Vec::new();
        // name -> line, so that a large grid is not checked in quadratic time
        let mut lines: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
        let mut push = |ctx: &Ctx,
                        name: String,
                        problem: OcpProblem,
                        span: &Range<usize>,
                        key: &str,
                        at: Option<GridCoords>| {
            if let Some(other) = lines.get(&name) {
                return Err(ctx.err(
                    span,
                    key,
                    format!("entry name {name:?} is already used on line {other}; names must be unique"),
                ));
            }
            lines.insert(name.clone(), ctx.line(span));
            entries.push(SpecEntry {
                name,
                problem,
                // set below, once every neighbour is known
                hash: [0; 32],
                line: ctx.line(span),
                neighbours: Vec::new(),
            });
            coords.push(at);
            Ok(())
        };

        for (i, p) in raw.problem.iter().enumerate() {
            let k = |f: &str| format!("problem[{i}].{f}");
            let name = check_name(&ctx, &p.name, &k("name"))?;
            let at = p.name.span();
            let start = required(
                &ctx,
                pick(&p.start, &k("start"), &d.start, "defaults.start"),
                &k("start"),
                &at,
            )?;
            let end = required(
                &ctx,
                pick(&p.end, &k("end"), &d.end, "defaults.end"),
                &k("end"),
                &at,
            )?;
            let tf = required(&ctx, pick(&p.tf, &k("tf"), &d.tf, "defaults.tf"), &k("tf"), &at)?;
            let problem = OcpProblem {
                start: state(&ctx, &arm, &start, "start")?,
                end: state(&ctx, &arm, &end, "end")?,
                tf: check_tf(&ctx, tf.value, &tf.key, &tf.span)?,
                cost: pick(&p.cost, "", &d.cost, "").map_or(CostKind::EffortAboveGravity, |c| c.value),
                intervals: check_intervals(
                    &ctx,
                    pick(&p.intervals, &k("intervals"), &d.intervals, "defaults.intervals"),
                )?,
                time_weight: check_weight(
                    &ctx,
                    pick(
                        &p.time_weight,
                        &k("time_weight"),
                        &d.time_weight,
                        "defaults.time_weight",
                    ),
                )?,
            };
            push(&ctx, name, problem, &at, &k("name"), None)?;
        }

        for (i, g) in raw.grid.iter().enumerate() {
            let k = |f: &str| format!("grid[{i}].{f}");
            let gname = check_name(&ctx, &g.name, &k("name"))?;
            let at = g.name.span();
            let start = required(
                &ctx,
                pick(&g.start, &k("start"), &d.start, "defaults.start"),
                &k("start"),
                &at,
            )?;
            let end = required(
                &ctx,
                pick(&g.end, &k("end"), &d.end, "defaults.end"),
                &k("end"),
                &at,
            )?;
            let start_state = state(&ctx, &arm, &start, "start")?;
            let centre = state(&ctx, &arm, &end, "end")?;
            let tfs: Vec<(f64, Range<usize>)> = match (&g.tf, &d.tf) {
                (Some(l), _) => {
                    if l.get_ref().is_empty() {
                        return Err(ctx.err(
                            &l.span(),
                            &k("tf"),
                            "the list is empty; give at least one value",
                        ));
                    }
                    l.get_ref().iter().map(|v| (*v, l.span())).collect()
                }
                (None, Some(v)) => vec![(*v.get_ref(), v.span())],
                (None, None) => return Err(ctx.err(&at, &k("tf"), "missing; set it here or in [defaults]")),
            };
            for (tf, span) in &tfs {
                check_tf(&ctx, *tf, &k("tf"), span)?;
            }
            let costs: Vec<CostKind> = match (&g.cost, &d.cost) {
                (Some(l), _) if l.get_ref().is_empty() => {
                    return Err(ctx.err(
                        &l.span(),
                        &k("cost"),
                        "the list is empty; give at least one value",
                    ));
                }
                (Some(l), _) => l.get_ref().to_vec(),
                (None, Some(c)) => vec![*c.get_ref()],
                (None, None) => vec![CostKind::EffortAboveGravity],
            };
            let intervals = check_intervals(
                &ctx,
                pick(&g.intervals, &k("intervals"), &d.intervals, "defaults.intervals"),
            )?;
            let time_weight = check_weight(
                &ctx,
                pick(
                    &g.time_weight,
                    &k("time_weight"),
                    &d.time_weight,
                    "defaults.time_weight",
                ),
            )?;
            let (dxs, show_dx) = list(&ctx, &g.end_dx, &k("end_dx"), 0.0)?;
            let (dys, show_dy) = list(&ctx, &g.end_dy, &k("end_dy"), 0.0)?;
            let (dphis, show_dphi) = list(&ctx, &g.end_dphi, &k("end_dphi"), 0.0)?;
            let (scales, show_vs) = list(&ctx, &g.end_velocity_scale, &k("end_velocity_scale"), 1.0)?;
            let end_span = end.value.position.span();
            for (itf, &(tf, _)) in tfs.iter().enumerate() {
                for (icost, &cost) in costs.iter().enumerate() {
                    for (idx, &dx) in dxs.iter().enumerate() {
                        for (idy, &dy) in dys.iter().enumerate() {
                            for (idphi, &dphi) in dphis.iter().enumerate() {
                                for (ivs, &vs) in scales.iter().enumerate() {
                                    // The name lists every axis the grid spells out, so that it
                                    // stays the same when another axis gains a value.
                                    let mut name = format!("{gname}/tf={tf}/{}", cost.name());
                                    if show_dx {
                                        name += &format!("/dx={dx:+}");
                                    }
                                    if show_dy {
                                        name += &format!("/dy={dy:+}");
                                    }
                                    if show_dphi {
                                        name += &format!("/dphi={dphi:+}");
                                    }
                                    if show_vs {
                                        name += &format!("/vs={vs}");
                                    }
                                    let e = [
                                        centre[0] + dx,
                                        centre[1] + dy,
                                        centre[2] + dphi,
                                        centre[3] * vs,
                                        centre[4] * vs,
                                        centre[5] * vs,
                                    ];
                                    let pose = [e[0], e[1], e[2]];
                                    arm.inverse_kinematics(&pose).map_err(|err| {
                                        ctx.err(
                                            &end_span,
                                            &k("end"),
                                            format!(
                                                "grid entry {name:?}: end pose ({}, {}, {}): {err}; shrink the offsets or move the centre",
                                                pose[0], pose[1], pose[2]
                                            ),
                                        )
                                    })?;
                                    let problem = OcpProblem {
                                        start: start_state,
                                        end: e,
                                        tf,
                                        cost,
                                        intervals,
                                        time_weight,
                                    };
                                    let grid_at = (i, [itf, icost, idx, idy, idphi, ivs]);
                                    push(&ctx, name, problem, &at, &k("name"), Some(grid_at))?;
                                }
                            }
                        }
                    }
                }
            }
        }
        if entries.is_empty() {
            return Err(BakeError::Spec(format!(
                "{}: the spec defines no entry; add a [[problem]] or a [[grid]] table",
                ctx.file
            )));
        }
        for (e, nb) in entries.iter_mut().zip(neighbours_of(&coords)) {
            e.neighbours = nb;
        }
        set_hashes(&mut entries, &fingerprint, &solver);
        Ok(BakeSpec {
            path: path.to_path_buf(),
            robot_path,
            arm,
            robot_file,
            fingerprint,
            solver,
            entries,
        })
    }

    /// Replaces the solver settings (command-line overrides of `[solver]`) and recomputes
    /// every entry's problem hash, which the iteration limit is part of.
    pub fn set_solver(&mut self, solver: SolverConfig) {
        set_hashes(&mut self.entries, &self.fingerprint, &solver);
        self.solver = solver;
    }

    /// The entry with `name`, if the spec has it.
    pub fn entry(&self, name: &str) -> Option<&SpecEntry> {
        self.entries.iter().find(|e| e.name == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn fingerprint() -> [u8; 32] {
        [7; 32]
    }

    #[test]
    fn the_hash_covers_every_setting_but_the_wall_clock_limit() {
        let p = OcpProblem::paper();
        let base = sqp::SqpSettings::default();
        let h0 = hash_with(&p, &fingerprint(), base.clone());
        assert_eq!(h0, hash_with(&p, &fingerprint(), base.clone()), "deterministic");
        assert_eq!(
            h0,
            hash_with(
                &p,
                &fingerprint(),
                base.clone().max_time(Some(Duration::from_secs(5)))
            ),
            "max_time must not change the hash"
        );
        let variants = [
            ("max_iter", base.clone().max_iter(201)),
            ("tol_opt", base.clone().tol_opt(2e-6)),
            ("rho_resets", base.clone().rho_resets(11)),
            ("soc", base.clone().soc(sqp::SocMode::Qp)),
            ("watchdog", base.clone().watchdog(true)),
            ("elastic", base.clone().elastic(sqp::ElasticMode::Always)),
            ("delta_shrink", base.clone().delta_shrink(0.25)),
            ("gamma_steps", base.clone().gamma_steps(3)),
            ("qp_tol_max", base.clone().qp_tol_max(1e-9)),
            ("qp_refine", base.clone().qp_refine(true)),
            ("qp_max_step_fraction", base.clone().qp_max_step_fraction(0.99)),
        ];
        for (name, s) in variants {
            assert_ne!(
                h0,
                hash_with(&p, &fingerprint(), s),
                "{name} left the hash unchanged"
            );
        }
        let mut q = p.clone();
        q.end[5] = f64::from_bits(q.end[5].to_bits() + 1);
        assert_ne!(
            h0,
            hash_with(&q, &fingerprint(), base.clone()),
            "one ulp of the problem"
        );
        assert_ne!(h0, hash_with(&p, &[8; 32], base), "the robot");
    }

    fn grid_spec(dx: &str) -> BakeSpec {
        let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/x.toml"));
        let text = format!(
            r#"robot = "planar3.toml"
[defaults]
intervals = 10
start = {{ position = [0.0, 0.30, 0.7853981633974483] }}
end = {{ position = [-0.18, 0.46, 0.7853981633974483] }}
[[problem]]
name = "alone"
tf = 1.0
[[grid]]
name = "g"
tf = [0.9, 1.0]
end_dx = [{dx}]
"#
        );
        BakeSpec::from_toml(&text, path).unwrap()
    }

    #[test]
    fn grid_neighbours_are_one_step_along_one_or_two_lists_in_spec_order() {
        let spec = grid_spec("0.0, 0.02, 0.04");
        let nb = |i: usize| -> Vec<(usize, String)> {
            spec.entries[i]
                .neighbours
                .iter()
                .map(|n| (n.index, n.start.to_string()))
                .collect()
        };
        // entries: alone, then g/tf=0.9/dx=+0, +0.02, +0.04, g/tf=1/dx=+0, +0.02, +0.04
        assert!(nb(0).is_empty(), "a [[problem]] has no neighbours");
        assert_eq!(
            nb(1),
            vec![(2, "dx+".into()), (4, "tf+".into()), (5, "tf+dx+".into())]
        );
        assert_eq!(
            nb(5),
            vec![
                (1, "tf-dx-".into()),
                (2, "tf-".into()),
                (3, "tf-dx+".into()),
                (4, "dx-".into()),
                (6, "dx+".into())
            ]
        );
        let axis: Vec<usize> = spec.entries[5].axis_neighbours().map(|n| n.index).collect();
        assert_eq!(axis, [2, 4, 6]);
        // The hash covers what the two rounds depend on: moving the third dx (entries 3 and 6)
        // changes the first round of 2, 3, 5, 6 (they have 3 or 6 as a neighbour), and so the
        // result of every grid entry (1 and 4 start from 2's and 5's first round), but not the
        // lone problem's.
        let other = grid_spec("0.0, 0.02, 0.05");
        let same: Vec<bool> = spec
            .entries
            .iter()
            .zip(&other.entries)
            .map(|(a, b)| a.hash == b.hash)
            .collect();
        assert_eq!(same, [true, false, false, false, false, false, false]);
        let wide = grid_spec("0.0, 0.02, 0.04, 0.06, 0.08");
        let wider = grid_spec("0.0, 0.02, 0.04, 0.06, 0.09");
        let same: Vec<bool> = wide
            .entries
            .iter()
            .zip(&wider.entries)
            .map(|(a, b)| a.hash == b.hash)
            .collect();
        // five dx: the entries at dx index 0 and 1 are more than two rounds' reach from index 4
        assert_eq!(
            same,
            [
                true, true, true, false, false, false, true, true, false, false, false
            ]
        );
    }

    #[test]
    fn the_spec_solver_settings_enter_the_hash() {
        let p = OcpProblem::paper();
        let a = SolverConfig {
            max_iter: 200,
            max_time: None,
        };
        let b = SolverConfig {
            max_iter: 300,
            max_time: None,
        };
        let c = SolverConfig {
            max_iter: 200,
            max_time: Some(Duration::from_secs(1)),
        };
        assert_ne!(
            problem_hash(&p, &fingerprint(), &a),
            problem_hash(&p, &fingerprint(), &b)
        );
        assert_eq!(
            problem_hash(&p, &fingerprint(), &a),
            problem_hash(&p, &fingerprint(), &c)
        );
    }
}
