"""Type stubs of the native module (python/src/*.rs); the docstrings are the Rust ones."""

from __future__ import annotations

from os import PathLike
from typing import Any, Final

import numpy as np
import numpy.typing as npt

ArrayLike = npt.ArrayLike
F64 = npt.NDArray[np.float64]
StrPath = str | PathLike[str]

DOF: Final[int]  # 20
STATES: Final[int]  # 40
JOINT_NAMES: Final[list[str]]
PAPER_TF: Final[float]
PAPER_Q_DIAG: Final[list[float]]
PAPER_R_DIAG: Final[list[float]]
PAPER_F_OVER_Q: Final[float]
PAPER_TARGET_Q: Final[list[float]]

class Mode:
    """What the law is doing."""
    # Comparable with ints (int(m) is its value, in the order listed).

    FINITE_TIME: Final[Mode]
    STATION_KEEPING: Final[Mode]
    INFINITE_HORIZON: Final[Mode]
    LQR: Final[Mode]
    SAFE: Final[Mode]
    def __int__(self) -> int: ...

class GainSource:
    """Which gain a command used."""
    # Comparable with ints (int(m) is its value, in the order listed).

    FRESH: Final[GainSource]
    HELD: Final[GainSource]
    FALLBACK: Final[GainSource]
    def __int__(self) -> int: ...

class CarePath:
    """How the Riccati equation was solved."""
    # Comparable with ints (int(m) is its value, in the order listed).

    COLD: Final[CarePath]
    WARM: Final[CarePath]
    def __int__(self) -> int: ...

class StepErrorInfo:
    """Why a step or gain solve failed, or why the command is the safe command."""

    @property
    def kind(self) -> str:
        """"non_finite_state", "non_finite_time", "dynamics", "solver", "non_finite_command"
        or "no_gain"."""
    @property
    def message(self) -> str: ...
    @property
    def index(self) -> int | None:
        """The state entry for "non_finite_state"."""

class CareReport:
    """The Riccati figures of one solve."""

    @property
    def path(self) -> CarePath: ...
    @property
    def fallback(self) -> str | None:
        """Why the warm path was abandoned for the cold one."""
    @property
    def sign_iterations(self) -> int: ...
    @property
    def residual_plus(self) -> float | None: ...
    @property
    def iterations_plus(self) -> int | None: ...
    @property
    def residual_minus(self) -> float | None: ...
    @property
    def iterations_minus(self) -> int | None: ...

class Margins:
    """The paper's Conditions 1 and 2 (section 4.1) as margins in [0, 1]."""

    @property
    def controllability(self) -> float: ...
    @property
    def observability(self) -> float: ...

class Health:
    """Health of one control step (Controller.step) or one command (TwoTask.command)."""

    @property
    def mode(self) -> Mode: ...
    @property
    def error(self) -> StepErrorInfo | None: ...
    @property
    def care(self) -> CareReport | None: ...
    @property
    def lyapunov_residual(self) -> float | None: ...
    @property
    def margins(self) -> Margins | None: ...
    @property
    def time_to_go(self) -> float:
        """Tf - t, s (negative after Tf)."""
    @property
    def source(self) -> GainSource | None:
        """The gain the command applied (None: the safe command)."""
    @property
    def failed_solves(self) -> int: ...
    @property
    def gain_age_ticks(self) -> int | None:
        """Age of the newest solved gain held, control ticks since its state."""
    @property
    def gain_age_s(self) -> float | None: ...
    @property
    def ok(self) -> bool:
        """No error this step."""
    def raise_for_error(self) -> None:
        """Raise StepFailed when the step had an error."""

class GainHealth:
    """Health of one gain solve (TwoTask.gain_solve)."""

    @property
    def mode(self) -> Mode: ...
    @property
    def error(self) -> StepErrorInfo | None: ...
    @property
    def care(self) -> CareReport | None: ...
    @property
    def lyapunov_residual(self) -> float | None: ...
    @property
    def margins(self) -> Margins | None: ...
    @property
    def time_to_go(self) -> float: ...
    @property
    def serial(self) -> int | None:
        """Publication number of the gain published (1 for the first)."""
    @property
    def ok(self) -> bool: ...
    def raise_for_error(self) -> None: ...

