#!/usr/bin/env python3
"""Instructions per control step and per stage from callgrind output files (issue 16).

    scripts/step_instructions.py OUT_DIR N1:FILE1 [N2:FILE2 ...]

Each FILE is a callgrind.out of `step_instructions --steps N` collected only inside
`counted_steps` (scripts/step_instructions.sh runs them). Inclusive costs are summed per function
name over every source file its inlined code came from (callgrind_annotate --inclusive=yes shows
them split by file), from the raw call graph: inclusive(f) = self(f) + the cost of f's calls to
other functions. A stage is the cost of its calls caller -> callee under `Controller::step`; `N2 - N1`
differences cancel the cold first step. Writes OUT_DIR/step_instructions.{md,json}.
"""
import json
import os
import re
import subprocess
import sys
from collections import defaultdict

# Function names (suffixes of the demangled names, as callgrind records them; inlined code is
# charged to the function it was inlined into).
STEP = "control::regulator::Controller<_,_,_>::step"
SOLVE = "gain_solver::GainSolver<_,_,_>::solve"
# The harness function collected (bench/src/bin/step_instructions.rs): the N steps and their loop.
COUNTED = "step_instructions::counted_steps"
# The finite-time law's solve, out of line under `solve` (its stages are its callees).
FTS = "gain_solver::GainSolver<_,_,_>::finite_time_solve"
WARM = "care::CareWorkspace<D,M,H>>::solve_warm_single"
# kappa(t) and K(t): kappa_factored is inlined into it (its impl block is in
# control/finite_time/riccati.rs, so callgrind names it `<impl ...FactoredFiniteTime<_>>::`).
KAPPA = "FactoredFiniteTime<_>>::gain_factored"

# Stages: (name, depth, edges); a stage's cost is the inclusive cost of the calls caller -> callee
# listed (caller None: every call of callee), so a stage and its parts are exact parts of the
# step. A parent's cost not in its listed parts gets a row of its own, named in OTHER. Where the
# compiler may inline a stage's function into its caller (a codegen choice that moves with
# unrelated changes), `edges` is a list of alternatives, tried in order: the first one that
# was called counts.
STAGES = [
    # `step` inlined into the harness: everything collected is the steps.
    ("whole control step", 0, [[(None, STEP)], [(None, COUNTED)]]),
    # `solve` inlined into `step`: the finite-time solve (out of line) is the gain solve, and
    # what `solve` adds around it counts in the rest of the step.
    ("gain solve", 1, [[(None, SOLVE)], [(None, FTS)]]),
    # `update_sdc` inlined into the finite-time solve: its call of `sdc` is the stage.
    ("SDC A(x), B(x) (update_sdc)", 2,
     [[(FTS, "GainSolver<_,_,_>::update_sdc")], [(FTS, "controller::dynamics::sdc::sdc")]]),
    ("CARE K- (solve_warm_single)", 2, [(FTS, WARM)]),
    ("closed-loop Schur factorisation (factor_closed_loop)", 3, [(WARM, "factor_closed_loop")]),
    ("chord/Newton Lyapunov steps (solve_raw, lyapunov_step)", 3,
     [(WARM, "LyapunovWorkspace<D>::solve_raw"), (WARM, "lyapunov_step")]),
    ("residuals (residual_of)", 3, [(WARM, "residual_of")]),
    ("cold solve (CareWorkspace::cold, first step)", 3, [(WARM, "CareWorkspace<D,M,H>::cold")]),
    ("finite-time part", 2, [(None, KAPPA)]),
    ("E Lyapunov (tri_lyap)", 3, [(KAPPA, "bartels_stewart::tri_lyap")]),
    ("exponential (expm_quasi_triangular_in)", 3, [(KAPPA, "expm::expm_quasi_triangular_in")]),
    ("K(t) = K- + kappa^-1 (FactoredFiniteTime::riccati)", 3,
     [(KAPPA, "FactoredFiniteTime<_>>::riccati")]),
    ("gain forming (form_gain)", 2, [(FTS, "GainSolver<_,_,_>::form_gain")]),
]
OTHER = {
    "whole control step": "command u = R^-1 B' K(t) (x_ref - x), checks (rest of step)",
    "gain solve": "rest of the gain solve",
    "CARE K- (solve_warm_single)": "warm start extrapolation, checks (rest of solve_warm_single)",
    "finite-time part": "W in the Schur basis, terminal kappa, kappa(t) Cholesky (rest of gain_factored)",
}


