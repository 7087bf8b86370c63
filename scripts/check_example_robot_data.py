#!/usr/bin/env python3
"""Every URDF of the `example-robot-data` package through `sms-sim dynamics`, against Pinocchio.

    pip install pin==4.1.0 example-robot-data==6.0.0     # names in the Python package index; numpy comes with pin
    cargo build --release -p plant-sim                      # target/release/sms-sim
    python3 scripts/check_example_robot_data.py             # the acceptance table and rate
    python3 scripts/check_example_robot_data.py --fixtures  # also rewrite the committed fixtures

For each file Pinocchio loads as a fixed-base model (`buildModelFromUrdf`, no root joint), the
script runs `sms-sim dynamics --model FILE` on seeded random states and compares, joints matched
by the names the tool prints in `"joints"` (its coordinate order):
  M     crba (upper triangle mirrored)
  c     nle(q, qd) with gravity off
  qdd   aba(q, qd, tau) with gravity off, and once more with gravity (0, 0, -9.81) against
        `sms-sim dynamics --gravity 0,0,-9.81`
each to 1e-10 relative to the largest entry of Pinocchio's value. A file the tool rejects is
counted as rejected; its message must name the file, an element (`<...>` or `'...'`) and a reason.
A file rejected for a non-physical inertia is retried with `--allow-non-physical-inertia` (the
host tools' explicit option) and reported in its own column.

Pinocchio maps URDF `continuous` joints to unbounded revolute joints with nq = 2 (cos, sin);
the script converts each angle to that pair, as scripts/gen_pinocchio_fixtures.py does.

`--fixtures` writes, for the robots in FIXTURES (those whose own LICENSE file allows
redistribution), the URDF, its LICENSE and `NAME.pinocchio.json` into
urdf-import/tests/data/example-robot-data/, read by plant-sim/tests/example_robots.rs. The
fixture's joint order is computed here from the URDF itself (depth-first from the root link,
siblings in document order, the order the README documents), not taken from the tool.
"""

import argparse
import glob
import json
import os
import shutil
import site
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SMS_SIM = os.path.join(ROOT, "target", "release", "sms-sim")
FIXTURE_DIR = os.path.join(ROOT, "urdf-import", "tests", "data", "example-robot-data")
# (fixture name, path under robots/, licence file under robots/): each LICENSE allows
# redistribution with the notice kept (Apache-2.0, BSD-3-Clause, BSD-3-Clause).
FIXTURES = [
    ("panda", "panda_description/urdf/panda.urdf", "panda_description/LICENSE"),
    ("baxter", "baxter_description/urdf/baxter.urdf", "baxter_description/LICENSE"),
    ("anymal_c", "anymal_c_simple_description/urdf/anymal.urdf", "anymal_c_simple_description/LICENSE"),
]
SEED = 20261216
N_STATES = 4
RTOL = 1e-10
GRAVITY = np.array([0.0, 0.0, -9.81])


def robots_dir():
    for sp in site.getsitepackages() + [site.getusersitepackages()]:
        d = os.path.join(sp, "cmeel.prefix", "share", "example-robot-data", "robots")
        if os.path.isdir(d):
            return d
    sys.exit("example-robot-data not found: pip install example-robot-data==6.0.0")


def document_order(path):
    """Moving joints depth-first from the root link, children in document order."""
    robot = ET.parse(path).getroot()
    joints = robot.findall("joint")
    children = {}
    child_links = set()
    for j in joints:
        children.setdefault(j.find("parent").get("link"), []).append(j)
        child_links.add(j.find("child").get("link"))
    (root,) = [l.get("name") for l in robot.findall("link") if l.get("name") not in child_links]
    out, stack = [], list(reversed(children.get(root, [])))
    while stack:
        j = stack.pop()
        if j.get("type") != "fixed":
            out.append(j.get("name"))
        stack.extend(reversed(children.get(j.find("child").get("link"), [])))
    return out


