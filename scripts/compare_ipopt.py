#!/usr/bin/env python3
"""The docs/method.md §3 Hermite-Simpson NLP rebuilt in CasADi and solved by IPOPT (and by CasADi's
structure-aware solvers), as an outside reference for the objective, the optimum and the wall
time of our own solver.

Everything is derived here from scratch on purpose: the robot data (limits included) come from
the same TOML file as the Rust code, but M, C qdot and G come from the Lagrangian by CasADi's
symbolic derivatives (not from the Rust closed form), so agreement of the optima also checks the
dynamics. Run through `scripts/compare-ipopt`, which sets up the virtual environment.

Two modes:
- problem mode (default): `paper` by every solver set-up and by ours, interleaved in rounds
  (each round runs every solver once, so load drifts hit all alike), medians and ratios, as a
  Markdown table with date, commit and load;
- library mode (`--library-json`, the output of `ocp-bake info --json`): every entry's NLP by
  IPOPT (expand) from the initial guess of docs/method.md §3, its objective against the stored one, as a Markdown table.
"""

import argparse
import datetime
import json
import math
import os
import statistics
import subprocess
import sys
import tomllib

import casadi as ca
import numpy as np


def load_robot(path):
    with open(path, "rb") as f:
        spec = tomllib.load(f)
    links = spec["link"]
    key = lambda k: [float(l[k]) for l in links]  # noqa: E731
    return {
        "g": float(spec["gravity"]),
        "vs": float(spec["friction_smoothing"]),
        "l": key("length"),
        "m": key("mass"),
        "c": key("com"),
        "I": key("inertia"),
        "b": key("viscous"),
        "kc": key("coulomb"),
        "arm": key("armature"),
        "tmax": key("tau_max"),
        "q2": (float(spec["workspace"]["q2_min"]), float(spec["workspace"]["q2_max"])),
    }


def dynamics_functions(r):
    """M(q), C(q, qd) qd, G(q), FK, J, Jdot qd by Lagrange with CasADi's derivatives."""
    q = ca.SX.sym("q", 3)
    qd = ca.SX.sym("qd", 3)
    th = ca.vertcat(q[0], q[0] + q[1], q[0] + q[1] + q[2])  # absolute link angles
    l, m, c, inertia = r["l"], r["m"], r["c"], r["I"]
    kin, pot = 0, 0
    joint = ca.SX.zeros(2)
    for i in range(3):
        d = ca.vertcat(ca.cos(th[i]), ca.sin(th[i]))
        com = joint + c[i] * d
        v = ca.jtimes(com, q, qd)
        thd = ca.jtimes(th[i], q, qd)
        kin += 0.5 * m[i] * ca.dot(v, v) + 0.5 * inertia[i] * thd**2 + 0.5 * r["arm"][i] * qd[i] ** 2
        pot += m[i] * r["g"] * com[1]
        joint = joint + l[i] * d
    tip = ca.vertcat(joint, th[2])
    dkin_dqd = ca.gradient(kin, qd)
    mass = ca.jacobian(dkin_dqd, qd)  # kinetic energy is quadratic in qd
    # d/dt dT/dqd - dT/dq = M qdd + (d/dq dT/dqd) qd - dT/dq
    cqd = ca.jtimes(dkin_dqd, q, qd) - ca.gradient(kin, q)
    grav = ca.gradient(pot, q)
    jac = ca.jacobian(tip, q)
    jdqd = ca.jtimes(ca.mtimes(jac, qd), q, qd)
    return {
        "M": ca.Function("M", [q], [ca.simplify(mass)]),
        "Cqd": ca.Function("Cqd", [q, qd], [cqd]),
        "G": ca.Function("G", [q], [grav]),
        "FK": ca.Function("FK", [q], [tip]),
        "J": ca.Function("J", [q], [jac]),
        "Jdqd": ca.Function("Jdqd", [q, qd], [jdqd]),
    }


