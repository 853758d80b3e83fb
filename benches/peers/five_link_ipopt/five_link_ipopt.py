#!/usr/bin/env python3
"""IPOPT peer for the five-link benchmark NLP (docs/five_link_nlp.md).

An independent CasADi transcription of the benchmark, written from the specification
only. It is a *check* for the Rust solver of `stride`: nothing in the Rust build or
tests depends on it or reads its output.

Usage (after `bash benches/peers/five_link_ipopt/setup.sh`):

    .venv/bin/python five_link_ipopt.py --case ref_T1.5 --scheme trap --nodes 40 [--repeat 5]
    .venv/bin/python five_link_ipopt.py --all --repeat 5 --json-out results.json
    .venv/bin/python five_link_ipopt.py --selftest

Section numbers in comments refer to the specification.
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

# --------------------------------------------------------------------------------------
# Sec. 1: parameters and conventions
# --------------------------------------------------------------------------------------
G = 9.81
LEN = np.array([0.4, 0.3, 0.4, 0.3, 0.4])      # l_i
DCM = np.array([0.2, 0.15, 0.2, 0.15, 0.2])    # d_i (from proximal joint)
MASS = np.array([0.5, 0.5, 3.0, 0.5, 0.5])     # m_i
INER = np.array([0.002, 0.001, 0.01, 0.001, 0.002])  # I_i about CoM
MTOT = float(MASS.sum())                       # 5 kg
WEIGHT = MTOT * G                              # 49.05 N
LEG = LEN[0] + LEN[1]                          # 0.7 m
FOOT_HEEL, FOOT_TOE = -0.10, 0.15
FOOT_LEN = FOOT_TOE - FOOT_HEEL                # 0.25
MU_FRICTION = 0.7
CMP_RATIO_MAX = 0.14
EPS_TAU = 1e-3
EPS_RATE = 1e-3
KNEE_MAX = 2.0

B = np.array([[1, -1, 0, 0, 0],
              [0, 1, -1, 0, 0],
              [0, 0, 1, -1, 0],
              [0, 0, 0, 1, -1],
              [0, 0, 0, 0, 1]], dtype=float)
BINV = np.linalg.inv(B)

l1, l2, l3, l4, l5 = LEN
d1, d2, d3, d4, d5 = DCM
R = np.array([[d1, 0, 0, 0, 0],
              [l1, d2, 0, 0, 0],
              [l1, l2, d3, 0, 0],
              [l1, l2, 0, d4, 0],
              [l1, l2, 0, l4, d5]])
S_SW = np.array([l1, l2, 0.0, l4, l5])         # swing ankle coefficients
S_HIP = np.array([l1, l2, 0.0, 0.0, 0.0])      # hip coefficients

A_MAT = R.T @ np.diag(MASS) @ R                # Sec. 2.2
MU_VEC = R.T @ MASS

A_PRINTED = np.array([[0.74, 0.51, 0.24, 0.09, 0.04],
                      [0.51, 0.37125, 0.18, 0.0675, 0.03],
                      [0.24, 0.18, 0.12, 0, 0],
                      [0.09, 0.0675, 0, 0.05625, 0.03],
                      [0.04, 0.03, 0, 0.03, 0.02]])
MU_PRINTED = np.array([1.9, 1.275, 0.6, 0.225, 0.1])
TABLE24_THETA0 = np.array([0.197458, -0.537010, 0.0, -3.448850, -2.714382])
TABLE24_THETAN = np.array([0.427211, -0.307257, 0.0, -3.678603, -2.944135])

# Sec. 3: cases (T, S_L, Z_hip*, H_m)
CASES = {
    "ref_T1.5": dict(T=1.5, SL=0.15, Zhip=0.65, Hm=0.10),
    "fast_T1.0": dict(T=1.0, SL=0.15, Zhip=0.65, Hm=0.10),
    "fast_T1.0_SL0.3": dict(T=1.0, SL=0.30, Zhip=0.65, Hm=0.10),
}
SCHEMES = ("trap", "hs")

ALL_COMBOS = ([(c, s, n) for c in ("ref_T1.5", "fast_T1.0") for s in SCHEMES for n in (20, 40, 80)]
              + [("fast_T1.0_SL0.3", "trap", 40), ("fast_T1.0_SL0.3", "hs", 40)])


def ipopt_settings(default_ipopt=False):
    """IPOPT options. The defaults mode leaves every tolerance at IPOPT's default."""
    common = {"hessian_approximation": "exact", "linear_solver": "mumps",
              "print_level": 0, "sb": "yes", "max_iter": 3000}
    if default_ipopt:
        return common
    common.update({"tol": 1e-10, "constr_viol_tol": 1e-9, "bound_relax_factor": 0.0})
    return common


# --------------------------------------------------------------------------------------
# Sec. 2: model as CasADi SX functions
# --------------------------------------------------------------------------------------
def _e(th):
    return ca.sin(th), ca.cos(th)


