"""Readers of the files the tools write: a run's directory (``sms-sim run --out DIR``), a
rehearsal's (``sms-hil ... --out DIR``), a Monte Carlo campaign's (``sms-sim mc ... DIR``). The column names and JSON keys are the writers'
(``plant-sim/src/output/csv.rs``, ``plant-sim/src/output/campaign/``, ``shm-bridge/src/records/``): the readers take every column
by its header name and every JSON document as it is, so no schema is written twice.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ScenarioError
from .run import Run

#: trajectory.csv health columns that hold text, not numbers.
_TEXT_COLUMNS = {"mode", "care_path", "error", "gain_source"}

#: runs.csv columns that hold text: the seed (hexadecimal, as the manifest writes it), the
#: status (pass, fail, error, missing) and the reasons.
_CAMPAIGN_TEXT_COLUMNS = {"seed", "status", "reasons"}


def read_csv_columns(path: str | Path, text: set[str] | None = None) -> dict[str, np.ndarray]:
    """Every column of a CSV file with a header line, by name: numbers as float arrays (an
    empty field is NaN), the columns named in ``text`` (default: the text columns of
    trajectory.csv) as arrays of str."""
    path = Path(path)
    text = _TEXT_COLUMNS if text is None else text
    try:
        with path.open(newline="") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        raise ScenarioError(f"{path}: cannot read: {e}") from e
    if not rows:
        raise ScenarioError(f"{path}: empty file")
    header, body = rows[0], rows[1:]
    for k, r in enumerate(body):
        if len(r) != len(header):
            raise ScenarioError(f"{path}: line {k + 2}: {len(r)} fields, the header has {len(header)}")
    out: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        col = [r[j] for r in body]
        if name in text:
            out[name] = np.array(col, dtype=str)
            continue
        try:
            out[name] = np.array([float(v) if v != "" else np.nan for v in col])
        except ValueError as e:
            raise ScenarioError(f"{path}: column '{name}': {e}") from e
    return out


def _stack(cols: dict[str, np.ndarray], prefix: str, names: list[str], path: Path) -> np.ndarray:
    missing = [n for n in names if f"{prefix}_{n}" not in cols]
    if missing:
        raise ScenarioError(f"{path}: no column '{prefix}_{missing[0]}'")
    return np.stack([cols[f"{prefix}_{n}"] for n in names], axis=1)


def _joint_names(header: list[str]) -> list[str]:
    # q_* columns in file order (qd_ columns start with "qd_", not "q_").
    return [h[2:] for h in header if h.startswith("q_")]


def _read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except OSError as e:
        raise ScenarioError(f"{path}: cannot read: {e}") from e
    except json.JSONDecodeError as e:
        raise ScenarioError(f"{path}: malformed JSON: {e}") from e


def read_trajectory(path: str | Path, q_ref: np.ndarray | None = None) -> Run:
    """A ``trajectory.csv`` as a ``Run`` (``final_q`` is the last row's state: the file has one
    row per control period, the state at its start)."""
    path = Path(path)
    cols = read_csv_columns(path)
    names = _joint_names(list(cols))
    q = _stack(cols, "q", names, path)
    qd = _stack(cols, "qd", names, path)
    health = {
        k: cols[k]
        for k in cols
        if not any(k.startswith(p) for p in ("q_", "qd_", "u_", "qdd_")) and k != "t"
    }
    return Run(
        t=cols["t"],
        q=q,
        qd=qd,
        u=_stack(cols, "u", names, path),
        qdd=_stack(cols, "qdd", names, path),
        health=health,
        final_q=q[-1] if len(q) else np.zeros(len(names)),
        final_qd=qd[-1] if len(qd) else np.zeros(len(names)),
        q_ref=np.zeros(len(names)) if q_ref is None else np.asarray(q_ref, dtype=float),
        joint_names=names,
    )


def read_run(directory: str | Path) -> Run:
    """The output of ``sms-sim run SCENARIO --out DIR``: ``trajectory.csv`` as arrays,
    ``summary.json`` as a dict (``Run.summary``), the target and the final state q(t_end) =
    target + final_error from it."""
    d = Path(directory)
    summary = _read_json(d / "summary.json")
    run = read_trajectory(d / "trajectory.csv")
    names = run.joint_names
    target, final_error = summary.get("target"), summary.get("final_error")
    if isinstance(target, dict) and isinstance(final_error, dict):
        try:
            run.q_ref = np.array([target[n] for n in names], dtype=float)
            run.final_q = run.q_ref + np.array([final_error[n] for n in names], dtype=float)
        except KeyError as e:
            raise ScenarioError(f"{d / 'summary.json'}: no joint {e} in target/final_error") from e
    run.summary = summary
    run.failure = summary.get("failure")
    return run


def read_hil_report(directory: str | Path) -> dict[str, Any]:
    """The output of a rehearsal (``sms-hil ... --out DIR``): ``report`` (``hil-report.json``
    as a dict), ``trajectory`` (its ``trajectory.csv`` as columns, when present), ``timing``
    (``timing.csv`` as columns, when present) and ``flight`` (each ``flight-*.json``)."""
    d = Path(directory)
    out: dict[str, Any] = {"report": _read_json(d / "hil-report.json")}
    for name in ("trajectory", "timing"):
        p = d / f"{name}.csv"
        out[name] = read_csv_columns(p) if p.exists() else None
    out["flight"] = {p.stem: _read_json(p) for p in sorted(d.glob("flight-*.json"))}
    return out


def _read_jsonl(path: Path) -> list[dict[str, Any]]:
    try:
        lines = path.read_text().splitlines()
    except OSError as e:
        raise ScenarioError(f"{path}: cannot read: {e}") from e
    out = []
    for k, line in enumerate(lines):
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError as e:
            raise ScenarioError(f"{path}: line {k + 1}: malformed JSON: {e}") from e
    return out


def read_campaign(directory: str | Path) -> dict[str, Any]:
    """A Monte Carlo campaign (``sms-sim mc plan|run|merge ... DIR``, docs/monte_carlo.md):
    ``header`` (the manifest's first line: scenario, its hash, master seed, parameters) and
    ``planned`` (one dict per run: index, seed, drawn values) from ``manifest.jsonl``;
    ``runs`` (``runs.csv`` as columns: index, seed, status, each parameter, each metric,
    reasons), ``stats`` (``stats.json``) and ``envelopes`` (``envelopes.csv`` as columns), the
    merge's files, ``None`` before ``mc merge``; ``summaries``, each finished run's
    ``run_NNNNNN/summary.json`` by index (a run counts as finished when its ``complete``
    marker is written, as ``mc status`` counts it)."""
    d = Path(directory)
    manifest = _read_jsonl(d / "manifest.jsonl")
    if not manifest or manifest[0].get("format") != "sms-sim-mc-manifest":
        raise ScenarioError(f"{d / 'manifest.jsonl'}: line 1: not an sms-sim mc manifest header")
    runs_csv, envelopes_csv, stats_json = d / "runs.csv", d / "envelopes.csv", d / "stats.json"
    summaries = {}
    for run_dir in sorted(d.glob("run_*")):
        if (run_dir / "complete").exists():
            summaries[int(run_dir.name[len("run_"):])] = _read_json(run_dir / "summary.json")
    return {
        "header": manifest[0],
        "planned": manifest[1:],
        "runs": read_csv_columns(runs_csv, _CAMPAIGN_TEXT_COLUMNS) if runs_csv.exists() else None,
        "stats": _read_json(stats_json) if stats_json.exists() else None,
        "envelopes": read_csv_columns(envelopes_csv, set()) if envelopes_csv.exists() else None,
        "summaries": summaries,
    }