def point_function(r, d, cost_kind="effort-above-gravity"):
    """(xddot, L, q2) of one grid point z = (x, xdot, tau): docs/method.md §3's task-space dynamics."""
    z = ca.SX.sym("z", 9)
    x, y, phi = z[0], z[1], z[2]
    xd, tau = z[3:6], z[6:9]
    l1, l2, l3 = r["l"]
    wx, wy = x - l3 * ca.cos(phi), y - l3 * ca.sin(phi)
    c2 = (wx**2 + wy**2 - l1**2 - l2**2) / (2 * l1 * l2)
    q2 = ca.acos(c2)  # elbow branch q2 in (0, pi); NaN off the reachable set, which IPOPT rejects
    q1 = ca.atan2(wy, wx) - ca.atan2(l2 * ca.sin(q2), l1 + l2 * ca.cos(q2))
    q = ca.vertcat(q1, q2, phi - q1 - q2)
    qd = ca.solve(d["J"](q), xd)
    fric = ca.vertcat(*[r["b"][i] * qd[i] + r["kc"][i] * ca.tanh(qd[i] / r["vs"]) for i in range(3)])
    g = d["G"](q)
    qdd = ca.solve(d["M"](q), tau - d["Cqd"](q, qd) - g - fric)
    xdd = ca.mtimes(d["J"](q), qdd) + d["Jdqd"](q, qd)
    if cost_kind == "effort-above-gravity":
        cost = ca.sumsqr(tau - g)
    elif cost_kind == "effort":
        cost = ca.sumsqr(tau)
    else:
        raise SystemExit(f"unknown cost {cost_kind!r}: use effort-above-gravity or effort")
    return ca.Function("point", [z], [xdd, cost, q2])


PROBLEMS = {
    "paper": {
        "tf": 1.0,
        "start": [0.0, 0.30, math.pi / 4, 0.0, 0.0, 0.0],
        "end": [-0.18, 0.46, math.pi / 4, -0.40, 0.40, 0.08],
        "cost": "effort-above-gravity",
    }
}


def spec_guess(start, end, n):
    """docs/method.md §3's initial guess: positions and velocities linear in time, torques zero (9 x N+1)."""
    guess = np.zeros((9, n + 1))
    for j in range(n + 1):
        s = j / n
        guess[0:6, j] = (1 - s) * np.array(start) + s * np.array(end)
    return guess