def _build_model():
    th = ca.SX.sym("th", 5)
    om = ca.SX.sym("om", 5)
    tau = ca.SX.sym("tau", 5)
    acc_in = ca.SX.sym("acc", 5)
    s, c = _e(th)

    # D(theta) and h(theta, omega)
    D = ca.SX(5, 5)
    for j in range(5):
        for k in range(5):
            D[j, k] = A_MAT[j, k] * ca.cos(th[j] - th[k]) + (INER[j] if j == k else 0.0)
    hv = ca.SX(5, 1)
    for j in range(5):
        hv[j] = sum(A_MAT[j, k] * ca.sin(th[j] - th[k]) * om[k] ** 2 for k in range(5) if A_MAT[j, k] != 0.0) \
            - G * ca.sin(th[j]) * MU_VEC[j]
    acc = ca.solve(D, ca.mtimes(ca.DM(B), tau) - hv)

    # CoM positions, accelerations
    cx = [sum(R[i, j] * s[j] for j in range(5) if R[i, j] != 0.0) for i in range(5)]
    cz = [sum(R[i, j] * c[j] for j in range(5) if R[i, j] != 0.0) for i in range(5)]
    ddcx = [sum(R[i, j] * (acc_in[j] * c[j] - om[j] ** 2 * s[j]) for j in range(5) if R[i, j] != 0.0)
            for i in range(5)]
    ddcz = [sum(R[i, j] * (-acc_in[j] * s[j] - om[j] ** 2 * c[j]) for j in range(5) if R[i, j] != 0.0)
            for i in range(5)]
    xG = sum(MASS[i] * cx[i] for i in range(5)) / MTOT
    zG = sum(MASS[i] * cz[i] for i in range(5)) / MTOT
    Fx = sum(MASS[i] * ddcx[i] for i in range(5))
    Fz = sum(MASS[i] * ddcz[i] for i in range(5)) + MTOT * G
    tau1 = ca.SX.sym("tau1")
    Hdot = tau1 + xG * Fz - zG * Fx
    # centroidal form (Sec. 2.3, equal on solutions of 2.2)
    Hdot_c = sum(INER[i] * acc_in[i] for i in range(5)) + sum(
        MASS[i] * ((cz[i] - zG) * ddcx[i] - (cx[i] - xG) * ddcz[i]) for i in range(5))

    psw = ca.vertcat(sum(S_SW[j] * s[j] for j in range(5)), sum(S_SW[j] * c[j] for j in range(5)))
    phip = ca.vertcat(sum(S_HIP[j] * s[j] for j in range(5)), sum(S_HIP[j] * c[j] for j in range(5)))
    vsw = ca.vertcat(sum(S_SW[j] * om[j] * c[j] for j in range(5)),
                     sum(-S_SW[j] * om[j] * s[j] for j in range(5)))

    # energy
    V = G * sum(MASS[i] * cz[i] for i in range(5))
    KE = 0.5 * ca.mtimes([om.T, D, om])

    # Sec. 2.4 impact
    De = ca.SX.zeros(7, 7)
    for i in range(5):
        Ji = ca.SX.zeros(2, 7)
        for j in range(5):
            if R[i, j] != 0.0:
                Ji[0, j] = R[i, j] * c[j]
                Ji[1, j] = -R[i, j] * s[j]
        Ji[0, 5] = 1.0
        Ji[1, 6] = 1.0
        De = De + MASS[i] * ca.mtimes(Ji.T, Ji)
    for j in range(5):
        De[j, j] = De[j, j] + INER[j]
    E = ca.SX.zeros(2, 7)
    for j in range(5):
        if S_SW[j] != 0.0:
            E[0, j] = S_SW[j] * c[j]
            E[1, j] = -S_SW[j] * s[j]
    E[0, 5] = 1.0
    E[1, 6] = 1.0
    qe_minus = ca.vertcat(om, 0, 0)
    K = ca.vertcat(ca.horzcat(De, -E.T), ca.horzcat(E, ca.SX.zeros(2, 2)))
    rhs = ca.vertcat(ca.mtimes(De, qe_minus), ca.SX.zeros(2, 1))
    sol = ca.solve(K, rhs)
    om_plus = sol[0:5]
    v_old = sol[5:7]
    Lam = sol[7:9]
    qe_plus = sol[0:7]
    ke_loss = 0.5 * ca.mtimes([qe_minus.T, De, qe_minus]) - 0.5 * ca.mtimes([qe_plus.T, De, qe_plus])

    # Sec. 2.5 relabelling
    th_new = ca.vertcat(th[4] + math.pi, th[3] + math.pi, th[2], th[1] - math.pi, th[0] - math.pi)
    om_new = ca.vertcat(om_plus[4], om_plus[3], om_plus[2], om_plus[1], om_plus[0])

    m = {}
    m["D"] = ca.Function("D", [th], [D])
    m["hvec"] = ca.Function("hvec", [th, om], [hv])
    m["acc"] = ca.Function("acc", [th, om, tau], [acc])
    m["grf"] = ca.Function("grf", [th, om, acc_in, tau1], [Fx, Fz, Hdot])
    m["hdot_centroidal"] = ca.Function("hdot_c", [th, om, acc_in], [Hdot_c])
    m["psw"] = ca.Function("psw", [th], [psw])
    m["phip"] = ca.Function("phip", [th], [phip])
    m["vsw"] = ca.Function("vsw", [th, om], [vsw])
    m["energy"] = ca.Function("energy", [th, om], [KE + V])
    m["De"] = ca.Function("De", [th], [De])
    m["E"] = ca.Function("E", [th], [E])
    m["impact"] = ca.Function("impact", [th, om], [om_plus, v_old, Lam, ke_loss])
    m["relabel"] = ca.Function("relabel", [th, om], [th_new, om_new])
    # dE/dt along the dynamics, and joint power sum
    Efun = KE + V
    dEdt = ca.mtimes(ca.jacobian(Efun, th), om) + ca.mtimes(ca.jacobian(Efun, om), acc)
    power = ca.dot(tau, ca.mtimes(ca.DM(B.T), om))
    m["energy_rate"] = ca.Function("erate", [th, om, tau], [dEdt, power])
    return m


MODEL = _build_model()


def _np(x):
    return np.array(ca.DM(x)).squeeze()


