#!/usr/bin/env python3
"""An interior-point solver in-process (ours, `ipm`, or ripopt, the pure-Rust crate) against the
CasADi + IPOPT peer on the benchmark NLP, on this machine.

    python3 benches/peers/interior_point_vs_ipopt.py --solver ipm|ripopt [--repeat 3] [--resume]
        [--only ref_T1.5:trap:40 ...] [--report-only]

Builds `examples/plan_solvers.rs` in release mode (with the `ripopt` feature for ripopt, which
is never a dependency of the default build), sets up the peer's virtual environment if it is
missing, then solves all 18 combinations (3 cases x trap/hs x N = 20/40/80) with both solvers
from the Sec. 7 guess, IPOPT's "tight" settings on both (tol 1e-10, constr_viol_tol 1e-9, no bound
relaxation, exact Hessian), each pinned to one core, `--repeat` times. Times are the solve's wall
time and the solving thread's CPU time (the CPU time is what other processes on the machine do
not inflate); medians over the repeats. Writes `results/bench/<solver>_vs_ipopt.md` and `.json`;
every verdict in the report is computed here from those numbers (`--report-only` rewrites the
report from the JSON). Standard library only.
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from plan_vs_ipopt import (FILES, PEER, ROOT, TOL_OBJECTIVE, TOL_VIOLATION, median,  # noqa: E402
                           pinned, run_peer, single_thread_env)

# Every case x scheme x N (the 18 combinations of the solver suite; `plan_vs_ipopt.py` runs 14).
COMBOS = [(c, s, n) for c in FILES for s in ("trap", "hs") for n in (20, 40, 80)]

# The IPM target of issue 25 on ref_T1.5 trap N = 40, and over all combinations (geometric mean).
TARGET_REF_SPEEDUP = 3.0
TARGET_GEOMEAN_SPEEDUP = 2.0


NAMES = {"ipm": "stride's IPM (`stride_solvers::ipm`)", "ripopt": "ripopt"}


def run_ours(binary, solver, case, scheme, nodes, repeat, time_limit, extra=()):
    """One `plan_solvers` run; a run beyond `time_limit` seconds is killed and recorded as a
    failure with that status."""
    cmd = pinned([str(binary), "--solver", solver, "--case", case, "--scheme", scheme,
                  "--nodes", str(nodes), "--repeat", str(repeat), *extra])
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, env=single_thread_env(),
                              timeout=time_limit)
    except subprocess.TimeoutExpired:
        return {"status": f"killed after {time_limit:g} s", "converged": False, "iterations": None,
                "objective": float("nan"), "max_constraint_violation": float("nan"),
                "solve_cpu_times_s": [float(time_limit)], "solve_time_median_s": float(time_limit),
                "eval_time_s_last": float("nan")}
    if proc.returncode != 0:
        sys.exit(f"plan_solvers failed ({proc.returncode}): {proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def ripopt_version():
    """ripopt's version in Cargo.lock."""
    lock = (ROOT / "Cargo.lock").read_text()
    block = lock.split('name = "ripopt"\n', 1)
    return block[1].split('"')[1] if len(block) == 2 else "?"


def clean(v):
    """The value with every non-finite float as None (strict JSON has no NaN or Infinity)."""
    if isinstance(v, float):
        return v if v == v and abs(v) != float("inf") else None
    if isinstance(v, dict):
        return {k: clean(x) for k, x in v.items()}
    if isinstance(v, list):
        return [clean(x) for x in v]
    return v


def write_json(path, raw):
    path.write_text(json.dumps(clean(raw), indent=1, allow_nan=False))


def fmt_it(iterations):
    return "—" if iterations is None else str(iterations)


def num(x):
    """A JSON number, None (a non-finite value, see `clean`) as NaN."""
    return float("nan") if x is None else x


def solved(r):
    return r["converged"] and num(r["max_constraint_violation"]) <= TOL_VIOLATION


def agree(a, b):
    return abs(num(a) - b) <= TOL_OBJECTIVE * abs(b)


