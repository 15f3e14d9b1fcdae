//! The committed libraries are bakes of their specs as this build hashes them: the same robot,
//! entries, order and problem hashes (every solver setting). A change of any setting that can
//! change a result fails here until the libraries are re-baked.

use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn the_shipped_libraries_match_their_specs() {
    for (lib, spec) in [
        ("trajectories/planar3.lib", "configs/library.toml"),
        ("trajectories/paper.lib", "configs/paper.toml"),
    ] {
        let spec = bake::BakeSpec::from_file(&root().join(spec)).expect("the shipped spec");
        let lib = library::read(&root().join(lib)).expect("the shipped library");
        assert_eq!(
            bake::check_structure(&lib, &spec),
            None,
            "{}",
            spec.path.display()
        );
        assert!(
            lib.entries
                .iter()
                .zip(&spec.entries)
                .all(|(e, s)| e.problem_hash == s.hash)
        );
    }
}

/// Issue 18's acceptance on the shipped task-space libraries: every entry solved and a verified
/// strict local minimum (second-order check), every start of the multi-start recorded (the
/// spec's guess first, then each grid neighbour of the spec), and the stored objective the
/// lowest of the solved starts (ties to the earlier start).
#[test]
fn the_shipped_libraries_hold_verified_minima_and_their_best_start() {
    for (lib, spec) in [
        ("trajectories/planar3.lib", "configs/library.toml"),
        ("trajectories/paper.lib", "configs/paper.toml"),
    ] {
        let spec = bake::BakeSpec::from_file(&root().join(spec)).expect("the shipped spec");
        let lib = library::read(&root().join(lib)).expect("the shipped library");
        for (e, s) in lib.entries.iter().zip(&spec.entries) {
            let o = &e.optimality;
            assert_eq!(e.status, library::EntryStatus::Solved, "{}", e.name);
            assert_eq!(o.second_order, library::SecondOrder::LocalMinimum, "{}", e.name);
            // The first round: the spec's guess, then every neighbour (one- and two-axis steps)
            // in spec order; the second round: some one-axis neighbours' results, in spec order.
            let tried: Vec<library::Start> = o.starts.iter().map(|r| r.start).collect();
            let round1: Vec<library::Start> = std::iter::once(library::Start::Spec)
                .chain(s.neighbours.iter().map(|n| n.start))
                .collect();
            assert_eq!(tried[..round1.len().min(tried.len())], round1[..], "{}", e.name);
            let refined: Vec<library::Start> = s
                .axis_neighbours()
                .filter_map(|n| match n.start {
                    library::Start::Neighbour { axis, step } => Some(library::Start::Refined { axis, step }),
                    _ => None,
                })
                .collect();
            let mut rest = tried[round1.len()..].iter();
            assert!(
                rest.all(|t| refined.contains(t)),
                "{}: second-round starts {:?} not among {refined:?}",
                e.name,
                &tried[round1.len()..]
            );
            let won = o.winning_start().expect("a winner");
            assert!(won.solved && won.objective == e.solve.objective, "{}", e.name);
            let objectives: Vec<Option<f64>> =
                o.starts.iter().map(|r| r.solved.then_some(r.objective)).collect();
            assert_eq!(
                bake::lowest_objective(&objectives),
                o.winner.map(|w| w as usize),
                "{}",
                e.name
            );
        }
    }
}
