#!/usr/bin/env python3
"""The joint-space Hermite-Simpson NLP of docs/method.md ("Joint-space OCP") rebuilt in CasADi and
solved by IPOPT, as an outside reference for `collocation::joint` on `panda-reach` and `ur5-reach`.

The dynamics are written here from scratch on purpose: Pinocchio only reads the URDF (joint
placements, axes, inertias, limits; the fingers locked as robots/panda.toml says) and checks the
result numerically; the articulated-body algorithm (Featherstone's ABA, forward dynamics) and the
recursive Newton-Euler algorithm (RNEA, for G(q)) are written below in CasADi SX from those
constants, with the overlay's armature on M's diagonal and F = b qd + kc tanh(qd / v_s). Nothing
here reads the Rust code, so agreement of the optima also checks the Rust chain dynamics.

Run through `scripts/compare-ipopt --joint`, which sets up the virtual environment (CasADi and
Pinocchio from PyPI). Modes:
- side by side (default): one problem and N, IPOPT (and the other set-ups) and ours (the
  `joint_solve` example) interleaved in rounds, medians and ratios as a Markdown table;
- `--golden PATH`: both problems at N = 20/40/80 by IPOPT (expand), the objectives, iterations and
  times into PATH (JSON, written to a temporary file and renamed), and the well-posedness figures
  (objective change with N, active limits, peak velocity / limit) as Markdown.
"""

import argparse
import datetime
import json
import math
import os
import pathlib
import statistics
import subprocess
import sys
import tomllib

import casadi as ca
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from compare_ipopt import SETUPS, digits, provenance  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent

# joint_api.md's reference motions (start at rest), the same data as
# collocation::JointProblem::panda_reach / ur5_reach
PI = math.pi
PROBLEMS = {
    "panda-reach": {
        "robot": "robots/panda.toml",
        "tf": 0.8,
        "start_q": [0.0, -PI / 4, 0.0, -3 * PI / 4, 0.0, PI / 2, PI / 4],
        "end_q": [1.0, -0.35, 0.0, -2.2, 0.0, 1.9, PI / 4],
        "end_qd": [1.2, 0.6, 0.0, 0.6, 0.0, 0.0, 0.0],
        "cost": "effort-above-gravity",
    },
    "ur5-reach": {
        "robot": "robots/ur5.toml",
        "tf": 0.8,
        "start_q": [0.0, -PI / 2, PI / 2, -PI / 2, -PI / 2, 0.0],
        "end_q": [1.2, -1.1, 1.1, -1.5, -PI / 2, 0.0],
        "end_qd": [1.8, 0.6, -0.6, 0.0, 0.0, 0.0],
        "cost": "effort-above-gravity",
    },
}


def fail(msg):
    print(f"compare-ipopt: {msg}", file=sys.stderr)
    sys.exit(2)


# ---------------------------------------------------------------------------------------------
# The robot: constants from Pinocchio's URDF parser, the overlay's motor model
# ---------------------------------------------------------------------------------------------


