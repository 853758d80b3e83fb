#!/usr/bin/env python3
"""IPOPT peer for a Hock-Schittkowski subset (HS 1, 6, 13, 15, 35, 39, 40, 43, 71, 76).

An independent CasADi + IPOPT transcription of the problems from W. Hock and K. Schittkowski,
"Test Examples for Nonlinear Programming Codes", LNEMS 187, Springer (1981): objective,
constraints, bounds, starting points and published optima are written here from the book, not
translated from `solvers/src/hock_schittkowski.rs`. Its only job is to *check* the Rust solver
of `stride`; nothing in `cargo build`/`cargo test` depends on it or reads its output.

Constraints are the book's `g(x) >= 0` (lbg = 0, ubg = inf) and `h(x) = 0` (lbg = ubg = 0),
in the book's order. IPOPT: exact Hessian, MUMPS, the "tight" settings of five_link_ipopt.py.

Usage (venv from `bash benches/peers/five_link_ipopt/setup.sh`):

    PY=benches/peers/five_link_ipopt/.venv/bin/python
    $PY benches/peers/hs_ipopt.py --problem HS71 [--repeat K] [--json-out FILE]
                                  [--x0 FILE] [--solution-out FILE]
    $PY benches/peers/hs_ipopt.py --list        # problem names, one per line
    $PY benches/peers/hs_ipopt.py --selftest    # all problems against the published optima

`--x0 FILE` starts from the `solution` array of a JSON file; `--solution-out FILE` writes
`{"solution": [...]}` of the last solve. The result is one JSON object (last line of stdout).
"""
import os

# Single-threaded everything (set before numpy / casadi load their libraries).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
             "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS", "BLIS_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import casadi as ca  # noqa: E402

INF = math.inf

IPOPT_SETTINGS = {"hessian_approximation": "exact", "linear_solver": "mumps",
                  "print_level": 0, "sb": "yes", "max_iter": 3000,
                  "tol": 1e-10, "constr_viol_tol": 1e-9, "bound_relax_factor": 0.0}


# --------------------------------------------------------------------------------------
# The problems. Each builder takes the symbol vector x (1-based names in comments follow
# the book: x1 = x[0]) and returns (f, [g_1 .. g_p] (>= 0), [h_1 .. h_q] (= 0)).
# --------------------------------------------------------------------------------------
def _hs1(x):
    return 100 * (x[1] - x[0] ** 2) ** 2 + (1 - x[0]) ** 2, [], []


def _hs6(x):
    return (1 - x[0]) ** 2, [], [10 * (x[1] - x[0] ** 2)]


def _hs13(x):
    return (x[0] - 2) ** 2 + x[1] ** 2, [(1 - x[0]) ** 3 - x[1]], []


def _hs15(x):
    f = 100 * (x[1] - x[0] ** 2) ** 2 + (1 - x[0]) ** 2
    return f, [x[0] * x[1] - 1, x[0] + x[1] ** 2], []


def _hs35(x):
    x1, x2, x3 = x[0], x[1], x[2]
    f = (9 - 8 * x1 - 6 * x2 - 4 * x3 + 2 * x1 ** 2 + 2 * x2 ** 2 + x3 ** 2
         + 2 * x1 * x2 + 2 * x1 * x3)
    return f, [3 - x1 - x2 - 2 * x3], []


def _hs39(x):
    x1, x2, x3, x4 = x[0], x[1], x[2], x[3]
    return -x1, [], [x2 - x1 ** 3 - x3 ** 2, x1 ** 2 - x2 - x4 ** 2]


def _hs40(x):
    x1, x2, x3, x4 = x[0], x[1], x[2], x[3]
    return -x1 * x2 * x3 * x4, [], [x1 ** 3 + x2 ** 2 - 1, x1 ** 2 * x4 - x3, x4 ** 2 - x2]


def _hs43(x):
    x1, x2, x3, x4 = x[0], x[1], x[2], x[3]
    f = x1 ** 2 + x2 ** 2 + 2 * x3 ** 2 + x4 ** 2 - 5 * x1 - 5 * x2 - 21 * x3 + 7 * x4
    g1 = 8 - x1 ** 2 - x2 ** 2 - x3 ** 2 - x4 ** 2 - x1 + x2 - x3 + x4
    g2 = 10 - x1 ** 2 - 2 * x2 ** 2 - x3 ** 2 - 2 * x4 ** 2 + x1 + x4
    g3 = 5 - 2 * x1 ** 2 - x2 ** 2 - x3 ** 2 - 2 * x1 + x2 + x4
    return f, [g1, g2, g3], []


def _hs71(x):
    x1, x2, x3, x4 = x[0], x[1], x[2], x[3]
    f = x1 * x4 * (x1 + x2 + x3) + x3
    return f, [x1 * x2 * x3 * x4 - 25], [x1 ** 2 + x2 ** 2 + x3 ** 2 + x4 ** 2 - 40]


