"""Shared fixtures: the repository's paths and one `sms-sim run` of the paper's regulation.

`sms-sim` is the binary of the main workspace (`cargo build --release -p plant-sim`); the CI
step builds it, and `SMS_SIM` may name another one. A missing binary fails the tests that need
it (it is not a reason to skip them)."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"
PAPER = SCENARIOS / "paper_regulation.toml"


def sms_sim() -> Path:
    exe = Path(os.environ.get("SMS_SIM", ROOT / "target" / "release" / "sms-sim"))
    if not exe.exists():
        pytest.fail(f"{exe}: not built (cargo build --release -p plant-sim --bin sms-sim, or set SMS_SIM)")
    return exe


@pytest.fixture(scope="session")
def paper_run_dir(tmp_path_factory) -> Path:
    """`sms-sim run scenarios/paper_regulation.toml --out DIR`, once per session."""
    out = tmp_path_factory.mktemp("paper_regulation")
    done = subprocess.run(
        [str(sms_sim()), "run", str(PAPER), "--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return out


def shortened(src: Path, dst_dir: Path, duration: float) -> Path:
    """A copy of scenario `src` with `duration` seconds (same directory semantics: the copy's
    `model`, if any, is made absolute)."""
    text = src.read_text()
    lines = []
    for line in text.splitlines():
        if line.startswith("duration"):
            line = f"duration = {duration}"
        lines.append(line)
    dst = dst_dir / src.name
    dst.write_text("\n".join(lines) + "\n")
    return dst
