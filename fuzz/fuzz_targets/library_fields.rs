//! Structure-aware fuzzing of both library formats (issue 15 item 15): the checksums reject
//! almost every byte mutation, and bincode's layout makes most resealed ones fail to decode,
//! so the loader's *semantic* checks (trajectories of consistent, finite, time-ordered nodes,
//! the joint count, well-formed constants) and what reads a loaded entry are rarely reached
//! by `library_load`. Here the mutator decodes the input (a planar3 or a joint-space library),
//! changes typed fields (a float to NaN, infinity, -0, a subnormal or 1e308; a vector cut,
//! grown or reordered; a name with control characters; a status flipped; the joint count or
//! an entry count changed) and encodes it again with valid checksums; inputs that do not
//! decode fall back to libFuzzer's byte mutations.
//!
//! The target loads each input, and for what loads: the library re-encodes to the same bytes,
//! and its first entries go through the online path a query takes (`StoredTrajectory` /
//! `JointStored` and the sound check on the entry's own end state), which must return a result
//! or an error, never panic or hang.
#![no_main]

use libfuzzer_sys::{fuzz_mutator, fuzz_target, fuzzer_mutate};
use library::format::joint as jf;
use library::format::{from_bytes, reseal, to_bytes};
use library::{EntryStatus, JointLibrary, Library};
use std::path::Path;
use std::sync::{Arc, OnceLock};

/// The reference arm, its workspace constants (computed once: a few tenths of a second) and
/// the Panda and UR5 chains, for the online path.
struct Robots {
    arm: robot::Planar3,
    constants: Arc<library::WorkspaceConstants>,
    panda: robot::Chain,
    ur5: robot::Chain,
}

fn robots() -> &'static Robots {
    static ROBOTS: OnceLock<Robots> = OnceLock::new();
    ROBOTS.get_or_init(|| {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let spec = robot::RobotSpec::from_file(&root.join("configs/planar3.toml")).expect("planar3 robot file");
        let arm = robot::Planar3::from_spec(&spec);
        let constants = Arc::new(deform::constants::compute(&arm, deform::constants::DEFAULT_TOLERANCE));
        let panda = robot::Chain::from_file(&root.join("robots/panda.toml")).expect("panda robot file");
        let ur5 = robot::Chain::from_file(&root.join("robots/ur5.toml")).expect("ur5 robot file");
        Robots {
            arm,
            constants,
            panda,
            ur5,
        }
    })
}

/// Values that break arithmetic that assumes ordinary numbers.
const SPECIAL: [f64; 14] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    0.0,
    -0.0,
    1e308,
    -1e308,
    5e-324,
    1e-300,
    f64::MAX,
    f64::MIN_POSITIVE,
    1.0 + f64::EPSILON,
    -1.0,
    1e6,
];

/// xorshift64*, seeded by libFuzzer's seed: a mutation is reproducible from its seed.
struct Rng(u64);

impl Rng {
    fn new(seed: u32) -> Self {
        Rng(u64::from(seed).wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1)
    }
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 { 0 } else { (self.next() % n as u64) as usize }
    }
    fn float(&mut self, old: f64) -> f64 {
        match self.below(4) {
            0 => SPECIAL[self.below(SPECIAL.len())],
            1 => -old,
            2 => old * (1.0 + (self.below(1000) as f64 - 500.0) * 1e-3),
            _ => f64::from_bits(old.to_bits() ^ (1 << self.below(64))),
        }
    }
    fn name(&mut self) -> String {
        const PARTS: [&str; 8] = ["evil", "\n", "\u{1b}[31m", "\r", "\u{0}", "\\", "e\u{301}", "x"];
        (0..self.below(6)).map(|_| PARTS[self.below(PARTS.len())]).collect()
    }
}

/// Cuts, grows (repeats an element) or reorders a vector.
fn mutate_vec<T: Clone>(v: &mut Vec<T>, rng: &mut Rng) {
    match rng.below(4) {
        0 => v.truncate(rng.below(v.len() + 1)),
        1 if !v.is_empty() => {
            let i = rng.below(v.len());
            v.insert(i, v[i].clone());
        }
        2 if v.len() > 1 => {
            let (i, j) = (rng.below(v.len()), rng.below(v.len()));
            v.swap(i, j);
        }
        _ => v.clear(),
    }
}

