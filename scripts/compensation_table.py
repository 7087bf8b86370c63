#!/usr/bin/env python3
"""The table of scripts/compensation_sweep.sh: for each F, P = L and compensation, the largest
final-error change against the per-tick law (signed, the joint group that moved most) and the
largest trajectory deviation from the per-tick law in an arm joint and in the base attitude.

Usage: scripts/compensation_table.py out/compensation_sweep
"""
import json
import sys
from pathlib import Path

ORDER = ["none", "solve_time", "state", "extrapolate", "solve_time+extrapolate", "all"]


def largest_change(ratios):
    return max((r - 1.0 for r in ratios), key=abs)


def main(root: Path) -> None:
    print("| F | P = L (ms) | compensation | largest final-error change | largest arm-joint deviation (deg) | base attitude deviation (deg) |")
    print("|---|---:|---|---:|---:|---:|")
    for tag in sorted(p.name for p in root.iterdir() if p.is_dir()):
        sweeps = {}
        for comp in ORDER:
            f = root / tag / comp / "gain_sweep.json"
            if f.exists():
                sweeps[comp] = json.loads(f.read_text())
        if not sweeps:
            continue
        any_sweep = next(iter(sweeps.values()))
        groups = [g[0] for g in any_sweep["groups"]]
        arms = [i for i, g in enumerate(groups) if "arm" in g]
        att = [i for i, g in enumerate(groups) if "attitude" in g]
        periods = [r["period_ticks"] for r in any_sweep["runs"] if r["label"] != "per_tick"]
        for p in periods:
            for comp, s in sweeps.items():
                run = next(r for r in s["runs"] if r["period_ticks"] == p and r["label"] != "per_tick")
                dev = run["max_deviation_from_per_tick"]
                change = largest_change(run["relative_to_per_tick"])
                arm = max(dev[i] for i in arms)
                base = max(dev[i] for i in att) if att else float("nan")
                note = "" if run["completed"] else " (did not complete)"
                print(f"| {tag[1:]} Q | {p} | {comp}{note} | {100 * change:+.1f} % | {arm:.3f} | {base:.3f} |")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