def _hs76(x):
    x1, x2, x3, x4 = x[0], x[1], x[2], x[3]
    f = (x1 ** 2 + 0.5 * x2 ** 2 + x3 ** 2 + 0.5 * x4 ** 2 - x1 * x3 + x3 * x4
         - x1 - 3 * x2 + x3 - x4)
    g = [5 - x1 - 2 * x2 - x3 - x4, 4 - 3 * x1 - x2 - 2 * x3 + x4, x2 + 4 * x3 - 1.5]
    return f, g, []


# name: (builder, n, lbx, ubx, x0, f*, x* (book), has KKT point, other local minima)
PROBLEMS = {
    "HS1": (_hs1, 2, [-INF, -1.5], [INF, INF], [-2.0, 1.0], 0.0, [1, 1], True, []),
    "HS6": (_hs6, 2, [-INF] * 2, [INF] * 2, [-1.2, 1.0], 0.0, [1, 1], True, []),
    # Minimiser (1, 0) is a cusp of the feasible set: no KKT point. x0 violates x >= 0.
    "HS13": (_hs13, 2, [0.0] * 2, [INF] * 2, [-2.0, -2.0], 1.0, [1, 0], False, []),
    # Second local minimum on x1 x2 = 1 near (-0.79212, -1.26243) (not in the book).
    "HS15": (_hs15, 2, [-INF, -INF], [0.5, INF], [-2.0, 1.0], 306.5, [0.5, 2], True,
             [360.379767]),
    "HS35": (_hs35, 3, [0.0] * 3, [INF] * 3, [0.5] * 3, 1 / 9, [4 / 3, 7 / 9, 4 / 9], True, []),
    "HS39": (_hs39, 4, [-INF] * 4, [INF] * 4, [2.0] * 4, -1.0, [1, 1, 0, 0], True, []),
    "HS40": (_hs40, 4, [-INF] * 4, [INF] * 4, [0.8] * 4, -0.25,
             [2 ** (-1 / 3), 2 ** (-1 / 2), 2 ** (-11 / 12), 2 ** (-1 / 4)], True, []),
    "HS43": (_hs43, 4, [-INF] * 4, [INF] * 4, [0.0] * 4, -44.0, [0, 1, 2, -1], True, []),
    "HS71": (_hs71, 4, [1.0] * 4, [5.0] * 4, [1.0, 5.0, 5.0, 1.0], 17.0140173,
             [1.0, 4.7429994, 3.8211503, 1.3794082], True, []),
    "HS76": (_hs76, 4, [0.0] * 4, [INF] * 4, [0.5] * 4, -103 / 22,
             [3 / 11, 23 / 11, 0, 6 / 11], True, []),
}


def _vec(v):
    return np.array(ca.DM(v), dtype=float).reshape(-1)


def _max(a):
    return float(np.max(a)) if np.size(a) else 0.0


