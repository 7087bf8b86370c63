#!/usr/bin/env python3
"""Benchmark of `sms-sim mc merge` on 10,000 synthetic run summaries (issue 23's target:
seconds, not minutes).

    python3 scripts/mc_merge_bench.py [--runs 10000] [--out /tmp/mc_merge_bench]

Plans a campaign of scenarios/campaigns/smoke.toml with RUNS runs, runs run 0 for real, then
writes runs 1 .. RUNS-1 as copies of it with the manifest's own index, seed and values and
synthetic metrics (a deterministic spread of the final errors and the envelope), each with its
completion marker; then times the merge (with and without figures) and prints the wall times.
"""
import argparse
import copy
import json
import os
import random
import shutil
import subprocess
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SMS = os.path.join(ROOT, "target", "release", "sms-sim")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=10000)
    ap.add_argument("--out", default="/tmp/mc_merge_bench")
    a = ap.parse_args()
    shutil.rmtree(a.out, ignore_errors=True)
    scen = os.path.join(ROOT, "scenarios", "campaigns", "smoke.toml")
    subprocess.run([SMS, "mc", "plan", scen, "--runs", str(a.runs), "--out", a.out], check=True)
    subprocess.run([SMS, "mc", "run", a.out, "--only", "0"], check=True)
    lines = open(os.path.join(a.out, "manifest.jsonl")).read().splitlines()[1:]
    run0 = os.path.join(a.out, "run_000000")
    summary = json.load(open(os.path.join(run0, "summary.json")))
    rng = random.Random(23)
    for i in range(1, a.runs):
        m = json.loads(lines[i])
        d = os.path.join(a.out, f"run_{i:06d}")
        os.makedirs(d)
        s = copy.deepcopy(summary)
        s["index"], s["seed"] = i, m["seed"]
        k = 1.0 + 0.1 * rng.gauss(0.0, 1.0)
        for g in s["final_error"]:
            s["final_error"][g] *= k
        for g in s["envelope"]["groups"]:
            s["envelope"]["groups"][g] = [v * k for v in s["envelope"]["groups"][g]]
        s["worst_criterion_ratio"] = s["worst_criterion_ratio"] * k
        json.dump(s, open(os.path.join(d, "summary.json"), "w"), indent=2)
        json.dump({"index": i, "seed": m["seed"], "values": m["values"]},
                  open(os.path.join(d, "applied.json"), "w"), indent=2)
        shutil.copy(os.path.join(run0, "timing.json"), d)
        open(os.path.join(d, "complete"), "w").close()
    for args in (["--no-figures"], []):
        t0 = time.perf_counter()
        subprocess.run([SMS, "mc", "merge", a.out] + args, check=True, stdout=subprocess.DEVNULL)
        print(f"merge {a.runs} runs {' '.join(args) or '(with figures)'}: "
              f"{time.perf_counter() - t0:.2f} s wall")


if __name__ == "__main__":
    main()
