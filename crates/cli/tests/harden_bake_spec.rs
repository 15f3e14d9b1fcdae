//! Issue 15, the `ocp-bake` side, specs: arrays of the wrong length (item 5), a grid too large
//! to bake (item 9) and `--resume` with a spec that drops entries (item 11). Each case failed
//! on the main branch before (extra numbers silently dropped with exit 0, minutes of silence
//! on a 1e8-entry grid, a resume that threw away 107 of 108 entries with exit 0).
mod bake_util;
use bake_util::*;
use std::path::Path;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn robot() -> String {
    robot_file().display().to_string().replace('\\', "/")
}

#[test]
fn arrays_of_the_wrong_length_name_the_key_and_the_line() {
    let d = tempfile::tempdir().unwrap();
    let h = format!("robot = \"{}\"\n[defaults]\ntf = 1.0\nintervals = 10\n", robot());
    let start = "start = { position = [0.0, 0.30, 0.7853981633974483] }\n";
    let end = "end = { position = [-0.18, 0.46, 0.785] }\n";
    let cases: Vec<(String, &str, &str)> = vec![
        // too long: the 6-number position and the 4-number velocity baked before
        (
            format!(
                "{h}{end}[[problem]]\nname = \"a\"\nstart = {{ position = [0.0, 0.30, 0.7853981633974483, 1.0, 2.0, 3.0] }}\n"
            ),
            "bad.toml:8:",
            "`position` takes 3 numbers (x, y, phi), got 6",
        ),
        (
            format!(
                "{h}{start}[[problem]]\nname = \"a\"\n[problem.end]\nposition = [-0.18, 0.46, 0.785]\nvelocity = [0.1, 0.2, 0.3, 0.4]\n"
            ),
            "bad.toml:10:",
            "`velocity` takes 3 numbers (xd, yd, phid), got 4",
        ),
        // too short, in a grid and in [defaults]
        (
            format!("{h}{start}[[grid]]\nname = \"g\"\nend = {{ position = [-0.18, 0.46] }}\n"),
            "bad.toml:8:",
            "`position` takes 3 numbers (x, y, phi), got 2",
        ),
        (
            format!(
                "robot = \"{}\"\n[defaults]\ntf = 1.0\nstart = {{ position = [0.0, 0.30, 0.785], velocity = [] }}\n{end}[[problem]]\nname = \"a\"\n",
                robot()
            ),
            "bad.toml:4:",
            "`velocity` takes 3 numbers (xd, yd, phid), got 0",
        ),
    ];
    for (text, at, what) in cases {
        let spec = write(d.path(), "bad.toml", &text);
        let out = d.path().join("o.lib");
        let line = assert_input_error(&["--config", s(&spec), "--out", s(&out)], &[at, what]);
        assert!(line.contains("give exactly 3"), "{line}");
        assert!(!out.exists());
    }
}

/// A grid with lists of these lengths (numbers spaced so that every pose is reachable and the
/// names differ).
fn grid(lengths: [usize; 4]) -> String {
    let list = |n: usize, step: f64| {
        (0..n)
            .map(|i| format!("{:.7}", i as f64 * step))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let tfs = (0..lengths[0])
        .map(|i| format!("{:.6}", 1.0 + i as f64 * 1e-4))
        .collect::<Vec<_>>()
        .join(", ");
    format!(
        "robot = \"{}\"\n[defaults]\nintervals = 10\nstart = {{ position = [0.0, 0.30, 0.785] }}\n\n[[problem]]\nname = \"p\"\ntf = 1.0\nend = {{ position = [-0.18, 0.46, 0.785] }}\n\n[[grid]]\nname = \"huge\"\nend = {{ position = [-0.18, 0.46, 0.785] }}\ntf = [{tfs}]\nend_dx = [{}]\nend_dy = [{}]\nend_dphi = [{}]\n",
        robot(),
        list(lengths[1], 1e-6),
        list(lengths[2], 1e-6),
        list(lengths[3], 1e-6)
    )
}

#[test]
fn a_grid_beyond_the_entry_limit_is_refused_with_its_count() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o.lib");
    // 1e8 entries: counted, not expanded (this ran for minutes, silently)
    let spec = write(d.path(), "huge.toml", &grid([100, 100, 100, 100]));
    let line = assert_input_error(
        &["--config", s(&spec), "--out", s(&out)],
        &[
            "huge.toml:12:",
            "`grid[0]`",
            "expands to 100000000 entries",
            "100000001 with the entries before it",
            "at most 100000",
            "split the bake",
        ],
    );
    assert!(!line.contains("panicked"), "{line}");
    // one past the limit with the [[problem]] before it
    let spec = write(d.path(), "edge.toml", &grid([10, 100, 100, 1]));
    assert_input_error(
        &["--config", s(&spec), "--out", s(&out)],
        &["expands to 100000 entries", "100001 with the entries before it"],
    );
    assert!(!out.exists());
}