def parse(path):
    """(self cost by function, call cost by (caller, callee)) of one callgrind.out."""
    names = {}
    self_cost = defaultdict(int)
    calls = defaultdict(int)
    fn = None
    callee = None
    pending_call = False
    summary = None

    def name(v):
        m = re.match(r"\((\d+)\)(?: (.*))?$", v)
        if not m:
            return v
        if m.group(2) is not None:
            names[m.group(1)] = m.group(2)
        return names[m.group(1)]

    with open(path) as f:
        for line in f:
            line = line.rstrip("\n")
            if not line or line.startswith("#"):
                continue
            if line.startswith("fn="):
                fn = name(line[3:])
            elif line.startswith("cfn="):
                callee = name(line[4:])
            elif line.startswith("calls="):
                pending_call = True
            elif line.startswith("summary:"):
                summary = int(line.split()[1])
            elif line[0].isdigit() or line[0] in "+-*":
                parts = line.split()
                cost = int(parts[1]) if len(parts) > 1 else 0
                if pending_call:
                    if callee != fn:
                        calls[(fn, callee)] += cost
                    pending_call = False
                else:
                    self_cost[fn] += cost
    return self_cost, calls, summary


def demangle(names):
    out = subprocess.run(["c++filt"], input="\n".join(names), capture_output=True, text=True).stdout
    return dict(zip(names, out.splitlines()))


def with_other_rows(costs):
    """(name, depth, cost) rows of STAGES, with an "other" row closing every parent: the
    parent's cost not in its listed parts."""
    rows = []
    stack = []  # open parents: (name, depth, sum of their direct parts so far)

    def close_to(depth):
        while stack and stack[-1][1] >= depth:
            name, d, parts = stack.pop()
            if parts is not None:
                rows.append((OTHER.get(name, f"rest of {name}"), d + 1, costs[name] - parts))

    for i, (name, depth, _) in enumerate(STAGES):
        close_to(depth)
        if stack and stack[-1][2] is not None:
            stack[-1] = (stack[-1][0], stack[-1][1], stack[-1][2] + costs[name])
        rows.append((name, depth, costs[name]))
        has_parts = i + 1 < len(STAGES) and STAGES[i + 1][1] > depth
        stack.append((name, depth, 0 if has_parts else None))
    close_to(0)
    return rows


def stage_costs(path):
    self_cost, calls, summary = parse(path)
    incl = defaultdict(int)
    for f, c in self_cost.items():
        incl[f] += c
    for (f, _), c in calls.items():
        incl[f] += c
    dm = demangle(sorted(set(incl) | {g for e in calls for g in e}))
    d = lambda f: dm.get(f, f)
    costs = {}
    def cost(edges):
        total = 0
        for caller, callee in edges:
            if caller is None:
                total += sum(c for f, c in incl.items() if d(f).endswith(callee))
            else:
                total += sum(c for (f, g), c in calls.items()
                             if d(f).endswith(caller) and d(g).endswith(callee))
        return total

    for name, _, edges in STAGES:
        alternatives = edges if isinstance(edges[0], list) else [edges]
        costs[name] = next((c for c in map(cost, alternatives) if c > 0), 0)
    return with_other_rows(costs), summary


