"""Exceptions on bad input: the kind, and the CLI's one-line message."""

import pytest

import lte_motion
from conftest import LIBRARY, ROBOT

PAPER_GOAL = [-0.23, 0.56, 0.64, -0.53, 0.66, 0.03]


def test_hierarchy():
    assert issubclass(lte_motion.BadInput, lte_motion.Error)
    assert issubclass(lte_motion.InternalError, lte_motion.Error)
    assert lte_motion.BadInput.kind == "BadInput" and lte_motion.InternalError.kind == "Internal"


def test_missing_library():
    with pytest.raises(lte_motion.BadInput, match="no-such.lib"):
        lte_motion.Library.open("no-such.lib")
    with pytest.raises(lte_motion.BadInput, match="no-such.lib"):
        lte_motion.Session("no-such.lib", robot=ROBOT)


def test_not_a_library(tmp_path):
    f = tmp_path / "junk.lib"
    f.write_bytes(b"not a library at all" * 10)
    with pytest.raises(lte_motion.BadInput) as e:
        lte_motion.Library.open(str(f))
    assert "\n" not in e.value.args[0] and str(f) in e.value.args[0]


def test_bad_robot_file(tmp_path):
    f = tmp_path / "r.toml"
    f.write_text("[links]\nnonsense = 1\n")
    with pytest.raises(lte_motion.BadInput, match="r.toml"):
        lte_motion.Session(LIBRARY, robot=str(f))


@pytest.mark.parametrize(
    "query, fragment",
    [
        (dict(goal=[5.0, 0.0, 0.0, 0, 0, 0]), "outside the reachable set"),
        (dict(goal=PAPER_GOAL[:5]), "give 6"),
        (dict(goal=[float("nan")] + PAPER_GOAL[1:]), "give a finite number"),
        (dict(goal=PAPER_GOAL, time=-1.0), "--time"),
        (dict(goal=PAPER_GOAL, segments=0), "segments"),
        (dict(goal=PAPER_GOAL, disturbance=-0.1), "d_bar"),
        (dict(goal=PAPER_GOAL, gains=([1.0, 1.0], [1.0, 1.0, 1.0])), "kp has 2 numbers"),
        (dict(goal=PAPER_GOAL, gains=([-1.0, 1.0, 1.0], [1.0, 1.0, 1.0])), "gains"),
        (dict(goal=PAPER_GOAL, fallbacks="gains,bogus"), "--fallbacks"),
        (dict(goal=PAPER_GOAL, entry="no such entry"), "no entry has this name"),
        (dict(goal=PAPER_GOAL, entry=100000), "--entry 100000"),
        (dict(goal=PAPER_GOAL, bound="tight"), "bound"),
    ],
)
def test_bad_query(session, query, fragment):
    with pytest.raises(lte_motion.BadInput) as e:
        session.deform(**query)
    msg = e.value.args[0]
    assert fragment in msg and "\n" not in msg


def test_bad_rate(session):
    r = session.deform(goal=PAPER_GOAL, time=1.0)
    for rate in (0.0, -5.0, float("inf")):
        with pytest.raises(lte_motion.BadInput, match="sample rate"):
            r.sample(rate)
    with pytest.raises(lte_motion.BadInput, match="rows"):
        r.sample(1e9)


def test_entry_key_errors():
    lib = lte_motion.Library.open(LIBRARY)
    with pytest.raises(lte_motion.BadInput, match="108 entries"):
        lib.entry(108)
    with pytest.raises(lte_motion.BadInput, match="no entry is named"):
        lib.entry("nope")