#[test]
fn a_large_grid_says_how_large_before_expanding_it() {
    let d = tempfile::tempdir().unwrap();
    // 2001 entries, of which one shard of one entry is baked (and fails at one iteration)
    let spec = write(d.path(), "big.toml", &grid([1, 20, 10, 10]));
    let out = d.path().join("o.lib");
    let (_, se) = run_ok(
        &[
            "--config",
            s(&spec),
            "--out",
            s(&out),
            "--shard",
            "0/2001",
            "--max-iter",
            "1",
        ],
        3,
    );
    let first = se.lines().next().unwrap();
    assert!(
        first.ends_with("big.toml: 2001 entries; expanding and checking them"),
        "{se}"
    );
    assert!(se.contains("2001 entries; planning"), "{se}");
    assert!(
        se.contains("1 entries, shard 0/2001 = entries 0..1 of 2001"),
        "{se}"
    );
}

#[test]
fn resume_with_a_spec_that_drops_entries_is_refused_unless_pruned() {
    let d = tempfile::tempdir().unwrap();
    let four = write(d.path(), "four.toml", &small_spec(""));
    let out = d.path().join("o.lib");
    bake(&four, &out, &["--jobs", "2"]);
    let before = std::fs::read(&out).unwrap();
    // one problem, none of the four: resuming over the library would keep only it
    let one = write(
        d.path(),
        "one.toml",
        &format!(
            "robot = \"{}\"\n[[problem]]\nname = \"paper\"\ntf = 1.0\nintervals = 10\nstart = {{ position = [0.0, 0.30, 0.7853981633974483] }}\nend = {{ position = [-0.18, 0.46, 0.7853981633974483] }}\n",
            robot()
        ),
    );
    let line = assert_input_error(
        &["--config", s(&one), "--out", s(&out), "--resume"],
        &[
            "--resume",
            "o.lib hold 4 entries that this spec (and shard) does not define",
            "`t/tf=0.9/effort-above-gravity/dx=+0`, `t/tf=0.9/effort-above-gravity/dx=+0.02`, `t/tf=1/effort-above-gravity/dx=+0` and 1 more",
            "would drop them",
            "--prune",
        ],
    );
    assert!(!line.contains("panicked"));
    assert_eq!(std::fs::read(&out).unwrap(), before, "the library is untouched");
    // a shard that leaves entries out drops them too
    assert_input_error(
        &[
            "--config",
            s(&four),
            "--out",
            s(&out),
            "--resume",
            "--shard",
            "0/2",
        ],
        &["hold 2 entries", "`t/tf=1/effort-above-gravity/dx=+0`"],
    );
    // the same spec with another iteration limit re-solves the entries under their names:
    // nothing is dropped, so no refusal
    let (so, _) = bake(&four, &out, &["--resume", "--max-iter", "150", "--jobs", "2"]);
    assert!(so.contains("reused 0 entries"), "{so}");
    std::fs::write(&out, &before).unwrap();
    // --prune: said, then done
    let (so, se) = bake(&one, &out, &["--resume", "--prune"]);
    assert!(
        se.contains(
            "--prune: dropping 4 entries of the resumed files that this spec (and shard) does not define"
        ),
        "{se}"
    );
    assert!(so.contains("1 entries, 0 reused, 1 solved now"), "{so}");
    assert_eq!(library::read(&out).unwrap().entries.len(), 1);
    // --prune needs --resume
    let o = run(&["--config", s(&one), "--out", s(&out), "--prune"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--resume"));
}
