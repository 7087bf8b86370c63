#!/usr/bin/env python3
"""Reference solutions for the controller's linear-algebra tests (issue 3).

Writes controller/tests/data/care_fixtures.json, lyapunov_fixtures.json and expm_fixtures.json
with scipy's solvers as the independent truth:
  K+ = scipy.linalg.solve_continuous_are(A, B, Q, R)
  K- = -solve_continuous_are(-A, B, Q, R)  (None when that problem has no stabilising solution)
CAREX data (BB01AD .dat files, Benner-Laub-Mehrmann 1995) are read from the copies in
controller/tests/data/carex/. Matrices are stored row-major (lists of rows).
It also writes controller/tests/data/carex_fixtures.json (issue 15): every BB01AD example 1.1 to
4.4 with its default parameters and sweeps of the 2.x and 4.x parameters, built from BB01AD's
formulas and the .dat files; per problem A, B, Q, R (sparse), BB01AD's exact X where it gives
one, and scipy's K+ / K- figures (residual, error against the exact X, closed-loop extreme real
part, or why it has none; the matrices themselves for n <= 10).
Run from the repository root:  python3 scripts/gen_care_fixtures.py        (all files)
                               python3 scripts/gen_care_fixtures.py carex  (carex_fixtures.json only)
(scipy 1.17.1 / numpy 2.4.6 wrote the committed files.)
"""
import json
import os
import re
import sys

import numpy as np
import scipy
import scipy.linalg as sla

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, "controller", "tests", "data")
CAREX = os.path.join(DATA, "carex")


def read_dat(name):
    with open(os.path.join(CAREX, name)) as f:
        return np.array([float(t.replace("D", "e")) for t in f.read().split()])


def take(vals, pos, rows, cols):
    m = vals[pos:pos + rows * cols].reshape(rows, cols)  # listed row-wise
    return m, pos + rows * cols


def carex_1_3():
    v = read_dat("BB01103.dat")
    a, p = take(v, 0, 4, 4)
    b, p = take(v, p, 4, 2)
    q, p = take(v, p, 4, 4)
    assert p == len(v)
    return a, b, q, np.eye(2)


def carex_1_4():
    v = read_dat("BB01104.dat")
    a, p = take(v, 0, 8, 8)
    b, p = take(v, p, 8, 2)
    q, p = take(v, p, 8, 8)
    assert p == len(v)
    return a, b, q, np.eye(2)


def carex_1_5():
    # A (9x9) and B (9x3) from the file; the weights are the collection's defaults C = I, R = I.
    v = read_dat("BB01105.dat")
    a, p = take(v, 0, 9, 9)
    b, p = take(v, p, 9, 3)
    assert p == len(v)
    return a, b, np.eye(9), np.eye(3)


def carex_1_6():
    # A (30x30), B (30x3), C (5x30); Q = C'C, R = I.
    v = read_dat("BB01106.dat")
    a, p = take(v, 0, 30, 30)
    b, p = take(v, p, 30, 3)
    c, p = take(v, p, 5, 30)
    assert p == len(v)
    return a, b, c.T @ c, np.eye(3)


def carex_2_2(eps):
    # After CAREX Example 2.2 (R nearly singular as eps -> 0).
    a = np.array([[-0.1, 0.0], [0.0, -0.02]])
    b = np.array([[0.1, 0.0], [0.001, 0.01]])
    r = np.array([[1.0 + eps, 1.0], [1.0, 1.0]])
    q = np.array([[100.0, 1000.0], [1000.0, 10000.0]])
    return a, b, q, r


def arnold_laub(eps):
    # After CAREX Example 2.1: the mode -2 is uncontrollable, so no anti-stabilising solution.
    a = np.array([[1.0, 0.0], [0.0, -2.0]])
    b = np.array([[eps], [0.0]])
    q = np.ones((2, 2))
    r = np.array([[1.0]])
    return a, b, q, r


def robot_like(m, seed, mass_scale=1.0):
    # The robot's SDC structure: A = [[0, I], [0, -Minv C]], B = [[0], [Minv]], diagonal Q, R.
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((m, m))
    mm = mass_scale * (x @ x.T / m + np.diag(rng.uniform(0.5, 3.0, m)))
    cc = 0.3 * rng.standard_normal((m, m))
    minv = np.linalg.inv(mm)
    n = 2 * m
    a = np.zeros((n, n))
    a[:m, m:] = np.eye(m)
    a[m:, m:] = -minv @ cc
    b = np.zeros((n, m))
    b[m:, :] = minv
    q = np.diag(np.concatenate([rng.uniform(1.0, 100.0, m), rng.uniform(0.1, 10.0, m)]))
    r = np.diag(rng.uniform(0.01, 1.0, m))
    return a, b, q, r


