"""Joint-space sessions (issue 16): `Report.to_dict()` equals `deform --json` on a joint-space
library (the Panda's and the UR5's shipped libraries) on the README's queries and on 20 random
goals per arm; the arrays' shapes and dtypes (n = 7 and 6); bad input raises with the
binary's message."""

import json
import random
import subprocess

import numpy as np
import pytest

import lte_motion
from conftest import DEFORM, ROOT

ARMS = {
    "panda": ("trajectories/panda.lib", "robots/panda.toml", 7),
    "ur5": ("trajectories/ur5.lib", "robots/ur5.toml", 6),
}
FLAGS = dict(goal="--goal-q", start="--start-q", time="--time", disturbance="--d-bar",
             segments="--segments", refine_budget="--refine-budget", entry="--entry",
             goal_pose="--goal-pose", goal_twist="--goal-twist")
# README "Other arms": a Panda goal joint state, and a tip pose with a twist
PANDA_GOAL = [1.0, -0.35, 0, -2.2, 0, 1.9, 0.785, 1.2, 0.6, 0, 0.6, 0, 0, 0]
PANDA_POSE = [0.2454, 0.3822, 0.5291, 3.1416, -0.05, 1.0]
PANDA_TWIST = [-0.353, 0.459, 0.019, 0, 0, 1.2]


@pytest.fixture(scope="module")
def sessions():
    return {arm: lte_motion.Session(lib, robot=robot) for arm, (lib, robot, _) in ARMS.items()}


def cli(arm, query, *extra):
    lib, robot, _ = ARMS[arm]
    args = [str(DEFORM), "--library", lib, "--robot", robot]
    for k, v in query.items():
        if isinstance(v, (list, tuple)):
            args.append(f"{FLAGS[k]}=" + ",".join(repr(float(x)) for x in v))
        else:
            args += [FLAGS[k], repr(v) if isinstance(v, float) else str(v)]
    p = subprocess.run([*args, *extra], cwd=ROOT, capture_output=True, text=True, check=False)
    return p.returncode, p.stdout, p.stderr


def assert_parity(sessions, arm, **query):
    code, stdout, stderr = cli(arm, query, "--json")
    s = sessions[arm]
    if code == 2:
        with pytest.raises(lte_motion.BadInput) as err:
            s.deform(**query)
        assert stderr.strip() == f"deform: error: {err.value.args[0]}"
        return None
    assert code in (0, 3), stderr
    r = s.deform(**query)
    assert r.to_dict() == json.loads(stdout)
    assert r.to_json() + "\n" == stdout
    assert r.feasible == (code == 0) and r.kind == "joint"
    return r


README_QUERIES = [
    ("panda", dict(goal=PANDA_GOAL, time=0.8, disturbance=1.2)),
    ("panda", dict(goal_pose=PANDA_POSE, goal_twist=PANDA_TWIST)),
    ("panda", dict()),
    ("panda", dict(goal=PANDA_GOAL, time=0.2)),  # too fast: infeasible in fact
    ("panda", dict(entry=2, start=[0, 0, 0, -1.5, 0, 1.5, 0.785] + [0] * 7)),
    ("ur5", dict()),
    ("ur5", dict(segments=8, refine_budget=32)),
    ("ur5", dict(entry="0", disturbance=0.5, time=1.5)),
]


@pytest.mark.parametrize("arm, query", README_QUERIES, ids=range(len(README_QUERIES)))
def test_readme_queries(sessions, arm, query):
    assert_parity(sessions, arm, **query)


def random_goals(arm, n, seed):
    """Ends around the library's entries' end states (q within 0.15 rad, qdot within 0.3 rad/s),
    motion times 0.6-1.4 tf, d_bar 0 or 1: feasible and not feasible queries (seed 16: 13 and
    7 on the Panda, 15 and 5 on the UR5); refusals are test_bad_input's."""
    lib = lte_motion.Library.open(ARMS[arm][0])
    rng = random.Random(seed)
    solved = [i for i, e in enumerate(lib.entries) if e.status == "solved"]
    for _ in range(n):
        e = lib.entry(rng.choice(solved))
        q = e.q[-1] + np.array([rng.uniform(-0.15, 0.15) for _ in range(lib.dof)])
        qd = e.qd[-1] + np.array([rng.uniform(-0.3, 0.3) for _ in range(lib.dof)])
        tf = float(e.t[-1])
        yield dict(goal=[float(x) for x in np.concatenate([q, qd])],
                   time=round(rng.uniform(0.6, 1.4) * tf, 3), disturbance=rng.choice([0.0, 1.0]))


@pytest.mark.parametrize("arm", ARMS)
def test_random_goals(sessions, arm):
    outcomes = {"feasible": 0, "not feasible": 0, "refused": 0}
    for q in random_goals(arm, 20, seed=16):
        r = assert_parity(sessions, arm, **q)
        outcomes["refused" if r is None else "feasible" if r.feasible else "not feasible"] += 1
    assert outcomes["feasible"] >= 2 and outcomes["not feasible"] + outcomes["refused"] >= 2, outcomes