/// One float of a slice.
fn poke(v: &mut [f64], rng: &mut Rng) {
    if !v.is_empty() {
        let i = rng.below(v.len());
        v[i] = rng.float(v[i]);
    }
}

fn mutate_status(s: &mut EntryStatus, rng: &mut Rng) {
    *s = match s {
        EntryStatus::Solved => EntryStatus::Failed { reason: rng.name() },
        EntryStatus::Failed { .. } => EntryStatus::Solved,
    };
}

fn mutate_planar(lib: &mut Library, rng: &mut Rng) {
    let n = lib.entries.len();
    match rng.below(12) {
        0 => lib.robot_name = rng.name(),
        1 => mutate_vec(&mut lib.entries, rng),
        2 => {
            if let Some(c) = lib.constants.as_mut() {
                let mut f = [
                    c.s_max, c.jdot_rate, c.m_bar, c.m_inv_bar, c.c_bar, c.g_bar, c.v_b, c.k_b,
                ];
                poke(&mut f, rng);
                [c.s_max, c.jdot_rate, c.m_bar, c.m_inv_bar, c.c_bar, c.g_bar, c.v_b, c.k_b] = f;
                match rng.below(4) {
                    0 => poke(&mut c.m_inv_row, rng),
                    1 => mutate_vec(&mut c.m_inv_table, rng),
                    2 if !c.m_inv_table.is_empty() => {
                        let i = rng.below(c.m_inv_table.len());
                        poke(&mut c.m_inv_table[i], rng);
                    }
                    _ => c.version = rng.below(3) as u32,
                }
            }
        }
        _ if n > 0 => {
            let e = &mut lib.entries[rng.below(n)];
            match rng.below(10) {
                0 => e.name = rng.name(),
                1 => mutate_status(&mut e.status, rng),
                2 => {
                    let mut f = [e.problem.tf];
                    poke(&mut f, rng);
                    e.problem.tf = f[0];
                    poke(&mut e.problem.end, rng);
                    poke(&mut e.problem.start, rng);
                }
                3 => e.problem.intervals = [0, 1, 2, 65536, usize::MAX][rng.below(5)],
                4 => mutate_vec(&mut e.intervals, rng),
                5 if !e.intervals.is_empty() => {
                    let i = rng.below(e.intervals.len());
                    poke(&mut e.intervals[i].q_hi, rng);
                    poke(&mut e.intervals[i].xd_sup, rng);
                }
                _ => {
                    let Some(t) = e.trajectory.as_mut() else {
                        e.trajectory = None;
                        return;
                    };
                    let k = rng.below(t.t.len().max(1));
                    match rng.below(7) {
                        0 => poke(&mut t.t, rng),
                        1 => mutate_vec(&mut t.t, rng),
                        2 => mutate_vec(&mut t.x, rng),
                        3 => mutate_vec(&mut t.tau, rng),
                        4 if k < t.x.len() => poke(&mut t.x[k], rng),
                        5 if k < t.xd.len() => poke(&mut t.xd[k], rng),
                        _ if k < t.xdd.len() => poke(&mut t.xdd[k], rng),
                        _ => {}
                    }
                }
            }
        }
        _ => {}
    }
}