def _finite(obj):
    """Non-finite floats -> None, recursively (strict JSON)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def build(name):
    """The NLP of one problem as CasADi SX expressions plus its bounds."""
    builder, n, lbx, ubx, x0 = PROBLEMS[name][:5]
    x = ca.SX.sym("x", n)
    f, gs, hs = builder(x)
    g = ca.vertcat(*gs, *hs) if gs or hs else ca.SX(0, 1)
    lbg = np.array([0.0] * len(gs) + [0.0] * len(hs))
    ubg = np.array([INF] * len(gs) + [0.0] * len(hs))
    return dict(x=x, f=f, g=g, lbx=np.array(lbx, float), ubx=np.array(ubx, float),
                lbg=lbg, ubg=ubg, x0=np.array(x0, float), n=n, m=len(gs) + len(hs))


def violations(prob, xv, gv):
    rows = np.maximum(np.maximum(prob["lbg"] - gv, 0.0), gv - prob["ubg"])
    bnds = np.maximum(np.maximum(prob["lbx"] - xv, 0.0), xv - prob["ubx"])
    return _max(rows), _max(bnds)


def run(name, repeat=5, x0=None, solution_out=None):
    t0 = time.perf_counter()
    prob = build(name)
    solver = ca.nlpsol("solver", "ipopt", {"x": prob["x"], "f": prob["f"], "g": prob["g"]},
                       {"print_time": False, "ipopt": dict(IPOPT_SETTINGS)})
    build_time = time.perf_counter() - t0

    xs = prob["x0"] if x0 is None else np.asarray(x0, float).reshape(-1)
    if xs.shape != (prob["n"],):
        print(f"--x0 has {xs.size} variables, {name} has {prob['n']}", file=sys.stderr)
        sys.exit(2)
    args = dict(x0=xs, lbx=prob["lbx"], ubx=prob["ubx"], lbg=prob["lbg"], ubg=prob["ubg"])
    times, cpu_times, sol, stats = [], [], None, None
    for _ in range(max(1, repeat)):
        t1, c1 = time.perf_counter(), time.thread_time()
        sol = solver(**args)
        cpu_times.append(time.thread_time() - c1)
        times.append(time.perf_counter() - t1)
        stats = solver.stats()

    xv = _vec(sol["x"])
    if solution_out:
        with open(solution_out, "w") as fh:
            json.dump({"solution": [float(v) for v in xv]}, fh)
    lam_g, lam_x = _vec(sol["lam_g"]), _vec(sol["lam_x"])
    gv = _vec(ca.Function("g", [prob["x"]], [prob["g"]])(xv))
    viol_rows, viol_bounds = violations(prob, xv, gv)
    # KKT stationarity: grad f + J_g^T lam_g + lam_x (CasADi's sign convention)
    gradf = _vec(ca.Function("gradf", [prob["x"]], [ca.gradient(prob["f"], prob["x"])])(xv))
    jtl = np.zeros(prob["n"])
    if prob["m"]:
        lam = ca.SX.sym("lam", prob["m"])
        jac_t = ca.jacobian(prob["g"], prob["x"]).T
        jtl = _vec(ca.Function("jtl", [prob["x"], lam], [ca.mtimes(jac_t, lam)])(xv, lam_g))
    nlp_times = [v for k, v in stats.items() if k.startswith("t_wall_nlp_")]
    out = {
        "problem": name,
        "n_vars": prob["n"],
        "n_rows": prob["m"],
        "status": stats["return_status"],
        "success": bool(stats["success"]),
        "objective": float(sol["f"]),
        "iterations": int(stats["iter_count"]),
        "solve_times_s": times,
        "solve_cpu_times_s": cpu_times,
        "solve_time_median_s": statistics.median(times),
        "build_time_s": build_time,
        "max_constraint_violation": viol_rows,
        "max_bound_violation": viol_bounds,
        "kkt_stationarity_inf": _max(np.abs(gradf + jtl + lam_x)),
        "ipopt_eval_time_s_last": float(sum(nlp_times)) if nlp_times else None,
        "ipopt_settings": dict(IPOPT_SETTINGS),
        "versions": {"casadi": ca.__version__, "numpy": np.__version__,
                     "python": platform.python_version()},
    }
    return _finite(out)


def selftest():
    """Transcription check at the book's x*, then IPOPT from the book's x0 on every problem."""
    fails = []
    for name, (_, _, _, _, _, fstar, xstar, has_kkt, others) in PROBLEMS.items():
        prob = build(name)
        scale = max(1.0, abs(fstar))
        fg = ca.Function("fg", [prob["x"]], [prob["f"], prob["g"]])
        fx, gx = fg(np.array(xstar, float))
        vr, vb = violations(prob, np.array(xstar, float), _vec(gx))
        ok_x = abs(float(fx) - fstar) <= 1e-6 * scale and max(vr, vb) <= 1e-6
        print(f"{'PASS' if ok_x else 'FAIL'} {name:5s} at book x*: f = {float(fx):.10g} "
              f"(f* = {fstar:.10g}), max violation {max(vr, vb):.1e}")
        if not ok_x:
            fails.append(name + " x*")

        r = run(name, repeat=1)
        f = r["objective"]
        near = [v for v in [fstar] + others
                if f is not None and abs(f - v) <= 1e-6 * max(1.0, abs(v))]
        feasible = max(r["max_constraint_violation"], r["max_bound_violation"]) <= 1e-8
        ok = (bool(near) and feasible) if has_kkt else True
        where = ("" if not near else " (published optimum)" if near[0] == fstar
                 else " (other local minimum)")
        note = "" if has_kkt else " [no KKT point: reported only]"
        print(f"{'PASS' if ok else 'FAIL'} {name:5s} IPOPT: {r['status']}, {r['iterations']} it, "
              f"f = {f:.10g}{where}, viol {r['max_constraint_violation']:.1e}/"
              f"{r['max_bound_violation']:.1e}, stat {r['kkt_stationarity_inf']:.1e}{note}")
        if not ok:
            fails.append(name)
    print(f"{2 * len(PROBLEMS) - len(fails)} passed, {len(fails)} failed"
          + (f": {', '.join(fails)}" if fails else ""))
    return 1 if fails else 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--problem", help="problem name, e.g. HS71 (see --list)")
    mode.add_argument("--list", action="store_true", help="print the problem names")
    mode.add_argument("--selftest", action="store_true", help="solve all, check the optima")
    ap.add_argument("--repeat", type=int, default=5, help="timed solves (default 5)")
    ap.add_argument("--json-out", help="also write the JSON object to this file")
    ap.add_argument("--x0", help="start from the `solution` array of this JSON file")
    ap.add_argument("--solution-out", help="write {\"solution\": [...]} of the last solve")
    a = ap.parse_args(argv)
    if a.list:
        print("\n".join(PROBLEMS))
        return 0
    if a.selftest:
        return selftest()
    name = a.problem.upper()
    if name not in PROBLEMS:
        print(f"unknown problem {a.problem!r}; known: {', '.join(PROBLEMS)}", file=sys.stderr)
        return 2
    x0 = None
    if a.x0:
        with open(a.x0) as fh:
            x0 = json.load(fh)["solution"]
    r = run(name, repeat=a.repeat, x0=x0, solution_out=a.solution_out)
    text = json.dumps(r, allow_nan=False)
    if a.json_out:
        with open(a.json_out, "w") as fh:
            fh.write(text + "\n")
    print(text, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
