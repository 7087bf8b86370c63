#!/usr/bin/env python3
"""Time the peers on the problem of `stage_times --export` and write the side-by-side table.

    python3 bench/peers/peers.py --ours target/peers/ours.json --problem target/peers/problem.json \
        [--distribution bench/results/step_distribution.json] [--memory bench/results/memory.json] \
        [--out-md bench/peers/results.md] [--out-json bench/peers/results.json] [--budget 1.5]

Normally run by bench/peers/run.sh, right after our stage_times on the same machine, pinned to
the CPU our binary was pinned to, single-threaded BLAS. Peers (all at the same state / on the
same matrices as ours):
  Pinocchio (Python bindings of the C++ library): crba, rnea, nle, computeCoriolisMatrix,
    forwardKinematics on models/sms20.urdf at bench::state();
  scipy solve_continuous_are and slycot sb02md: the 40-state CARE of the SDC at that state;
  scipy solve_continuous_lyapunov(Acl, S) and scipy.linalg.expm(Acl (t - Tf)) on our Acl, S;
  the whole finite-time SDRE step written with scipy (bench/peers/sdre_step_scipy.py), from
    A, B and from the state (Pinocchio dynamics + scipy).
Each call: warm-up, then repeats of `number` calls (a repeat lasts >= ~200 us) until the budget
is spent (>= 11 repeats); the figure is the median per-call time. Ratio = peer / ours.
"""

import argparse
import datetime
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time

import numpy as np
import scipy
import scipy.linalg as sla

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
import sdre_step_scipy as ss  # noqa: E402


def timeit_median(fn, budget):
    """Median per-call time (us) of fn, and the number of repeats x calls."""
    fn()
    t0 = time.perf_counter()
    n = 0
    while n < 3 or time.perf_counter() - t0 < budget / 5:
        fn()
        n += 1
    per = (time.perf_counter() - t0) / n
    number = max(1, math.ceil(200e-6 / per))
    runs = []
    t0 = time.perf_counter()
    while len(runs) < 11 or (time.perf_counter() - t0 < budget and len(runs) < 20000):
        s = time.perf_counter()
        for _ in range(number):
            fn()
        runs.append((time.perf_counter() - s) / number * 1e6)
    runs.sort()
    return {"median_us": statistics.median(runs), "min_us": runs[0], "repeats": len(runs), "number": number}


