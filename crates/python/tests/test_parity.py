"""`Report.to_dict()` equals `deform --json` (same keys, same values) on the README's queries
and on 100 random goals; refused queries raise with the binary's message."""

import random

import pytest

import lte_motion
from conftest import LIBRARY, run_cli

PAPER_GOAL = [-0.23, 0.56, 0.64, -0.53, 0.66, 0.03]


def fmt(v):
    return ",".join(repr(float(x)) for x in v)


def cli_args(goal, start=None, time=None, disturbance=None, segments=None, refine_budget=None,
             fallbacks=None, entry=None, gains=None):
    a = [f"--goal={fmt(goal)}"]
    if start is not None:
        a.append(f"--start={fmt(start)}")
    if time is not None:
        a += ["--time", repr(float(time))]
    if disturbance is not None:
        a += ["--disturbance", repr(float(disturbance))]
    if segments is not None:
        a += ["--segments", str(segments)]
    if refine_budget is not None:
        a += ["--refine-budget", str(refine_budget)]
    if fallbacks is not None:
        a += ["--fallbacks", fallbacks]
    if entry is not None:
        a += ["--entry", str(entry)]
    if gains is not None:
        a += [f"--kp={fmt(gains[0])}", f"--kv={fmt(gains[1])}"]
    return a


def assert_parity(session, **query):
    code, doc, stdout, stderr = run_cli(cli_args(**query))
    if code == 2:
        # refused by the binary: the bindings refuse it with the same line
        with pytest.raises(lte_motion.BadInput) as err:
            session.deform(**query)
        assert stderr.strip() == f"deform: error: {err.value.args[0]}"
        assert err.value.kind == "BadInput"
        return None
    assert code in (0, 3), stderr
    report = session.deform(**query)
    assert report.to_dict() == doc
    # the very bytes, too
    assert report.to_json() + "\n" == stdout
    assert report.feasible == (code == 0)
    return report


README_QUERIES = [
    # README "Set-up": the paper's deformation query (docs/method.md §4)
    dict(goal=PAPER_GOAL, time=1.0),
    # README "The two tools": the flags at their defaults, spelled out
    dict(goal=PAPER_GOAL, time=1.0, disturbance=0.01, segments=16),
    # README "deform --json": no --time (the entry's tf)
    dict(goal=PAPER_GOAL),
    # README "The two tools": a larger refinement budget
    dict(goal=PAPER_GOAL, time=1.0, refine_budget=4096),
    # d_bar = 0 (README "Figures": paper-deform at d_bar 0.01 / 0)
    dict(goal=PAPER_GOAL, time=1.0, disturbance=0.0),
    # a given start, entry and gains, without fallbacks
    dict(goal=PAPER_GOAL, start=[-0.45, 0.25, 0.79, 0.0, 0.0, 0.0], time=1.1, entry=3, fallbacks="none",
         gains=([1369.0, 1089.0, 841.0], [74.0, 66.0, 58.0])),
    # too fast: infeasible, the fallbacks run (their record is in the document)
    dict(goal=PAPER_GOAL, time=0.3),
    dict(goal=PAPER_GOAL, time=0.3, fallbacks="none"),
]


@pytest.mark.parametrize("query", README_QUERIES, ids=range(len(README_QUERIES)))
def test_readme_queries(session, query):
    assert_parity(session, **query)


def test_readme_paper_query_is_feasible(session):
    r = assert_parity(session, goal=PAPER_GOAL, time=1.0)
    assert r.feasible and r.verdict == {"kind": "feasible"}
    assert r.verdict_line.startswith("verdict: FEASIBLE")


def test_infeasible_is_a_report(session):
    r = session.deform(goal=PAPER_GOAL, time=0.3, fallbacks="none")
    assert not r.feasible
    assert r.verdict["kind"] != "feasible" and r.margin < 0
    assert r.verdict == r.to_dict()["verdict"]
    assert r.to_dict()["exit_code"] == 3


def random_goals(n, seed):
    """Ends around the library's entries' ends (position within 25 cm and 0.4 rad, velocity
    within 0.5 of the stored), motion times 0.25-1.4 s: feasible, infeasible (too fast, the
    fallbacks run) and refused (unreachable) queries, on purpose."""
    lib = lte_motion.Library.open(LIBRARY)
    ends = [e.problem["end"] for e in lib.entries if e.status == "solved"]
    rng = random.Random(seed)
    for _ in range(n):
        end = rng.choice(ends)
        goal = [end[0] + rng.uniform(-0.25, 0.25), end[1] + rng.uniform(-0.25, 0.25),
                end[2] + rng.uniform(-0.4, 0.4)] + [v + rng.uniform(-0.5, 0.5) for v in end[3:]]
        yield dict(goal=goal, time=round(rng.uniform(0.25, 1.4), 3))


def test_random_goals(session):
    outcomes = {"feasible": 0, "infeasible": 0, "refused": 0}
    for q in random_goals(100, seed=16):
        r = assert_parity(session, **q)
        outcomes["refused" if r is None else "feasible" if r.feasible else "infeasible"] += 1
    # a draw that exercises one branch only would not test parity much
    assert min(outcomes.values()) >= 3, outcomes
