"""bake and check from Python: a small spec baked, its progress reported, the result equal
to the CLI's bake, checked; bad specs raise."""

import subprocess

import pytest

import lte_motion
from conftest import OCP_BAKE, ROOT


def test_bake_paper(tmp_path):
    out = tmp_path / "paper.lib"
    seen = []
    r = lte_motion.bake("configs/paper.toml", str(out), jobs=1, progress=lambda *a: seen.append(a))
    assert r.entries == 1 and r.solved == 1 and not r.failed and r.kind == "planar3"
    assert seen == [(1, 1, 0, "paper")]
    # the same bytes as the shipped library baked by ocp-bake from the same spec
    assert out.read_bytes() == (ROOT / "trajectories" / "paper.lib").read_bytes()
    lib = lte_motion.Library.open(str(out))
    assert lib.entries[0].name == "paper"
    c = lte_motion.check(str(out), "configs/paper.toml")
    assert c.passed and bool(c) and c.checked == 1 and c.structure is None and not c.drifted


def test_check_sample_and_mismatch():
    c = lte_motion.check("trajectories/planar3.lib", "configs/library.toml", sample=1, jobs=1)
    assert c.passed and c.checked == 1 and c.entries == 108
    wrong = lte_motion.check("trajectories/paper.lib", "configs/library.toml", sample=1)
    assert not wrong.passed and wrong.structure and wrong.checked == 0


SMALL_SPEC = """
robot = "{robot}"
[solver]
max_iter = 200
[defaults]
intervals = 20
start = {{ position = [0.0, 0.30, 0.7853981633974483] }}
end = {{ position = [-0.18, 0.46, 0.7853981633974483], velocity = [-0.40, 0.40, 0.08] }}
[[grid]]
name = "small"
tf = [1.0]
cost = ["effort-above-gravity"]
end_dx = [0.0, 0.05]
end_dy = [0.0]
end_velocity_scale = [1.0]
"""


def small_spec(tmp_path):
    spec = tmp_path / "small.toml"
    spec.write_text(SMALL_SPEC.format(robot=ROOT / "configs" / "planar3.toml"))
    return spec


def test_bake_small_spec_equals_ocp_bake(tmp_path):
    spec = small_spec(tmp_path)
    seen = []
    r = lte_motion.bake(str(spec), str(tmp_path / "py.lib"), jobs=2, progress=lambda *a: seen.append(a))
    assert (r.entries, r.solved, r.reused) == (2, 2, 0)
    assert [s[:3] for s in seen] == [(1, 2, 0), (2, 2, 0)]
    assert sorted(s[3] for s in seen) == sorted(e.name for e in lte_motion.Library.open(str(tmp_path / "py.lib")).entries)
    subprocess.run([str(OCP_BAKE), "--config", str(spec), "--out",
                    str(tmp_path / "cli.lib"), "--jobs", "1"], check=True, capture_output=True)
    assert (tmp_path / "py.lib").read_bytes() == (tmp_path / "cli.lib").read_bytes()
    # a resume reuses both
    again = lte_motion.bake(str(spec), str(tmp_path / "py.lib"), resume=True)
    assert again.reused == 2


def test_progress_exception_stops_the_bake(tmp_path):
    def boom(*_):
        raise ValueError("stop here")

    with pytest.raises(ValueError, match="stop here"):
        lte_motion.bake(str(small_spec(tmp_path)), str(tmp_path / "p.lib"), jobs=1, progress=boom)
    assert not (tmp_path / "p.lib").exists()


def test_bad_spec(tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text("[nonsense]\nx = 1\n")
    with pytest.raises(lte_motion.BadInput) as e:
        lte_motion.bake(str(spec), str(tmp_path / "o.lib"))
    # the message ocp-bake prints
    p = subprocess.run([str(OCP_BAKE), "--config", str(spec), "--out",
                        str(tmp_path / "o.lib")], capture_output=True, text=True)
    assert p.returncode == 2
    assert e.value.args[0] in p.stderr
    with pytest.raises(lte_motion.BadInput, match="bad.toml"):
        lte_motion.check("trajectories/paper.lib", str(spec))
    with pytest.raises(lte_motion.BadInput, match="jobs 0"):
        lte_motion.bake("configs/paper.toml", str(tmp_path / "o.lib"), jobs=0)


def test_bake_refuses_to_write_over_its_spec_and_a_locked_output(tmp_path):
    import fcntl

    spec = small_spec(tmp_path)
    before = spec.read_bytes()
    with pytest.raises(lte_motion.BadInput, match="is the same file as --config"):
        lte_motion.bake(str(spec), str(spec))
    assert spec.read_bytes() == before
    # a second writer of the same output (ocp-bake's lock file beside it) is refused at once
    out = tmp_path / "held.lib"
    with open(tmp_path / ".held.lib.lock", "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(lte_motion.BadInput, match="is writing this file"):
            lte_motion.bake(str(spec), str(out), jobs=1)
    assert not out.exists()
