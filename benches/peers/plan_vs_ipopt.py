#!/usr/bin/env python3
"""stride plan against the CasADi + IPOPT peer on the benchmark NLP, on this machine.

    python3 benches/peers/plan_vs_ipopt.py [--repeat 5] [--only ref_T1.5:trap:20 ...]

Builds `stride` in release mode, sets up the peer's virtual environment if it is missing
(`benches/peers/five_link_ipopt/setup.sh`), then solves every case x scheme x N of
the five-link benchmark NLP (`src/planning/nlp.rs`) with both solvers from the Sec. 7 guess, each pinned to
one core, `--repeat` times, and writes `results/bench/plan_vs_ipopt.md` (the report) and
`results/bench/plan_vs_ipopt.json` (all raw numbers). Every verdict in the report is computed
here from those numbers. The peer is a check: nothing it outputs is read by the Rust build or
tests. Standard library only.
"""

import argparse
import json
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PEER = ROOT / "benches" / "peers" / "five_link_ipopt"
FILES = {
    "ref_T1.5": ("problems/five_link_ch2.toml", None),
    "fast_T1.0": ("problems/five_link_fast.toml", None),
    "fast_T1.0_SL0.3": ("problems/five_link_fast.toml", 0.30),
}
COMBOS = [(c, s, n) for c in ("ref_T1.5", "fast_T1.0") for s in ("trap", "hs") for n in (20, 40, 80)]
COMBOS += [("fast_T1.0_SL0.3", s, 40) for s in ("trap", "hs")]
TOL_VIOLATION = 1e-8
TOL_STATIONARITY = 1e-6
TOL_OBJECTIVE = 1e-6
# Targets (issue 23): ref_T1.5 trap N = 40 no slower than IPOPT; every combination within 2x.
TARGET_REF_RATIO = 1.0
TARGET_ALL_RATIO = 2.0
# IPOPT rows at Solved_To_Acceptable_Level whose own relative stationarity is above this are
# marked: IPOPT stopped before its tolerance there.
ACCEPTABLE_STATIONARITY = 1e-6


def pinned(cmd):
    """Prefix a command with taskset (one core) where available."""
    if shutil.which("taskset"):
        return ["taskset", "-c", "0"] + cmd
    return cmd