def check(path, rows, total):
    """Fail loudly when the stage names no longer match the binary (a renamed or inlined
    function would otherwise count as 0): the step must be nearly all that was collected, and
    every warm-path stage must have been called."""
    step = rows[0][2]
    if not total or not 0.99 * total <= step <= total:
        sys.exit(f"{path}: the step ({STEP}) has {step} of {total} collected instructions; "
                 "check the function names in scripts/step_instructions.py against "
                 "callgrind_annotate --inclusive=yes")
    for name, _, cost in rows:
        if cost <= 0 and "cold" not in name and not name.startswith("rest of"):
            sys.exit(f"{path}: stage '{name}' has no instructions; is its function still called "
                     "by that name (scripts/step_instructions.py, STAGES)?")


def main():
    out_dir = sys.argv[1]
    runs = []
    for arg in sys.argv[2:]:
        n, path = arg.split(":", 1)
        rows, total = stage_costs(path)
        check(path, rows, total)
        runs.append({"steps": int(n), "file": os.path.basename(path), "collected_ir": total,
                     "stages": [{"stage": r[0], "depth": r[1], "ir": r[2]} for r in rows]})
    runs.sort(key=lambda r: r["steps"])
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo")
                if l.startswith("model name")), "unknown")
    git = lambda *a: subprocess.run(["git", *a], capture_output=True, text=True).stdout.strip()
    commit = git("rev-parse", "--short=12", "HEAD")
    if git("status", "--porcelain", "--untracked-files=no", "--", "controller", "bench", "plant-sim"):
        commit += " (with uncommitted changes)"
    valgrind = subprocess.run(["valgrind", "--version"], capture_output=True, text=True).stdout.strip()
    build = f"cargo --release, RUSTFLAGS='{os.environ.get('RUSTFLAGS', '')}'"
    names = [(s["stage"], s["depth"]) for s in runs[0]["stages"]]
    columns = [(f"mean of {r['steps']} steps", [s["ir"] / r["steps"] for s in r["stages"]]) for r in runs]
    if len(runs) >= 2:
        a, b = runs[0], runs[-1]
        d = b["steps"] - a["steps"]
        columns.append((f"steps {a['steps'] + 1}-{b['steps']}, (I({b['steps']}) - I({a['steps']})) / {d}",
                        [(y["ir"] - x["ir"]) / d for x, y in zip(a["stages"], b["stages"])]))
    report = {
        "tool": "scripts/step_instructions.sh: valgrind --tool=callgrind on "
                "bench/src/bin/step_instructions.rs, collected in counted_steps only",
        "scenario": "scenarios/paper_regulation.toml: the first N recorded states at 1 kHz, "
                    "one pass, the first step cold",
        "cpu_model": cpu,
        "git_commit": commit,
        "valgrind": valgrind,
        "build": build,
        "unit": "instructions (Ir) per control step, inclusive",
        "runs": runs,
        "per_step": {title: {n: v for (n, _), v in zip(names, col)} for title, col in columns},
    }
    lines = [
        "# Instructions per control step (callgrind)",
        "",
        f"`scripts/step_instructions.sh`, commit {commit}, {build}, {valgrind}, run on {cpu}. "
        "Instruction counts depend on the build and the states, not on the machine's load.",
        "The paper's regulation, the first N states at 1 kHz, one pass from a cold start. "
        "Inclusive instructions per step, millions (share of the whole step); indentation marks "
        "the parts of the stage above.",
        "",
        "| stage | " + " | ".join(t for t, _ in columns) + " |",
        "|---|" + "---:|" * len(columns),
    ]
    for i, (name, depth) in enumerate(names):
        cells = []
        for _, col in columns:
            share = f" ({100 * col[i] / col[0]:.0f} %)" if i and col[0] else ""
            cells.append(f"{col[i] / 1e6 + 0.0:.3f}{share}".replace("-0.000", "0.000").replace("(-0 %)", "(0 %)"))
        lines.append(f"| {'&nbsp;' * 4 * depth}{name} | " + " | ".join(cells) + " |")
    lines.append("")
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, "step_instructions.json"), "w") as f:
        json.dump(report, f, indent=2)
        f.write("\n")
    with open(os.path.join(out_dir, "step_instructions.md"), "w") as f:
        f.write("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