def random_dense(n, m, seed):
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((n, n)) / np.sqrt(n)
    b = rng.standard_normal((n, m))
    c = rng.standard_normal((n, n))
    q = c.T @ c / n + 0.1 * np.eye(n)
    x = rng.standard_normal((m, m))
    r = x @ x.T / m + np.eye(m)
    return a, b, q, r


def state_scaled(problem, lo, hi):
    # x -> T x with T = diag(10^k): A_s = T A T^-1, B_s = T B, Q_s = T^-1 Q T^-1, K_s = T^-1 K T^-1.
    a, b, q, r = problem
    n = a.shape[0]
    t = np.diag(10.0 ** np.linspace(lo, hi, n))
    ti = np.linalg.inv(t)
    return t @ a @ ti, t @ b, ti @ q @ ti, r


def graph_condition(a, b, q, r, sort):
    """cond(U11) of the ordered Schur basis [U11; U21] of the Hamiltonian's invariant subspace."""
    n = a.shape[0]
    s = b @ np.linalg.solve(r, b.T)
    h = np.block([[a, -s], [-q, -a.T]])
    _, u, _ = sla.schur(h, sort=sort)
    return float(np.linalg.cond(u[:n, :n]))


def solve_both(a, b, q, r):
    kp = sla.solve_continuous_are(a, b, q, r)
    try:
        km = -sla.solve_continuous_are(-a, b, q, r)
    except (np.linalg.LinAlgError, ValueError):
        km = None
    # Numerically non-existent: the unstable subspace is (to working precision) not a graph.
    if km is not None and graph_condition(a, b, q, r, "rhp") > 1e12:
        km = None
    return kp, km


def rel_res(a, b, q, r, k):
    s = b @ np.linalg.solve(r, b.T)
    res = a.T @ k + k @ a - k @ s @ k + q
    den = 2 * np.linalg.norm(k @ a) + np.linalg.norm(k @ s @ k) + np.linalg.norm(q)
    return float(np.linalg.norm(res) / den)


def mat(x):
    return None if x is None else [[float(v) for v in row] for row in np.asarray(x)]


def main():
    cases = [
        ("carex_1_3", carex_1_3(), "CAREX 1.3 (BB01103.dat), R = I"),
        ("carex_1_4", carex_1_4(), "CAREX 1.4 (BB01104.dat), R = I"),
        ("carex_1_5", carex_1_5(), "CAREX 1.5 (BB01105.dat), Q = I, R = I"),
        ("carex_1_6", carex_1_6(), "CAREX 1.6 (BB01106.dat), Q = C'C, R = I"),
        ("carex_2_2_eps1e-4", carex_2_2(1e-4), "after CAREX 2.2, eps = 1e-4"),
        ("carex_2_2_eps1e-8", carex_2_2(1e-8), "after CAREX 2.2, eps = 1e-8 (R nearly singular)"),
        ("carex_1_3_cheap", (lambda p: (p[0], p[1], p[2], 1e-6 * p[3]))(carex_1_3()), "CAREX 1.3, R = 1e-6 I"),
        ("carex_1_3_expensive", (lambda p: (p[0], p[1], p[2], 1e6 * p[3]))(carex_1_3()), "CAREX 1.3, R = 1e6 I"),
        ("carex_1_4_scaled", state_scaled(carex_1_4(), -2, 2), "CAREX 1.4, states scaled by 10^-2..10^2"),
        ("robot_like_m6", robot_like(6, 1), "robot SDC structure, n = 12, m = 6"),
        ("robot_like_m20_a", robot_like(20, 2), "robot SDC structure, n = 40, m = 20"),
        ("robot_like_m20_b", robot_like(20, 3, mass_scale=10.0), "robot SDC structure, n = 40, m = 20, heavy"),
        ("dense_n64_m32", random_dense(64, 32, 4), "random dense, n = 64, m = 32 (host size limit)"),
        ("arnold_laub_eps1e-3", arnold_laub(1e-3), "after CAREX 2.1, eps = 1e-3: no anti-stabilising solution"),
    ]
    out = []
    for name, (a, b, q, r), note in cases:
        kp, km = solve_both(a, b, q, r)
        out.append({
            "name": name,
            "note": note,
            "A": mat(a), "B": mat(b), "Q": mat(q), "R": mat(r),
            "Kp": mat(kp), "Km": mat(km),
            "scipy_residual_Kp": rel_res(a, b, q, r, kp),
            "scipy_residual_Km": None if km is None else rel_res(a, b, q, r, km),
        })
        print(f"{name:24s} n={a.shape[0]:3d} res+={out[-1]['scipy_residual_Kp']:.2e} "
              f"res-={out[-1]['scipy_residual_Km']}")
    meta = {"generator": "scripts/gen_care_fixtures.py", "scipy": scipy.__version__, "numpy": np.__version__}
    with open(os.path.join(DATA, "care_fixtures.json"), "w") as f:
        json.dump({"meta": meta, "cases": out}, f)

    rng = np.random.default_rng(7)
    lyap = []
    for n in (3, 9, 40):
        a = rng.standard_normal((n, n)) - 3.0 * np.sqrt(n) * np.eye(n) / 2
        c = rng.standard_normal((n, n))
        c = c + c.T
        lyap.append({"name": f"random_{n}", "A": mat(a), "C": mat(c),
                     "X": mat(sla.solve_continuous_lyapunov(a, c))})  # A X + X A' = C
    with open(os.path.join(DATA, "lyapunov_fixtures.json"), "w") as f:
        json.dump({"meta": meta, "form": "A X + X A' = C", "cases": lyap}, f)

    ex = []
    for n, scale in ((4, 0.01), (6, 0.2), (8, 1.0), (10, 2.0), (12, 5.0), (40, 30.0)):
        a = scale * rng.standard_normal((n, n)) / np.sqrt(n)
        ex.append({"name": f"random_{n}_{scale}", "A": mat(a), "E": mat(sla.expm(a))})
    with open(os.path.join(DATA, "expm_fixtures.json"), "w") as f:
        json.dump({"meta": meta, "cases": ex}, f)


