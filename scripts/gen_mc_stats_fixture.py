#!/usr/bin/env python3
"""Write plant-sim/tests/data/mc_stats.json: the reference values of the campaign statistics
(issue 23), from numpy and scipy, for plant-sim/tests/mc_stats.rs.

    python3 scripts/gen_mc_stats_fixture.py

- percentiles: numpy.percentile(method="inverted_cdf"), the nearest-rank definition of
  plant_sim::stats::percentile, at the campaign's levels, over samples of the campaign sizes;
- mean and sample standard deviation (numpy, ddof=1);
- one-sided Clopper-Pearson lower bounds: scipy.stats.beta.ppf(1 - confidence, k, n - k + 1)
  (0 for k = 0), at 90 % and 95 %, for pass counts from none to all of n runs.
Needs numpy and scipy.
"""
import json
import os

import numpy as np
from scipy import stats

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "plant-sim", "tests", "data", "mc_stats.json")
LEVELS = [0.0, 0.135, 2.275, 15.865, 50.0, 84.135, 97.725, 99.865, 100.0]


def main():
    rng = np.random.default_rng(23)
    samples = []
    for n, kind in [(1, "normal"), (7, "normal"), (852, "lognormal"), (1000, "normal"),
                    (1109, "uniform"), (3, "ties")]:
        if kind == "normal":
            x = rng.normal(0.0, 1.0, n)
        elif kind == "lognormal":
            x = rng.lognormal(-3.0, 0.5, n)
        elif kind == "uniform":
            x = rng.uniform(-1.0, 1.0, n)
        else:
            x = np.array([2.0, 2.0, 1.0])
        x = [float(v) for v in x]
        samples.append({
            "values": x,
            "levels": LEVELS,
            "percentiles": [float(np.percentile(x, p, method="inverted_cdf")) for p in LEVELS],
            "mean": float(np.mean(x)),
            "sd": float(np.std(x, ddof=1)) if n > 1 else 0.0,
        })
    bounds = []
    for n in [1, 10, 100, 852, 1000, 1109, 10000]:
        for k in sorted({0, 1, n // 2, n - 10 if n > 10 else 1, n - 1, n}):
            for c in [0.90, 0.95]:
                lo = 0.0 if k == 0 else float(stats.beta.ppf(1.0 - c, k, n - k + 1))
                bounds.append({"passes": k, "runs": n, "confidence": c, "lower": lo})
    doc = {
        "generator": "scripts/gen_mc_stats_fixture.py",
        "numpy": np.__version__,
        "scipy": __import__("scipy").__version__,
        "samples": samples,
        "clopper_pearson": bounds,
    }
    with open(OUT, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
