"""numpy shapes and dtypes of libraries, entries, reports and samples."""

import numpy as np

import lte_motion
from conftest import LIBRARY

PAPER_GOAL = [-0.23, 0.56, 0.64, -0.53, 0.66, 0.03]


def test_library_outline():
    lib = lte_motion.Library.open(LIBRARY)
    assert lib.kind == "planar3" and lib.robot == "planar3" and lib.dof == 3
    assert len(lib) == len(lib.entries) == 108
    e = lib.entries[5]
    assert e.index == 5 and e.status == "solved" and e.reason is None
    assert isinstance(e.objective, float) and e.objective > 0
    assert set(e.problem) >= {"start", "end", "tf", "intervals", "cost"}


def test_entry_arrays():
    lib = lte_motion.Library.open(LIBRARY)
    by_index = lib.entry(7)
    by_name = lib.entry(lib.entries[7].name)
    n = lib.entries[7].problem["intervals"] + 1
    for e in (by_index, by_name):
        assert e.t.shape == (n,) and e.t.dtype == np.float64
        for a in (e.x, e.xd, e.xdd, e.tau):
            assert a.shape == (n, 3) and a.dtype == np.float64
        assert e.q is None and e.qd is None
    np.testing.assert_array_equal(by_index.x, by_name.x)
    # the stored start and end are the problem's boundary states
    p = lib.entries[7].problem
    np.testing.assert_allclose(by_index.x[0], p["start"][:3], atol=1e-7)
    np.testing.assert_allclose(by_index.x[-1], p["end"][:3], atol=1e-7)
    assert by_index.t[0] == 0.0 and abs(by_index.t[-1] - p["tf"]) < 1e-12


def test_joint_library():
    lib = lte_motion.Library.open("trajectories/panda.lib")
    assert lib.kind == "joint" and lib.dof == 7 and len(lib.joint_names) == 7
    e = lib.entry(0)
    n = e.t.shape[0]
    for a in (e.q, e.qd, e.qdd, e.tau):
        assert a.shape == (n, 7) and a.dtype == np.float64
    assert e.x is None


def test_report_arrays(session):
    r = session.deform(goal=PAPER_GOAL, time=1.0)
    n = r.to_dict()["grid"]["intervals"]
    for a in (r.t0, r.t1, r.tau_paper):
        assert a.shape == (n,) and a.dtype == np.float64
    for a in (r.tau_sound, r.tau_paper_joint, r.margins, r.relative_margins, r.e, r.edot, r.u):
        assert a.shape == (n, 3) and a.dtype == np.float64
    assert r.q2_range.shape == (n, 2)
    assert r.tau_max.shape == (3,)
    np.testing.assert_allclose(r.margins, r.tau_max - r.tau_sound)
    assert abs(r.relative_margins.min() - r.margin) < 1e-15
    assert np.all(r.t1 > r.t0) and r.t0[0] == 0.0 and abs(r.t1[-1] - 1.0) < 1e-12
    d = r.to_dict()["intervals"]
    np.testing.assert_array_equal(r.tau_sound, np.array([i["tau_sound"] for i in d]))


def test_sample(session):
    r = session.deform(goal=PAPER_GOAL, time=1.0)
    t, q, qd, qdd, tau = r.sample(100)
    assert t.shape == (101,) and t[0] == 0.0 and t[-1] == 1.0
    for a in (q, qd, qdd, tau):
        assert a.shape == (101, 3) and a.dtype == np.float64 and np.all(np.isfinite(a))
    # the feed-forward torque stays under the sound bound of its interval
    k = np.searchsorted(r.t1, t, side="right").clip(0, len(r.t1) - 1)
    assert np.all(np.abs(tau) <= r.tau_sound[k] + 1e-9)
    # a rate that is not a multiple: t_h is the last row
    t2, *_ = r.sample(3.5)
    np.testing.assert_array_equal(t2, [0.0, 1 / 3.5, 2 / 3.5, 3 / 3.5, 1.0])


def test_sample_matches_emit(session, tmp_path):
    import subprocess

    from conftest import DEFORM, ROBOT

    out = tmp_path / "m.csv"
    subprocess.run([str(DEFORM), "--library", LIBRARY, "--robot", ROBOT,
                    "--goal=-0.23,0.56,0.64,-0.53,0.66,0.03", "--time", "1.0",
                    "--emit", str(out), "--rate", "50"], check=True, capture_output=True)
    # '#' lines state the guarantee's conditions, then the header row
    data = [l for l in out.read_text().splitlines() if not l.startswith("#")]
    rows = np.loadtxt(data[1:], delimiter=",")
    t, q, qd, qdd, tau = session.deform(goal=PAPER_GOAL, time=1.0).sample(50)
    np.testing.assert_array_equal(rows, np.column_stack([t, q, qd, qdd, tau]))