class Nlp:
    """The compressed Hermite-Simpson NLP with Simpson cost, exactly as docs/method.md §3 (9 variables per
    node), as a CasADi MX graph for `nlpsol`: the torque limits of the robot file are variable
    bounds (as ours are), the elbow range q2 a two-sided constraint per node, the boundary
    states and tf parameters (so one solver instance serves a whole library).

    `lifted`: the same NLP posed for the OCP solvers (fatrop, hpipm), which need explicit
    dynamics `x_k+1 = F(x_k, u_k)`: the stage state is node k's z_k and the stage control is a
    copy u_k of z_k+1, with the gap `x_k+1 - u_k = 0` and the implicit Hermite-Simpson defect as
    a stage equality of (x_k, u_k). Same optimum, twice the variables, banded structure.
    """

    def __init__(self, r, n, cost_kind, lifted=False):
        d = dynamics_functions(r)
        point = point_function(r, d, cost_kind)
        self.n, self.lifted = n, lifted
        p = ca.MX.sym("p", 13)  # start state, end state, tf
        start, end, h = p[0:6], p[6:12], p[12] / n
        g, lbg, ubg, eq = [], [], [], []

        def add(expr, lo, hi):
            k = expr.numel()
            g.append(expr)
            lbg.extend([lo] * k if np.isscalar(lo) else list(lo))
            ubg.extend([hi] * k if np.isscalar(hi) else list(hi))
            eq.extend([bool(np.all(np.equal(lo, hi)))] * k)

        def fz(z):
            xdd, cost, q2 = point(z)
            return ca.vertcat(z[3:6], xdd), cost, q2

        def defect(zj, zk):
            fj, lj, _ = fz(zj)
            fk, lk, _ = fz(zk)
            s0, s1 = zj[0:6], zk[0:6]
            sc = (s0 + s1) / 2 + h / 8 * (fj - fk)
            uc = (zj[6:9] + zk[6:9]) / 2
            xddc, costc, _ = point(ca.vertcat(sc, uc))
            fc = ca.vertcat(sc[3:6], xddc)
            add(s1 - s0 - h / 6 * (fj + 4 * fc + fk), 0, 0)
            return h / 6 * (lj + 4 * costc + lk)

        node_lb = [-np.inf] * 6 + [-t for t in r["tmax"]]
        node_ub = [np.inf] * 6 + list(r["tmax"])
        X = [ca.MX.sym(f"z{k}", 9) for k in range(n + 1)]
        obj = 0
        if not lifted:
            xs, lbx, ubx = X, node_lb * (n + 1), node_ub * (n + 1)
            for j in range(n + 1):
                add(fz(X[j])[2], r["q2"][0], r["q2"][1])
            for j in range(n):
                obj += defect(X[j], X[j + 1])
            add(X[0][0:6] - start, 0, 0)
            add(X[n][0:6] - end, 0, 0)
        else:
            # variable and constraint order as the OCP structure detection wants: per stage
            # x_k, u_k; the gap first (fatrop's form x_k+1 - F(x_k, u_k)), then the stage's own
            U = [ca.MX.sym(f"u{k}", 9) for k in range(n)]
            xs, lbx, ubx = [], [], []
            for k in range(n + 1):
                xs.append(X[k])
                lbx += node_lb
                ubx += node_ub
                if k < n:
                    xs.append(U[k])
                    lbx += [-np.inf] * 9
                    ubx += [np.inf] * 9
            for k in range(n + 1):
                if k < n:
                    add(X[k + 1] - U[k], 0, 0)
                if k == 0:
                    add(X[0][0:6] - start, 0, 0)
                if k == n:
                    add(X[n][0:6] - end, 0, 0)
                add(fz(X[k])[2], r["q2"][0], r["q2"][1])
                if k < n:
                    obj += defect(X[k], U[k])
        self.problem = {"x": ca.vertcat(*xs), "p": p, "f": obj, "g": ca.vertcat(*g)}
        self.bounds = {"lbx": np.array(lbx), "ubx": np.array(ubx), "lbg": np.array(lbg), "ubg": np.array(ubg)}
        self.equality = eq
        self.solver = None

    def guess(self, start, end):
        """the initial guess of docs/method.md §3 in this formulation's variable order."""
        gs = spec_guess(start, end, self.n)
        if not self.lifted:
            return gs.T.reshape(-1)
        parts = []
        for k in range(self.n + 1):
            parts.append(gs[:, k])
            if k < self.n:
                parts.append(gs[:, k + 1])
        return np.concatenate(parts)

    def node_vector(self, x):
        """Node-major solution vector, like the Rust layout."""
        x = np.asarray(x).reshape(-1)
        if not self.lifted:
            return x
        return np.concatenate([x[18 * k:18 * k + 9] for k in range(self.n + 1)])


SETUPS = {
    # name: (lifted formulation, nlpsol plugin, expand)
    "ipopt-default": (False, "ipopt", False),
    "ipopt-expand": (False, "ipopt", True),
    # the same with IPOPT's adaptive barrier update, a common expert setting (not the target)
    "ipopt-expand-adaptive": (False, "ipopt", True),
    "fatrop": (True, "fatrop", True),
    "sqpmethod-hpipm": (True, "sqpmethod", True),
}