class Mapping:
    """Our coordinates (joint names in our order) <-> Pinocchio configuration / tangent."""

    def __init__(self, model, names):
        pin_names = list(model.names)[1:]
        if sorted(pin_names) != sorted(names):
            raise ValueError(f"joint sets differ: pinocchio {pin_names}, ours {names}")
        self.model = model
        self.idx_q, self.nq, self.perm = [], [], []
        for name in names:
            j = model.joints[model.getJointId(name)]
            if j.nv != 1 or j.nq not in (1, 2):
                raise ValueError(f"joint {name}: nq={j.nq}, nv={j.nv} ({j.shortname()})")
            self.idx_q.append(j.idx_q)
            self.nq.append(j.nq)
            self.perm.append(j.idx_v)
        self.perm = np.array(self.perm, dtype=int)

    def config(self, q):
        qp = pin.neutral(self.model)
        for i, k in enumerate(self.idx_q):
            if self.nq[i] == 1:
                qp[k] = q[i]
            else:
                qp[k], qp[k + 1] = np.cos(q[i]), np.sin(q[i])
        return qp

    def tangent(self, x):
        out = np.zeros(self.model.nv)
        out[self.perm] = x
        return out

    def vec(self, xp):
        return np.asarray(xp)[self.perm].copy()

    def mat(self, mp):
        return np.asarray(mp)[np.ix_(self.perm, self.perm)].copy()


def states(n, seed):
    rng = np.random.default_rng(seed)
    out = [(np.zeros(n), rng.uniform(-1, 1, n), rng.uniform(-1, 1, n))]
    for _ in range(N_STATES - 1):
        out.append((rng.uniform(-2, 2, n), rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)))
    return out


def pinocchio_values(model, m, q, qd, tau, gravity):
    data = model.createData()
    qp, vp, tp = m.config(q), m.tangent(qd), m.tangent(tau)
    model.gravity = pin.Motion(np.zeros(3), np.zeros(3))
    mass = pin.crba(model, data, qp).copy()
    mass = np.triu(mass) + np.triu(mass, 1).T
    c = pin.nle(model, data, qp, vp).copy()
    qdd = pin.aba(model, data, qp, vp, tp).copy()
    model.gravity = pin.Motion(gravity, np.zeros(3))
    qdd_g = pin.aba(model, data, qp, vp, tp).copy()
    model.gravity = pin.Motion(np.zeros(3), np.zeros(3))
    return {"M": m.mat(mass), "c": m.vec(c), "qdd": m.vec(qdd), "qdd_gravity": m.vec(qdd_g)}


def sms_sim(path, lines, extra):
    proc = subprocess.run(
        [SMS_SIM, "dynamics", "--model", path] + extra,
        input="".join(json.dumps(l) + "\n" for l in lines),
        capture_output=True,
        text=True,
    )
    return proc.returncode, [json.loads(l) for l in proc.stdout.splitlines()], proc.stderr.strip()