def load_chain(overlay_path):
    """Constants of the serial chain of a robots/NAME.toml overlay: per joint its parent, placement
    (R, p) in the parent body, kind and axis, body inertia (m, c, I_c), limits, armature,
    friction; gravity. Pinocchio parses the URDF and merges locked and fixed bodies."""
    import pinocchio as pin

    overlay_path = ROOT / overlay_path
    ov = tomllib.loads(overlay_path.read_text())
    full = pin.buildModelFromUrdf(str(overlay_path.parent / ov["urdf"]))
    locked = ov.get("locked", {})
    if locked:
        q_ref = pin.neutral(full)
        ids = []
        for name, value in locked.items():
            jid = full.getJointId(name)
            if jid >= full.njoints or full.joints[jid].nq != 1:
                fail(f"{overlay_path}: locked joint {name} is not a 1-dof joint of the URDF")
            q_ref[full.joints[jid].idx_q] = value
            ids.append(jid)
        model = pin.buildReducedModel(full, ids, q_ref)
    else:
        model = full
    base = model.frames[model.getFrameId(ov["base"])]
    if base.parentJoint != 0 or not np.allclose(base.placement.homogeneous, np.eye(4)):
        fail(f"{overlay_path}: base link {ov['base']} is not the URDF's root frame")
    overrides = ov.get("joint", {})
    joints = []
    for jid in range(1, model.njoints):
        jm = model.joints[jid]
        name = model.names[jid]
        kind = jm.shortname()
        unit = {"X": [1.0, 0, 0], "Y": [0, 1.0, 0], "Z": [0, 0, 1.0]}
        if kind in ("JointModelRX", "JointModelRY", "JointModelRZ"):
            typ, axis = "revolute", unit[kind[-1]]
        elif kind in ("JointModelPX", "JointModelPY", "JointModelPZ"):
            typ, axis = "prismatic", unit[kind[-1]]
        elif kind == "JointModelRevoluteUnaligned":
            typ, axis = "revolute", list(jm.extract().axis)
        elif kind == "JointModelPrismaticUnaligned":
            typ, axis = "prismatic", list(jm.extract().axis)
        else:
            fail(f"{overlay_path}: joint {name} is a {kind}; this reference takes revolute and prismatic joints")
        o = overrides.get(name, {})
        pl = model.jointPlacements[jid]
        inertia = model.inertias[jid]
        iq, iv = jm.idx_q, jm.idx_v
        joints.append({
            "name": name,
            "parent": model.parents[jid] - 1,  # -1: the base
            "R": np.array(pl.rotation),
            "p": np.array(pl.translation),
            "type": typ,
            "axis": np.array(axis, dtype=float),
            "mass": float(inertia.mass),
            "com": np.array(inertia.lever),
            "I_c": np.array(inertia.inertia),
            "q_min": float(o.get("q_min", model.lowerPositionLimit[iq])),
            "q_max": float(o.get("q_max", model.upperPositionLimit[iq])),
            "v_max": float(o.get("v_max", model.velocityLimit[iv])),
            "tau_max": float(o.get("tau_max", model.effortLimit[iv])),
            "armature": float(o.get("armature", 0.0)),
            "viscous": float(o.get("viscous", 0.0)),
            "coulomb": float(o.get("coulomb", 0.0)),
        })
    for j in joints:
        if not (j["tau_max"] > 0 and j["v_max"] > 0 and j["q_min"] <= j["q_max"]):
            fail(f"{overlay_path}: joint {j['name']} has no usable limits (tau_max, v_max, q range)")
    return {
        "name": ov["name"],
        "joints": joints,
        "gravity": np.array(ov["gravity"], dtype=float),
        "vs": float(ov.get("friction_smoothing", 0.1)),
        "pin_model": model,
    }


# ---------------------------------------------------------------------------------------------
# Spatial algebra (Featherstone, 6-vectors ordered (linear, angular) as Pinocchio's) in CasADi
# ---------------------------------------------------------------------------------------------


def skew(v):
    return ca.vertcat(ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]), ca.horzcat(-v[1], v[0], 0))


def rodrigues(axis, angle):
    k = ca.DM(skew(axis.tolist()))
    return ca.DM.eye(3) + ca.sin(angle) * k + (1 - ca.cos(angle)) * ca.mtimes(k, k)


def joint_transform(j, qi):
    """(R, p) of the child joint frame in the parent body at q_i: placement * joint motion."""
    R0, p0 = ca.DM(j["R"]), ca.DM(j["p"])
    if j["type"] == "revolute":
        return ca.mtimes(R0, rodrigues(j["axis"], qi)), p0
    return R0, p0 + ca.mtimes(R0, ca.DM(j["axis"])) * qi


def x_motion(R, p):
    """The 6x6 transform of a motion vector from the parent's frame to the child's (M^-1 act)."""
    Rt = R.T
    return ca.vertcat(ca.horzcat(Rt, -ca.mtimes(Rt, skew(p))), ca.horzcat(ca.SX.zeros(3, 3), Rt))


def cross_motion(v):
    lin, ang = v[0:3], v[3:6]
    return ca.vertcat(ca.horzcat(skew(ang), skew(lin)), ca.horzcat(ca.SX.zeros(3, 3), skew(ang)))


def cross_force(v):
    return -cross_motion(v).T


def spatial_inertia(j):
    m, c, Ic = j["mass"], j["com"], j["I_c"]
    cx = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
    top = np.hstack([m * np.eye(3), -m * cx])
    bottom = np.hstack([m * cx, Ic - m * cx @ cx])
    return ca.DM(np.vstack([top, bottom]))