def set_solver(nlp, setup, tol, verbose):
    """Builds one solver set-up for the NLP with our tolerances."""
    _, plugin, expand = SETUPS[setup]
    # record_time makes CasADi report t_wall_total: the solve alone, without building the solver
    opts = {"expand": expand, "print_time": False, "record_time": True}
    if plugin == "ipopt":
        opts["ipopt"] = {"tol": tol, "constr_viol_tol": tol, "max_iter": 3000, "print_level": 5 if verbose else 0}
        if setup.endswith("-adaptive"):
            opts["ipopt"]["mu_strategy"] = "adaptive"
    elif plugin == "fatrop":
        opts.update(structure_detection="auto", equality=nlp.equality)
        opts["fatrop"] = {"tol": tol, "max_iter": 3000, "print_level": 10 if verbose else 0}
    else:
        # hpipm finds the stage structure from the variable and constraint order; tol_du is
        # sqpmethod's stationarity (our tol_opt 1e-6), tol_pr its feasibility
        opts.update(qpsol="hpipm", tol_du=1e-6, tol_pr=tol, max_iter=500, print_iteration=verbose,
                    print_header=verbose, print_status=verbose, convexify_strategy="eigen-reflect",
                    qpsol_options={"error_on_fail": False})
    nlp.solver = ca.nlpsol("solver", plugin, nlp.problem, opts)
    nlp.setup = setup


def run_once(nlp, start, end, tf):
    """One solve from the initial guess of docs/method.md §3; returns its figures (a failed solve reports what it reached)."""
    try:
        sol = nlp.solver(x0=nlp.guess(start, end), p=np.concatenate([start, end, [tf]]), **nlp.bounds)
        err = None
    except RuntimeError as e:
        sol, err = None, str(e).strip().splitlines()[-1]
    try:
        stats = nlp.solver.stats()
    except RuntimeError:
        stats = {"return_status": "exception"}
    if sol is None:
        return {"status": stats.get("return_status", "exception"), "success": False, "error": err,
                "objective": float("nan"), "iterations": -1, "t_wall": float("nan"), "max_violation": float("nan")}
    gv = np.array(sol["g"]).reshape(-1)
    b = nlp.bounds
    return {
        # fatrop reports its return code (0: success) as the status
        "status": {"0": "0 (success)"}.get(str(stats.get("return_status", "?")), str(stats.get("return_status", "?"))),
        "success": bool(stats.get("success", False)),
        "error": None,
        "objective": float(sol["f"]),
        "iterations": int(stats.get("iter_count", -1)),
        "t_wall": float(stats.get("t_wall_total", float("nan"))),
        "max_violation": float(np.max(np.maximum(0, np.maximum(b["lbg"] - gv, gv - b["ubg"])))),
        "z": nlp.node_vector(sol["x"]),
    }


def run_ours(binary, n):
    """One solve by our SQP through the paper_solve example (its own timer, set-up included)."""
    out = subprocess.run([binary, "--intervals", str(n), "--reps", "1"], check=True, capture_output=True, text=True)
    d = dict(line.split(None, 1) for line in out.stdout.splitlines() if line.strip())
    return {
        "status": d["status"].strip(),
        "success": d["solved"].strip() == "true",
        "objective": float(d["objective"]),
        "iterations": int(d["iterations"]),
        "t_wall": float(d["median_s"]),
        "max_violation": float(d["max_equality"]),
        "phases": d["phases_ms"].strip(),
    }


def digits(a, b):
    """Significant digits to which a and b agree."""
    rel = abs(a - b) / max(abs(b), 1e-300)
    return 16.0 if rel == 0 else min(16.0, -math.log10(rel))


def provenance():
    """Date, commit and load of this run, for the benchmarks document."""
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                               text=True).stdout.strip()
    except OSError:
        commit, dirty = "?", ""
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    return f"{now}, commit {commit}{' (with local changes)' if dirty else ''}, load {load} (1/5/15 min), CasADi {ca.__version__}"