# --------------------------------------------------------------------------------------
# Sec. 7: initial guess
# --------------------------------------------------------------------------------------
def ik_leg(a, P, ls, lt):
    dx, dz = P[0] - a[0], P[1] - a[1]
    r = math.hypot(dx, dz)
    phi = math.atan2(dx, dz)
    alpha = math.acos((ls ** 2 + r ** 2 - lt ** 2) / (2 * ls * r))
    phis = phi + alpha
    Kx, Kz = a[0] + ls * math.sin(phis), a[1] + ls * math.cos(phis)
    phit = math.atan2(P[0] - Kx, P[1] - Kz)
    return phis, phit


def ik_posture(Xhip, Zhip, xsw, zsw):
    th1, th2 = ik_leg((0.0, 0.0), (Xhip, Zhip), l1, l2)
    p5, p4 = ik_leg((xsw, zsw), (Xhip, Zhip), l5, l4)
    return np.array([th1, th2, 0.0, p4 - math.pi, p5 - math.pi])


def initial_guess_trajectory(case, N):
    cp = CASES[case]
    T, SL, Zs, Hm = cp["T"], cp["SL"], cp["Zhip"], cp["Hm"]
    h = T / N
    th = np.zeros((N + 1, 5))
    for k in range(N + 1):
        sk = k / N
        th[k] = ik_posture(-SL / 2 + SL * sk, Zs, -SL * math.cos(math.pi * sk),
                           Hm * math.sin(math.pi * sk) ** 2)
    om = np.gradient(th, h, axis=0, edge_order=2)
    al = np.gradient(om, h, axis=0, edge_order=2)
    tau = np.zeros((N + 1, 5))
    for k in range(N + 1):
        Dk = _np(MODEL["D"](th[k]))
        hk = _np(MODEL["hvec"](th[k], om[k]))
        tau[k] = BINV @ (Dk @ al[k] + hk)
    pw = tau * (om @ B)          # tau_j * qdot_j, qdot = B^T omega  -> row form omega @ B
    p = np.maximum(pw, 0.0)
    n = np.maximum(-pw, 0.0)
    taum = 0.5 * (tau[:-1] + tau[1:])
    pwm = taum * ((0.5 * (om[:-1] + om[1:])) @ B)
    pm = np.maximum(pwm, 0.0)
    nm = np.maximum(-pwm, 0.0)
    return dict(th=th, om=om, tau=tau, p=p, n=n, taum=taum, pm=pm, nm=nm, h=h)


# --------------------------------------------------------------------------------------
# Sec. 3-5: NLP
# --------------------------------------------------------------------------------------
class Layout:
    def __init__(self, scheme, N):
        self.scheme, self.N = scheme, N
        self.stride = 40 if scheme == "hs" else 25
        self.n_vars = 25 * (N + 1) + (15 * N if scheme == "hs" else 0)

    def z(self, k):
        return k * self.stride

    def m(self, k):
        assert self.scheme == "hs"
        return k * self.stride + 25


def pack_guess(lay, gs):
    w = np.zeros(lay.n_vars)
    for k in range(lay.N + 1):
        o = lay.z(k)
        w[o:o + 25] = np.concatenate([gs["th"][k], gs["om"][k], gs["tau"][k], gs["p"][k], gs["n"][k]])
    if lay.scheme == "hs":
        for k in range(lay.N):
            o = lay.m(k)
            w[o:o + 15] = np.concatenate([gs["taum"][k], gs["pm"][k], gs["nm"][k]])
    return w


def _point(th, om, tau):
    """Acceleration and ground quantities at one point (symbolic, shared subexpressions)."""
    acc = MODEL["acc"](th, om, tau)
    Fx, Fz, Hdot = MODEL["grf"](th, om, acc, tau[0])
    return acc, Fx, Fz, Hdot


