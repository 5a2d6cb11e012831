"""bbmpc: bang-bang model predictive control for quadcopter position control.

Conventions: world frame x, y horizontal, z up; SI units, angles in radians. Positive pitch
accelerates toward +x and positive roll toward +y of the heading frame (paper Eq. 3-5).

The library is this package's top level (controller, simulator, records, metrics, PID,
maneuvers, plots, references); ``bbmpc.experiments`` holds the studies the CLI runs.
"""

from ._bbmpc import (
    AxisPlan,
    BbmpcError,
    Command,
    Controller,
    OnlineTransition,
    RateLimitedTransition,
    SecondOrderTransition,
    Vehicle,
    default_config,
    min_effort_tilt,
    plan_axis,
    predict,
)
from .identification import identify
from .transition import RegressionTransition


def _message_naming_the_argument(self: BaseException) -> str:
    """``str()`` of a BbmpcError raised while converting an argument starts with the
    argument's name (pyo3 records it as a note: "while processing 'tolerance'")."""
    text = ValueError.__str__(self)
    for note in getattr(self, "__notes__", ()):
        if isinstance(note, str) and note.startswith("while processing '") and note.endswith("'"):
            name = note[len("while processing '") : -1]
            if not text.startswith(name):
                return f"{name}: {text}"
    return text


BbmpcError.__str__ = _message_naming_the_argument  # type: ignore[method-assign,assignment]

__all__ = [
    "AxisPlan",
    "BbmpcError",
    "Command",
    "Controller",
    "OnlineTransition",
    "RateLimitedTransition",
    "RegressionTransition",
    "SecondOrderTransition",
    "Vehicle",
    "default_config",
    "identify",
    "min_effort_tilt",
    "plan_axis",
    "predict",
]
__version__ = "0.1.0"
