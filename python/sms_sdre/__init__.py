"""sms_sdre: the finite-time SDRE flight controller of the 20-DoF free-flying dual-arm space
manipulator (Scalvini et al., Acta Astronautica 2024) from Python.

- ``Controller``: the single-task regulator (gain solve and command each tick, the step
  ``sms-sim run`` flies); ``TwoTask``: the flight code's two-task law (a gain task and a
  command task sharing the lock-free hand-over).
- ``Health``, ``GainHealth``: the health of a step, a command, a gain solve, as typed objects
  (``Mode``, ``GainSource``, ``CarePath``, ``CareReport``, ``Margins``, ``StepErrorInfo``).
- ``Dynamics``: M, c, C, the SDC pair (A, B) and the ABA of any URDF the CLI accepts.
- ``simulate(scenario)``, ``Plant``: the closed loop of a scenario file, whole or one period at
  a time; ``read_run``, ``read_hil_report``, ``read_campaign``: the files the tools write.

State x = [q; qd] (40), q in the order of ``JOINT_NAMES``: base position (m), base XYZ Euler
angles (rad), right arm, left arm (rad). Commands u (20): base force (N, inertial frame),
torques on the Euler-angle coordinates and joint torques (N m). Arrays in and out are numpy
float64; shapes are checked (``ShapeError`` names the argument).
"""

from .errors import (
    BusyError,
    ConfigError,
    ModelError,
    ScenarioError,
    ShapeError,
    SmsError,
    StepFailed,
)
from ._native import (
    DOF,
    JOINT_NAMES,
    PAPER_F_OVER_Q,
    PAPER_Q_DIAG,
    PAPER_R_DIAG,
    PAPER_TARGET_Q,
    PAPER_TF,
    STATES,
    CarePath,
    CareReport,
    Controller,
    Dynamics,
    GainHealth,
    GainSource,
    Health,
    Margins,
    Mode,
    Plant,
    StepErrorInfo,
    TwoTask,
)
from .readers import read_campaign, read_csv_columns, read_hil_report, read_run, read_trajectory
from .run import GROUPS, Run, simulate

__all__ = [
    "BusyError",
    "CarePath",
    "CareReport",
    "ConfigError",
    "Controller",
    "DOF",
    "Dynamics",
    "GROUPS",
    "GainHealth",
    "GainSource",
    "Health",
    "JOINT_NAMES",
    "Margins",
    "Mode",
    "ModelError",
    "PAPER_F_OVER_Q",
    "PAPER_Q_DIAG",
    "PAPER_R_DIAG",
    "PAPER_TARGET_Q",
    "PAPER_TF",
    "Plant",
    "Run",
    "STATES",
    "ScenarioError",
    "ShapeError",
    "SmsError",
    "StepErrorInfo",
    "StepFailed",
    "TwoTask",
    "read_campaign",
    "read_csv_columns",
    "read_hil_report",
    "read_run",
    "read_trajectory",
    "simulate",
]
