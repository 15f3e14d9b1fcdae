//! Issue 14 item 7, CLI conventions: `-h` of both tools prints the tool's own about text (it
//! printed the cli crate's description), and a bare `ocp-bake` lists its subcommands. Items 1,
//! 3 and 9, the documents a user's clone holds: every link resolves inside the repository,
//! nothing points outside it, the README stays a guide, and deny.toml records the bincode
//! decision.

use std::process::Command;

fn run(bin: &str, args: &[&str]) -> (Option<i32>, String, String) {
    let o = Command::new(bin).args(args).output().unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn short_help_is_the_tools_own_about_text() {
    for (bin, about) in [
        (env!("CARGO_BIN_EXE_ocp-bake"), "Bake optimal trajectories"),
        (env!("CARGO_BIN_EXE_deform"), "Deform a stored optimal trajectory"),
    ] {
        for flag in ["-h", "--help"] {
            let (code, out, _) = run(bin, &[flag]);
            assert_eq!(code, Some(0));
            assert!(out.starts_with(about), "{bin} {flag}: {out}");
            assert!(!out.contains("The two binaries"), "{bin} {flag}: {out}");
        }
    }
}

#[test]
fn bare_ocp_bake_lists_its_subcommands() {
    let (code, out, err) = run(env!("CARGO_BIN_EXE_ocp-bake"), &[]);
    // clap prints the help on stderr and exits 2, like any usage error
    assert_eq!(code, Some(2), "{out}{err}");
    let text = format!("{out}{err}");
    for sub in ["robot", "merge", "info", "check", "plot"] {
        assert!(text.contains(&format!("  {sub} ")), "{sub}: {text}");
    }
    assert!(text.contains("--config"), "{text}");
}

/// Numbers a user gave are printed with sensible precision: a huge `--time` or `--d-bar` on a
/// joint-space library printed 300-digit times and a 301-digit d_bar in the table.
#[test]
fn huge_numbers_are_printed_in_scientific_form() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    for extra in [["--time", "1e300"], ["--d-bar", "1e300"]] {
        let o = Command::new(env!("CARGO_BIN_EXE_deform"))
            .args([
                "--library",
                "trajectories/panda.lib",
                "--robot",
                "robots/panda.toml",
            ])
            .args(extra)
            .current_dir(&root)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(3), "{text}");
        assert!(
            text.contains("e300") || text.contains("e299"),
            "{extra:?}: {text}"
        );
        for line in text.lines() {
            assert!(
                line.len() < 240,
                "{extra:?}: a {}-character line: {line}",
                line.len()
            );
        }
    }
}

/// The same in the task-space mode's errors: an unreachable 1e300 goal and a 1e300 --rate were
/// printed with all their digits (a 550-character line, a 1 072-character line).
#[test]
fn huge_numbers_in_errors_are_printed_in_scientific_form() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    for args in [
        &["--goal=1e300,0.56,0.64,-0.53,0.66,0.03"][..],
        &[
            "--goal=-0.23,0.56,0.64,-0.53,0.66,0.03",
            "--emit",
            "/tmp/never-written.csv",
            "--rate",
            "1e300",
        ][..],
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_deform"))
            .args(["--library", "trajectories/planar3.lib"])
            .args(args)
            .current_dir(&root)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains("e300") && err.lines().all(|l| l.len() < 300),
            "{args:?}: {err}"
        );
    }
}

fn repo() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The documents a user reads: the README, ARCHITECTURE.md, docs/ and the crates' READMEs.
fn documents() -> Vec<std::path::PathBuf> {
    let root = repo();
    let mut docs = vec![root.join("README.md"), root.join("ARCHITECTURE.md")];
    for dir in ["docs", "crates/python", "crates/campaign"] {
        for e in std::fs::read_dir(root.join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "md") {
                docs.push(p);
            }
        }
    }
    docs
}

#[test]
fn every_document_link_resolves_inside_the_repository() {
    let root = std::fs::canonicalize(repo()).unwrap();
    let mut checked = 0;
    for doc in documents() {
        let text = std::fs::read_to_string(&doc).unwrap();
        let name = doc.display().to_string();
        // the method's source is cited in docs/method.md, never linked out of the clone (the
        // development checkout's folder beside the repository, spelled here at run time)
        let shared = ["..", "shared"].join("/");
        for outside in [
            shared.clone(),
            format!("{}/SPEC", &shared[3..]),
            format!("{}/paper", &shared[3..]),
        ] {
            assert!(
                !text.contains(outside.as_str()),
                "{name} points outside the repository ({outside})"
            );
        }
        for (at, _) in text.match_indices("](") {
            let rest = &text[at + 2..];
            let Some(end) = rest.find(')') else { continue };
            let target = rest[..end].split('#').next().unwrap();
            if target.is_empty()
                || target.contains("://")
                || target.starts_with("mailto:")
                || target.contains(' ')
            {
                continue;
            }
            let path = doc.parent().unwrap().join(target);
            let resolved = std::fs::canonicalize(&path)
                .unwrap_or_else(|e| panic!("{name}: the link ({target}) names no file: {e}"));
            assert!(
                resolved.starts_with(&root),
                "{name}: the link ({target}) leaves the repository"
            );
            checked += 1;
        }
    }
    assert!(checked >= 10, "only {checked} links found: is the parser broken?");
}

#[test]
fn the_readme_is_a_guide_and_the_details_live_in_docs() {
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    for section in [
        "## Set-up on a fresh machine",
        "### Install",
        "## The two tools",
        "## Your own arm",
        "## Failure behaviour",
        "## Layout",
    ] {
        assert!(readme.contains(section), "README lacks {section}");
    }
    // measured figures and output schemas live in docs/, linked from the README
    for doc in ["docs/method.md", "docs/outputs.md", "docs/BENCHMARKS.md"] {
        assert!(
            readme.contains(&format!("]({doc})")),
            "README does not link {doc}"
        );
    }
    assert!(
        readme.len() < 48_000,
        "README is {} bytes: move details to docs/",
        readme.len()
    );
}

#[test]
fn deny_toml_acknowledges_the_bincode_advisory_with_its_reason() {
    let deny = std::fs::read_to_string(repo().join("deny.toml")).unwrap();
    let line = deny
        .lines()
        .find(|l| l.contains("RUSTSEC-2025-0141"))
        .expect("deny.toml acknowledges RUSTSEC-2025-0141 (bincode unmaintained)");
    assert!(
        line.contains("reason") && line.contains("library::format"),
        "{line}"
    );
}