def build_nlp(case, scheme, N, impact_rows="cone"):
    """The benchmark NLP. impact_rows="cone" is the specification (Sec. 4 item 5).

    impact_rows="lambda_z" is a DIAGNOSTIC variant, not the benchmark: the two cone rows
    are replaced by the single equality Lambda_z = 0. It has the same feasible set (see
    README, "Degeneracy") but satisfies LICQ, so its multipliers stay bounded.
    """
    assert scheme in SCHEMES and N % 2 == 0
    assert impact_rows in ("cone", "lambda_z")
    cp = CASES[case]
    T, SL, Zs, Hm = cp["T"], cp["SL"], cp["Zhip"], cp["Hm"]
    h = T / N
    hs = scheme == "hs"
    lay = Layout(scheme, N)
    w = ca.SX.sym("w", lay.n_vars)
    lbx = -np.inf * np.ones(lay.n_vars)
    ubx = np.inf * np.ones(lay.n_vars)

    nodes = []
    for k in range(N + 1):
        o = lay.z(k)
        th, om, tau, p, n = (w[o:o + 5], w[o + 5:o + 10], w[o + 10:o + 15], w[o + 15:o + 20], w[o + 20:o + 25])
        lbx[o + 15:o + 25] = 0.0
        acc, Fx, Fz, Hdot = _point(th, om, tau)
        nodes.append(dict(th=th, om=om, tau=tau, p=p, n=n, acc=acc, Fx=Fx, Fz=Fz, Hdot=Hdot,
                          x=ca.vertcat(th, om), f=ca.vertcat(om, acc)))
    mids = []
    if hs:
        for k in range(N):
            o = lay.m(k)
            taum, pm, nm = w[o:o + 5], w[o + 5:o + 10], w[o + 10:o + 15]
            lbx[o + 5:o + 15] = 0.0
            xm = 0.5 * (nodes[k]["x"] + nodes[k + 1]["x"]) + (h / 8.0) * (nodes[k]["f"] - nodes[k + 1]["f"])
            thm, omm = xm[0:5], xm[5:10]
            acc, Fx, Fz, Hdot = _point(thm, omm, taum)
            mids.append(dict(th=thm, om=omm, tau=taum, p=pm, n=nm, acc=acc, Fx=Fx, Fz=Fz, Hdot=Hdot,
                             x=xm, f=ca.vertcat(omm, acc)))

    rows, lbg, ubg, kinds, labels = [], [], [], [], []

    def add(expr, lo, hi, label):
        expr = ca.vertcat(expr)
        nr = expr.shape[0]
        rows.append(expr)
        lbg.extend([lo] * nr)
        ubg.extend([hi] * nr)
        kinds.extend(["eq" if lo == hi else "ineq"] * nr)
        labels.extend([label] * nr)

    Bt = ca.DM(B.T)
    # 1. dynamics defects
    for k in range(N):
        a, b = nodes[k], nodes[k + 1]
        if hs:
            d = b["x"] - a["x"] - (h / 6.0) * (a["f"] + 4 * mids[k]["f"] + b["f"])
        else:
            d = b["x"] - a["x"] - (h / 2.0) * (a["f"] + b["f"])
        add(d, 0.0, 0.0, "defect")
    # 2. torso upright
    add(nodes[0]["th"][2], 0.0, 0.0, "torso_theta0")
    add(nodes[0]["om"][2], 0.0, 0.0, "torso_omega0")
    for pt in nodes:
        add(pt["acc"][2], 0.0, 0.0, "torso_acc")
    for pt in mids:
        add(pt["acc"][2], 0.0, 0.0, "torso_acc_mid")
    # 3. boundary posture at t=0
    psw0 = MODEL["psw"](nodes[0]["th"])
    phip0 = MODEL["phip"](nodes[0]["th"])
    add(psw0[0] + SL, 0.0, 0.0, "posture")
    add(psw0[1], 0.0, 0.0, "posture")
    add(phip0[0] + SL / 2, 0.0, 0.0, "posture")
    add(phip0[1] - Zs, 0.0, 0.0, "posture")
    # 4. periodicity
    thN, omN = nodes[N]["th"], nodes[N]["om"]
    th_new, om_new = MODEL["relabel"](thN, omN)
    for i in (0, 1, 3, 4):
        add(nodes[0]["th"][i] - th_new[i], 0.0, 0.0, "periodic_theta")
    add(nodes[0]["om"] - om_new, 0.0, 0.0, "periodic_omega")
    # 5. impact admissibility
    _, _, Lam, _ = MODEL["impact"](thN, omN)
    if impact_rows == "cone":
        add(MU_FRICTION * Lam[1] - Lam[0], 0.0, np.inf, "impact_cone")
        add(MU_FRICTION * Lam[1] + Lam[0], 0.0, np.inf, "impact_cone")
    else:
        add(Lam[1], 0.0, 0.0, "impact_lambda_z")
    # 6. path constraints (nodes, then HS midpoints)
    for pt in nodes + mids:
        Fz, t1, Hd, Fx = pt["Fz"], pt["tau"][0], pt["Hdot"], pt["Fx"]
        add(ca.vertcat(-FOOT_HEEL * Fz - t1, FOOT_TOE * Fz + t1,
                       CMP_RATIO_MAX * FOOT_LEN * Fz - Hd, CMP_RATIO_MAX * FOOT_LEN * Fz + Hd,
                       MU_FRICTION * Fz - Fx, MU_FRICTION * Fz + Fx), 0.0, np.inf, "path")
    # 7. clearance
    for k in range(1, N):
        z = MODEL["psw"](nodes[k]["th"])[1]
        add(z - (Hm if k == N // 2 else 0.0), 0.0, np.inf, "clearance")
    for pt in mids:
        add(MODEL["psw"](pt["th"])[1], 0.0, np.inf, "clearance_mid")
    # 8. knee range
    for pt in nodes[1:N] + mids:
        add(pt["th"][0] - pt["th"][1], 0.0, KNEE_MAX, "knee")
        add(pt["th"][4] - pt["th"][3], 0.0, KNEE_MAX, "knee")
    # 9. work slacks
    for pt in nodes + mids:
        qd = ca.mtimes(Bt, pt["om"])
        add(pt["p"] - pt["n"] - pt["tau"] * qd, 0.0, 0.0, "work")

    g = ca.vertcat(*rows)

    # Sec. 5 objective
    Dist = 2 * SL

    def Lrun(pt):
        return ca.sum1(pt["p"] + pt["n"]) + EPS_TAU * ca.sumsqr(pt["tau"])

    J = 0
    for k in range(N):
        a, b = nodes[k], nodes[k + 1]
        dtau = b["tau"] - a["tau"]
        if hs:
            mtau = mids[k]["tau"]
            J += (h / 6.0) * (Lrun(a) + 4 * Lrun(mids[k]) + Lrun(b)) \
                + EPS_RATE * (ca.sumsqr(dtau) + (4.0 / 3.0) * ca.sumsqr(a["tau"] - 2 * mtau + b["tau"])) / h
        else:
            J += (h / 2.0) * (Lrun(a) + Lrun(b)) + EPS_RATE * ca.sumsqr(dtau) / h
    J = J / (WEIGHT * Dist)

    # Sec. 4 table of counts
    n_rows = g.shape[0]
    n_eq = kinds.count("eq")
    n_in = kinds.count("ineq")
    if hs:
        exp = (40 * N + 25, 40 * N + 26, 22 * N + 21, 18 * N + 5)
    else:
        exp = (25 * (N + 1), 25 * N + 26, 16 * N + 21, 9 * N + 5)
    if impact_rows == "lambda_z":
        exp = (exp[0], exp[1] - 1, exp[2] + 1, exp[3] - 2)
    got = (lay.n_vars, n_rows, n_eq, n_in)
    assert got == exp, f"counts {got} != spec {exp} for {scheme} N={N}"
    return dict(w=w, f=J, g=g, lbx=lbx, ubx=ubx, lbg=np.array(lbg), ubg=np.array(ubg), impact_rows=impact_rows,
                kinds=kinds, labels=labels, layout=lay, h=h, case=case, scheme=scheme, N=N)


# --------------------------------------------------------------------------------------
# Sec. 6: metrics on the discrete solution
# --------------------------------------------------------------------------------------
def unpack(lay, w):
    N = lay.N
    nodes = []
    for k in range(N + 1):
        o = lay.z(k)
        nodes.append(dict(th=w[o:o + 5], om=w[o + 5:o + 10], tau=w[o + 10:o + 15],
                          p=w[o + 15:o + 20], n=w[o + 20:o + 25]))
    mids = []
    if lay.scheme == "hs":
        for k in range(N):
            o = lay.m(k)
            mids.append(dict(tau=w[o:o + 5], p=w[o + 5:o + 10], n=w[o + 10:o + 15]))
    return nodes, mids


def metrics(prob, wsol):
    lay, h, N = prob["layout"], prob["h"], prob["N"]
    cp = CASES[prob["case"]]
    T, SL = cp["T"], cp["SL"]
    hs = lay.scheme == "hs"
    nodes, mids = unpack(lay, wsol)

    def pt_eval(th, om, tau):
        acc = _np(MODEL["acc"](th, om, tau))
        Fx, Fz, Hd = (float(v) for v in MODEL["grf"](th, om, acc, tau[0]))
        return acc, Fx, Fz, Hd

    for pt in nodes:
        pt["acc"], pt["Fx"], pt["Fz"], pt["Hdot"] = pt_eval(pt["th"], pt["om"], pt["tau"])
    for k, pt in enumerate(mids):
        a, b = nodes[k], nodes[k + 1]
        xa = np.concatenate([a["th"], a["om"]])
        xb = np.concatenate([b["th"], b["om"]])
        fa = np.concatenate([a["om"], a["acc"]])
        fb = np.concatenate([b["om"], b["acc"]])
        xm = 0.5 * (xa + xb) + (h / 8.0) * (fa - fb)
        pt["th"], pt["om"] = xm[:5], xm[5:]
        pt["acc"], pt["Fx"], pt["Fz"], pt["Hdot"] = pt_eval(pt["th"], pt["om"], pt["tau"])
    allp = nodes + mids
    for pt in allp:
        pt["power"] = pt["tau"] * (B.T @ pt["om"])

    def quad(fun):
        tot = 0.0
        for k in range(N):
            if hs:
                tot += (h / 6.0) * (fun(nodes[k]) + 4 * fun(mids[k]) + fun(nodes[k + 1]))
            else:
                tot += (h / 2.0) * (fun(nodes[k]) + fun(nodes[k + 1]))
        return float(tot)

    Dist = 2 * SL
    abs_work = quad(lambda p: np.sum(np.abs(p["power"])))
    pos_work = quad(lambda p: np.sum(np.maximum(p["power"], 0.0)))
    slack_work = quad(lambda p: np.sum(p["p"] + p["n"]))
    int_tau2 = quad(lambda p: np.sum(p["tau"] ** 2))
    zmp = np.array([-p["tau"][0] / p["Fz"] for p in allp])
    cmp_ratio = np.array([abs(p["Hdot"] / p["Fz"]) / FOOT_LEN for p in allp])
    fric = np.array([abs(p["Fx"] / p["Fz"]) for p in allp])
    fzmin = min(p["Fz"] for p in allp) / WEIGHT
    thN, omN = nodes[N]["th"], nodes[N]["om"]
    om_plus, v_old, Lam, ke_loss = MODEL["impact"](thN, omN)
    vsw = _np(MODEL["vsw"](thN, omN))
    speed = Dist / T
    return {
        "cot_mech": abs_work / (WEIGHT * Dist),
        "cot_mech_hipdist": abs_work / (WEIGHT * SL),
        "cot_positive_work": pos_work / (WEIGHT * Dist),
        "cot_slack": slack_work / (WEIGHT * Dist),
        "int_tau2": int_tau2,
        "froude": speed / math.sqrt(G * LEG),
        "froude_leg065": speed / math.sqrt(G * 0.65),
        "froude_hipdist": (SL / T) / math.sqrt(G * LEG),
        "zmp_min": float(zmp.min()),
        "zmp_max": float(zmp.max()),
        "zmp_max_excursion": float(np.abs(zmp).max()),
        "cmp_zmp_ratio_max": float(cmp_ratio.max()),
        "friction_ratio_max": float(fric.max()),
        "fz_min_over_weight": float(fzmin),
        "impact_impulse": [float(v) for v in _np(Lam)],
        "impact_old_stance_vz": float(_np(v_old)[1]),
        "impact_old_stance_velocity": [float(v) for v in _np(v_old)],
        "impact_ke_loss_J": float(ke_loss),
        "touchdown_swing_velocity": [float(v) for v in vsw],
        "theta_0": [float(v) for v in nodes[0]["th"]],
        "theta_N": [float(v) for v in thN],
        "omega_0": [float(v) for v in nodes[0]["om"]],
        "omega_N": [float(v) for v in omN],
    }


# --------------------------------------------------------------------------------------
# Solve
# --------------------------------------------------------------------------------------
def run_combo(case, scheme, N, repeat=5, default_ipopt=False, impact_rows="cone", x0=None,
              solution_out=None):
    t0 = time.perf_counter()
    prob = build_nlp(case, scheme, N, impact_rows)
    t_sym = time.perf_counter() - t0
    opts_ipopt = ipopt_settings(default_ipopt)
    opts = {"print_time": False, "ipopt": dict(opts_ipopt)}
    solver = ca.nlpsol("solver", "ipopt", {"x": prob["w"], "f": prob["f"], "g": prob["g"]}, opts)
    build_time = time.perf_counter() - t0

    lay = prob["layout"]
    w0 = pack_guess(lay, initial_guess_trajectory(case, N)) if x0 is None else np.asarray(x0, float)
    if w0.shape != (lay.n_vars,):
        raise SystemExit(f"--x0 has {w0.size} variables, this NLP {lay.n_vars}")
    args = dict(x0=w0, lbx=prob["lbx"], ubx=prob["ubx"], lbg=prob["lbg"], ubg=prob["ubg"])
    times, cpu_times, objs, sol, stats = [], [], [], None, None
    for _ in range(max(1, repeat)):
        t1 = time.perf_counter()
        c1 = time.thread_time()
        sol = solver(**args)
        cpu_times.append(time.thread_time() - c1)
        times.append(time.perf_counter() - t1)
        stats = solver.stats()
        objs.append(float(sol["f"]))

    wsol = _np(sol["x"])
    if solution_out:  # {"solution": w}: the form `stride plan --warm-start` reads
        with open(solution_out, "w") as fh:
            json.dump({"solution": [float(v) for v in wsol]}, fh)
    lam_g = _np(sol["lam_g"])
    lam_x = _np(sol["lam_x"])
    gfun = ca.Function("gfun", [prob["w"]], [prob["g"]])
    gval = _np(gfun(wsol))
    viol_rows = np.maximum(prob["lbg"] - gval, 0.0)
    viol_rows = np.maximum(viol_rows, gval - prob["ubg"])
    viol_bounds = np.maximum(np.maximum(prob["lbx"] - wsol, 0.0), wsol - prob["ubx"])
    # KKT stationarity: grad f + J_g^T lam_g + lam_x  (CasADi sign convention)
    gradf = ca.Function("gradf", [prob["w"]], [ca.gradient(prob["f"], prob["w"])])
    lam_sym = ca.SX.sym("lam", prob["g"].shape[0])
    jtl = ca.Function("jtl", [prob["w"], lam_sym], [ca.jtimes(prob["g"], prob["w"], lam_sym, True)])
    gf = _np(gradf(wsol))
    jl = _np(jtl(wsol, lam_g))
    stat = gf + jl + lam_x
    stat_inf = float(np.abs(stat).max())
    stat_rel = stat_inf / max(1.0, float(np.abs(gf).max()), float(np.abs(jl).max()))
    # complementarity of inequality rows (unscaled, max |lam * slack to active bound|)
    ineq = np.array([k == "ineq" for k in prob["kinds"]])
    comp = 0.0
    for i in np.where(ineq)[0]:
        lo, hi = prob["lbg"][i], prob["ubg"][i]
        s = min(abs(gval[i] - lo), abs(hi - gval[i]) if np.isfinite(hi) else np.inf)
        comp = max(comp, abs(lam_g[i]) * s)
    met = metrics(prob, wsol)
    status = stats["return_status"]
    out = {
        "case": case, "scheme": scheme, "nodes": N,
        "impact_rows": impact_rows,
        "start": "sec7_guess" if x0 is None else "x0",
        "n_vars": lay.n_vars, "n_rows": int(prob["g"].shape[0]),
        "n_eq_rows": prob["kinds"].count("eq"), "n_ineq_rows": prob["kinds"].count("ineq"),
        "status": status, "success": bool(stats["success"]),
        "objective": float(sol["f"]),
        "objective_spread_over_repeats": float(max(objs) - min(objs)),
        "iterations": int(stats["iter_count"]),
        "solve_time_median_s": statistics.median(times),
        "solve_times_s": times,
        # CPU time of this thread during each solve (not inflated by other processes).
        "solve_cpu_times_s": cpu_times,
        "ipopt_t_wall_total_s_last": float(stats.get("t_wall_total", float("nan"))),
        # CasADi's own timers of the last solve: wall time in the NLP callbacks (objective,
        # constraints, gradient, Jacobian, Lagrangian Hessian); the rest of the solve is IPOPT.
        "ipopt_eval_time_s_last": float(sum(stats.get(f"t_wall_nlp_{k}", 0.0)
                                            for k in ("f", "g", "grad_f", "jac_g", "hess_l"))),
        "build_time_s": build_time,
        "build_time_symbolic_s": t_sym,
        "max_constraint_violation": float(viol_rows.max()),
        "max_bound_violation": float(viol_bounds.max()),
        "max_abs_multiplier": float(np.abs(lam_g).max()),
        "max_abs_bound_multiplier": float(np.abs(lam_x).max()),
        "argmax_abs_multiplier_row": int(np.abs(lam_g).argmax()),
        "argmax_abs_multiplier_kind": prob["labels"][int(np.abs(lam_g).argmax())],
        "kkt_stationarity_inf": stat_inf,
        "kkt_stationarity_rel": stat_rel,
        "kkt_complementarity_inf": float(comp),
    }
    out.update(met)
    out["ipopt_settings"] = opts_ipopt
    out["ipopt_settings_mode"] = "default" if default_ipopt else "tight"
    out["versions"] = {"casadi": ca.__version__, "numpy": np.__version__, "python": platform.python_version()}
    return out


# --------------------------------------------------------------------------------------
# Self-tests
# --------------------------------------------------------------------------------------
def selftest():
    fails = []
    passes = 0

    def check(name, ok, detail=""):
        nonlocal passes
        if ok:
            passes += 1
            print(f"PASS {name} {detail}")
        else:
            fails.append(name)
            print(f"FAIL {name} {detail}")

    # Sec. 2.2 numbers
    check("A matrix", np.allclose(A_MAT, A_PRINTED, atol=1e-12, rtol=0), f"max err {np.abs(A_MAT - A_PRINTED).max():.1e}")
    check("mu vector", np.allclose(MU_VEC, MU_PRINTED, atol=1e-12, rtol=0), f"{MU_VEC}")
    check("total mass / weight", abs(MTOT - 5) < 1e-12 and abs(WEIGHT - 49.05) < 1e-9)
    # Appendix A corrections: D_33 = m3 d3^2 + I3 ; D_55 = m5 d5^2 + I5
    D0 = _np(MODEL["D"](np.zeros(5)))
    check("D_33 = m3 d3^2 + I3", abs(D0[2, 2] - (MASS[2] * d3 ** 2 + INER[2])) < 1e-14)
    check("D_55 = m5 d5^2 + I5", abs(D0[4, 4] - (MASS[4] * d5 ** 2 + INER[4])) < 1e-14)

    # Table 2.4 postures through the IK of Sec. 7
    for case in ("ref_T1.5", "fast_T1.0"):
        gs = initial_guess_trajectory(case, 40)
        e0 = np.abs(gs["th"][0] - TABLE24_THETA0).max()
        eN = np.abs(gs["th"][-1] - TABLE24_THETAN).max()
        check(f"Table 2.4 theta_0 ({case})", e0 < 1e-5, f"err {e0:.2e}")
        check(f"Table 2.4 theta_N ({case})", eN < 1e-5, f"err {eN:.2e}")
        thn, _ = MODEL["relabel"](gs["th"][-1], np.zeros(5))
        er = np.abs(_np(thn) - gs["th"][0]).max()
        check(f"relabel(theta_N) = theta_0 ({case})", er < 1e-12, f"err {er:.1e}")

    # Mass matrix SPD at the guess, every node, every case
    for case in CASES:
        gs = initial_guess_trajectory(case, 40)
        worst_sym, worst_eig = 0.0, np.inf
        for th in gs["th"]:
            Dk = _np(MODEL["D"](th))
            worst_sym = max(worst_sym, np.abs(Dk - Dk.T).max())
            worst_eig = min(worst_eig, np.linalg.eigvalsh(Dk).min())
        check(f"D(theta) symmetric PD at guess ({case})", worst_sym < 1e-14 and worst_eig > 0,
              f"asym {worst_sym:.1e}, min eig {worst_eig:.3e}")

    # Energy-rate identity at random states
    rng = np.random.default_rng(12345)
    worst = 0.0
    for _ in range(5):
        th = rng.uniform(-math.pi, math.pi, 5)
        om = rng.normal(0, 2, 5)
        tau = rng.normal(0, 3, 5)
        dEdt, pw = (float(v) for v in MODEL["energy_rate"](th, om, tau))
        worst = max(worst, abs(dEdt - pw) / max(1.0, abs(pw)))
    check("energy rate: sum tau_j qdot_j = dE/dt", worst < 1e-10, f"rel err {worst:.1e}")
    # finite-difference version along a short integration (independent of symbolic AD)
    th = rng.uniform(-1, 1, 5)
    om = rng.normal(0, 1, 5)
    tau = rng.normal(0, 1, 5)
    dt = 1e-5

    def rk4(x, dt):
        f = lambda x: np.concatenate([x[5:], _np(MODEL["acc"](x[:5], x[5:], tau))])  # noqa: E731
        k1 = f(x); k2 = f(x + dt / 2 * k1); k3 = f(x + dt / 2 * k2); k4 = f(x + dt * k3)  # noqa: E702
        return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    x0 = np.concatenate([th, om])
    xp, xm = rk4(x0, dt), rk4(x0, -dt)
    dE_fd = (float(MODEL["energy"](xp[:5], xp[5:])) - float(MODEL["energy"](xm[:5], xm[5:]))) / (2 * dt)
    pw = float(tau @ (B.T @ om))
    check("energy rate (finite difference of E along RK4)", abs(dE_fd - pw) < 1e-6 * max(1, abs(pw)),
          f"fd {dE_fd:.9f} vs power {pw:.9f}")

    # Hdot identity (Sec. 2.3) at random state
    acc = _np(MODEL["acc"](th, om, tau))
    _, _, Hd = MODEL["grf"](th, om, acc, tau[0])
    Hc = float(MODEL["hdot_centroidal"](th, om, acc))
    check("Hdot = tau1 + xG Fz - zG Fx = centroidal form", abs(float(Hd) - Hc) < 1e-10, f"{float(Hd):.6e} vs {Hc:.6e}")

    # Impact: landing foot at rest after impact; Sec. 4 item 5 claim v_old,z >= 0 on the cone
    for SL in (0.15, 0.30):
        thN = ik_posture(SL / 2, 0.65, SL, 0.0)
        De = _np(MODEL["De"](thN))
        E = _np(MODEL["E"](thN))
        Dinv = np.linalg.inv(De)
        # v_old = P Lam with P = (De^-1 E^T)[5:7]; check both cone edges
        P = (Dinv @ E.T)[5:7]
        edges = [P @ np.array([MU_FRICTION, 1.0]), P @ np.array([-MU_FRICTION, 1.0])]
        check(f"cone rows imply v_old,z >= 0 (S_L={SL})", min(e[1] for e in edges) >= 0,
              f"v_old,z on edges {[round(float(e[1]), 6) for e in edges]}")
        # D_e and E against finite differences of the free chain's positions (q_e = (theta, b))
        def com_pos(qe):
            sn, cs = np.sin(qe[:5]), np.cos(qe[:5])
            return [np.array([R[i] @ sn, R[i] @ cs]) + qe[5:7] for i in range(5)], \
                np.array([S_SW @ sn, S_SW @ cs]) + qe[5:7]
        qe0 = np.concatenate([thN, [0.0, 0.0]])
        Jfd = [np.zeros((2, 7)) for _ in range(5)]
        Efd = np.zeros((2, 7))
        for j in range(7):
            dq = np.zeros(7)
            dq[j] = 1e-6
            cp_, sp_ = com_pos(qe0 + dq)
            cm_, sm_ = com_pos(qe0 - dq)
            for i in range(5):
                Jfd[i][:, j] = (cp_[i] - cm_[i]) / 2e-6
            Efd[:, j] = (sp_ - sm_) / 2e-6
        Defd = sum(MASS[i] * Jfd[i].T @ Jfd[i] for i in range(5)) + np.diag(np.concatenate([INER, [0, 0]]))
        check(f"impact: D_e, E match finite differences (S_L={SL})",
              np.abs(Defd - De).max() < 1e-8 and np.abs(Efd - E).max() < 1e-8,
              f"{np.abs(Defd - De).max():.1e}, {np.abs(Efd - E).max():.1e}")
        omr = rng.normal(0, 1, 5)
        omp, vold, Lam, _ = MODEL["impact"](thN, omr)
        qep = np.concatenate([_np(omp), _np(vold)])
        check(f"impact: landing foot at rest (S_L={SL})", np.abs(E @ qep).max() < 1e-12)
        mom = De @ (qep - np.concatenate([omr, [0, 0]])) - E.T @ _np(Lam)
        check(f"impact: momentum balance (S_L={SL})", np.abs(mom).max() < 1e-12)
        # Degeneracy note (README): the torso rows give omega_3,N = 0 and the omega_3
        # periodicity row then demands c . Lam = 0 (c = torso-rate jump per unit impulse).
        # That line lies outside the friction cone, so the only feasible impulse is 0.
        c = (Dinv @ E.T)[2]
        ratio = abs(c[1] / c[0])   # |Lam_x / Lam_z| on the line c . Lam = 0
        print(f"INFO  torso-rate jump per impulse c = {c}; line c.Lam=0 has |Lam_x/Lam_z| = {ratio:.4f}"
              f" {'>' if ratio > MU_FRICTION else '<='} mu = {MU_FRICTION} (S_L={SL})")

    # Counts of the spec table, all schemes and N
    for scheme in SCHEMES:
        for N in (20, 40, 80):
            prob = build_nlp("ref_T1.5", scheme, N)
            check(f"counts {scheme} N={N}", True,
                  f"vars {prob['layout'].n_vars} rows {prob['g'].shape[0]}")
    # The guess satisfies rows 3 and 4 (angles) exactly; torso rows at nodes hold at theta3=0
    for case in CASES:
        for scheme in SCHEMES:
            prob = build_nlp(case, scheme, 20)
            w0 = pack_guess(prob["layout"], initial_guess_trajectory(case, 20))
            g0 = _np(ca.Function("g", [prob["w"]], [prob["g"]])(w0))
            lab = np.array(prob["labels"])
            ep = np.abs(g0[(lab == "posture") | (lab == "periodic_theta") | (lab == "torso_theta0")]).max()
            check(f"guess satisfies posture/periodic-angle rows ({case},{scheme})", ep < 1e-12, f"{ep:.1e}")
            ek = g0[lab == "knee"]
            check(f"guess inside knee range ({case},{scheme})", ek.min() >= 0 and ek.max() <= KNEE_MAX,
                  f"[{ek.min():.3f}, {ek.max():.3f}]")
    print(f"{passes} passed, {len(fails)} failed")
    return 0 if not fails else 1


# --------------------------------------------------------------------------------------
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", choices=sorted(CASES))
    ap.add_argument("--scheme", choices=SCHEMES)
    ap.add_argument("--nodes", type=int)
    ap.add_argument("--all", action="store_true", help="run the 14 benchmark combinations")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--default-ipopt", action="store_true", help="IPOPT default tolerances")
    ap.add_argument("--json-out", help="write a JSON array of all results to this file")
    ap.add_argument("--selftest", action="store_true")
    ap.add_argument("--x0", help="start from the `solution` array of this JSON file (e.g. a "
                    "summary.json of `stride plan`) instead of the Sec. 7 guess")
    ap.add_argument("--solution-out", help="write the solution as {\"solution\": [...]} to this file")
    ap.add_argument("--impact-rows", choices=("cone", "lambda_z"), default="cone",
                    help="cone = the benchmark (default); lambda_z = diagnostic variant, NOT the benchmark")
    a = ap.parse_args(argv)
    if a.selftest:
        return selftest()
    if a.all:
        combos = ALL_COMBOS
    else:
        if not (a.case and a.scheme and a.nodes):
            ap.error("give --case, --scheme and --nodes, or --all, or --selftest")
        combos = [(a.case, a.scheme, a.nodes)]
    if (a.x0 or a.solution_out) and len(combos) != 1:
        ap.error("--x0 and --solution-out go with one --case/--scheme/--nodes")
    x0 = json.load(open(a.x0))["solution"] if a.x0 else None
    results = []
    for case, scheme, N in combos:
        r = run_combo(case, scheme, N, repeat=a.repeat, default_ipopt=a.default_ipopt,
                      impact_rows=a.impact_rows, x0=x0, solution_out=a.solution_out)
        results.append(r)
        print(json.dumps(r), flush=True)
        if a.json_out:  # rewrite after each combination so partial runs keep their results
            with open(a.json_out, "w") as fh:
                json.dump(results, fh, indent=1)
                fh.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
