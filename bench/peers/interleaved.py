#!/usr/bin/env python3
"""Our warm step and the scipy SDRE step timed alternately in one run (issue 25, item 5).

    python3 bench/peers/interleaved.py [--pairs 21] [--block-ms 300] [--core 1] \
        [--problem target/peers/problem.json] [--out bench/peers/interleaved.json]

Ours: target/release/step_blocks (one process kept up, the warm step of `stage_times`'
controller/step_warm), asked for one block of --block-ms at a time. Peers, in this process,
pinned to the same CPU, single-threaded BLAS: the Pinocchio + scipy SDRE step from x and the
scipy step from A, B (bench/peers/sdre_step_scipy.py), each for a block of the same length,
at the same state (the problem `stage_times --export` wrote). The blocks run A B C A B C ...,
so a change of the machine's speed (another engineer's build) hits both sides of a pair. Each
block's figure is the median per-step time of its batches; the ratio of a pair is
peer / ours; the result is the median of the per-pair ratios with its spread (min, p25, p75,
max), and the load average before and after.
"""

import argparse
import datetime
import json
import os
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
import sdre_step_scipy as ss  # noqa: E402


def block(fn, ms):
    """Median per-call time (us) of fn over batches filling about ms milliseconds."""
    per = []
    t0 = time.perf_counter()
    while len(per) < 5 or time.perf_counter() - t0 < ms / 1e3:
        s = time.perf_counter()
        fn()
        per.append((time.perf_counter() - s) * 1e6)
    return statistics.median(per)


def quartiles(v):
    v = sorted(v)
    q = statistics.quantiles(v, n=4, method="inclusive") if len(v) > 1 else [v[0]] * 3
    return {"median": statistics.median(v), "min": v[0], "p25": q[0], "p75": q[2], "max": v[-1]}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pairs", type=int, default=21)
    ap.add_argument("--block-ms", type=float, default=300.0)
    ap.add_argument("--core", type=int, default=1)
    ap.add_argument("--problem", default=os.path.join(ROOT, "target", "peers", "problem.json"))
    ap.add_argument("--out", default=os.path.join(HERE, "interleaved.json"))
    args = ap.parse_args()

    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.core})
    p = ss.load_problem(args.problem)
    Q, R, F, A, B = p["Q"], p["R"], p["F"], p["A"], p["B"]
    x, xr, t, tf = p["x"], p["x_ref"], p["t"], p["tf"]
    psdc = ss.PinocchioSdc()
    peers = {
        "Pinocchio + scipy SDRE step from x": lambda: ss.sdre_step_state(psdc, x, Q, R, F, xr, t, tf),
        "scipy SDRE step from A, B": lambda: ss.sdre_step_ab(A, B, Q, R, F, x, xr, t, tf),
    }
    ours = subprocess.Popen([os.path.join(ROOT, "target", "release", "step_blocks"), "--core", str(args.core)],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)

    def ours_block(ms):
        ours.stdin.write(f"{ms}\n")
        ours.stdin.flush()
        median, _p10, _p90, _n = ours.stdout.readline().split()
        return float(median)

    # Warm-up of both sides (caches, the CARE warm start, scipy's first calls).
    ours_block(args.block_ms)
    for fn in peers.values():
        block(fn, args.block_ms)
    load_before = os.getloadavg()[0]
    started = datetime.datetime.now(datetime.timezone.utc)
    pairs = []
    for i in range(args.pairs):
        row = {"ours_us": ours_block(args.block_ms)}
        for name, fn in peers.items():
            row[name] = block(fn, args.block_ms)
        pairs.append(row)
        print(f"pair {i}: ours {row['ours_us']:.0f} us, " + ", ".join(
            f"{n} {row[n]:.0f} us ({row[n] / row['ours_us']:.1f}x)" for n in peers), file=sys.stderr)
    ours.stdin.write("quit\n")
    ours.stdin.close()
    ours.wait()
    load_after = os.getloadavg()[0]
    result = {
        "started_utc": started.isoformat(timespec="seconds"),
        "pairs": args.pairs,
        "block_ms": args.block_ms,
        "core": args.core,
        "load_1min_before_after": [load_before, load_after],
        "ours_us": quartiles([r["ours_us"] for r in pairs]),
        "peers": {n: {"us": quartiles([r[n] for r in pairs]),
                      "ratio_peer_over_ours": quartiles([r[n] / r["ours_us"] for r in pairs])}
                  for n in peers},
        "raw": pairs,
    }
    with open(args.out, "w") as f:
        json.dump(result, f, indent=1)
    print(f"ours: median {result['ours_us']['median']:.0f} us (min {result['ours_us']['min']:.0f}, "
          f"max {result['ours_us']['max']:.0f}); load {load_before:.2f} -> {load_after:.2f}")
    for n, r in result["peers"].items():
        q = r["ratio_peer_over_ours"]
        print(f"{n}: ratio median {q['median']:.2f}x (p25 {q['p25']:.2f}, p75 {q['p75']:.2f}, "
              f"min {q['min']:.2f}, max {q['max']:.2f}) over {args.pairs} pairs")
    print(f"wrote {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
