"""The Python binding's call overhead per control step, as a ratio to the step's own cost.

Each call is timed twice in the same run, interleaved by construction: from Python around the
call (`perf_counter_ns`: argument checks, the GIL's release and re-acquisition, the lock, the
result array and the Health object) and inside the binding around the Rust call alone
(`Controller.last_step_ns`). overhead = outer - inner; ratio = overhead / inner, per call. The
states are those of the paper's regulation (the warm steps a control loop makes), replayed
from one `simulate()` run so that the plant's cost is not in either figure.

    python python/bench/overhead.py [--steps N]

Prints the median and 90th percentile of the ratio and of the overhead in us, for the
single-task step (the paper's per-tick law) and for the two-task command (u = X dx from the
newest gain: microseconds, so the same overhead is a much larger share of it).
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np

import sms_sdre as sms

ROOT = Path(__file__).resolve().parents[2]


def stats(name: str, outer: np.ndarray, inner: np.ndarray) -> None:
    over = outer - inner
    ratio = over / inner
    print(
        f"{name}: own cost p50 {np.median(inner) / 1e3:8.1f} us | overhead p50 {np.median(over) / 1e3:6.2f} us"
        f" p90 {np.percentile(over, 90) / 1e3:6.2f} us | ratio p50 {100 * np.median(ratio):6.2f} %"
        f" p90 {100 * np.percentile(ratio, 90):6.2f} %  ({len(inner)} calls)"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=2000)
    args = ap.parse_args()
    run = sms.simulate(ROOT / "scenarios" / "paper_regulation.toml")
    states = np.concatenate([run.q, run.qd], axis=1)[: args.steps]
    print(f"{platform.processor() or platform.machine()}, load average {os.getloadavg()}, {time.strftime('%Y-%m-%d')}")

    ctrl = sms.Controller.paper()
    ctrl.step(0.0, states[0])
    out = np.empty(20)
    outer, inner = [], []
    for k, x in enumerate(states):
        t0 = time.perf_counter_ns()
        ctrl.step(k * 1e-3, x, out)
        t1 = time.perf_counter_ns()
        outer.append(t1 - t0)
        inner.append(ctrl.last_step_ns)
    stats("single-task step   ", np.array(outer, float), np.array(inner, float))

    pair = sms.TwoTask.paper()
    pair.arm(0, 0.0, states[0])
    outer, inner = [], []
    for k, x in enumerate(states):
        if k % 5 == 0:
            pair.gain_solve(k, k * 1e-3, x)
        t0 = time.perf_counter_ns()
        pair.command(k, k * 1e-3, x, out)
        t1 = time.perf_counter_ns()
        outer.append(t1 - t0)
        inner.append(pair.last_command_ns)
    stats("two-task command   ", np.array(outer, float), np.array(inner, float))


if __name__ == "__main__":
    main()