def lscpu():
    out = {"model_name": platform.processor() or "unknown", "cpus": os.cpu_count()}
    try:
        text = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        for line in text.splitlines():
            k, _, v = line.partition(":")
            if k.strip() == "Model name":
                out["model_name"] = v.strip()
            elif k.strip() == "CPU(s)":
                out["cpus"] = int(v.strip())
    except (OSError, subprocess.CalledProcessError):
        pass
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ours", default=os.path.join(ROOT, "target", "peers", "ours.json"))
    ap.add_argument("--problem", default=os.path.join(ROOT, "target", "peers", "problem.json"))
    ap.add_argument("--distribution", default=None)
    ap.add_argument("--distribution-v3", default=None,
                    help="step_distribution JSON of the x86-64-v3 build (optional)")
    ap.add_argument("--memory", default=None)
    ap.add_argument("--out-md", default=os.path.join(HERE, "results.md"))
    ap.add_argument("--out-json", default=os.path.join(HERE, "results.json"))
    ap.add_argument("--budget", type=float, default=1.5, help="seconds per timed call")
    ap.add_argument("--started", type=float, default=None, help="epoch seconds run.sh started")
    ap.add_argument("--command", default="bench/peers/run.sh")
    args = ap.parse_args()

    ours = json.load(open(args.ours))
    od = {s["stage"]: s["median_us"] for s in ours["stages"]}
    p = ss.load_problem(args.problem)
    cpu = ours.get("pinned_cpu")
    pin_note = "not pinned"
    if cpu is not None and hasattr(os, "sched_setaffinity"):
        try:
            os.sched_setaffinity(0, {cpu})
            pin_note = f"pinned to CPU {cpu}"
        except OSError as e:
            pin_note = f"not pinned ({e})"
    print(f"peers: {pin_note}", file=sys.stderr)
    load_before = os.getloadavg()[0]

    # ---- cross-check first (also warms everything up) ----
    check = ss.cross_check(p)
    traj_path = os.path.join(os.path.dirname(args.problem), "problem_trajectory.json")
    pt = ss.load_problem(traj_path) if os.path.exists(traj_path) else None
    check_traj = ss.cross_check(pt) if pt is not None else None

    peer = {}

    def run(name, fn):
        r = timeit_median(fn, args.budget)
        peer[name] = r
        print(f"  {name:<44} {r['median_us']:>10.3f} us ({r['repeats']} x {r['number']})", file=sys.stderr)
        return r

    # ---- Pinocchio ----
    import pinocchio as pin

    psdc = ss.PinocchioSdc()
    model, data = psdc.model, psdc.data
    q, v, a = psdc.config(p["q"], p["qd"], p["qdd"])
    tau = pin.rnea(model, data, q, v, a).copy()
    run("pinocchio.crba", lambda: pin.crba(model, data, q))
    run("pinocchio.rnea", lambda: pin.rnea(model, data, q, v, a))
    run("pinocchio.nle", lambda: pin.nle(model, data, q, v))
    run("pinocchio.computeCoriolisMatrix", lambda: pin.computeCoriolisMatrix(model, data, q, v))
    run("pinocchio.forwardKinematics", lambda: pin.forwardKinematics(model, data, q))
    run("pinocchio.aba", lambda: pin.aba(model, data, q, v, tau))
    run("pinocchio.crba+nle", lambda: (pin.crba(model, data, q), pin.nle(model, data, q, v)))
    run("pinocchio SDC (crba, nle, C = c qd^+, inv(M), A, B; numpy)", lambda: psdc.sdc(p["q"], p["qd"]))
    run("python empty call (binding overhead floor)", lambda: None)

    # ---- CARE ----
    A, B, Q, R, F = p["A"], p["B"], p["Q"], p["R"], p["F"]
    run("scipy.solve_continuous_are (K+)", lambda: sla.solve_continuous_are(A, B, Q, R))
    run("scipy.solve_continuous_are x2 (K+ and K-)",
        lambda: (sla.solve_continuous_are(A, B, Q, R), sla.solve_continuous_are(-A, B, Q, R)))
    slycot_ok = True
    slycot_version = None
    try:
        import slycot
        from slycot import sb02md

        slycot_version = slycot.__version__
        G = B @ np.diag(1.0 / np.diag(R)) @ B.T
        n = A.shape[0]
        xs = sb02md(n, A.copy(order="F"), G.copy(order="F"), Q.copy(order="F"), "C")[0]
        check["slycot_sb02md_vs_ours_K_plus"] = ss.rel(xs, p["K_plus"])
        xm = -sb02md(n, (-A).copy(order="F"), G.copy(order="F"), Q.copy(order="F"), "C")[0]
        check["slycot_sb02md_vs_ours_K_minus"] = ss.rel(xm, p["K_minus"])
        run("slycot.sb02md (K+)", lambda: sb02md(n, A.copy(order="F"), G.copy(order="F"), Q.copy(order="F"), "C"))
        run("slycot.sb02md x2 (K+ and K-)", lambda: (
            sb02md(n, A.copy(order="F"), G.copy(order="F"), Q.copy(order="F"), "C"),
            sb02md(n, (-A).copy(order="F"), G.copy(order="F"), Q.copy(order="F"), "C")))
    except ImportError as e:
        slycot_ok = False
        slycot_version = f"not installed ({e})"

    # ---- Lyapunov, expm ----
    acl, s_mat, tau_t = p["Acl"], p["S"], p["tau"]
    run("scipy.solve_continuous_lyapunov", lambda: sla.solve_continuous_lyapunov(acl, s_mat))
    run("scipy.linalg.expm", lambda: sla.expm(acl * tau_t))

    # ---- whole step ----
    x, xr, t, tf = p["x"], p["x_ref"], p["t"], p["tf"]
    run("scipy SDRE step from A, B", lambda: ss.sdre_step_ab(A, B, Q, R, F, x, xr, t, tf))
    run("Pinocchio + scipy SDRE step from x", lambda: ss.sdre_step_state(psdc, x, Q, R, F, xr, t, tf))
    if pt is not None:
        At, Bt, xt_, xrt, tt = pt["A"], pt["B"], pt["x"], pt["x_ref"], pt["t"]
        run("trajectory: scipy.solve_continuous_are (K+)", lambda: sla.solve_continuous_are(At, Bt, Q, R))
        run("trajectory: Pinocchio + scipy SDRE step from x",
            lambda: ss.sdre_step_state(psdc, xt_, Q, R, F, xrt, tt, tf))
    load_after = os.getloadavg()[0]

    dist = json.load(open(args.distribution)) if args.distribution and os.path.exists(args.distribution) else None
    dist_v3 = (json.load(open(args.distribution_v3))
               if args.distribution_v3 and os.path.exists(args.distribution_v3) else None)
    mem = json.load(open(args.memory)) if args.memory and os.path.exists(args.memory) else None

    def pk(name):
        return peer[name]["median_us"] if name in peer else None

    traj_p50 = dist["us"]["p50"] if dist else None
    table = [
        # stage, ours us, ours what, peer name, peer us
        ("M(q): CRBA", od.get("dynamics/mass_matrix_crba"), "crba", "Pinocchio crba", pk("pinocchio.crba")),
        ("c(q, qd): Coriolis vector", od.get("dynamics/coriolis_vector"), "coriolis_vector", "Pinocchio nle",
         pk("pinocchio.nle")),
        ("M and c", (od.get("dynamics/mass_matrix_crba") or 0) + (od.get("dynamics/coriolis_vector") or 0),
         "crba + coriolis_vector", "Pinocchio crba + nle", pk("pinocchio.crba+nle")),
        ("inverse dynamics tau", od.get("dynamics/rnea"), "rnea", "Pinocchio rnea", pk("pinocchio.rnea")),
        ("Coriolis matrix (Mdot = C + C')", od.get("dynamics/coriolis_matrix_christoffel"),
         "coriolis_matrix_christoffel", "Pinocchio computeCoriolisMatrix", pk("pinocchio.computeCoriolisMatrix")),
        ("forward kinematics", od.get("dynamics/forward_kinematics"), "forward_kinematics",
         "Pinocchio forwardKinematics", pk("pinocchio.forwardKinematics")),
        ("SDC A(x), B(x) (paper's C)", od.get("dynamics/sdc_paper"), "sdc (paper)",
         "Pinocchio crba + nle, numpy rest", pk("pinocchio SDC (crba, nle, C = c qd^+, inv(M), A, B; numpy)")),
        ("CARE cold (ours K+ and K-, peer K+ only)", od.get("controller/care_cold"), "care_cold",
         "scipy solve_continuous_are", pk("scipy.solve_continuous_are (K+)")),
        ("CARE cold, K+ and K- both", od.get("controller/care_cold"), "care_cold", "scipy solve_continuous_are x2",
         pk("scipy.solve_continuous_are x2 (K+ and K-)")),
        ("CARE cold (ours K+ and K-, peer K+ only)", od.get("controller/care_cold"), "care_cold", "slycot sb02md",
         pk("slycot.sb02md (K+)")),
        ("CARE cold, K+ and K- both", od.get("controller/care_cold"), "care_cold", "slycot sb02md x2",
         pk("slycot.sb02md x2 (K+ and K-)")),
        ("CARE K- warm (1 ms drift)", od.get("controller/care_warm_antistabilizing"),
         "care_warm_antistabilizing", "scipy solve_continuous_are (no warm start)",
         pk("scipy.solve_continuous_are (K+)")),
        ("CARE K- warm (1 ms drift)", od.get("controller/care_warm_antistabilizing"),
         "care_warm_antistabilizing", "slycot sb02md (no warm start)", pk("slycot.sb02md (K+)")),
        ("Lyapunov Acl E + E Acl' = S", od.get("controller/lyapunov"), "lyapunov (Schur + solve)",
         "scipy solve_continuous_lyapunov", pk("scipy.solve_continuous_lyapunov")),
        ("expm(Acl (t - Tf)), dense", od.get("controller/expm_dense"), "expm_scaled", "scipy.linalg.expm",
         pk("scipy.linalg.expm")),
        ("whole step, cold start", od.get("controller/step_cold"), "step after reset()",
         "Pinocchio + scipy step from x", pk("Pinocchio + scipy SDRE step from x")),
        ("whole step, warm (1 ms drift)", od.get("controller/step_warm"), "step, x / x' alternating",
         "Pinocchio + scipy step from x", pk("Pinocchio + scipy SDRE step from x")),
        ("whole step, warm (1 ms drift)", od.get("controller/step_warm"), "step, x / x' alternating",
         "scipy step from A, B", pk("scipy SDRE step from A, B")),
    ]
    if traj_p50 is not None:
        table.append(("whole step along the paper's trajectory (p50)", traj_p50,
                      f"step_distribution p50 ({dist['steps']} steps)", "Pinocchio + scipy step from x",
                      pk("Pinocchio + scipy SDRE step from x")))
    if dist_v3 is not None:
        table.append(("whole step along the paper's trajectory (p50), x86-64-v3 build", dist_v3["us"]["p50"],
                      f"step_distribution p50 ({dist_v3['steps']} steps)", "Pinocchio + scipy step from x",
                      pk("Pinocchio + scipy SDRE step from x")))
    if pt is not None:
        table += [
            ("[trajectory state] CARE cold (ours K+ and K-, peer K+ only)", od.get("trajectory/care_cold"),
             "care_cold", "scipy solve_continuous_are", pk("trajectory: scipy.solve_continuous_are (K+)")),
            ("[trajectory] CARE K- warm along consecutive states", od.get("trajectory/care_warm_antistabilizing"),
             "care_warm_antistabilizing", "scipy solve_continuous_are (no warm start)",
             pk("trajectory: scipy.solve_continuous_are (K+)")),
            ("[trajectory] Lyapunov", od.get("trajectory/lyapunov"), "lyapunov", "scipy (at bench state)",
             pk("scipy.solve_continuous_lyapunov")),
            ("[trajectory] whole step along consecutive states", od.get("trajectory/sms20_step"),
             "sms20_step (criterion's states)", "Pinocchio + scipy step from x",
             pk("trajectory: Pinocchio + scipy SDRE step from x")),
        ]
    ours_only = [
        ("Lyapunov, factored closed loop (solve only)", od.get("controller/lyapunov_stored_schur")),
        ("expm on the quasi-triangular Schur form T (flight path)", od.get("controller/expm_quasi_triangular")),
        ("finite-time gain K(t), dense reference", od.get("controller/finite_time_gain_dense")),
        ("finite-time gain K(t), factored (flight path)", od.get("controller/finite_time_gain_factored")),
        ("CARE warm, both K+ and K-", od.get("controller/care_warm_both")),
        ("[trajectory] CARE warm, both K+ and K-", od.get("trajectory/care_warm_both")),
        ("[trajectory] Lyapunov, stored Schur form (solve only)", od.get("trajectory/lyapunov_stored_schur")),
        ("[trajectory] expm dense", od.get("trajectory/expm_dense")),
        ("[trajectory] expm quasi-triangular", od.get("trajectory/expm_quasi_triangular")),
        ("mass matrix, Algorithm 1 (paper)", od.get("dynamics/mass_matrix_algorithm1")),
        ("SDC with the Christoffel C", od.get("dynamics/sdc_christoffel")),
    ]

    machine = lscpu()
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    rustc = subprocess.run(["rustc", "--version"], capture_output=True, text=True).stdout.strip()
    versions = {"pinocchio": pin.__version__, "scipy": scipy.__version__, "numpy": np.__version__,
                "slycot": slycot_version, "python": platform.python_version(), "rustc": rustc}

    def f(v):
        if v is None:
            return "n/a"
        return f"{v:.2f}" if v < 100 else f"{v:.0f}"

    lines = []
    lines.append("# Side-by-side with peer implementations")
    lines.append("")
    lines.append(f"Machine: **{machine['model_name']}**, {machine['cpus']} CPUs (`lscpu`); {now}. "
                 f"Ours: {ours.get('pinned_cpu') is not None and 'pinned to CPU %s' % ours['pinned_cpu'] or 'not pinned'}; "
                 f"peers: {pin_note}, single-threaded BLAS. Load average (1 min) during the run: "
                 f"ours {ours['loadavg_before']:.2f} -> {ours['loadavg_after']:.2f}, peers {load_before:.2f} -> "
                 f"{load_after:.2f} (2 cores shared with other builds: absolute times are noisy, ratios from this one "
                 f"run are the figure to read).")
    lines.append("")
    lines.append(f"Regenerate: `{args.command}` (one run: builds, times ours with `target/release/stage_times`, "
                 "the step distribution and the memory probe, then the peers, and writes this file and "
                 "`results.json`).")
    lines.append("")
    lines.append(f"Problem: the benchmark state `bench::state()` (x = [q; qd], 20 DoF), t = {p['t']} s of the paper's "
                 f"regulation (Tf = {p['tf']} s, Table 3 weights, `scenarios/paper_regulation.toml`); CARE of the "
                 "SDC A(x), B(x) with the paper's C = c qd^+ (40 states, 20 inputs); Acl = A - S K-. Times are medians "
                 "per call in microseconds; **ratio = peer / ours** (> 1: ours is faster).")
    lines.append("")
    lines.append("| stage | ours (us) | ours: what | peer | peer (us) | ratio |")
    lines.append("|---|---:|---|---|---:|---:|")
    rows_json = []
    for stage, o, ow, pn, pv in table:
        if pv is None and pn.startswith("slycot"):
            pn = pn + " — not installed here"
        ratio = pv / o if (o and pv) else None
        lines.append(f"| {stage} | {f(o)} | {ow} | {pn} | {f(pv)} | {('%.2f' % ratio) if ratio else 'n/a'} |")
        rows_json.append({"stage": stage, "ours_us": o, "ours": ow, "peer": pn, "peer_us": pv, "ratio": ratio})
    lines.append("")
    lines.append("Ours only (no direct peer):")
    lines.append("")
    lines.append("| stage | ours (us) |")
    lines.append("|---|---:|")
    for stage, o in ours_only:
        lines.append(f"| {stage} | {f(o)} |")
    lines.append("")
    lines.append("Notes: the CARE peers compute one solution per call (scipy: Schur method; slycot sb02md: "
                 "Hamiltonian Schur, no scaling) and have no warm start, so the warm rows compare our warm-started "
                 "K- with a cold peer solve, which is what the scipy step has to do every period. Our cold CARE returns "
                 "both K+ and K- from one sign-function iteration. The dense expm row is our generic scaling and "
                 "squaring on the full 40x40 Acl; the step itself uses the quasi-triangular exponential of the Schur "
                 "form (ours-only table). The SDC peer row is Pinocchio for M and c and numpy for the rest (inv, "
                 "products), as a Python user would write it.")
    lines.append("")
    lines.append(f"The Pinocchio figures are its C++ called through the Python bindings, so each includes the "
                 f"binding's argument conversion and result wrapping: forwardKinematics "
                 f"({f(pk('pinocchio.forwardKinematics'))} us, 20 joint transforms) bounds that overhead from above. "
                 f"The timing loop's own cost (empty lambda) is {f(pk('python empty call (binding overhead floor)'))} us.")
    lines.append("")
    lines.append("## Cross-check at the same state and time (relative differences)")
    lines.append("")
    lines.append(f"At the benchmark state (t = {p['t']} s) and, second column, at the criterion bench's trajectory "
                 f"state ({'t = %s s' % pt['t'] if pt is not None else 'not exported'}); slycot only at the first.")
    lines.append("")
    lines.append("| quantity | bench state | trajectory state |")
    lines.append("|---|---:|---:|")
    for k, v in check.items():
        if k != "u_norm_ours":
            w = check_traj.get(k) if check_traj else None
            lines.append(f"| {k} | {v:.2e} | {'%.2e' % w if w is not None else 'n/a'} |")
    agree = check["u_scipy_from_our_AB_vs_ours"] < 1e-6 and check["u_pinocchio_scipy_vs_ours"] < 1e-6
    if check_traj:
        agree = agree and check_traj["u_scipy_from_our_AB_vs_ours"] < 1e-6 and check_traj["u_pinocchio_scipy_vs_ours"] < 1e-6
    lines.append("")
    def warm_path(prob):
        rep = str(prob.get("u_warm_care_report", ""))
        if "fallback: true" in rep:
            i = rep.find("fallback_reason")
            return "fell back to the cold path (" + rep[i:rep.find("}", i) + 1] + "))"
        return "warm" if "path: Warm" in rep else rep[:60]

    lines.append("")
    lines.append(f"The warm step behind `u_ours_warm_vs_cold` (warm start from a cold step one period earlier): "
                 f"bench state: {warm_path(p)}"
                 + (f"; trajectory state: {warm_path(pt)}." if pt is not None else "."))
    worst = max(check["u_scipy_from_our_AB_vs_ours"], check["u_pinocchio_scipy_vs_ours"],
                *([check_traj["u_scipy_from_our_AB_vs_ours"], check_traj["u_pinocchio_scipy_vs_ours"]]
                  if check_traj else []))
    lines.append(f"u (|u| = {check['u_norm_ours']:.4e} at the bench state) agrees with the scipy step to {worst:.1e} "
                 f"relative at worst: {'yes' if agree else 'NO'} (requirement 1e-6).")
    if dist:
        lines.append("")
        lines.append("## Step-time distribution along the paper's regulation")
        lines.append("")
        u = dist["us"]
        lines.append(f"{dist['steps']} steps through {dist['trajectory_states']} recorded states ({dist['passes']} passes, "
                     f"warm start reset at each pass start), "
                     f"{'pinned to CPU %s' % dist['pinned_cpu'] if dist.get('pinned_cpu') is not None else 'not pinned: ' + str(dist.get('pinning_error'))}:")
        lines.append("")
        lines.append("| p50 | p90 | p99 | p99.9 | max | mean | cold steps | of which fallbacks | errors | > 1 ms |")
        lines.append("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        lines.append(f"| {f(u['p50'])} | {f(u['p90'])} | {f(u['p99'])} | {f(u['p99_9'])} | {f(u['max'])} | "
                     f"{f(u['mean'])} | {dist['cold_steps']} | {dist['fallbacks']} | {dist['errors']} | "
                     f"{dist['steps_over_1ms']} |")
        lines.append("")
        if "by_work_class" in dist:
            lines.append("By work class of the step (CARE path / Newton-chord iterations / Schur factorisations):")
            lines.append("")
            lines.append("| class | steps | p50 | p99 | max |")
            lines.append("|---|---:|---:|---:|---:|")
            for c in dist["by_work_class"]:
                lines.append(f"| {c['class']} | {c['steps']} | {f(c['p50_us'])} | {f(c['p99_us'])} | {f(c['max_us'])} |")
            lines.append("")
            lines.append(f"Trajectory states whose median step time over the {dist['passes']} passes exceeds 1 ms: "
                         f"{dist['states_with_median_over_1ms']} of {dist['trajectory_states']} (a tail that is not "
                         "repeatable state by state is preemption by other work on the shared core).")
            lines.append("")
        if dist_v3:
            v = dist_v3["us"]
            lines.append("The same distribution from a build for this machine's instruction set "
                         "(`RUSTFLAGS=\"-C target-cpu=x86-64-v3\"`: AVX2, 4-wide vectors; the default build is "
                         "portable x86-64 with SSE2), run right after it:")
            lines.append("")
            lines.append("| build | p50 | p90 | p99 | p99.9 | max | mean | cold steps | errors |")
            lines.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
            for name, d in (("x86-64 (default)", dist), ("x86-64-v3", dist_v3)):
                w = d["us"]
                lines.append(f"| {name} | {f(w['p50'])} | {f(w['p90'])} | {f(w['p99'])} | {f(w['p99_9'])} | "
                             f"{f(w['max'])} | {f(w['mean'])} | {d['cold_steps']} | {d['errors']} |")
            lines.append("")
        lines.append("(us; `bench/results/step_distribution.json`"
                     + (", `bench/results/step_distribution_x86-64-v3.json`" if dist_v3 else "") + ".)")
    if mem:
        lines.append("")
        lines.append("## Memory of one control step")
        lines.append("")
        sb = mem["static_bytes"]
        lines.append(f"Static workspace `size_of::<Sms20Controller>()` = {sb['Sms20Controller']} B "
                     f"({sb['Sms20Controller'] / 1024:.1f} KiB):")
        lines.append("")
        lines.append("| part | bytes |")
        lines.append("|---|---:|")
        for part in sb["parts"]:
            lines.append(f"| {part['part']} | {part['bytes']} |")
        st = mem["stack"]
        lines.append("")
        lines.append("Measured stack high-water mark of one `step` (stack painting):")
        lines.append("")
        lines.append("| step | stack bytes | CARE path |")
        lines.append("|---|---:|---|")
        for s in st["steps"]:
            lines.append(f"| {s['step']} | {s['bytes']} | {s['care_path']} |")
        for s in st["trajectory_max_by_path"]:
            lines.append(f"| max over {s['steps']} trajectory steps | {s['max_bytes']} | {s['care_path']} |")
        lines.append("")
        lines.append("(`bench/results/memory.json`.)")
    lines.append("")
    lines.append("Versions: " + ", ".join(f"{k} {v}" for k, v in versions.items()) + ".")
    if args.started:
        lines.append("")
        lines.append(f"`run.sh` wall time up to writing this file: {time.time() - args.started:.0f} s.")
    md = "\n".join(lines) + "\n"
    with open(args.out_md, "w") as fh:
        fh.write(md)
    result = {"machine": machine, "date": now, "versions": versions, "pinning": pin_note,
              "loadavg_peers": [load_before, load_after], "table": rows_json,
              "ours_only": [{"stage": s, "ours_us": o} for s, o in ours_only],
              "peer_timings": peer, "ours": ours, "cross_check": check, "cross_check_trajectory": check_traj, "agreement_1e-6": agree,
              "step_distribution": dist and {k: dist[k] for k in ("steps", "us", "cold_steps", "fallbacks",
                                                                  "errors", "steps_over_1ms", "pinned_cpu")},
              "step_distribution_x86_64_v3": dist_v3 and {k: dist_v3[k] for k in (
                  "steps", "us", "cold_steps", "fallbacks", "errors", "steps_over_1ms", "pinned_cpu")},
              "memory": mem and {"static_bytes": mem["static_bytes"]["Sms20Controller"],
                                 "stack_worst_bytes": mem["stack"]["worst_bytes"]}}
    with open(args.out_json, "w") as fh:
        json.dump(result, fh, indent=1)
        fh.write("\n")
    print(md)
    return 0 if agree else 1


if __name__ == "__main__":
    raise SystemExit(main())