def rel(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.size == 0 and b.size == 0:
        return 0.0
    if a.shape != b.shape:
        return float("inf")
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def check(path, model, extra):
    """('accepted', worst relative error, names) or ('rejected', message, None)."""
    code, out, err = sms_sim(path, [{"q": [0.0], "qd": [0.0]}], extra)
    if code == 2:
        return "rejected", err, None
    names = out[0]["joints"]
    m = Mapping(model, names)
    n = len(names)
    cases = states(n, SEED)
    lines = [{"q": q.tolist(), "qd": qd.tolist(), "tau": tau.tolist()} for q, qd, tau in cases]
    code, ours, err = sms_sim(path, lines, extra)
    code_g, ours_g, err_g = sms_sim(path, lines, extra + ["--gravity", "0,0,-9.81"])
    if code != 0 or code_g != 0:
        return "failed", f"{err} {err_g} {[o.get('error') for o in ours + ours_g]}", names
    worst = 0.0
    for (q, qd, tau), o, og in zip(cases, ours, ours_g):
        ref = pinocchio_values(model, m, q, qd, tau, GRAVITY)
        worst = max(
            worst,
            rel(o["M"], ref["M"]),
            rel(o["c"], ref["c"]) if np.abs(ref["c"]).max(initial=0.0) > 0 else 0.0,
            rel(o["qdd"], ref["qdd"]),
            rel(og["qdd"], ref["qdd_gravity"]),
        )
    return "accepted", worst, names


def message_is_clear(path, msg):
    return path in msg and ("<" in msg or "'" in msg) and len(msg) > len(path) + 20


def write_fixture(robots, name, rel_urdf, rel_licence):
    src = os.path.join(robots, rel_urdf)
    os.makedirs(FIXTURE_DIR, exist_ok=True)
    shutil.copyfile(src, os.path.join(FIXTURE_DIR, f"{name}.urdf"))
    shutil.copyfile(os.path.join(robots, rel_licence), os.path.join(FIXTURE_DIR, f"{name}.LICENSE"))
    model = pin.buildModelFromUrdf(src)
    names = document_order(src)
    m = Mapping(model, names)
    records = []
    for q, qd, tau in states(len(names), SEED + 1):
        ref = pinocchio_values(model, m, q, qd, tau, GRAVITY)
        records.append({"q": q.tolist(), "qd": qd.tolist(), "tau": tau.tolist(),
                        **{k: v.tolist() for k, v in ref.items()}})
    fixture = {
        "generator": "scripts/check_example_robot_data.py --fixtures",
        "library": f"pinocchio {pin.__version__}, example-robot-data 6.0.0 ({rel_urdf})",
        "licence": f"{name}.LICENSE (copied from {rel_licence})",
        "gravity": GRAVITY.tolist(),
        "joint_names": names,
        "pinocchio_joint_names": list(model.names)[1:],
        "states": records,
    }
    with open(os.path.join(FIXTURE_DIR, f"{name}.pinocchio.json"), "w") as f:
        head = {k: v for k, v in fixture.items() if k != "states"}
        f.write(json.dumps(head, allow_nan=False)[:-1] + ', "states": [\n')
        f.write(",\n".join(json.dumps(r, allow_nan=False) for r in records))
        f.write("\n]}\n")
    print(f"wrote {name}: {len(names)} joints, {len(records)} states")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fixtures", action="store_true", help="rewrite the committed fixtures")
    ap.add_argument("--robots", help="robots/ directory of example-robot-data (default: found)")
    args = ap.parse_args()
    robots = args.robots or robots_dir()
    if not os.path.exists(SMS_SIM):
        sys.exit(f"{SMS_SIM} missing: cargo build --release -p plant-sim")
    print("pinocchio", pin.__version__, "robots", robots)
    files = sorted(glob.glob(os.path.join(robots, "**", "*.urdf"), recursive=True))
    rows, loaded = [], 0
    for path in files:
        short = os.path.relpath(path, robots)
        try:
            model = pin.buildModelFromUrdf(path)
        except Exception as e:  # noqa: BLE001 - Pinocchio raises plain RuntimeError/ValueError
            rows.append((short, "pinocchio rejects", str(e).splitlines()[0][:80]))
            continue
        loaded += 1
        status, detail, _ = check(path, model, [])
        if status == "rejected" and "non-physical" in detail:
            status2, detail2, _ = check(path, model, ["--allow-non-physical-inertia"])
            if status2 == "accepted":
                status, detail = "accepted with --allow-non-physical-inertia", detail2
            else:
                status, detail = status2, "with --allow-non-physical-inertia: " + str(detail2)
        if status == "rejected":
            clear = message_is_clear(path, detail)
            detail = "\n    ".join(l for l in detail.splitlines() if "warning" not in l)
            rows.append((short, "rejected" + ("" if clear else " (UNCLEAR MESSAGE)"), detail.replace(path, "FILE")))
        elif status.startswith("accepted"):
            ok = detail <= RTOL
            rows.append((short, status if ok else "MISMATCH", f"max rel err {detail:.1e}"))
        else:
            rows.append((short, "FAILED", detail))
    width = max(len(r[0]) for r in rows)
    for short, status, detail in rows:
        print(f"{short:<{width}}  {status:<22}  {detail if len(detail) < 300 else detail[-300:]}")
    plain = sum(1 for r in rows if r[1] == "accepted")
    lenient = sum(1 for r in rows if r[1].startswith("accepted with"))
    for r in rows:
        if r[1].startswith("FAILED"):
            print(f"FAILED (accepted, but a state was answered with an error): {r[0]}: {r[2][-300:]}")
    bad = [r for r in rows if r[1] in ("MISMATCH", "FAILED") or "UNCLEAR" in r[1]]
    print(f"\n{len(files)} URDF files, Pinocchio loads {loaded} as fixed-base models")
    print(f"accepted with the default options: {plain}/{loaded} ({100.0 * plain / max(loaded, 1):.1f} %)")
    print(f"accepted with --allow-non-physical-inertia: {plain + lenient}/{loaded} "
          f"({100.0 * (plain + lenient) / max(loaded, 1):.1f} %)")
    print(f"mismatches above {RTOL:g}, failures or unclear rejections: {len(bad)}")
    if args.fixtures:
        for name, rel_urdf, rel_licence in FIXTURES:
            write_fixture(robots, name, rel_urdf, rel_licence)
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