def problem_mode(a, r):
    prob = PROBLEMS[a.problem]
    setups = [s for s in a.solvers.split(",") if s]
    for s in setups:
        if s not in SETUPS and s != "ours":
            raise SystemExit(f"unknown solver set-up {s!r}: choose from ours,{','.join(SETUPS)}")
    nlps = {}
    for s in setups:
        if s == "ours":
            continue
        lifted = SETUPS[s][0]
        key = ("lifted" if lifted else "plain", prob["cost"])
        if key not in nlps:
            nlps[key] = Nlp(r, a.intervals, prob["cost"], lifted)
    runs = {s: [] for s in setups}
    solver_of = {}
    for rnd in range(a.reps):
        for s in setups:
            if s == "ours":
                if not a.ours_bin:
                    raise SystemExit("solver 'ours' needs --ours-bin (the paper_solve example)")
                runs[s].append(run_ours(a.ours_bin, a.intervals))
                continue
            nlp = nlps[("lifted" if SETUPS[s][0] else "plain", prob["cost"])]
            if solver_of.get(id(nlp)) != s:
                set_solver(nlp, s, a.tol, a.verbose and rnd == 0)
                solver_of[id(nlp)] = s
            runs[s].append(run_once(nlp, prob["start"], prob["end"], prob["tf"]))
    print(f"## `{a.problem}`, N = {a.intervals}: {provenance()}")
    print()
    print(f"Medians of {a.reps} interleaved rounds; times are each solver's own wall clock of the solve "
          f"(IPOPT/fatrop/sqpmethod: CasADi's t_wall_total; ours: the SQP with its cache set-up).")
    print()
    ours = runs.get("ours")
    ours_t = statistics.median(x["t_wall"] for x in ours) if ours else None
    ours_f = ours[0]["objective"] if ours else None
    print("| solver | status | objective | rel. diff to ours | iterations | max violation | t_wall median (ms) | ours / this |")
    print("|---|---|---|---|---|---|---|---|")
    for s in setups:
        xs = runs[s]
        t = statistics.median(x["t_wall"] for x in xs)
        x0 = xs[-1]
        status = x0["status"] + ("" if x0["success"] else " (failed)")
        rel = "" if ours_f is None or s == "ours" else f"{abs(x0['objective'] - ours_f) / abs(ours_f):.1e}"
        ratio = "" if ours_t is None or s == "ours" or not x0["success"] else f"{ours_t / t:.3f}"
        print(f"| {s} | {status} | {x0['objective']:.12f} | {rel} | {x0['iterations']} | {x0['max_violation']:.1e} "
              f"| {t * 1e3:.1f} (min {min(x['t_wall'] for x in xs) * 1e3:.1f}) | {ratio} |")
    print()
    for s in setups:
        e = runs[s][-1].get("error")
        if e:
            print(f"- {s}: {e}")
    if ours:
        print(f"- ours, phases of the last solve (ms): {ours[-1]['phases']}")
    if a.ours_z:
        z = np.loadtxt(a.ours_z)
        for s in setups:
            if runs[s][0].get("z") is not None and s != "ours" and runs[s][0]["success"]:
                print(f"- max |z_ours - z_{s}| = {np.max(np.abs(z - runs[s][0]['z'])):.1e}")