@pytest.mark.parametrize("arm", ARMS)
def test_shapes_and_dtypes(sessions, arm):
    n = ARMS[arm][2]
    s = sessions[arm]
    assert s.kind == "joint" and s.dof == n and len(s.joint_names) == n and s.tau_max.shape == (n,)
    r = s.deform()
    d = r.to_dict()
    m = len(d["report"]["intervals"])
    assert r.joint_names == d["joint_names"] == s.joint_names
    for a in (r.t0, r.t1, r.tau_paper):
        assert a.shape == (m,) and a.dtype == np.float64
    for a in (r.torque_lo, r.torque_hi, r.tau_bound, r.margins, r.relative_margins, r.q_lo, r.q_hi,
              r.qd_abs, r.qdd_abs):
        assert a.shape == (m, n) and a.dtype == np.float64
    for a in (r.tau_max, r.e_max, r.edot_max, r.u_max):
        assert a.shape == (n,) and a.dtype == np.float64
    np.testing.assert_array_equal(r.torque_hi, np.array([i["torque_hi"] for i in d["report"]["intervals"]]))
    np.testing.assert_allclose(r.margins, r.tau_max - r.tau_bound)
    # the smallest relative margin is the report's
    assert abs(r.relative_margins.min() - r.margin) < 1e-12
    b = r.binding
    assert r.relative_margins[b["interval"], b["joint"]] == pytest.approx(b["relative_margin"], abs=1e-12)
    assert r.verdict == d["report"]["verdict"] and r.verdict["kind"] in ("feasible", "torque_limit", "joint_limit")
    assert r.entry == d["selection"]["entry"] and r.entry_index == d["selection"]["index"]
    assert not r.rescued and r.fallback is None and r.decided_by == "sound"
    t, q, qd, qdd, tau = r.sample(100)
    rows = t.shape[0]
    assert rows >= 2 and t[0] == 0.0 and t[-1] == r.motion_time
    for a in (q, qd, qdd, tau):
        assert a.shape == (rows, n) and a.dtype == np.float64 and np.all(np.isfinite(a))
    # the feed-forward torque lies in the sound enclosure of its interval (d = 0 is inside)
    k = np.searchsorted(r.t1, t, side="left").clip(0, m - 1)
    assert np.all(tau <= r.torque_hi[k] + 1e-9) and np.all(tau >= r.torque_lo[k] - 1e-9)
    # planar3's attributes say what to use instead
    with pytest.raises(AttributeError, match="joint-space report"):
        r.tau_sound


def test_sample_matches_emit(sessions, tmp_path):
    out = tmp_path / "m.json"
    code, _, err = cli("panda", dict(goal=PANDA_GOAL, time=0.8), "--emit", str(out), "--rate", "50")
    assert code == 0, err
    emitted = json.loads(out.read_text())["samples"]
    t, q, qd, qdd, tau = sessions["panda"].deform(goal=PANDA_GOAL, time=0.8).sample(50)
    assert len(emitted) == t.shape[0]
    np.testing.assert_array_equal(t, [s["t"] for s in emitted])
    np.testing.assert_array_equal(tau, [s["tau"] for s in emitted])
    np.testing.assert_array_equal(q, [s["q"] for s in emitted])


def test_the_carried_robot_is_used_and_a_given_one_checked():
    s = lte_motion.Session("trajectories/panda.lib")
    assert (s.robot, s.dof) == ("panda", 7) and "carried by the library" in s.robot_file
    with pytest.raises(lte_motion.BadInput, match="differs from the robot .* in name: `ur5` vs `panda`"):
        lte_motion.Session("trajectories/panda.lib", robot="robots/ur5.toml")
    with pytest.raises(lte_motion.BadInput, match="not a planar3 file"):
        lte_motion.Session("trajectories/panda.lib", robot="configs/planar3.toml")


@pytest.mark.parametrize(
    "query, fragment",
    [
        (dict(goal=PANDA_GOAL[:12]), "give 14 (q1..q7, then qdot1..qdot7)"),
        (dict(goal=[float("nan")] + PANDA_GOAL[1:]), "give a finite number"),
        (dict(goal=[float("inf")] + PANDA_GOAL[1:]), "give a finite number"),
        (dict(goal=[9.0] + PANDA_GOAL[1:]), "is outside its limits"),
        (dict(goal=PANDA_GOAL[:7] + [50.0] + PANDA_GOAL[8:]), "is outside its limits"),
        (dict(start=[0.0] * 13), "give 14"),
        (dict(goal_pose=[5.0, 5.0, 5.0, 0, 0, 0]), "--goal-pose: IK did not reach"),
        (dict(goal_pose=PANDA_POSE[:5]), "give 6"),
        (dict(goal_twist=PANDA_TWIST), "needs goal_pose"),
        (dict(goal=PANDA_GOAL, goal_pose=PANDA_POSE), "give one end"),
        (dict(time=-1.0), "--time"),
        (dict(segments=0), "segments"),
        (dict(entry="no such entry"), "no such entry"),
        (dict(gains=([1.0] * 7, [1.0] * 7)), "gains"),
        (dict(fallbacks="none"), "fallbacks"),
        (dict(bound="paper"), "bound"),
    ],
)
def test_bad_input(sessions, query, fragment):
    with pytest.raises(lte_motion.BadInput) as e:
        sessions["panda"].deform(**query)
    assert fragment in e.value.args[0] and "\n" not in e.value.args[0]


def test_out_of_limits_message_is_the_clis(sessions):
    goal = [9.0] + PANDA_GOAL[1:]
    code, _, err = cli("panda", dict(goal=goal))
    assert code == 2
    with pytest.raises(lte_motion.BadInput) as e:
        sessions["panda"].deform(goal=goal)
    assert err.strip() == f"deform: error: {e.value.args[0]}"


def test_planar3_session_refuses_joint_arguments():
    s = lte_motion.Session("trajectories/planar3.lib", robot="configs/planar3.toml")
    with pytest.raises(lte_motion.BadInput, match="goal_pose"):
        s.deform(goal=[-0.23, 0.56, 0.64, -0.53, 0.66, 0.03], goal_pose=PANDA_POSE)
    with pytest.raises(lte_motion.BadInput, match="goal"):
        s.deform()
