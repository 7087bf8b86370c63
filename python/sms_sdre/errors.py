"""The exceptions of sms_sdre. Every message names the argument or field and the value.

The argument errors are also ``ValueError`` (a wrong argument); ``BusyError`` is also a
``RuntimeError``. The native module raises these very classes.
"""


class SmsError(Exception):
    """Base of every error of sms_sdre."""


class ShapeError(SmsError, ValueError):
    """An array argument has the wrong shape or is not numbers (names the argument, both shapes)."""


class ConfigError(SmsError, ValueError):
    """A controller configuration that cannot be flown (names the field, entry and value)."""


class ScenarioError(SmsError, ValueError):
    """A scenario file, URDF or output directory that cannot be read (file, field, value)."""


class ModelError(SmsError, ValueError):
    """A model the dynamics cannot use, or a dynamics or plant call that failed on it."""


class StepFailed(SmsError):
    """A control step, gain solve or arming that failed (``Health.raise_for_error``, ``arm``)."""


class BusyError(SmsError, RuntimeError):
    """Another thread is in a call of the same task's part of this controller."""


__all__ = [
    "SmsError",
    "ShapeError",
    "ConfigError",
    "ScenarioError",
    "ModelError",
    "StepFailed",
    "BusyError",
]
