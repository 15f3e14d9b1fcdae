"""Shared fixtures: the repository root as the working folder (the CLI's default paths are
relative to it), the `deform` and `ocp-bake` binaries the parity tests compare with (in
LTE_BIN_DIR, default target/debug: what scripts/test-python builds), one session."""

import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(os.environ.get("LTE_ROOT", pathlib.Path(__file__).resolve().parents[3]))
LIBRARY = "trajectories/planar3.lib"
ROBOT = "configs/planar3.toml"
BIN_DIR = pathlib.Path(os.environ.get("LTE_BIN_DIR", ROOT / "target" / "debug"))
DEFORM = BIN_DIR / "deform"
OCP_BAKE = BIN_DIR / "ocp-bake"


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
    assert DEFORM.exists(), f"{DEFORM} is missing: cargo test --no-run builds it (or set LTE_BIN_DIR)"
    p = subprocess.run(
        [str(DEFORM), "--library", LIBRARY, "--robot", ROBOT, *args, "--json"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    doc = json.loads(p.stdout) if p.stdout.strip() else None
    return p.returncode, doc, p.stdout, p.stderr