def motion_subspace(j):
    s = np.zeros(6)
    if j["type"] == "revolute":
        s[3:6] = j["axis"]
    else:
        s[0:3] = j["axis"]
    return ca.DM(s)


def friction(chain, qd):
    return ca.vertcat(*[j["viscous"] * qd[i] + j["coulomb"] * ca.tanh(qd[i] / chain["vs"])
                        for i, j in enumerate(chain["joints"])])


def rnea(chain, q, qd, qdd):
    """M(q) qdd + C(q, qd) qd + G(q) with the armature (no friction): Featherstone's RNEA."""
    js = chain["joints"]
    n = len(js)
    a0 = ca.vertcat(-ca.DM(chain["gravity"]), ca.DM.zeros(3))
    X, S, v, a, f = [], [], [], [], []
    for i, j in enumerate(js):
        R, p = joint_transform(j, q[i])
        X.append(x_motion(R, p))
        S.append(motion_subspace(j))
        vp = ca.SX.zeros(6) if j["parent"] < 0 else v[j["parent"]]
        ap = a0 if j["parent"] < 0 else a[j["parent"]]
        vj = S[i] * qd[i]
        v.append(ca.mtimes(X[i], vp) + vj)
        a.append(ca.mtimes(X[i], ap) + S[i] * qdd[i] + ca.mtimes(cross_motion(v[i]), vj))
        inertia = spatial_inertia(j)
        f.append(ca.mtimes(inertia, a[i]) + ca.mtimes(cross_force(v[i]), ca.mtimes(inertia, v[i])))
    tau = [None] * n
    for i in reversed(range(n)):
        tau[i] = ca.dot(S[i], f[i]) + js[i]["armature"] * qdd[i]
        if js[i]["parent"] >= 0:
            f[js[i]["parent"]] = f[js[i]["parent"]] + ca.mtimes(X[i].T, f[i])
    return ca.vertcat(*tau)


def aba(chain, q, qd, tau):
    """qdd = M(q)^-1 (tau - C(q, qd) qd - G(q)) with the armature: Featherstone's articulated-body
    algorithm (O(n), no matrix inverse in the expression graph). Friction is not included: pass
    tau - F(qd)."""
    js = chain["joints"]
    n = len(js)
    a0 = ca.vertcat(-ca.DM(chain["gravity"]), ca.DM.zeros(3))
    X, S, v, c, IA, pA = [], [], [], [], [], []
    for i, j in enumerate(js):
        R, p = joint_transform(j, q[i])
        X.append(x_motion(R, p))
        S.append(motion_subspace(j))
        vp = ca.SX.zeros(6) if j["parent"] < 0 else v[j["parent"]]
        vj = S[i] * qd[i]
        v.append(ca.mtimes(X[i], vp) + vj)
        c.append(ca.mtimes(cross_motion(v[i]), vj))
        inertia = spatial_inertia(j)
        IA.append(ca.SX(inertia))
        pA.append(ca.mtimes(cross_force(v[i]), ca.mtimes(inertia, v[i])))
    U, D, u = [None] * n, [None] * n, [None] * n
    for i in reversed(range(n)):
        U[i] = ca.mtimes(IA[i], S[i])
        D[i] = ca.dot(S[i], U[i]) + js[i]["armature"]
        u[i] = tau[i] - ca.dot(S[i], pA[i])
        par = js[i]["parent"]
        if par >= 0:
            Ia = IA[i] - ca.mtimes(U[i], U[i].T) / D[i]
            pa = pA[i] + ca.mtimes(Ia, c[i]) + U[i] * u[i] / D[i]
            IA[par] = IA[par] + ca.mtimes(X[i].T, ca.mtimes(Ia, X[i]))
            pA[par] = pA[par] + ca.mtimes(X[i].T, pa)
    a, qdd = [None] * n, [None] * n
    for i, j in enumerate(js):
        ap = a0 if j["parent"] < 0 else a[j["parent"]]
        a_prime = ca.mtimes(X[i], ap) + c[i]
        qdd[i] = (u[i] - ca.dot(U[i], a_prime)) / D[i]
        a[i] = a_prime + S[i] * qdd[i]
    return ca.vertcat(*qdd)