def library_mode(a, r):
    info = json.load(open(a.library_json))
    rows, nlps = [], {}
    for e in info["entries"]:
        p = e.get("problem")
        if e.get("status") != "solved" or p is None:
            rows.append((e["name"], e.get("objective"), None, "not solved in the library", e))
            continue
        if p.get("time_weight") is not None:
            rows.append((e["name"], e["objective"], None, "free tf: not compared", e))
            continue
        key = (p["intervals"], p["cost"])
        if key not in nlps:
            nlps[key] = Nlp(r, p["intervals"], p["cost"])
            set_solver(nlps[key], "ipopt-expand", a.tol, False)
        res = run_once(nlps[key], p["start"], p["end"], p["tf"])
        rows.append((e["name"], e["objective"], res["objective"], res["status"] if not res["success"] else "", e))
        print(f"{e['name']}: ours {e['objective']:.10f} ipopt {res['objective']:.10f} {res['status']}",
              file=sys.stderr)
    lines = [f"## Library `{os.path.basename(info.get('file', a.library_json))}` against IPOPT: {provenance()}", "",
             "Every solved entry's NLP by IPOPT (expand, MUMPS, tol 1e-8) from the initial guess of docs/method.md §3; relative difference "
             "(stored - IPOPT) / |IPOPT|: negative means the library's entry is better.", ""]
    compared = [(n, o, i) for n, o, i, note, _ in rows if i is not None and not note]
    opt = lambda e: e.get("optimality") or {}
    verified = sum(1 for *_, e in rows if opt(e).get("second_order") == "local-minimum")
    warm = sum(1 for *_, e in rows if opt(e).get("winner") not in (None, "spec"))
    worse = [x for x in compared if (x[1] - x[2]) / abs(x[2]) > a.library_tol]
    better = [x for x in compared if (x[1] - x[2]) / abs(x[2]) < -a.library_tol]
    lines.append(f"{len(compared)} compared: {len(compared) - len(worse) - len(better)} agree to {a.library_tol:g}, "
                 f"{len(worse)} worse than IPOPT, {len(better)} better; "
                 f"{len(rows) - len(compared)} not compared. Second-order check: {verified} of {len(rows)} "
                 f"entries a verified local minimum; {warm} stored from a neighbour's start (multi-start).")
    if worse:
        lines.append(f"Worst: {max(worse, key=lambda x: (x[1] - x[2]) / abs(x[2]))[0]}, "
                     f"{max((x[1] - x[2]) / abs(x[2]) for x in worse):+.1e}.")
    lines += ["", "| entry | stored objective | IPOPT objective | rel. diff | 2nd order | start | note |",
              "|---|---|---|---|---|---|---|"]
    for n, o, i, note, e in rows:
        so, won = opt(e).get("second_order", ""), opt(e).get("winner") or ""
        if i is None:
            lines.append(f"| {n} | {o if o is None else f'{o:.10f}'} | | | {so} | {won} | {note} |")
        else:
            lines.append(f"| {n} | {o:.10f} | {i:.10f} | {(o - i) / abs(i):+.1e} | {so} | {won} | {note} |")
    text = "\n".join(lines) + "\n"
    if a.library_out:
        tmp = a.library_out + ".tmp"
        with open(tmp, "w") as f:
            f.write(text)
        os.replace(tmp, a.library_out)
    print(text, end="")
    # the acceptance of issue 18: no stored entry worse than IPOPT from the same guess
    return 1 if worse else 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default="configs/planar3.toml", help="robot file (limits come from it)")
    ap.add_argument("--problem", default="paper", choices=sorted(PROBLEMS))
    ap.add_argument("--intervals", type=int, default=40)
    ap.add_argument("--reps", type=int, default=5, help="interleaved rounds (medians reported)")
    ap.add_argument("--tol", type=float, default=1e-8)
    ap.add_argument("--solvers", default="ours,ipopt-default,ipopt-expand,ipopt-expand-adaptive,fatrop,sqpmethod-hpipm",
                    help="comma-separated set-ups: ours," + ",".join(SETUPS))
    ap.add_argument("--verbose", action="store_true", help="print the solvers' logs of the first round")
    ap.add_argument("--ours-bin", help="the paper_solve example binary")
    ap.add_argument("--ours-z", help="solution vector the paper_solve example dumped")
    ap.add_argument("--library-json", help="library mode: `ocp-bake info --json` of a library")
    ap.add_argument("--library-out", help="library mode: write the Markdown table here too")
    ap.add_argument("--library-tol", type=float, default=1e-6, help="relative objective tolerance of library mode")
    a = ap.parse_args()
    r = load_robot(a.config)
    if a.library_json:
        sys.exit(library_mode(a, r))
    problem_mode(a, r)


if __name__ == "__main__":
    main()
