//! Bad input to `deform`: every case exits 2 with one line on stderr naming the problem and
//! the fix, writes nothing and never panics.
mod deform_util;
use deform_util::*;
use library::{EntryStatus, Library};

/// `deform --library <test lib> <args>` must fail as bad input with all `needles`.
fn bad(args: &[&str], needles: &[&str]) -> String {
    let lib = lib_args();
    let mut all: Vec<&str> = vec![&lib[0], &lib[1]];
    all.extend_from_slice(args);
    assert_input_error(&all, needles)
}

#[test]
fn numbers_that_are_not_finite_or_miscounted() {
    bad(
        &["--goal=nan,0.56,0.64,-0.53,0.66,0.03"],
        &["--goal", "number 1", "finite"],
    );
    bad(
        &["--goal=-0.23,0.56,inf,-0.53,0.66,0.03"],
        &["--goal", "number 3", "finite"],
    );
    bad(&["--goal=-0.23,0.56,0.64"], &["--goal takes 6", "got 3"]);
    bad(
        &["--goal=-0.23,0.56,0.64,-0.53,0.66,0.03,1"],
        &["--goal takes 6", "got 7"],
    );
    bad(
        &["--goal=-0.23,0.56,x,-0.53,0.66,0.03"],
        &["--goal", "`x`", "not a number"],
    );
    bad(&[GOAL, "--start=0,0.3,0.78"], &["--start takes 6", "got 3"]);
    bad(&[GOAL, "--time", "NaN"], &["--time", "finite"]);
    bad(&[GOAL, "--disturbance", "inf"], &["--disturbance", "finite"]);
    bad(&[GOAL, "--kp", "1369,1089"], &["--kp takes 3", "got 2"]);
    bad(&[GOAL, "--kv", "74,66,58,1"], &["--kv takes 3", "got 4"]);
}

#[test]
fn out_of_range_settings() {
    bad(&[GOAL, "--time", "0"], &["--time 0", "must be > 0 s"]);
    bad(&[GOAL, "--time", "-1"], &["--time -1", "must be > 0 s"]);
    bad(&[GOAL, "--segments", "0"], &["--segments 0", "1..=65536"]);
    bad(&[GOAL, "--segments", "-3"], &["--segments -3", "1..=65536"]);
    bad(
        &[GOAL, "--segments", "many"],
        &["--segments", "not a whole number"],
    );
    bad(
        &[GOAL, "--disturbance", "-0.01"],
        &["--disturbance -0.01", "must be >= 0"],
    );
    bad(&[GOAL, "--kp", "1369,0,841"], &["--kp", "gain 2", "must be > 0"]);
    bad(&[GOAL, "--kv", "-74,66,58"], &["--kv", "gain 1", "must be > 0"]);
}

#[test]
fn goals_outside_the_reachable_set_or_the_workspace() {
    // 1.35 m from the base: the arm reaches 0.7 m
    bad(
        &["--goal=1,1,0,0,0,0"],
        &["--goal", "end pose", "outside the reachable set", "reaches only"],
    );
    bad(
        &[GOAL, "--start=1,1,0,0,0,0"],
        &["--start", "start pose", "outside the reachable set"],
    );
    // reachable with the elbow almost straight (q2 = 0.10 < q2_min = 0.15)
    bad(
        &["--goal=0.1,0.6991,0,0,0,0"],
        &["--goal", "outside the workspace", "q2 = 0.10", "[0.1500, 2.9916]"],
    );
}