def dynamics_functions(chain):
    n = len(chain["joints"])
    q, qd, qdd, tau = (ca.SX.sym(s, n) for s in ("q", "qd", "qdd", "tau"))
    zero = ca.SX.zeros(n)
    return {
        "rnea": ca.Function("rnea", [q, qd, qdd], [rnea(chain, q, qd, qdd)]),
        "G": ca.Function("G", [q], [rnea(chain, q, zero, zero)]),
        "F": ca.Function("F", [qd], [friction(chain, qd)]),
        "fd": ca.Function("fd", [q, qd, tau], [aba(chain, q, qd, tau - friction(chain, qd))]),
    }


def check_against_pinocchio(chain, d, samples=20, seed=1):
    """Our CasADi RNEA/ABA against Pinocchio's numerics at random states: a wrong axis, sign or
    frame here would make the 'independent' optimum meaningless, so refuse to go on."""
    import pinocchio as pin

    model = chain["pin_model"].copy()
    model.gravity.linear = chain["gravity"]
    for i, j in enumerate(chain["joints"]):
        model.armature[i] = j["armature"]
    data = model.createData()
    rng = np.random.default_rng(seed)
    n = len(chain["joints"])
    worst = 0.0
    for _ in range(samples):
        q = np.array([rng.uniform(max(j["q_min"], -3), min(j["q_max"], 3)) for j in chain["joints"]])
        qd = rng.uniform(-2, 2, n)
        qdd = rng.uniform(-5, 5, n)
        tau = rng.uniform(-20, 20, n)
        ref_tau = pin.rnea(model, data, q, qd, qdd)
        ref_qdd = pin.aba(model, data, q, qd, tau)
        ours_tau = np.array(d["rnea"](q, qd, qdd)).reshape(-1)
        ours_qdd = np.array(d["fd"](q, qd, tau + np.array(d["F"](qd)).reshape(-1))).reshape(-1)
        worst = max(worst, np.max(np.abs(ours_tau - ref_tau)) / (1 + np.max(np.abs(ref_tau))),
                    np.max(np.abs(ours_qdd - ref_qdd)) / (1 + np.max(np.abs(ref_qdd))))
    if worst > 1e-10:
        fail(f"{chain['name']}: the CasADi dynamics disagree with Pinocchio ({worst:.1e} relative); not comparing")
    return worst


# ---------------------------------------------------------------------------------------------
# The NLP
# ---------------------------------------------------------------------------------------------