def single_thread_env():
    env = dict(os.environ)
    for k in ("RAYON_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        env[k] = "1"
    return env


def problem_file(case, tmp):
    path, step_length = FILES[case]
    if step_length is None:
        return ROOT / path
    text = (ROOT / path).read_text()
    text, count = re.subn(r"(?m)^step_length = [0-9.]+", f"step_length = {step_length}", text)
    if count != 1:
        sys.exit(f"cannot set step_length in {path}")
    out = Path(tmp) / f"{case}.toml"
    out.write_text(text)
    return out


OURS_FIELDS = ("status", "converged", "iterations", "objective", "max_constraint_violation",
               "stationarity", "stationarity_abs", "complementarity", "max_abs_multiplier",
               "wall_time_s", "build_time_s", "qp_time_s", "eval_time_s", "factor_time_s")


def solve_ours(binary, case, scheme, nodes, out, warm_start=None):
    """One `stride plan` run into `out`; its summary.json as a dict."""
    cmd = [str(binary), "plan", str(problem_file(case, out.parent)), "--nodes", str(nodes),
           "--scheme", scheme, "--format", "json", "--out", str(out)]
    if warm_start is not None:
        cmd += ["--warm-start", str(warm_start)]
    proc = subprocess.run(pinned(cmd), capture_output=True, text=True, env=single_thread_env())
    if proc.returncode not in (0, 1):
        sys.exit(f"stride plan failed ({proc.returncode}): {proc.stderr}")
    return json.loads((out / "summary.json").read_text())


def run_ours(binary, case, scheme, nodes, repeat, tmp):
    runs = []
    for r in range(repeat):
        out = Path(tmp) / f"ours_{case}_{scheme}_{nodes}_{r}"
        s = solve_ours(binary, case, scheme, nodes, out)
        runs.append({k: s.get(k) for k in OURS_FIELDS})
        shutil.rmtree(out, ignore_errors=True)
    return runs


def run_peer(python, case, scheme, nodes, repeat, tmp, extra=()):
    out = Path(tmp) / f"peer_{case}_{scheme}_{nodes}.json"
    cmd = pinned([str(python), str(PEER / "five_link_ipopt.py"), "--case", case, "--scheme", scheme,
                  "--nodes", str(nodes), "--repeat", str(repeat), "--json-out", str(out), *extra])
    proc = subprocess.run(cmd, capture_output=True, text=True, env=single_thread_env(), cwd=PEER)
    if proc.returncode != 0:
        sys.exit(f"peer failed: {proc.stderr}")
    data = json.loads(out.read_text())
    return data[0] if isinstance(data, list) else data


def cross_start(binary, python, case, scheme, nodes, tmp):
    """Each solver started at the other's end point (one untimed solve each): tells a second
    local minimum (both stay) from a point one solver does not accept as a minimum."""
    tmp = Path(tmp)
    peer_solution = tmp / f"peer_solution_{case}_{scheme}_{nodes}.json"
    peer = run_peer(python, case, scheme, nodes, 1, tmp, ["--solution-out", str(peer_solution)])
    ours_from_peer = solve_ours(binary, case, scheme, nodes, tmp / "ours_from_peer",
                                warm_start=peer_solution)
    ours_summary = tmp / "ours_from_guess" / "summary.json"
    ours = solve_ours(binary, case, scheme, nodes, ours_summary.parent)
    peer_from_ours = run_peer(python, case, scheme, nodes, 1, tmp, ["--x0", str(ours_summary)])
    pick = ("objective", "status", "iterations")
    return {
        "ours_from_guess": {k: ours[k] for k in pick},
        "ipopt_from_guess": {k: peer[k] for k in pick},
        "ours_from_ipopt": {k: ours_from_peer[k] for k in pick},
        "ipopt_from_ours": {k: peer_from_ours[k] for k in pick},
    }


def median(values):
    return statistics.median(values) if values else float("nan")


def fmt(v, spec=".3g"):
    return "—" if v is None else format(v, spec)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=5, help="solves per solver and combination")
    ap.add_argument("--only", nargs="*", help="combinations case:scheme:N (default: all)")
    ap.add_argument("--out", default=str(ROOT / "results" / "bench" / "plan_vs_ipopt"))
    ap.add_argument("--cross-check", action="store_true",
                    help="only add cross-starts (each solver from the other's end point, untimed) "
                         "to the rows of the existing JSON whose objectives differ, then rewrite the report")
    ap.add_argument("--update", action="store_true",
                    help="replace only the combinations run in the existing JSON, then rewrite the report")
    args = ap.parse_args()
    combos = COMBOS
    if args.only:
        combos = [(c, s, int(n)) for c, s, n in (x.split(":") for x in args.only)]

    subprocess.run(["cargo", "build", "--release", "--bin", "stride"], cwd=ROOT, check=True)
    binary = ROOT / "target" / "release" / "stride"
    python = PEER / ".venv" / "bin" / "python"
    if not python.exists():
        subprocess.run(["bash", str(PEER / "setup.sh")], check=True)

    if args.cross_check:
        raw = json.loads(Path(args.out + ".json").read_text())
        with tempfile.TemporaryDirectory() as tmp:
            for r in raw["combinations"]:
                if not disagree(r):
                    continue
                print(f"cross-start {r['case']} {r['scheme']} N={r['nodes']} ...", file=sys.stderr,
                      flush=True)
                r["cross"] = cross_start(binary, python, r["case"], r["scheme"], r["nodes"], tmp)
        Path(args.out + ".json").write_text(json.dumps(raw, indent=1))
        Path(args.out + ".md").write_text(report(raw))
        print(f"wrote {args.out}.md and {args.out}.json", file=sys.stderr)
        return

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for case, scheme, nodes in combos:
            print(f"{case} {scheme} N={nodes} ...", file=sys.stderr, flush=True)
            ours = run_ours(binary, case, scheme, nodes, args.repeat, tmp)
            peer = run_peer(python, case, scheme, nodes, args.repeat, tmp)
            rows.append({"case": case, "scheme": scheme, "nodes": nodes, "ours": ours, "ipopt": peer})

    if args.update:
        old = json.loads(Path(args.out + ".json").read_text())
        if old["repeat"] != args.repeat:
            sys.exit(f"--update needs the same --repeat as the existing run ({old['repeat']})")
        done = {(r["case"], r["scheme"], r["nodes"]) for r in rows}
        rows = [r if (r["case"], r["scheme"], r["nodes"]) not in done else
                next(x for x in rows if (x["case"], x["scheme"], x["nodes"]) ==
                     (r["case"], r["scheme"], r["nodes"]))
                for r in old["combinations"]] + [
                    r for r in rows
                    if (r["case"], r["scheme"], r["nodes"]) not in
                    {(x["case"], x["scheme"], x["nodes"]) for x in old["combinations"]}]
        for r in rows:
            r.setdefault("rerun", (r["case"], r["scheme"], r["nodes"]) in done)
    raw = {"repeat": args.repeat, "machine": platform.platform(), "cpus": os.cpu_count(),
           "combinations": rows}
    Path(args.out + ".json").write_text(json.dumps(raw, indent=1))
    Path(args.out + ".md").write_text(report(raw))
    print(f"wrote {args.out}.md and {args.out}.json", file=sys.stderr)