class Controller:
    """The single-task finite-time SDRE regulator of the 20-DoF robot (gain solve and command
    each tick). x = [q; qd] (40), u (20)."""

    DOF: Final[int]
    STATES: Final[int]
    BYTES: Final[int]
    def __init__(
        self,
        *,
        q: ArrayLike | None = None,
        r: ArrayLike | None = None,
        f: ArrayLike | None = None,
        tf: float = 10.0,
        q_ref: ArrayLike | None = None,
        law: str = "finite_time_sdre",
        max_gain_age_s: float = 0.1,
        coriolis: str = "pseudo_inverse",
        model: StrPath | None = None,
    ) -> None:
        """From arrays (each left out is the paper's). Raises ShapeError, ConfigError."""
    @staticmethod
    def paper(law: str = "finite_time_sdre") -> Controller: ...
    @staticmethod
    def from_scenario(path: StrPath) -> Controller: ...
    def step(self, t: float, x: ArrayLike, out: F64 | None = None) -> tuple[F64, Health]:
        """One control step; the safe command (and health.error) for a bad state."""
    def arm(self, t: float, x: ArrayLike) -> None:
        """Arm at x: design the LQR fallback there, then solve the first gain (cold); raises
        StepFailed naming the stage that failed."""
    def reset(self) -> None: ...
    def gain(self) -> F64 | None:
        """X = R^-1 B' K of the last successful step (20 x 40)."""
    def riccati(self) -> F64 | None:
        """K of the last successful step (40 x 40)."""
    @property
    def last_step_ns(self) -> int:
        """Wall time of the last step's Rust call alone, ns (the overhead benchmark's reference)."""
    @property
    def x_ref(self) -> F64: ...
    @property
    def tf(self) -> float: ...
    @property
    def law(self) -> str: ...
    @property
    def joint_names(self) -> list[str]: ...

class TwoTask:
    """The flight code's two-task law: gain_solve (gain task, releases the GIL) and command
    (command task), sharing the lock-free hand-over."""

    def __init__(
        self,
        *,
        q: ArrayLike | None = None,
        r: ArrayLike | None = None,
        f: ArrayLike | None = None,
        tf: float = 10.0,
        q_ref: ArrayLike | None = None,
        law: str = "finite_time_sdre",
        max_gain_age_s: float = 0.1,
        coriolis: str = "pseudo_inverse",
        model: StrPath | None = None,
    ) -> None: ...
    @staticmethod
    def paper(law: str = "finite_time_sdre") -> TwoTask: ...
    @staticmethod
    def from_scenario(path: StrPath) -> TwoTask: ...
    def arm(self, tick: int, t: float, x: ArrayLike) -> None:
        """Arm at x: the LQR fallback, then the first gain (cold), which the command flies
        until a gain is published; raises StepFailed naming the stage that failed."""
    def set_compensation(
        self,
        *,
        solve_time: str = "snapshot",
        state: str = "snapshot",
        interpolation: str = "hold",
        latency_percentile: float = 0.9,
        latency_window: int = 16,
        latency_initial_s: float = 0.0,
        latency_max_s: float = 0.1,
    ) -> None:
        """The gain-freshness compensations (issue 25), before ``arm``: ``solve_time``
        "snapshot" | "expected_use", ``state`` "snapshot" | "sdc_model", ``interpolation``
        "hold" | "extrapolate", and the online latency estimate. ConfigError names a bad
        keyword and its value."""
    def gain_solve(self, tick: int, t: float, x: ArrayLike) -> GainHealth: ...
    def command(self, tick: int, t: float, x: ArrayLike, out: F64 | None = None) -> tuple[F64, Health]: ...
    def held_gain(self) -> F64 | None: ...
    @property
    def last_command_ns(self) -> int:
        """Wall time of the last command's Rust calls alone, ns."""
    @property
    def failed_solves(self) -> int: ...
    @property
    def tf(self) -> float: ...
    @property
    def law(self) -> str: ...

class Dynamics:
    """M, c, C, the SDC pair and the ABA of a URDF (0 to 64 joints; default: the built-in robot)."""

    def __init__(self, urdf: StrPath | None = None) -> None: ...
    @property
    def dof(self) -> int: ...
    @property
    def joint_names(self) -> list[str]: ...
    def mass_matrix(self, q: ArrayLike) -> F64: ...
    def coriolis_vector(self, q: ArrayLike, qd: ArrayLike) -> F64: ...
    def coriolis_matrix(self, q: ArrayLike, qd: ArrayLike, christoffel: bool = False) -> F64: ...
    def sdc(self, q: ArrayLike, qd: ArrayLike, christoffel: bool = False) -> tuple[F64, F64]: ...
    def aba(
        self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, gravity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ) -> F64: ...

class Plant:
    """A scenario's simulated spacecraft (ABA + its integrator, zero-order hold)."""

    @staticmethod
    def from_scenario(path: StrPath) -> Plant: ...
    @property
    def dt(self) -> float: ...
    @property
    def duration(self) -> float: ...
    def initial_state(self) -> tuple[F64, F64]: ...
    def step(self, q: ArrayLike, qd: ArrayLike, u: ArrayLike) -> tuple[F64, F64]: ...
    def acceleration(self, q: ArrayLike, qd: ArrayLike, u: ArrayLike) -> F64: ...

def simulate_raw(scenario: StrPath, check_margins: bool = False) -> dict[str, Any]: ...