def cross_start(binary, python, solver, r, time_limit, tmp):
    """Each solver started at the other's end point (one untimed solve each)."""
    case, scheme, nodes = r["case"], r["scheme"], r["nodes"]
    tmp = Path(tmp)
    ours_x, peer_x = tmp / "ours_solution.json", tmp / "peer_solution.json"
    run_ours(binary, solver, case, scheme, nodes, 1, time_limit, ["--solution-out", str(ours_x)])
    run_peer(python, case, scheme, nodes, 1, tmp, ["--solution-out", str(peer_x)])
    pick = lambda d, ok: {"objective": d["objective"], "status": d["status"],  # noqa: E731
                          "iterations": d["iterations"], "converged": ok}
    ours = run_ours(binary, solver, case, scheme, nodes, 1, time_limit, ["--x0", str(peer_x)])
    peer = run_peer(python, case, scheme, nodes, 1, tmp, ["--x0", str(ours_x)])
    return {"ours_from_ipopt": pick(ours, solved(ours)), "ipopt_from_ours": pick(peer, peer["success"])}


def accepted(r):
    """(ours, IPOPT): whether each end point counts. Both must meet their tolerances; then the
    objectives agree, or the other solver started at that point stays there (a cross-start
    verifies it as a local minimum)."""
    rp, ip = r["ours"], r["ipopt"]
    if not (solved(rp) and ip["success"]):
        return solved(rp), ip["success"]
    if agree(rp["objective"], ip["objective"]):
        return True, True
    c = r.get("cross")
    if c is None:
        return False, False
    stays = lambda end, at: end["converged"] and agree(end["objective"], at)  # noqa: E731
    return stays(c["ipopt_from_ours"], rp["objective"]), stays(c["ours_from_ipopt"], ip["objective"])


def geomean(values):
    values = [v for v in values if v > 0]
    if not values:
        return float("nan")
    prod = 1.0
    for v in values:
        prod *= v
    return prod ** (1.0 / len(values))