def relative_difference(r):
    """|J_ours − J_ipopt| / |J_ipopt| of a combination (the last of our runs)."""
    return abs(r["ours"][-1]["objective"] - r["ipopt"]["objective"]) / abs(r["ipopt"]["objective"])


def disagree(r):
    return relative_difference(r) > TOL_OBJECTIVE


def cross_lines(raw):
    rows = [r for r in raw["combinations"] if "cross" in r]
    if not rows:
        return []
    lines = [
        "",
        "Cross-starts where the objectives differ (`--cross-check`: one untimed solve each, every "
        "solver also started at the other's end point; ours reads the peer's solution with "
        "`stride plan --warm-start`, the peer ours with `--x0`). A solver that stays at the other's "
        "point (same objective to the agreement tolerance) accepts it as a local minimum. IPOPT first moves any start "
        "strictly inside the variable bounds (its bound push lifts the work slacks off zero), so "
        "IPOPT leaving our point does not by itself show that the point is not a minimum.",
        "",
        "| case | scheme | N | ours from guess | IPOPT from guess | ours from IPOPT's end | stays | "
        "IPOPT from ours | stays |",
        "|---|---|---|---|---|---|---|---|---|",
    ]

    def cell(x):
        return f"{x['objective']:.9f} ({x['status']}, {x['iterations']} it.)"

    def stays(start, end):
        return "yes" if abs(end["objective"] - start["objective"]) <= TOL_OBJECTIVE * abs(start["objective"]) else "no"

    for r in rows:
        c = r["cross"]
        lines.append(
            f"| {r['case']} | {r['scheme']} | {r['nodes']} | {cell(c['ours_from_guess'])} "
            f"| {cell(c['ipopt_from_guess'])} | {cell(c['ours_from_ipopt'])} "
            f"| {stays(c['ipopt_from_guess'], c['ours_from_ipopt'])} | {cell(c['ipopt_from_ours'])} "
            f"| {stays(c['ours_from_guess'], c['ipopt_from_ours'])} |")
    return lines


def acceptable_early(p):
    """IPOPT stopped at the acceptable level with its own relative stationarity above 1e-6."""
    return (p["status"] == "Solved_To_Acceptable_Level"
            and p.get("kkt_stationarity_rel", 0.0) > ACCEPTABLE_STATIONARITY)


def converged(last):
    return (last["converged"] and last["max_constraint_violation"] <= TOL_VIOLATION
            and last["stationarity"] <= TOL_STATIONARITY)


def names(rows):
    return ", ".join(f"{r['case']} {r['scheme']} N = {r['nodes']}" for r in rows) or "none"


