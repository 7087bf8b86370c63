"""The result of a closed-loop run: ``simulate(scenario)`` and ``read_run(dir)`` both give one."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import _native

#: Coordinate groups of the 20-DoF robot (slices of q): base position (m), base XYZ Euler
#: angles (rad), right arm, left arm (rad).
GROUPS = {
    "base_position": slice(0, 3),
    "base_attitude": slice(3, 6),
    "right_arm": slice(6, 13),
    "left_arm": slice(13, 20),
}


@dataclass
class Run:
    """A run's time histories, one row per control period (the state at its start and the
    command held over it), SI units.

    ``t`` (K,), ``q``, ``qd``, ``u``, ``qdd`` (K, n); ``health`` a dict of (K,) arrays:
    ``mode`` (``Mode`` int values, -1 for none), ``source`` (``GainSource`` values, -1),
    ``gain_age_ticks`` (-1), ``care_path`` (``CarePath`` values, -1), the float figures
    ``gain_age_s``, ``care_residual_plus``, ``care_residual_minus``, ``lyapunov_residual``,
    ``margin_controllability``, ``margin_observability``, ``time_to_go`` (NaN for none) and
    ``error`` (a list of messages or None). ``final_q``, ``final_qd``: the state at the end;
    ``q_ref`` the target; ``failure`` why the run stopped early (None: it did not)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    u: np.ndarray
    qdd: np.ndarray
    health: dict[str, Any]
    final_q: np.ndarray
    final_qd: np.ndarray
    q_ref: np.ndarray
    joint_names: list[str]
    failure: str | None = None
    summary: dict[str, Any] | None = field(default=None)

    def final_errors(self) -> dict[str, float]:
        """Largest |q(T) - q_ref| per joint group (base position m, angles deg), as the
        final-error tables of ``sms-sim run`` give them."""
        err = np.abs(self.final_q - self.q_ref)
        out = {}
        for name, sl in GROUPS.items():
            e = float(np.max(err[sl]))
            out[name] = e if name == "base_position" else float(np.degrees(e))
        return out


def simulate(scenario: str | Path, check_margins: bool = False) -> Run:
    """Fly a scenario file's closed loop in process, as ``sms-sim run`` does (same controller
    step, same plant, same integrator: the same trajectory, bit for bit), and return its
    arrays. ``check_margins`` adds the PBH test of every step (costly; the trajectory does not
    change). Raises ScenarioError naming the file, field and value. The GIL is released
    during the run."""
    d = _native.simulate_raw(str(scenario), check_margins)
    return Run(**d)