def report(raw):
    rows = raw["combinations"]
    solver = raw["solver"]
    name = NAMES[solver] + (f" {raw['ripopt_version']} through `stride_solvers::ripopt_nlp`"
                            if solver == "ripopt" else "")
    lines = [
        f"# {NAMES[solver]} against IPOPT on the five-link benchmark NLP",
        "",
        f"Generated by `python3 benches/peers/interior_point_vs_ipopt.py --solver {solver} --repeat "
        f"{raw['repeat']}` on {raw['machine']} ({raw['cpus']} CPUs): {name}, in-process with our "
        "per-node derivatives, against IPOPT through the CasADi peer; both "
        "with tol 1e-10, constr_viol_tol 1e-9, bound_relax_factor 0 and the exact Hessian, from the "
        "Sec. 7 guess, one core each. Times: medians of the solve's CPU time (the solving thread's, "
        "which other processes do not inflate) and wall time. A solve counts when the solver reports "
        f"optimal and the row violation is ≤ {TOL_VIOLATION:g}; the objectives agree when they differ "
        f"by ≤ {TOL_OBJECTIVE:g} relative. Speed-up = IPOPT CPU time / {solver} CPU time (> 1: {solver} "
        "faster).",
        "",
        f"| case | scheme | N | {solver} status | it. | IPOPT status | it. | ΔJ rel. | {solver} CPU [s] "
        f"| IPOPT CPU [s] | {solver} wall [s] | IPOPT wall [s] | {solver}: our callbacks [s] | speed-up |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    speedups = []
    for r in rows:
        rp, ip = r["ours"], r["ipopt"]
        dj = abs(num(rp["objective"]) - ip["objective"]) / abs(ip["objective"])
        rc, ic = median(rp["solve_cpu_times_s"]), median(ip["solve_cpu_times_s"])
        ours_ok, ipopt_ok = accepted(r)
        r["accepted"] = ours_ok
        speedup = ic / rc if ours_ok and ipopt_ok else None
        r["speedup"] = speedup
        if speedup is not None:
            speedups.append(speedup)
        lines.append(
            f"| {r['case']} | {r['scheme']} | {r['nodes']} | {rp['status']} | {fmt_it(rp['iterations'])} "
            f"| {ip['status']} | {ip['iterations']} | {dj:.1e} | {rc:.3f} | {ic:.3f} "
            f"| {rp['solve_time_median_s']:.3f} | {ip['solve_time_median_s']:.3f} "
            f"| {num(rp['eval_time_s_last']):.3f} | {'—' if speedup is None else f'{speedup:.2f}'} |")
    differ = [r for r in rows if solved(r["ours"]) and r["ipopt"]["success"]
              and abs(r["ours"]["objective"] - r["ipopt"]["objective"])
              > TOL_OBJECTIVE * abs(r["ipopt"]["objective"])]
    if differ:
        lines += ["", "Both converged, to different objectives. `--cross-check` starts each solver "
                  "at the other's end point (one untimed solve each); a solver that stays there "
                  "(same objective to 1e-6) verifies the point as a local minimum, and only then "
                  "does the row count (without a cross-start it does not). Both solvers first move "
                  "a start strictly inside the variable bounds (bound push), so a solver leaving "
                  "the other's point does not by itself show that the point is not a minimum.", "",
                  f"| case | scheme | N | {solver} | IPOPT | lower | IPOPT from {solver}'s point "
                  f"| {solver} from IPOPT's point | {solver}'s point verified | IPOPT's point verified |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for r in differ:
            a, b = r["ours"]["objective"], r["ipopt"]["objective"]
            lower = solver if a < b else "IPOPT"
            c = r.get("cross")
            cell = lambda d: f"{d['objective']:.9f} ({d['status']})"  # noqa: E731
            ours_ok, ipopt_ok = accepted(r)
            lines.append(
                f"| {r['case']} | {r['scheme']} | {r['nodes']} | {a:.9f} | {b:.9f} | {lower} "
                f"| {cell(c['ipopt_from_ours']) if c else 'not run'} "
                f"| {cell(c['ours_from_ipopt']) if c else 'not run'} "
                f"| {'yes' if ours_ok else 'no'} | {'yes' if ipopt_ok else 'no'} |")
    ref = next((r for r in rows if (r["case"], r["scheme"], r["nodes"]) == ("ref_T1.5", "trap", 40)),
               None)
    n_ok = len(speedups)
    gm = geomean(speedups)
    lines += ["", "## Against the IPM targets (issue 25)", ""]
    if ref is not None and ref["speedup"] is not None:
        verdict = "met" if ref["speedup"] >= TARGET_REF_SPEEDUP else "**missed**"
        lines.append(f"- ref_T1.5 trap N = 40: {solver} {ref['speedup']:.2f}× IPOPT's speed, target "
                     f"≥ {TARGET_REF_SPEEDUP:g}×: {verdict}.")
    elif ref is not None:
        lines.append(f"- ref_T1.5 trap N = 40: {solver} did not solve it to the tolerances: **missed**.")
    n_ours = sum(1 for r in rows if r["accepted"])
    verdict = ("met" if n_ours == len(rows) and gm >= TARGET_GEOMEAN_SPEEDUP else "**missed**")
    lines.append(f"- {solver} solved {n_ours} of {len(rows)} (converged, and at IPOPT's objective or "
                 f"at a verified local minimum); geometric-mean speed-up over the {n_ok} rows where "
                 f"both count: {gm:.2f}×; target all solved and ≥ {TARGET_GEOMEAN_SPEEDUP:g}×: "
                 f"{verdict}.")
    share = [r["ours"]["eval_time_s_last"] / r["ours"]["solve_time_median_s"] for r in rows
             if r["ours"]["eval_time_s_last"] is not None and r["ours"]["solve_time_median_s"] > 0]
    if share:
        lines.append(f"- Share of {solver}'s wall time spent in our callbacks (function and "
                     f"derivative evaluations): median {100 * median(share):.0f} %, the rest is the "
                     "solver's own work (KKT assembly, factorisation, line search).")
    return "\n".join(lines) + "\n"


def build(args):
    """Builds the example (with the ripopt feature for ripopt) and the peer's environment;
    (example binary, peer python)."""
    features = ["--features", "ripopt"] if args.solver == "ripopt" else []
    subprocess.run(["cargo", "build", "--release", *features, "--example", "plan_solvers"],
                   cwd=ROOT, check=True)
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    python = PEER / ".venv" / "bin" / "python"
    if not python.exists():
        subprocess.run(["bash", str(PEER / "setup.sh")], check=True)
    return target / "release" / "examples" / "plan_solvers", python


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--solver", choices=sorted(NAMES), required=True)
    ap.add_argument("--repeat", type=int, default=3, help="solves per solver and combination")
    ap.add_argument("--only", nargs="*", help="combinations case:scheme:N (default: all)")
    ap.add_argument("--out", help="output path without suffix (default results/bench/<solver>_vs_ipopt)")
    ap.add_argument("--report-only", action="store_true", help="rewrite the report from the JSON")
    ap.add_argument("--resume", action="store_true",
                    help="keep the rows of the existing JSON and run only the missing combinations")
    ap.add_argument("--cross-check", action="store_true",
                    help="add cross-starts to the rows of the JSON whose objectives differ")
    ap.add_argument("--time-limit", type=float, default=900.0,
                    help="seconds after which one run (all its repeats) of ours is killed and failed")
    args = ap.parse_args()
    out = Path(args.out or ROOT / "results" / "bench" / f"{args.solver}_vs_ipopt")
    if args.report_only:
        raw = json.loads(out.with_suffix(".json").read_text())
        write_json(out.with_suffix(".json"), raw)
        out.with_suffix(".md").write_text(report(raw))
        return
    if args.cross_check:
        raw = json.loads(out.with_suffix(".json").read_text())
        binary, python = build(args)
        with tempfile.TemporaryDirectory() as tmp:
            for r in raw["combinations"]:
                rp, ip = r["ours"], r["ipopt"]
                if (solved(rp) and ip["success"] and not agree(rp["objective"], ip["objective"])
                        and "cross" not in r):
                    print(f"cross-start {r['case']} {r['scheme']} N={r['nodes']} ...",
                          file=sys.stderr, flush=True)
                    r["cross"] = cross_start(binary, python, args.solver, r, args.time_limit, tmp)
        write_json(out.with_suffix(".json"), raw)
        out.with_suffix(".md").write_text(report(raw))
        return
    combos = COMBOS
    if args.only:
        combos = [(c, s, int(n)) for c, s, n in (x.split(":") for x in args.only)]
    binary, python = build(args)
    raw = {"solver": args.solver, "repeat": args.repeat, "machine": platform.platform(),
           "cpus": os.cpu_count(), "ripopt_version": ripopt_version(), "combinations": []}
    if args.resume and out.with_suffix(".json").exists():
        raw = json.loads(out.with_suffix(".json").read_text())
        if raw["repeat"] != args.repeat or raw["solver"] != args.solver:
            sys.exit(f"--resume needs the same --solver and --repeat as {out}.json")
    done = {(r["case"], r["scheme"], r["nodes"]) for r in raw["combinations"]}
    with tempfile.TemporaryDirectory() as tmp:
        for case, scheme, nodes in combos:
            if (case, scheme, nodes) in done:
                continue
            print(f"{case} {scheme} N={nodes} ...", file=sys.stderr, flush=True)
            ours = run_ours(binary, args.solver, case, scheme, nodes, args.repeat, args.time_limit)
            ip = run_peer(python, case, scheme, nodes, args.repeat, tmp)
            raw["combinations"].append({"case": case, "scheme": scheme, "nodes": nodes,
                                        "ours": ours, "ipopt": ip})
            key = lambda r: (COMBOS.index(k) if (k := (r["case"], r["scheme"], r["nodes"]))  # noqa: E731
                             in COMBOS else len(COMBOS))
            raw["combinations"].sort(key=key)
            # Written after every combination: an interrupted run keeps what it finished.
            write_json(out.with_suffix(".json"), raw)
            out.with_suffix(".md").write_text(report(raw))
    print(f"wrote {out}.md and {out}.json", file=sys.stderr)


if __name__ == "__main__":
    main()