def report(raw):
    lines = [
        "# stride plan against IPOPT on the five-link benchmark NLP",
        "",
        "Generated by `python3 benches/peers/plan_vs_ipopt.py --repeat "
        f"{raw['repeat']}` on {raw['machine']} ({raw['cpus']} cores; both solvers pinned to one "
        "core with `taskset -c 0`, single-threaded). Both start from the benchmark's Sec. 7 guess; "
        "times are the solve only (building the NLP is excluded), median of "
        f"{raw['repeat']} solve(s). Raw numbers: `plan_vs_ipopt.json` beside this file. Rows marked "
        "(re-run) were solved again with `--update --only …` after a solver change; both solvers "
        "were re-run for them in the same session. Every sentence below is computed from the "
        "table by the script.",
        "",
    ]
    ipopt_settings = next((r["ipopt"].get("ipopt_settings") for r in raw["combinations"]), None)
    if ipopt_settings:
        lines += [f"IPOPT settings: `{json.dumps(ipopt_settings)}`.", ""]
    lines += [
        "Convergence of ours: max-norm violation ≤ 1e-8 and relative stationarity "
        "‖∇L‖∞/max(1, ‖∇f‖∞) ≤ 1e-6 (the README's definition; not multiplier-scaled). "
        f"Objective agreement: |J_ours − J_ipopt| / J_ipopt ≤ {TOL_OBJECTIVE:g}. IPOPT's split: "
        "CasADi's `stats()` wall timers of the NLP callbacks (objective, constraints, gradient, "
        "Jacobian, Hessian) of the last solve, the rest of its solve time is IPOPT itself "
        "(factorisation with MUMPS and the algorithm). A † marks IPOPT rows that stopped at "
        f"`Solved_To_Acceptable_Level` with their own relative stationarity above "
        f"{ACCEPTABLE_STATIONARITY:g}.",
        "",
        "| case | scheme | N | ours: status | J ours | J IPOPT (status) | rel. diff | agree | iter ours / IPOPT "
        "| solve ours [s] | solve IPOPT [s] | ratio | ms/iter ours / IPOPT "
        "| ours: eval / QP / factor / other [s] | IPOPT: eval / rest [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    n_conv = n_agree = 0
    lower, higher, within, early = [], [], [], []
    for r in raw["combinations"]:
        o, p = r["ours"], r["ipopt"]
        last = o[-1]
        conv = converged(last)
        n_conv += conv
        rel = relative_difference(r)
        agree = not disagree(r)
        n_agree += agree
        if agree:
            agree_cell = "yes"
        elif last["objective"] < p["objective"]:
            agree_cell = "ours lower"
            lower.append(r)
        else:
            agree_cell = "**no** (ours higher)"
            higher.append(r)
        if acceptable_early(p):
            early.append(r)
        t_ours = median([x["wall_time_s"] for x in o])
        t_peer = p["solve_time_median_s"]
        ratio = t_ours / t_peer
        if ratio <= TARGET_ALL_RATIO and conv:
            within.append(r)
        ev = median([x["eval_time_s"] for x in o])
        qp = median([x["qp_time_s"] for x in o])
        fa = median([x["factor_time_s"] for x in o])
        p_ev = p.get("ipopt_eval_time_s_last")
        p_split = "—" if p_ev is None else f"{p_ev:.3f} / {t_peer - p_ev:.3f}"
        mark = " †" if acceptable_early(p) else ""
        ms_ours = 1e3 * t_ours / max(1, last["iterations"])
        ms_peer = 1e3 * t_peer / max(1, p["iterations"])
        lines.append(
            f"| {r['case']} | {r['scheme']} | {r['nodes']}{' (re-run)' if r.get('rerun') else ''} | {last['status']}{'' if conv else ' (**not converged**)'} "
            f"| {last['objective']:.9f} | {p['objective']:.9f} ({p['status']}{mark}) | {rel:.1e} | {agree_cell} "
            f"| {last['iterations']} / {p['iterations']} "
            f"| {t_ours:.3f} | {t_peer:.3f} | {ratio:.2f} | {ms_ours:.1f} / {ms_peer:.1f} "
            f"| {ev:.3f} / {qp:.3f} / {fa:.3f} / {t_ours - ev - qp - fa:.3f} | {p_split} |")
    total = len(raw["combinations"])
    agree_rows = [r for r in raw["combinations"] if not disagree(r)]
    worst = max((relative_difference(r) for r in agree_rows), default=float("nan"))
    lines += [
        "",
        f"* Converged to the tolerances: **{n_conv} of {total}**.",
        f"* Objective equal to IPOPT's to {TOL_OBJECTIVE:g} relative: **{n_agree} of {total}** "
        f"(largest difference among them {worst:.1e}); ours lower in {len(lower)} ({names(lower)}), "
        f"ours higher in {len(higher)} ({names(higher)}).",
        f"* IPOPT stopped at the acceptable level above its tolerance (†) in {len(early)} "
        f"({names(early)}).",
        f"* Within {TARGET_ALL_RATIO:g}× IPOPT's time (and converged): **{len(within)} of {total}**; "
        f"target all {total}: {'met' if len(within) == total else '**missed**'}.",
    ]
    r = next((x for x in raw["combinations"]
              if x["case"] == "ref_T1.5" and x["scheme"] == "trap" and x["nodes"] == 40), None)
    if r is not None:
        t = median([x["wall_time_s"] for x in r["ours"]])
        tp = r["ipopt"]["solve_time_median_s"]
        ok = t <= TARGET_REF_RATIO * tp and converged(r["ours"][-1])
        lines.append(f"* Target ref_T1.5 trap N = 40 no slower than IPOPT: {t:.3f} s against "
                     f"{tp:.3f} s ({t / tp:.2f}×), {'met' if ok else '**missed**'}.")
    lines += cross_lines(raw)
    lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
