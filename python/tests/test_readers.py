"""The readers of the tools' outputs, on files their writers made: a `sms-sim run` directory
(this session's) and a committed rehearsal (`docs/hil/1k10`, written by `sms-hil`)."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

import sms_sdre as sms
from conftest import ROOT


def test_read_run_gives_the_summary_and_its_final_state(paper_run_dir):
    run = sms.read_run(paper_run_dir)
    assert run.summary["steps_run"] == 10_000 and run.summary["completed"] is True
    assert run.joint_names == list(sms.JOINT_NAMES)
    np.testing.assert_allclose(run.q_ref, sms.PAPER_TARGET_Q, rtol=0, atol=1e-15)
    # The summary's final state (q_ref + final_error) is simulate()'s state at t = 10 s.
    sim = sms.simulate(ROOT / "scenarios" / "paper_regulation.toml")
    np.testing.assert_allclose(run.final_q, sim.final_q, rtol=0, atol=1e-15)
    assert run.final_errors() == pytest.approx(sim.final_errors(), rel=1e-12)
    # Health columns: text as text, numbers as floats (empty fields NaN).
    assert set(run.health["mode"]) == {"finite_time"}
    assert set(run.health["gain_source"]) == {"fresh"}
    assert np.all(run.health["gain_age_ticks"] == 0)


def test_read_hil_report_of_a_committed_rehearsal():
    hil = sms.read_hil_report(ROOT / "docs" / "hil" / "1k10")
    report = hil["report"]
    assert (report["rate_hz"], report["ticks"], report["ticks_run"]) == (1000.0, 10000, 10000)
    # The README's rehearsal table: 1 kHz, 10 s, final max |q - q_ref| 0.0240.
    assert round(report["final_error"]["max_abs_q_error"], 4) == 0.0240
    assert list(hil["flight"]) == ["flight-0"]
    assert hil["trajectory"] is None and hil["timing"] is None  # not committed for this run


def test_a_malformed_csv_names_the_file_and_line(tmp_path):
    bad = tmp_path / "trajectory.csv"
    bad.write_text("t,q_a\n0,1\n0.001\n")
    with pytest.raises(sms.ScenarioError, match=r"trajectory\.csv: line 3: 1 fields, the header has 2"):
        sms.read_csv_columns(bad)
    with pytest.raises(sms.ScenarioError, match=r"summary\.json: cannot read"):
        sms.read_run(tmp_path)


def test_the_stubs_name_what_the_native_module_has():
    """Every public name of _native.pyi exists in the module, and every public name of the
    module is in the stubs (classes with their public methods and properties)."""
    stub = ast.parse((Path(sms.__file__).parent / "_native.pyi").read_text())
    native = sms._native
    top = {}
    for node in stub.body:
        if isinstance(node, ast.ClassDef):
            top[node.name] = {
                n.name if isinstance(n, ast.FunctionDef) else n.target.id
                for n in node.body
                if isinstance(n, (ast.FunctionDef, ast.AnnAssign)) and not getattr(n, "name", "_").startswith("__")
            }
        elif isinstance(node, ast.FunctionDef):
            top[node.name] = set()
        elif isinstance(node, ast.AnnAssign) and node.target.id.isupper() and node.target.id not in ("F64",):
            top[node.target.id] = set()
    public = {n for n in dir(native) if not n.startswith("_")}
    assert set(top) == public, (set(top) ^ public)
    for name, members in top.items():
        obj = getattr(native, name)
        have = {n for n in dir(obj) if not n.startswith("_")}
        assert members <= have, (name, members - have)
        if isinstance(obj, type):
            assert have - {"mro"} <= members, (name, have - members)


def _sms_mc(*args) -> None:
    import subprocess

    from conftest import sms_sim

    done = subprocess.run([str(sms_sim()), "mc", *map(str, args)], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr


def test_read_campaign_agrees_with_the_manifest_and_each_run(tmp_path):
    """A 3-run campaign of the smoke scenario: the merge's runs.csv against the plan's manifest
    (written by different code: `mc plan` draws, `mc merge` tabulates) and against each run's
    own summary.json; the counts of stats.json against the statuses."""
    out = tmp_path / "mc"
    _sms_mc("plan", ROOT / "scenarios" / "campaigns" / "smoke.toml", "--runs", 3, "--seed", 7, "--out", out)
    planned = sms.read_campaign(out)
    assert planned["runs"] is None and planned["stats"] is None and planned["summaries"] == {}
    _sms_mc("run", out, "--jobs", 1)
    _sms_mc("merge", out)
    mc = sms.read_campaign(out)
    assert mc["header"]["runs"] == len(mc["planned"]) == 3
    runs = mc["runs"]
    assert list(runs["index"]) == [0, 1, 2]
    assert list(runs["seed"]) == [p["seed"] for p in mc["planned"]]
    for k, p in enumerate(mc["planned"]):
        for name, value in p["values"].items():
            if isinstance(value, (int, float)):
                assert runs[name][k] == value, name
        assert mc["summaries"][k]["status"] == runs["status"][k]
        assert mc["summaries"][k]["seed"] == runs["seed"][k]
    stats = mc["stats"]
    assert stats["runs_merged"] == 3 and stats["missing"] == []
    count = {status: int(np.sum(runs["status"] == status)) for status in ("pass", "fail", "error")}
    assert (stats["pass"]["passes"], stats["fail"], stats["error"]) == (count["pass"], count["fail"], count["error"])
    assert stats["pass"]["runs"] == sum(count.values()) == 3
    assert mc["envelopes"]["t"][0] == 0.0


def test_read_campaign_refuses_a_directory_without_a_manifest(tmp_path):
    with pytest.raises(sms.ScenarioError, match="manifest.jsonl: cannot read"):
        sms.read_campaign(tmp_path)