# ---------------------------------------------------------------------------------------------
# The CAREX collection (issue 15, item 3): every example of SLICOT's BB01AD, 1.1 to 4.4, with its
# default parameters (Abels & Benner, SLICOT Working Note 1999-14; Benner, Laub & Mehrmann, SPC
# 95_22), and sweeps of the parameters of the 2.x and 4.x families. The formulas are BB01AD's
# (SLICOT-Reference src/BB01AD.f), transcribed with its 1-based indices; the data files are the
# copies in controller/tests/data/carex/. Each problem is (A, B, Q, R, exact X or None) with
# Q = C' W C and G = B R^-1 B' as BB01AD forms them.
# ---------------------------------------------------------------------------------------------


def bb_1_1():
    a = np.array([[0.0, 1.0], [0.0, 0.0]])
    b = np.array([[0.0], [1.0]])
    return a, b, np.diag([1.0, 2.0]), np.eye(1), np.array([[2.0, 1.0], [1.0, 2.0]])


def bb_1_2():
    a = np.array([[4.0, 3.0], [-4.5, -3.5]])
    b = np.array([[1.0], [-1.0]])
    q = np.array([[9.0, 6.0], [6.0, 4.0]])
    return a, b, q, np.eye(1), (1.0 + np.sqrt(2.0)) * q


def bb_2_1(eps):
    a = np.diag([1.0, -2.0])
    b = np.array([[eps], [0.0]])
    c = np.ones((1, 2))
    t = np.hypot(1.0, eps)
    x12 = 1.0 / (2.0 + t)
    tt = eps * x12
    x = np.array([[(1.0 + t) / eps / eps, x12], [x12, (1.0 - tt) * (1.0 + tt) / 4.0]])
    return a, b, c.T @ c, np.eye(1), x


def bb_2_2(eps):
    a, b, q, r = carex_2_2(eps)
    return a, b, q, r, None


def bb_2_3(eps):
    a = np.array([[0.0, eps], [0.0, 0.0]])
    b = np.array([[0.0], [1.0]])
    t = np.sqrt(1.0 + 2.0 * eps)
    x = np.array([[t / eps, 1.0], [1.0, t]])
    return a, b, np.eye(2), np.eye(1), x


def bb_2_4(eps):
    t = eps + 1.0
    a = np.array([[t, 1.0], [1.0, t]])
    x11 = (2.0 * t + np.sqrt(2.0) * (np.sqrt(t * t + 1.0) + eps)) / 2.0
    x21 = x11 / (x11 - t)
    x = np.array([[x11, x21], [x21, x11]])
    return a, np.eye(2), eps * eps * np.eye(2), np.eye(2), x


