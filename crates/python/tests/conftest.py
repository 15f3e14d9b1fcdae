"""Shared fixtures: the repository root as the working folder (the CLI's default paths are
relative to it), the release `deform` binary the parity tests compare with, one session."""

import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(os.environ.get("LTE_ROOT", pathlib.Path(__file__).resolve().parents[3]))
LIBRARY = "trajectories/planar3.lib"
ROBOT = "configs/planar3.toml"
DEFORM = ROOT / "target" / "release" / "deform"


@pytest.fixture(autouse=True)
def _at_root(monkeypatch):
    monkeypatch.chdir(ROOT)


@pytest.fixture(scope="session")
def session():
    import lte_motion

    os.chdir(ROOT)
    return lte_motion.Session(LIBRARY, robot=ROBOT)


def run_cli(args):
    """`deform ARGS --json`: (exit code, parsed document or None, stderr)."""
    assert DEFORM.exists(), f"{DEFORM} is missing: cargo build --release --bin deform"
    p = subprocess.run(
        [str(DEFORM), "--library", LIBRARY, "--robot", ROBOT, *args, "--json"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    doc = json.loads(p.stdout) if p.stdout.strip() else None
    return p.returncode, doc, p.stdout, p.stderr