fn mutate_joint(lib: &mut JointLibrary, rng: &mut Rng) {
    let n = lib.entries.len();
    match rng.below(10) {
        0 => lib.robot_name = rng.name(),
        1 => mutate_vec(&mut lib.entries, rng),
        2 => mutate_vec(&mut lib.joint_names, rng),
        3 if !lib.joint_names.is_empty() => {
            let i = rng.below(lib.joint_names.len());
            lib.joint_names[i] = rng.name();
        }
        _ if n > 0 => {
            let e = &mut lib.entries[rng.below(n)];
            match rng.below(9) {
                0 => e.name = rng.name(),
                1 => mutate_status(&mut e.status, rng),
                2 => {
                    poke(&mut e.problem.end.q, rng);
                    poke(&mut e.problem.start.qd, rng);
                    mutate_vec(&mut e.problem.end.qd, rng);
                }
                3 => e.problem.intervals = [0, 1, 2, 65536, usize::MAX][rng.below(5)],
                _ => {
                    let Some(t) = e.trajectory.as_mut() else {
                        return;
                    };
                    match rng.below(8) {
                        0 => poke(&mut t.t, rng),
                        1 => mutate_vec(&mut t.t, rng),
                        2 => mutate_vec(&mut t.q, rng),
                        3 => t.dof = [0, 1, 6, 7, 8, usize::MAX][rng.below(6)],
                        4 => poke(&mut t.q, rng),
                        5 => poke(&mut t.qd, rng),
                        6 => poke(&mut t.qdd, rng),
                        _ => poke(&mut t.tau, rng),
                    }
                }
            }
        }
        _ => {}
    }
}

/// The structured mutation of `bytes`, when they decode as a library (resealed first).
fn mutate_structured(bytes: &[u8], rng: &mut Rng) -> Option<Vec<u8>> {
    let rounds = 1 + rng.below(3);
    if jf::is_joint_library(bytes) {
        let mut lib = jf::from_bytes(&jf::reseal(bytes), "fuzz").ok()?;
        for _ in 0..rounds {
            mutate_joint(&mut lib, rng);
        }
        Some(jf::to_bytes(&lib))
    } else {
        let mut lib = from_bytes(&reseal(bytes), "fuzz").ok()?;
        for _ in 0..rounds {
            mutate_planar(&mut lib, rng);
        }
        Some(to_bytes(&lib))
    }
}

fuzz_mutator!(|data: &mut [u8], size: usize, max_size: usize, seed: u32| {
    let mut rng = Rng::new(seed);
    // one in four: byte mutations, so that the encoding itself is explored too
    if rng.below(4) != 0
        && let Some(out) = mutate_structured(&data[..size], &mut rng)
        && out.len() <= max_size
    {
        data[..out.len()].copy_from_slice(&out);
        return out.len();
    }
    fuzzer_mutate(data, size, max_size)
});

fn exercise_planar(lib: &Library) {
    let r = robots();
    // stored constants as a reader would take them (forged ones included), else the computed
    let constants = match lib.constants.as_ref() {
        Some(c) if deform::constants::is_current(c) => Arc::new(c.clone()),
        _ => r.constants.clone(),
    };
    let Ok(checker) = deform::Checker::new(&r.arm, deform::Settings::default(), constants) else {
        return;
    };
    for entry in lib.entries.iter().take(2) {
        if let Ok(stored) = deform::StoredTrajectory::from_entry(entry) {
            let _ = checker.check(&stored, &deform::Goal::to_end(entry.problem.end));
        }
    }
}

fn exercise_joint(lib: &JointLibrary) {
    // the library's robot by its joint count (a forged count meets the other chain)
    let chain = if lib.joint_names.len() == 6 {
        &robots().ur5
    } else {
        &robots().panda
    };
    let Ok(checker) = deform::JointChecker::new(chain, deform::JointSettings::default()) else {
        return;
    };
    for entry in lib.entries.iter().take(2) {
        if let Ok(stored) = deform::JointStored::from_entry(entry, chain) {
            let _ = checker.check(&stored, &deform::JointGoal::default());
        }
    }
}

fuzz_target!(|data: &[u8]| {
    if jf::is_joint_library(data) {
        if let Ok(lib) = jf::from_bytes(data, "fuzz") {
            let again = jf::to_bytes(&lib);
            let back = jf::from_bytes(&again, "fuzz").expect("a re-encoded joint library loads");
            assert!(jf::to_bytes(&back) == again, "joint encoding is not stable");
            exercise_joint(&lib);
        }
    } else if let Ok(lib) = from_bytes(data, "fuzz") {
        let again = to_bytes(&lib);
        let back = from_bytes(&again, "fuzz").expect("a re-encoded library loads");
        assert!(to_bytes(&back) == again, "encoding is not stable");
        exercise_planar(&lib);
    }
});