def bb_2_5(eps):
    a = np.array([[3.0 - eps, 1.0], [4.0, 2.0 - eps]])
    b = np.array([[1.0], [1.0]])
    q = np.array([[4.0 * eps - 11.0, 2.0 * eps - 5.0], [2.0 * eps - 5.0, 2.0 * eps - 2.0]])
    return a, b, q, np.eye(1), np.array([[2.0, 1.0], [1.0, 1.0]])


def bb_2_6(eps):
    v = np.eye(3) - 2.0 / 3.0 * np.ones((3, 3))
    a = v @ np.diag([eps, 2.0 * eps, 3.0 * eps]) @ v
    q = v @ np.diag([1.0 / eps, 1.0, eps]) @ v
    t = eps * eps
    d = [t + np.sqrt(t * t + 1.0), 2.0 * t + np.sqrt(4.0 * t * t + eps),
         3.0 * t + eps * np.sqrt(9.0 * t + 1.0)]
    return a, np.eye(3), q, eps * np.eye(3), v @ np.diag(d) @ v


def bb_2_7(eps):
    a = np.zeros((4, 4))
    a[0, 1], a[1, 2] = 0.4, 0.345
    a[2, 1], a[2, 2], a[2, 3] = -0.524 / eps, -0.465 / eps, 0.262 / eps
    a[3, 3] = -1.0 / eps
    b = np.zeros((4, 1))
    b[3, 0] = 1.0 / eps
    c = np.zeros((2, 4))
    c[0, 0], c[1, 2] = 1.0, 1.0
    return a, b, c.T @ c, np.eye(1), None


def bb_2_8(eps):
    a = np.array([[-eps, 1.0, 0.0, 0.0], [-1.0, -eps, 0.0, 0.0],
                  [0.0, 0.0, eps, 1.0], [0.0, 0.0, -1.0, eps]])
    c = np.ones((1, 4))
    return a, np.ones((4, 1)), c.T @ c, np.eye(1), None


def fortran_float(t):
    """A list-directed Fortran number: `D` exponents, and `0.12317-02` (the letter omitted)."""
    t = t.replace("D", "e").replace("d", "e")
    return float(re.sub(r"(?<=[0-9.])([+-][0-9]+)$", r"e\1", t) if "e" not in t else t)


def bb_2_9(kalman=False):
    """IFAC benchmark 90-06 (B-767 at flutter), n = 55: LQR CARE (IPAR(1) = 1, the default) or
    the Kalman filter CARE (IPAR(1) = 2); one READ per record as BB01AD reads them."""
    name = "BB012092.dat" if kalman else "BB012091.dat"
    with open(os.path.join(CAREX, name)) as f:
        recs = [[fortran_float(t) for t in line.split()] for line in f]
    recs = iter(r for r in recs if r)
    n = 55
    a = np.zeros((n, n))
    for start in list(range(1, 28, 2)) + list(range(30, 45, 2)):
        v = next(recs)
        i = start - 1
        blk = np.array(v).reshape(2, 2)  # row-wise for the LQR file, column-wise for Kalman
        a[i:i + 2, i:i + 2] = blk.T if kalman else blk
    for i in range(n):
        vals = []
        while len(vals) < 10:
            vals += next(recs)
        if kalman:
            a[45:55, i] = vals[:10]
        else:
            a[i, 45:55] = vals[:10]
    a[28, 28] = -5.301
    if not kalman:
        b = np.zeros((n, 2))
        b[47, 0] = b[50, 1] = 8e5
        r = np.diag([364.7, 14.59])
        c = np.zeros((10, n))
        for i in range(6):
            vals = []
            while len(vals) < 45:
                vals += next(recs)
            c[i, :45] = vals[:45]
        c[6, 46] = c[7, 45] = c[8, 49] = c[9, 48] = 1.0
        w = np.zeros((10, 10))
        w[1, 1], w[2, 2], w[5, 5] = 0.376e-13, 0.120e-12, 0.245e-11
    else:
        b = np.zeros((n, 2))
        for j in range(2):
            vals = []
            while len(vals) < n:
                vals += next(recs)
            b[:, j] = vals[:n]
        r = np.diag([0.685e-5, 0.373e3])
        c = np.zeros((3, n))
        c[0, 51], c[0, 52] = 0.3713, 1.245
        c[1, 47], c[1, 53] = 8e5, 1.0
        c[2, 50], c[2, 54] = 8e5, 1.0
        w = np.diag([0.28224e5, 0.2742e-4, 0.6854e-3])
    return a, b, c.T @ w @ c, r, None