class JointNlp:
    """The compressed Hermite-Simpson NLP in joint space (3n variables per node: q, qd, tau), with
    the Simpson cost of |tau - G(q)|^2 (or |tau|^2), as `collocation::joint` poses it: torque,
    position and velocity limits of the robot file as variable bounds at every node, the boundary
    states as equalities, start, end and tf as parameters. The interface (problem, bounds,
    equality, guess, node_vector, lifted) is compare_ipopt.Nlp's, so the same solver set-ups run it;
    `lifted` is the same NLP for the OCP solvers (see compare_ipopt.Nlp)."""

    def __init__(self, chain, n, cost_kind, lifted=False, tau_guess="zero"):
        d = dynamics_functions(chain)
        self.d = d
        js = chain["joints"]
        nj = len(js)
        self.nj, self.n, self.lifted, self.tau_guess = nj, n, lifted, tau_guess
        nz = 3 * nj
        self.nz = nz
        z = ca.SX.sym("z", nz)
        qz, qdz, tz = z[0:nj], z[nj:2 * nj], z[2 * nj:nz]
        if cost_kind == "effort-above-gravity":
            cost = ca.sumsqr(tz - d["G"](qz))
        elif cost_kind == "effort":
            cost = ca.sumsqr(tz)
        else:
            fail(f"unknown cost {cost_kind!r}: use effort-above-gravity or effort")
        point = ca.Function("point", [z], [ca.vertcat(qdz, d["fd"](qz, qdz, tz)), cost])
        self.point = point
        p = ca.MX.sym("p", 4 * nj + 1)  # start state, end state, tf
        start, end, h = p[0:2 * nj], p[2 * nj:4 * nj], p[4 * nj] / n
        g, lbg, ubg, eq = [], [], [], []

        def add(expr, lo, hi):
            k = expr.numel()
            g.append(expr)
            lbg.extend([lo] * k)
            ubg.extend([hi] * k)
            eq.extend([lo == hi] * k)

        def defect(zj, zk, pj=None, pk=None):
            # pj, pk: the nodes' (f, L) when already evaluated (each node once, as an expert writes it)
            fj, lj = pj or point(zj)
            fk, lk = pk or point(zk)
            s0, s1 = zj[0:2 * nj], zk[0:2 * nj]
            sc = (s0 + s1) / 2 + h / 8 * (fj - fk)
            uc = (zj[2 * nj:nz] + zk[2 * nj:nz]) / 2
            fc, lc = point(ca.vertcat(sc, uc))
            add(s1 - s0 - h / 6 * (fj + 4 * fc + fk), 0, 0)
            return h / 6 * (lj + 4 * lc + lk)

        node_lb = [j["q_min"] for j in js] + [-j["v_max"] for j in js] + [-j["tau_max"] for j in js]
        node_ub = [j["q_max"] for j in js] + [j["v_max"] for j in js] + [j["tau_max"] for j in js]
        self.node_lb, self.node_ub = np.array(node_lb), np.array(node_ub)
        X = [ca.MX.sym(f"z{k}", nz) for k in range(n + 1)]
        obj = 0
        if not lifted:
            xs, lbx, ubx = X, node_lb * (n + 1), node_ub * (n + 1)
            at_node = [point(x) for x in X]
            for j in range(n):
                obj += defect(X[j], X[j + 1], at_node[j], at_node[j + 1])
            add(X[0][0:2 * nj] - start, 0, 0)
            add(X[n][0:2 * nj] - end, 0, 0)
        else:
            U = [ca.MX.sym(f"u{k}", nz) for k in range(n)]
            xs, lbx, ubx = [], [], []
            for k in range(n + 1):
                xs.append(X[k])
                lbx += node_lb
                ubx += node_ub
                if k < n:
                    xs.append(U[k])
                    lbx += [-np.inf] * nz
                    ubx += [np.inf] * nz
            for k in range(n + 1):
                if k < n:
                    add(X[k + 1] - U[k], 0, 0)
                if k == 0:
                    add(X[0][0:2 * nj] - start, 0, 0)
                if k == n:
                    add(X[n][0:2 * nj] - end, 0, 0)
                if k < n:
                    obj += defect(X[k], U[k])
        self.problem = {"x": ca.vertcat(*xs), "p": p, "f": obj, "g": ca.vertcat(*g)}
        self.bounds = {"lbx": np.array(lbx), "ubx": np.array(ubx), "lbg": np.array(lbg), "ubg": np.array(ubg)}
        self.equality = eq
        self.solver = None

    def node_guess(self, start, end):
        """q and qd linear in time between the boundary states; tau zero, or G(q) of the guess."""
        nj, n = self.nj, self.n
        gs = np.zeros((self.nz, n + 1))
        for k in range(n + 1):
            s = k / n
            gs[0:2 * nj, k] = (1 - s) * np.asarray(start) + s * np.asarray(end)
            if self.tau_guess == "gravity":
                gs[2 * nj:, k] = np.array(self.d["G"](gs[0:nj, k])).reshape(-1)
        return gs

    def guess(self, start, end):
        gs = self.node_guess(start, end)
        if not self.lifted:
            return gs.T.reshape(-1)
        parts = []
        for k in range(self.n + 1):
            parts.append(gs[:, k])
            if k < self.n:
                parts.append(gs[:, k + 1])
        return np.concatenate(parts)

    def node_vector(self, x):
        x = np.asarray(x).reshape(-1)
        if not self.lifted:
            return x
        return np.concatenate([x[2 * self.nz * k:2 * self.nz * k + self.nz] for k in range(self.n + 1)])


def boundary(prob):
    nj = len(prob["start_q"])
    start = np.array(prob["start_q"] + [0.0] * nj)
    end = np.array(prob["end_q"] + prob["end_qd"])
    return start, end


