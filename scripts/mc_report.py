#!/usr/bin/env python3
"""Print the markdown results of a merged campaign (docs/monte_carlo.md's tables):

    python3 scripts/mc_report.py DIR [DIR2]

the pass rate with its bounds, each metric's percentiles (angles in degrees), the worst runs,
the ten most influential dispersions; with DIR2, its final-error percentiles beside DIR's.
"""
import json
import math
import sys


def shown(name, v):
    if v is None:
        return "-"
    deg = any(k in name for k in ("base_attitude", "right_arm", "left_arm")) and \
        not name.startswith("max_abs_u") and not name.startswith("max_sensor_error.base_position")
    if deg or name == "max_base_angular_rate":
        v = math.degrees(v)
    return f"{v:.4g}"


def main():
    st = json.load(open(sys.argv[1] + "/stats.json"))
    p = st["pass"]
    print(f"pass {p['passes']} of {p['runs']} ({100 * p['rate']:.2f} %); one-sided Clopper-Pearson "
          f"lower bound {100 * p['lower_90']:.2f} % (90 %), {100 * p['lower_95']:.2f} % (95 %); "
          f"{st['fail']} fail, {st['error']} error; missing {len(st['missing'])}\n")
    print("| metric | unit | mean | sd | p0.135 | p50 | p99.865 | max | criterion |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for name, m in st["metrics"].items():
        unit = "deg" if any(k in name for k in ("base_attitude", "arm")) and "max_abs_u" not in name else ""
        if name.startswith("max_abs_u"):
            unit = "N" if "position" in name else "N m"
        if "base_position" in name and not name.startswith("max_abs_u"):
            unit = "m"
        pc = m["percentiles"]
        crit = st["criteria"].get(name)
        print(f"| {name} | {unit} | {shown(name, m['mean'])} | {shown(name, m['sd'])} | "
              f"{shown(name, pc['p0.135'])} | {shown(name, pc['p50'])} | {shown(name, pc['p99.865'])} | "
              f"{shown(name, m['max'])} | {shown(name, crit) if crit else ''} |")
    print("\nworst runs (worst criterion ratio):")
    for w in st["worst"]:
        if w["metric"] == "worst_criterion_ratio":
            for r in w["runs"]:
                print(f"- run {r['index']} seed {r['seed']}: {r['value']:.4g} {r['status']} "
                      f"`{r['command']}` {'; '.join(r.get('reasons', []))}")
    print("\nmost influential dispersions (Spearman rho with the worst criterion ratio):")
    for s in st["sensitivity"][:10]:
        print(f"- {s['parameter']}: {s['spearman']:+.3f}")
    if len(sys.argv) > 2:
        o = json.load(open(sys.argv[2] + "/stats.json"))
        print("\n| metric | with limits p50 / p99.865 / max | without limits p50 / p99.865 / max |")
        print("|---|---:|---:|")
        for name in st["metrics"]:
            if not (name.startswith("final_error") or name.startswith("max_abs_u") or name.startswith("max_base")):
                continue
            a, b = st["metrics"][name], o["metrics"].get(name)
            f = lambda m: " / ".join(shown(name, x) for x in (m["percentiles"]["p50"], m["percentiles"]["p99.865"], m["max"]))
            print(f"| {name} | {f(a)} | {f(b) if b else '-'} |")
        q = o["pass"]
        print(f"\nwithout limits: pass {q['passes']} of {q['runs']}, lower bound {100 * q['lower_95']:.2f} % (95 %)")


if __name__ == "__main__":
    main()