def bb_3_1(l):
    """String of l high-speed vehicles, n = 2l - 1, m = l, p = l - 1, W = 10 I."""
    n = 2 * l - 1
    a, b, c = np.zeros((n, n)), np.zeros((n, l)), np.zeros((l - 1, n))
    for i in range(1, n + 1):
        if i % 2 == 1:
            a[i - 1, i - 1] = -1.0
            b[i - 1, (i + 1) // 2 - 1] = 1.0
        else:
            a[i - 1, i - 2] = 1.0
            a[i - 1, i] = -1.0
            c[i // 2 - 1, i - 1] = 1.0
    return a, b, 10.0 * c.T @ c, np.eye(l), None


def bb_3_2(n):
    """Circulant A, B = C = Q = R = I; the exact X is circulant."""
    a = -2.0 * np.eye(n) + np.eye(n, k=1) + np.eye(n, k=-1)
    a[0, n - 1] = a[n - 1, 0] = 1.0
    t = 2.0 * np.pi / n
    cs = np.cos(t * np.arange(n))
    lam = -2.0 + 2.0 * cs + np.sqrt(5.0 + 4.0 * cs * (cs - 2.0))
    col = np.array([np.dot(lam, np.cos(t * np.arange(n) * j)) / n for j in range(n)])
    x = np.array([[col[(i - j) % n] for j in range(n)] for i in range(n)])
    return a, np.eye(n), np.eye(n), np.eye(n), x


def bb_4_1(n, q=1.0, r=1.0):
    """Laub 1979 Ex. 6: a chain of integrators, ill conditioned as n grows."""
    a = np.eye(n, k=1)
    b = np.zeros((n, 1))
    b[n - 1, 0] = 1.0
    c = np.zeros((1, n))
    c[0, 0] = 1.0
    return a, b, q * c.T @ c, r * np.eye(1), None


def bb_4_2(n, a_par=0.01, b_par=1.0, c_par=1.0, beta=(0.2, 0.3), gamma=(0.2, 0.3)):
    """Rosen & Wang 1992: LQ control of 1-D heat flow (finite elements of order n)."""
    app = float(n + 1)
    temp = -a_par * app
    k = 2.0 * temp * np.eye(n) - temp * (np.eye(n, k=1) + np.eye(n, k=-1))
    t = 1.0 / (6.0 * app)
    mass = 4.0 * t * np.eye(n) + t * (np.eye(n, k=1) + np.eye(n, k=-1))

    def load(i, lo, hi):
        x1 = max((i - 1) / app, lo)
        x2 = min((i + 1) / app, hi)
        if x1 >= x2:
            return 0.0
        v = x2 - x1
        tm = min(x2, i / app)
        if x1 < tm:
            v += app * (tm * tm - x1 * x1) / 2.0 + i * (x1 - tm)
        tm = max(x1, i / app)
        if tm < x2:
            v -= app * (x2 * x2 - tm * tm) / 2.0 + i * (tm - x2)
        return v

    bv = b_par * np.array([load(i, *beta) for i in range(1, n + 1)])
    cv = c_par * np.array([load(i, *gamma) for i in range(1, n + 1)])
    a = np.linalg.solve(mass, k)
    b = np.linalg.solve(mass, bv).reshape(n, 1)
    c = cv.reshape(1, n)
    return a, b, c.T @ c, np.eye(1), None


def bb_4_3(l, mu=4.0, delta=4.0, kappa=1.0):
    """Hench et al. 1995: l coupled masses, springs and dashpots, n = 2l, m = 2, Q = R = I."""
    n = 2 * l
    a = np.zeros((n, n))
    a[:l, l:] = np.eye(l)
    t = kappa / mu
    a[l, 0], a[l, 1] = -t, t
    a[n - 1, l - 2], a[n - 1, l - 1] = t, -t
    for i in range(2, l):  # BB01AD's I = 2 .. L-1
        a[l + i - 1, i - 1] = -2.0 * t
        a[l + i - 1, i] = t
        a[l + i - 1, i - 2] = t
    a[l:, l:] += -delta / mu * np.eye(l)
    b = np.zeros((n, 2))
    b[l, 0] = 1.0 / mu
    b[n - 1, 1] = -1.0 / mu
    return a, b, np.eye(n), np.eye(2), None


def bb_4_4(l=211):
    """Lang & Penzl 1994: rotating axle, n = 2l - 1, m = p = l. The data are mu, delta (l values
    each), gamma, kappa (l - 1 each): BB01404.dat for l = 211, its leading entries of each vector
    for a smaller l (a user data file in BB01AD's terms)."""
    v = read_dat("BB01404.dat")
    L0 = 211
    assert len(v) == 4 * L0 - 2
    mu, de, ga, ka = v[:L0], v[L0:2 * L0], v[2 * L0:3 * L0 - 1], v[3 * L0 - 1:]
    d = np.concatenate([[np.nan], mu[:l], de[:l], ga[:l - 1], ka[:l - 1]])  # 1-based DWORK
    L = l
    n = 2 * L - 1
    A = np.zeros((n + 1, n + 1))  # 1-based
    for i in range(1, L):
        A[L + i, 1 + i] = 1.0
    pos = 2 * L + 1
    A[1, 2] = -d[pos] / d[1]
    for i in range(2, L + 1):
        temp, ttemp = d[pos] / d[i - 1], d[pos] / d[i]
        if i > 2:
            A[i - 1, i] = temp
        A[i, i] = -(temp + ttemp)
        if i < L:
            A[i + 1, i] = ttemp
        pos += 1
    pos = L
    temp = d[pos + 1] / d[1]
    A[1, 1] = -temp
    for i in range(2, L + 1):
        ttemp = temp
        temp = d[pos + i] / d[i]
        s = ttemp - temp
        A[i, 1] = -s
        A[i, i] -= temp
        for j in range(2, i - 1):
            A[i, j] = s
        if i > 2:
            A[i, i - 1] += s
    pos = 3 * L
    A[1, L + 1] = -d[3 * L] / d[1]
    for i in range(2, L + 1):
        temp, ttemp = d[pos] / d[i - 1], d[pos] / d[i]
        if i > 2:
            A[i - 1, L + i - 1] = temp
        A[i, L + i - 1] = -(temp + ttemp)
        if i < L:
            A[i + 1, L + i - 1] = ttemp
        pos += 1
    B = np.zeros((n + 1, L + 1))
    B[1, 1] = 1.0 / d[1]
    for i in range(1, L + 1):
        temp = 1.0 / d[i]
        if i > 1:
            B[i, i] = -temp
        if i < L:
            B[i + 1, i] = temp
    C = np.zeros((L + 1, n + 1))
    W = np.zeros((L + 1, L + 1))
    C[1, 1] = W[1, 1] = 1.0
    pos = 2 * L - 1
    for i in range(2, L + 1):
        temp, ttemp = d[pos + i], d[pos + L + i - 1]
        C[i, i] = temp
        C[i, L + i - 1] = ttemp
        W[i, i] = 1.0 / (temp * temp + ttemp * ttemp)
    a, b, c, w = A[1:, 1:], B[1:, 1:], C[1:, 1:], W[1:, 1:]
    return a, b, c.T @ w @ c, np.eye(L), None


def carex_problems():
    """(name, problem, note): the defaults first (BB01AD DEF = 'D'), then the sweeps."""
    f = lambda g: g()[:4] + (None,)  # file examples: no exact X
    out = [
        ("1.1", bb_1_1(), "Laub 1979, Ex. 1"),
        ("1.2", bb_1_2(), "Laub 1979, Ex. 2: uncontrollable-unobservable data"),
        ("1.3", f(carex_1_3), "Beale & Shafai 1989: L-1011 aircraft (BB01103.dat)"),
        ("1.4", f(carex_1_4), "Bhattacharyya et al. 1983: binary distillation column (BB01104.dat)"),
        ("1.5", f(carex_1_5), "Patnaik et al. 1980: tubular ammonia reactor (BB01105.dat)"),
        ("1.6", f(carex_1_6), "Davison & Gesing 1978: J-100 jet engine (BB01106.dat)"),
        ("2.1", bb_2_1(1e-6), "Arnold & Laub 1984, Ex. 1, eps = 1e-6"),
        ("2.2", bb_2_2(1e-8), "Arnold & Laub 1984, Ex. 3, eps = 1e-8"),
        ("2.3", bb_2_3(1e6), "Kenney, Laub & Wette 1989, Ex. 2, eps = 1e6"),
        ("2.4", bb_2_4(1e-7), "Bai & Qian 1994, eps = 1e-7"),
        ("2.5", bb_2_5(0.0), "Laub 1992, eps = 0: Hamiltonian eigenvalues +-i on the axis"),
        ("2.6", bb_2_6(1e6), "Petkov et al. 1987, eps = 1e6"),
        ("2.7", bb_2_7(1e-5), "Chow & Kokotovic 1976: magnetic tape, eps = 1e-5"),
        ("2.8", bb_2_8(1e-5), "Arnold & Laub 1984, Ex. 2, eps = 1e-5"),
        ("2.9", bb_2_9(), "IFAC 90-06: B-767 at flutter, LQR CARE (BB012091.dat)"),
        ("2.9-kalman", bb_2_9(kalman=True), "IFAC 90-06: B-767, Kalman filter CARE (BB012092.dat)"),
        ("3.1", bb_3_1(20), "Laub 1979, Ex. 4: string of 20 vehicles"),
        ("3.2", bb_3_2(64), "Laub 1979, Ex. 5: circulant, n = 64"),
        ("4.1", bb_4_1(21), "Laub 1979, Ex. 6, n = 21, q = r = 1"),
        ("4.2", bb_4_2(100), "Rosen & Wang 1992: heat flow, n = 100, a = 0.01"),
        ("4.3", bb_4_3(30), "Hench et al. 1995: 30 masses, mu = delta = 4, kappa = 1"),
        ("4.4", bb_4_4(211), "Lang & Penzl 1994: rotating axle, l = 211 (BB01404.dat)"),
    ]
    sweeps = [
        ("2.1", bb_2_1, [1.0, 1e-2, 1e-4, 1e-8], "(A, B) unstabilisable as eps -> 0"),
        ("2.2", bb_2_2, [1.0, 1e-2, 1e-4, 1e-6, 1e-10], "R singular as eps -> 0"),
        ("2.3", bb_2_3, [1.0, 1e2, 1e4, 1e8], "ill conditioned as eps -> oo"),
        ("2.4", bb_2_4, [1e-1, 1e-3, 1e-5, 1e-9], "ill-conditioned Hamiltonian as eps -> 0"),
        ("2.5", bb_2_5, [1.0, 1e-1, 1e-2, 1e-4, 1e-6], "Hamiltonian eigenvalues +-eps +-i"),
        ("2.6", bb_2_6, [1.0, 1e2, 1e4, 1e7], "badly scaled as eps -> oo"),
        ("2.7", bb_2_7, [1e-1, 1e-3, 1e-7], "singularly perturbed as eps -> 0"),
        ("2.8", bb_2_8, [1.0, 1e-1, 1e-3, 1e-7], "closed-loop spectrum poorly separated as eps -> 0"),
    ]
    for base, gen, values, why in sweeps:
        for eps in values:
            out.append((f"{base} eps={eps:g}", gen(eps), f"{why}: eps = {eps:g}"))
    more = [
        ("4.1 n=10", bb_4_1(10), "chain of 10 integrators"),
        ("4.1 n=40", bb_4_1(40), "chain of 40 integrators"),
        ("4.1 n=21 r=1e-4", bb_4_1(21, 1.0, 1e-4), "n = 21, r = 1e-4"),
        ("4.1 n=21 q=1e4", bb_4_1(21, 1e4, 1.0), "n = 21, q = 1e4"),
        ("4.2 n=20", bb_4_2(20), "heat flow, n = 20"),
        ("4.2 n=50", bb_4_2(50), "heat flow, n = 50"),
        ("4.2 n=50 a=1", bb_4_2(50, a_par=1.0), "heat flow, n = 50, a = 1 (stiffer)"),
        ("4.3 l=5", bb_4_3(5), "5 masses"),
        ("4.3 l=10", bb_4_3(10), "10 masses"),
        ("4.3 l=30 delta=0.04", bb_4_3(30, delta=0.04), "30 masses, light damping delta = 0.04"),
        ("4.3 l=30 delta=4e-4", bb_4_3(30, delta=4e-4), "30 masses, delta = 4e-4: poles near the axis"),
        ("4.3 l=50", bb_4_3(50), "50 masses, n = 100"),
        ("4.4 l=10", bb_4_4(10), "rotating axle, the first 10 segments' data"),
        ("4.4 l=32", bb_4_4(32), "rotating axle, the first 32 segments' data (n = 63)"),
        ("4.4 l=100", bb_4_4(100), "rotating axle, the first 100 segments' data"),
    ]
    return out + more


def chol_gain(b, r):
    """G = B L^-T with R = L L', so that S = G G' (without forming R^-1)."""
    l = np.linalg.cholesky(r)
    return sla.solve_triangular(l, b.T, lower=True).T


def rel_res_g(a, g, q, k):
    s = g @ g.T
    res = a.T @ k + k @ a - k @ s @ k + q
    den = 2 * np.linalg.norm(k @ a) + np.linalg.norm(k @ s @ k) + np.linalg.norm(q)
    return float(np.linalg.norm(res) / den)


def sparse(x):
    x = np.asarray(x, dtype=float)
    ij = [[int(i), int(j), float(x[i, j])] for i, j in zip(*np.nonzero(x))]
    return {"rows": x.shape[0], "cols": x.shape[1], "ij": ij}


def scipy_branch(a, b, q, r, g, sign):
    """scipy's K+ (sign = +1) or K- = -K+(-A) (sign = -1): (X, residual, closed-loop extreme real
    part, None) or (None, None, None, reason)."""
    try:
        x = sign * sla.solve_continuous_are(sign * a, b, q, r)
    except (np.linalg.LinAlgError, ValueError) as e:
        return None, None, None, f"scipy: {e}"
    if not np.all(np.isfinite(x)):
        return None, None, None, "scipy: non-finite solution"
    re = np.linalg.eigvals(a - g @ g.T @ x).real
    ext = float(re.max() if sign > 0 else re.min())
    if sign * ext >= 0:
        return None, None, ext, f"scipy's solution leaves a closed-loop eigenvalue at {ext:.1e}"
    if sign < 0 and graph_condition(a, b, q, r, "rhp") > 1e12:
        return None, None, ext, "unstable invariant subspace of the Hamiltonian not a graph (cond > 1e12)"
    return x, rel_res_g(a, g, q, x), ext, None


def write_carex():
    cases = []
    for name, (a, b, q, r, xe), note in carex_problems():
        g = chol_gain(b, r)
        kp, rp, ep, why_p = scipy_branch(a, b, q, r, g, 1.0)
        km, rm, em, why_m = scipy_branch(a, b, q, r, g, -1.0)
        n = a.shape[0]
        # Where BB01AD's exact X leaves A - G X with eigenvalues on the imaginary axis (2.5 with
        # eps = 0: +-i), no stabilising solution exists, whatever a solver returns.
        none_exists = None
        if xe is not None:
            top = float(np.linalg.eigvals(a - g @ g.T @ xe).real.max())
            if top > -1e-12:
                none_exists = (f"A - G X_exact has eigenvalues on the imaginary axis "
                               f"(largest real part {top:.1e})")
        small = n <= 10  # scipy's X itself only for the small problems (file size)
        case = {
            "name": name, "note": note, "n": n, "m": b.shape[1],
            "A": sparse(a), "B": sparse(b), "Q": sparse(q), "R": sparse(r),
            "X_exact": mat(xe),
            "no_stabilizing_solution": none_exists,
            "scipy": {
                "Kp": mat(kp) if small else None,
                "Kp_norm": None if kp is None else float(np.linalg.norm(kp)),
                "residual_Kp": rp,
                "error_Kp": None if (kp is None or xe is None)
                else float(np.linalg.norm(kp - xe) / np.linalg.norm(xe)),
                "closed_loop_max_real_part": ep,
                "Kp_absent": why_p,
                "Km": mat(km) if small else None,
                "residual_Km": rm,
                "closed_loop_min_real_part": em,
                "Km_absent": why_m,
            },
        }
        cases.append(case)
        s = case["scipy"]
        print(f"{name:22s} n={n:3d} m={b.shape[1]:3d} res+={rp if rp is None else f'{rp:.1e}'} "
              f"err+={s['error_Kp'] if s['error_Kp'] is None else format(s['error_Kp'], '.1e')} "
              f"res-={rm if rm is None else f'{rm:.1e}'} {why_p or ''} {why_m or ''}")
    meta = {"generator": "scripts/gen_care_fixtures.py", "scipy": scipy.__version__,
            "numpy": np.__version__,
            "residual": "||A'X + XA - XGX + Q||_F / (2 ||XA||_F + ||XGX||_F + ||Q||_F), "
                        "G = (B L^-T)(B L^-T)', R = L L'",
            "error": "||X - X_exact||_F / ||X_exact||_F"}
    with open(os.path.join(DATA, "carex_fixtures.json"), "w") as f:
        json.dump({"meta": meta, "cases": cases}, f)


if __name__ == "__main__":
    # `carex` alone rewrites only carex_fixtures.json (the other files are kept as recorded:
    # another BLAS changes their last digits).
    if sys.argv[1:] != ["carex"]:
        main()
    write_carex()