#[test]
fn libraries_that_cannot_be_used() {
    let dir = test_dir("libraries");
    // missing
    let missing = dir.join("missing.lib");
    assert_input_error(
        &["--library", missing.to_str().unwrap(), GOAL],
        &["missing.lib", "cannot read the library"],
    );
    // not a library, and a library with one flipped byte
    let junk = dir.join("junk.lib");
    std::fs::write(&junk, b"this is not a library").unwrap();
    assert_input_error(
        &["--library", junk.to_str().unwrap(), GOAL],
        &["junk.lib", "not a trajectory library"],
    );
    // (a flipped byte in the index; one in an entry the query does not use is left alone, see
    // deform_lazy_load.rs)
    let mut bytes = std::fs::read(library()).unwrap();
    bytes[library::format::HEADER_LEN + 10] ^= 0x5a;
    let corrupt = dir.join("corrupt.lib");
    std::fs::write(&corrupt, &bytes).unwrap();
    assert_input_error(
        &["--library", corrupt.to_str().unwrap(), GOAL],
        &["corrupt.lib", "checksum mismatch in its index", "corrupt"],
    );
    // another robot: the same arm with a stronger wrist motor
    let text = std::fs::read_to_string(robot_file()).unwrap();
    let other = text.replace("tau_max = 1.5", "tau_max = 2.0");
    assert_ne!(text, other);
    let robot = dir.join("other.toml");
    std::fs::write(&robot, other).unwrap();
    let lib = lib_args();
    // (a library that carries its robot names the parameter: tests/carried_robot.rs)
    assert_input_error(
        &[&lib[0], &lib[1], "--robot", robot.to_str().unwrap(), GOAL],
        &["other.toml", "the robot", "was baked for"],
    );
    // empty, and without a solved entry
    let base = library::read(library()).unwrap();
    let empty = dir.join("empty.lib");
    library::write(
        &empty,
        &Library {
            entries: vec![],
            ..base.clone()
        },
    )
    .unwrap();
    assert_input_error(
        &["--library", empty.to_str().unwrap(), GOAL],
        &["empty.lib", "no entries"],
    );
    let mut failed = base.clone();
    for e in &mut failed.entries {
        e.status = EntryStatus::Failed {
            reason: "did not converge".into(),
        };
        e.trajectory = None;
        e.intervals.clear();
    }
    let none = dir.join("failed.lib");
    library::write(&none, &failed).unwrap();
    assert_input_error(
        &["--library", none.to_str().unwrap(), GOAL],
        &["failed.lib", "none of the library's"],
    );
    // --entry naming a failed entry of a library that has solved ones
    let mut mixed = base.clone();
    let mut f = failed.entries[0].clone();
    f.name = "broken".into();
    mixed.entries.push(f);
    let mixed_path = dir.join("mixed.lib");
    library::write(&mixed_path, &mixed).unwrap();
    assert_input_error(
        &[
            "--library",
            mixed_path.to_str().unwrap(),
            GOAL,
            "--entry",
            "broken",
        ],
        &["--entry", "`broken` failed to solve", "did not converge"],
    );
    // ... while the nearest-entry choice skips it
    run_code(&["--library", mixed_path.to_str().unwrap(), GOAL], 0);
}

#[test]
fn entries_and_output_files_that_do_not_exist() {
    bad(
        &[GOAL, "--entry", "no-such-entry"],
        &["--entry no-such-entry", "no entry has this name"],
    );
    bad(&[GOAL, "--entry", "100000"], &["--entry 100000", "indices 0..="]);
    let dir = test_dir("outputs");
    let txt = dir.join("motion.txt");
    bad(
        &[GOAL, "--emit", txt.to_str().unwrap()],
        &["--emit", "*.csv, *.json or *.yaml"],
    );
    let csv = dir.join("motion.csv");
    bad(
        &[GOAL, "--emit", csv.to_str().unwrap(), "--rate", "0"],
        &["--rate 0", "> 0 Hz"],
    );
    let nowhere = dir.join("no/such/folder/motion.csv");
    bad(
        &[GOAL, "--emit", nowhere.to_str().unwrap()],
        &["--emit", "does not exist"],
    );
    let png = dir.join("plot.png");
    bad(&[GOAL, "--plot", png.to_str().unwrap()], &["--plot", "*.svg"]);
    assert!(
        std::fs::read_dir(&dir).unwrap().next().is_none(),
        "nothing may be written on bad input"
    );
}

#[test]
fn split_depth_and_tolerance_out_of_range() {
    for d in ["9", "-1", "x", "2.5"] {
        bad(&[GOAL, "--split-depth", d], &["--split-depth", "0..=8"]);
    }
    for t in ["0", "-0.1"] {
        bad(&[GOAL, "--split-tolerance", t], &["--split-tolerance", "> 0"]);
    }
    bad(
        &[GOAL, "--split-tolerance", "nan"],
        &["--split-tolerance", "finite"],
    );
}
