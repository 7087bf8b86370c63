#!/usr/bin/env python3
"""Write controller/tests/data/step_scipy.json: scipy's finite-time SDRE step along the paper's
regulation (issue 16's accuracy check, controller/tests/step_scipy.rs).

    python3 scripts/gen_step_scipy_fixture.py [--every 25]

The consecutive states of the regulation's first 0.3 s come from the controller's test
(`export_states`, test_support::paper_trajectory); at every `--every`-th state the step of
bench/peers/sdre_step_scipy.py (Pinocchio's SDC A(x), B(x), then scipy's CARE, Lyapunov solver,
expm and inverses) gives u and K(t). The states are part of the fixture: the test replays them
in order, so that its sampled steps are warm ones. Needs numpy, scipy and pinocchio.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "bench", "peers"))
import sdre_step_scipy as peer  # noqa: E402

OUT = os.path.join(ROOT, "controller", "tests", "data", "step_scipy.json")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--every", type=int, default=25)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        states = os.path.join(d, "states.json")
        subprocess.run(["cargo", "test", "--release", "-p", "controller", "--test", "step_scipy",
                        "--", "--ignored", "export_states"], cwd=ROOT, check=True,
                       env={**os.environ, "STEP_SCIPY_STATES": states})
        with open(states) as f:
            p = json.load(f)
    Q, R, F = (np.diag(p[k]) for k in ("Q_diag", "R_diag", "F_diag"))
    x_ref = np.array(p["x_ref"])
    psdc = peer.PinocchioSdc()
    n = len(p["t"])
    idx = sorted(set(range(0, n, args.every)) | {n - 1})
    samples = []
    for k in idx:
        x = np.array(p["x"][k])
        parts = {}
        u = peer.sdre_step_state(psdc, x, Q, R, F, x_ref, p["t"][k], p["tf"], parts)
        samples.append({"index": k, "u": u.tolist(), "K": parts["K"].tolist()})
        print(f"state {k}: |u| = {np.linalg.norm(u):.6e}", file=sys.stderr)
    out = {
        "generator": "scripts/gen_step_scipy_fixture.py (bench/peers/sdre_step_scipy.py: "
                     "Pinocchio SDC, scipy solve_continuous_are, solve_continuous_lyapunov, expm)",
        "t": p["t"],
        "x": p["x"],
        "samples": samples,
    }
    with open(OUT, "w") as f:
        json.dump(out, f)
    print(f"wrote {OUT}: {n} states, {len(samples)} samples", file=sys.stderr)


if __name__ == "__main__":
    main()