def solve(nlp, prob):
    """One solve from the linear guess, with its figures (compare_ipopt.run_once's, plus the node arrays)."""
    from compare_ipopt import run_once

    start, end = boundary(prob)
    res = run_once(nlp, start, end, prob["tf"])
    if res.get("z") is not None:
        res["nodes"] = np.asarray(res["z"]).reshape(nlp.n + 1, nlp.nz)
    try:
        st = nlp.solver.stats()
        # where the solve's time goes: CasADi's function evaluations (the Lagrangian Hessian of
        # the expanded graph dominates) and the rest (the solver's own linear algebra)
        parts = {k[len("t_wall_"):]: v for k, v in st.items()
                 if k.startswith("t_wall_nlp_") and isinstance(v, float) and v > 0}
        if parts:
            rest = st["t_wall_total"] - sum(parts.values())
            res["phases"] = " ".join(f"{k} {v * 1e3:.1f}" for k, v in parts.items()) + f" solver {rest * 1e3:.1f}"
    except (RuntimeError, KeyError):
        pass
    return res


def limit_figures(chain, nlp, nodes, tol=1e-6):
    """Active limits at the optimum (within tol of a bound, scaled by the bound's size) and the peak
    |qd_i| / v_max_i and |tau_i| / tau_max_i per joint."""
    nj = nlp.nj
    js = chain["joints"]
    active = []
    for k in range(nodes.shape[0]):
        for i in range(nlp.nz):
            lo, hi, x = nlp.node_lb[i], nlp.node_ub[i], nodes[k, i]
            # boundary nodes' q and qd are fixed by the equalities, not by limits
            if (k == 0 or k == nodes.shape[0] - 1) and i < 2 * nj:
                continue
            scale = max(1.0, abs(lo) if np.isfinite(lo) else 1.0, abs(hi) if np.isfinite(hi) else 1.0)
            if x - lo <= tol * scale or hi - x <= tol * scale:
                what = ("q", "qd", "tau")[i // nj]
                active.append(f"node {k} {what}[{i % nj}] ({js[i % nj]['name']})")
    vel = [float(np.max(np.abs(nodes[:, nj + i])) / js[i]["v_max"]) for i in range(nj)]
    tor = [float(np.max(np.abs(nodes[:, 2 * nj + i])) / js[i]["tau_max"]) for i in range(nj)]
    return active, vel, tor


# ---------------------------------------------------------------------------------------------
# Modes
# ---------------------------------------------------------------------------------------------


def ipopt_version():
    """IPOPT's and its linear solver's versions, from the banner of a one-variable solve in a child
    process (IPOPT prints it to the C stdout, which Python cannot capture in-process)."""
    code = ("import casadi as ca; x = ca.SX.sym('x'); "
            "ca.nlpsol('s', 'ipopt', {'x': x, 'f': x**2}, {'ipopt': {'print_level': 5}, 'print_time': False})(x0=1)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout
    for line in out.splitlines():
        if line.startswith("This is Ipopt version"):
            return line[len("This is "):].strip().rstrip(".")
    return "IPOPT (version not reported)"


def golden_mode(a):
    """Both problems at N = 20/40/80 by IPOPT (expand, MUMPS, tol 1e-8): objectives into a JSON file
    for the Rust test, well-posedness figures as Markdown."""
    out = {
        "what": "Objectives of the joint-space reference problems by IPOPT on the same Hermite-Simpson NLP "
                "(scripts/compare-ipopt --joint-golden; dynamics in CasADi from Pinocchio's URDF data, "
                "independent of the Rust code)",
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d"),
        "generated": provenance(),
        "casadi": ca.__version__,
        "pinocchio": __import__("pinocchio").__version__,
        "ipopt": f"{ipopt_version()}; expand: true, tol = constr_viol_tol = {a.tol:g}",
        "initial_guess": "q, qd linear in time; tau " + ("G(q) of the guess" if a.tau_guess == "gravity" else "zero"),
        "problems": {},
    }
    lines = [f"## Joint-space reference problems by IPOPT: {provenance()}", ""]
    for name in a.problems:
        prob = PROBLEMS[name]
        chain = load_chain(prob["robot"])
        entry = {"robot": prob["robot"], "tf": prob["tf"], "cost": prob["cost"], "intervals": {}}
        objectives = {}
        lines += [f"### `{name}`", "",
                  "| N | status | objective | iterations | t_wall_total (s) | max violation | active limits |"
                  " peak qd/v_max (joint) | peak tau/tau_max (joint) |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for n in a.golden_intervals:
            nlp = JointNlp(chain, n, prob["cost"], tau_guess=a.tau_guess)
            if n == a.golden_intervals[0]:
                worst = check_against_pinocchio(chain, nlp.d)
                print(f"{name}: CasADi RNEA/ABA vs Pinocchio: worst relative difference {worst:.1e}",
                      file=sys.stderr)
            from compare_ipopt import set_solver

            set_solver(nlp, "ipopt-expand", a.tol, a.verbose)
            res = solve(nlp, prob)
            if not res["success"]:
                fail(f"{name} N = {n}: IPOPT did not converge ({res['status']}); no golden file written")
            active, vel, tor = limit_figures(chain, nlp, res["nodes"])
            iv, it = int(np.argmax(vel)), int(np.argmax(tor))
            objectives[n] = res["objective"]
            entry["intervals"][str(n)] = {
                "objective": res["objective"],
                "iterations": res["iterations"],
                "t_wall_total_s": round(res["t_wall"], 4),
                "max_violation": float(f"{res['max_violation']:.2e}"),
                "active_limits": len(active),
                "peak_velocity_ratio": [round(v, 6) for v in vel],
                "peak_torque_ratio": [round(t, 6) for t in tor],
            }
            lines.append(f"| {n} | {res['status']} | {res['objective']:.12f} | {res['iterations']} | "
                         f"{res['t_wall']:.3f} | {res['max_violation']:.1e} | {len(active)} | "
                         f"{vel[iv]:.3f} ({iv + 1}) | {tor[it]:.3f} ({it + 1}) |")
            print(f"{name} N = {n}: objective {res['objective']:.12f}, {res['iterations']} iterations, "
                  f"{res['t_wall']:.3f} s", file=sys.stderr)
        ns = a.golden_intervals
        changes = {f"{ns[k]}->{ns[k + 1]}": abs(objectives[ns[k + 1]] - objectives[ns[k]]) / abs(objectives[ns[k + 1]])
                   for k in range(len(ns) - 1)}
        entry["relative_objective_change"] = {k: float(f"{v:.3e}") for k, v in changes.items()}
        out["problems"][name] = entry
        lines += ["", "Relative objective change: " + ", ".join(f"{k}: {v:.1e}" for k, v in changes.items()), ""]
    text = json.dumps(out, indent=2) + "\n"
    tmp = a.golden + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, a.golden)
    print("\n".join(lines))


def run_ours(binary, name, n):
    """One solve by our SQP through the joint_solve example (its own timer, set-up included)."""
    out = subprocess.run([binary, "--problem", name, "--intervals", str(n), "--reps", "1"],
                         check=True, capture_output=True, text=True)
    d = dict(line.split(None, 1) for line in out.stdout.splitlines() if line.strip())
    return {
        "status": d["status"].strip(),
        "success": d["solved"].strip() == "true",
        "objective": float(d["objective"]),
        "iterations": int(d["iterations"]),
        "t_wall": float(d["median_s"]),
        "max_violation": float(d["max_defect"]),
        "phases": d.get("phases_ms", "").strip(),
    }


def side_by_side_mode(a):
    from compare_ipopt import set_solver

    name = a.problems[0]
    prob = PROBLEMS[name]
    chain = load_chain(prob["robot"])
    setups = [s for s in a.solvers.split(",") if s]
    for s in setups:
        if s not in SETUPS and s != "ours":
            fail(f"unknown solver set-up {s!r}: choose from ours,{','.join(SETUPS)}")
    if "ours" in setups and not a.ours_bin:
        fail("solver 'ours' needs --ours-bin (the joint_solve example)")
    nlps = {}
    for s in setups:
        if s != "ours" and SETUPS[s][0] not in nlps:
            nlps[SETUPS[s][0]] = JointNlp(chain, a.intervals, prob["cost"], SETUPS[s][0], a.tau_guess)
    worst = check_against_pinocchio(chain, next(iter(nlps.values())).d) if nlps else float("nan")
    runs = {s: [] for s in setups}
    current = {}
    for rnd in range(a.reps):
        for s in setups:
            if s == "ours":
                runs[s].append(run_ours(a.ours_bin, name, a.intervals))
                continue
            nlp = nlps[SETUPS[s][0]]
            if current.get(id(nlp)) != s:
                set_solver(nlp, s, a.tol, a.verbose and rnd == 0)
                current[id(nlp)] = s
            runs[s].append(solve(nlp, prob))
    print(f"## `{name}`, N = {a.intervals}: {provenance()}")
    print()
    print(f"Medians of {a.reps} interleaved rounds; times are each solver's own wall clock of the solve "
          f"(IPOPT/fatrop/sqpmethod: CasADi's t_wall_total; ours: the SQP with its set-up). Initial guess: "
          f"q, qd linear in time, tau {a.tau_guess}. CasADi dynamics vs Pinocchio: {worst:.0e} relative.")
    print()
    ours = runs.get("ours")
    ours_t = statistics.median(x["t_wall"] for x in ours) if ours else None
    ours_f = ours[-1]["objective"] if ours else None
    print("| solver | status | objective | digits vs ours | iterations | max violation | t_wall median (ms) "
          "| ours / this |")
    print("|---|---|---|---|---|---|---|---|")
    for s in setups:
        xs = runs[s]
        t = statistics.median(x["t_wall"] for x in xs)
        x0 = xs[-1]
        status = x0["status"] + ("" if x0["success"] else " (failed)")
        dig = "" if ours_f is None or s == "ours" or not x0["success"] else f"{digits(x0['objective'], ours_f):.1f}"
        ratio = "" if ours_t is None or s == "ours" or not x0["success"] else f"{ours_t / t:.3f}"
        print(f"| {s} | {status} | {x0['objective']:.12f} | {dig} | {x0['iterations']} | "
              f"{x0['max_violation']:.1e} | {t * 1e3:.1f} (min {min(x['t_wall'] for x in xs) * 1e3:.1f}) | {ratio} |")
    print()
    for s in setups:
        e = runs[s][-1].get("error")
        if e:
            print(f"- {s}: {e}")
    for s in setups:
        if runs[s][-1].get("phases"):
            print(f"- {s}, phases of the last solve (ms): {runs[s][-1]['phases']}")
    if a.ours_z:
        z = np.loadtxt(a.ours_z).reshape(-1)
        for s in setups:
            r0 = runs[s][-1]
            if s != "ours" and r0["success"] and r0.get("z") is not None and z.size == r0["z"].size:
                print(f"- max |z_ours - z_{s}| = {np.max(np.abs(z - r0['z'])):.1e}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--problem", default="panda-reach", help="panda-reach, ur5-reach or all")
    ap.add_argument("--intervals", type=int, default=40)
    ap.add_argument("--reps", type=int, default=5, help="interleaved rounds (medians reported)")
    ap.add_argument("--tol", type=float, default=1e-8)
    ap.add_argument("--solvers", default="ours,ipopt-expand",
                    help="comma-separated set-ups: ours," + ",".join(SETUPS))
    ap.add_argument("--tau-guess", default="gravity", choices=["zero", "gravity"],
                    help="torque of the initial guess: zero or G(q) of the linear guess")
    ap.add_argument("--verbose", action="store_true", help="print the solvers' logs of the first round")
    ap.add_argument("--ours-bin", help="the joint_solve example binary")
    ap.add_argument("--ours-z", help="solution vector the joint_solve example dumped")
    ap.add_argument("--golden", help="golden mode: write the N = 20/40/80 objectives of both problems here")
    ap.add_argument("--golden-intervals", default="20,40,80")
    a = ap.parse_args()
    if a.problem == "all":
        a.problems = sorted(PROBLEMS)
    elif a.problem in PROBLEMS:
        a.problems = [a.problem]
    else:
        fail(f"unknown problem {a.problem!r}: use {', '.join(sorted(PROBLEMS))} or all")
    a.golden_intervals = [int(x) for x in a.golden_intervals.split(",")]
    if a.golden:
        golden_mode(a)
    else:
        if len(a.problems) != 1:
            fail("the side-by-side run takes one problem: give --problem panda-reach or ur5-reach")
        side_by_side_mode(a)


if __name__ == "__main__":
    main()
