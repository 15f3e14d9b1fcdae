//! `ocp-bake export` (issue 14 item 5): the export read back equals the library, value for
//! value, in JSON and CSV, for a planar3 and a joint-space library; its refusals.
#![cfg(unix)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn export(args: &[&str]) -> (Option<i32>, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_ocp-bake"))
        .arg("export")
        .args(args)
        .current_dir(root())
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Per entry with a trajectory: (name, t, rows of state ++ velocity ++ acceleration ++ torque).
type Nodes = Vec<(String, Vec<f64>, Vec<Vec<f64>>)>;

fn library_nodes(path: &Path) -> Nodes {
    if library::format::joint::is_joint_library_file(path) {
        let lib = library::format::joint::read(path).unwrap();
        lib.entries
            .iter()
            .filter_map(|e| {
                let t = e.trajectory.as_ref()?;
                let rows = (0..t.nodes())
                    .map(|k| [t.q_at(k), t.qd_at(k), t.qdd_at(k), t.tau_at(k)].concat())
                    .collect();
                Some((e.name.clone(), t.t.clone(), rows))
            })
            .collect()
    } else {
        let lib = library::read(path).unwrap();
        lib.entries
            .iter()
            .filter_map(|e| {
                let t = e.trajectory.as_ref()?;
                let rows = (0..t.t.len())
                    .map(|k| [t.x[k], t.xd[k], t.xdd[k], t.tau[k]].concat())
                    .collect();
                Some((e.name.clone(), t.t.clone(), rows))
            })
            .collect()
    }
}

fn json_nodes(text: &str) -> Nodes {
    let doc: serde_json::Value = serde_json::from_str(text).unwrap();
    assert_eq!(doc["schema_version"], 1);
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    doc["entries"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| !e["nodes"].is_null())
        .map(|e| {
            let n = &e["nodes"];
            let t: Vec<f64> = n["t"].as_array().unwrap().iter().map(f).collect();
            let rows = (0..t.len())
                .map(|k| {
                    ["state", "velocity", "acceleration", "torque"]
                        .iter()
                        .flat_map(|c| n[c][k].as_array().unwrap().iter().map(f))
                        .collect()
                })
                .collect();
            (e["name"].as_str().unwrap().to_string(), t, rows)
        })
        .collect()
}

fn csv_nodes(text: &str) -> Nodes {
    let mut out: Nodes = Vec::new();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header = lines.next().unwrap();
    assert!(header.starts_with("entry,index,node,t,"), "{header}");
    for line in lines {
        // the shipped names hold no comma, so a plain split reads them
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells.len(), header.split(',').count(), "{line}");
        let (name, t) = (cells[0].to_string(), cells[3].parse::<f64>().unwrap());
        let row: Vec<f64> = cells[4..].iter().map(|c| c.parse().unwrap()).collect();
        match out.last_mut() {
            Some((n, ts, rows)) if *n == name => {
                ts.push(t);
                rows.push(row);
            }
            _ => out.push((name, vec![t], vec![row])),
        }
    }
    out
}

#[test]
fn the_export_reads_back_to_the_library_exactly() {
    for lib in ["trajectories/paper.lib", "trajectories/panda.lib"] {
        let want = library_nodes(&root().join(lib));
        assert!(!want.is_empty());
        let (code, json, err) = export(&[lib]);
        assert_eq!(code, Some(0), "{err}");
        assert_eq!(json_nodes(&json), want, "{lib} JSON");
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("x.csv");
        let (code, so, err) = export(&[lib, "--format", "csv", "-o", out.to_str().unwrap()]);
        assert_eq!(code, Some(0), "{err}");
        assert!(so.is_empty());
        let csv = std::fs::read_to_string(&out).unwrap();
        assert!(csv.starts_with("# ocp-bake export, schema_version 1"), "{csv}");
        assert_eq!(csv_nodes(&csv), want, "{lib} CSV");
    }
    // one entry by index, with the joint names in the header
    let (code, csv, _) = export(&["trajectories/panda.lib", "--entry", "1", "--format", "csv"]);
    assert_eq!(code, Some(0));
    assert!(csv.contains("q_panda_joint1,") && csv.contains(",tau_panda_joint7\n"));
    let want = library_nodes(&root().join("trajectories/panda.lib"));
    assert_eq!(csv_nodes(&csv), vec![want[1].clone()]);
}

#[test]
fn bad_exports_are_refused_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let copy = dir.path().join("paper.lib");
    std::fs::copy(root().join("trajectories/paper.lib"), &copy).unwrap();
    let before = std::fs::read(&copy).unwrap();
    let c = copy.to_str().unwrap();
    for (args, needle, code) in [
        (vec![c, "-o", c], "is the same file as LIB", 2),
        (vec![c, "--entry", "7"], "indices 0..=0", 2),
        (vec![c, "--entry", "nope"], "no entry has this name", 2),
        (vec!["Cargo.toml"], "not a trajectory library", 2),
        (vec![c, "-o", "/nonexistent-dir/x.json"], "nothing was written", 2),
    ] {
        let (got, so, err) = export(&args);
        assert_eq!(got, Some(code), "{args:?}: {err}");
        assert!(
            so.is_empty() && err.contains(needle) && err.lines().count() == 1,
            "{args:?}: {err}"
        );
    }
    assert_eq!(std::fs::read(&copy).unwrap(), before, "the input is untouched");
    // stdout full: exit 1, never a panic
    let o = Command::new("sh")
        .arg("-c")
        .arg(format!("exec \"$0\" export {c} >/dev/full"))
        .arg(env!("CARGO_BIN_EXE_ocp-bake"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("cannot write the export to stdout") && !err.contains("panicked"),
        "{err}"
    );
}
