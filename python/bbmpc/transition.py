"""Transition-compensation modes (paper §5): the Rust classes, plus file loading for the
regression, which belongs on the Python side (TOML/JSON parsing)."""

from __future__ import annotations

import os

from . import _bbmpc
from ._bbmpc import OnlineTransition, RateLimitedTransition, SecondOrderTransition
from .transition_io import load_regression

__all__ = ["OnlineTransition", "RateLimitedTransition", "RegressionTransition", "SecondOrderTransition"]


class RegressionTransition(_bbmpc.RegressionTransition):
    """The paper's regression (Eq. 6): for each of forward, backward, sideways, three rows
    ``[xi0, xi_dTheta, xi_vi]`` for dt [s], dy [m], dv [m/s]."""

    @classmethod
    def preset(cls, name: str) -> RegressionTransition:
        """A named coefficient set. Only ``"bebop"`` (the thesis code's Parrot Bebop fit) exists."""
        base = _bbmpc.RegressionTransition.preset(name)
        return cls(base.forward, base.backward, base.sideways)

    @classmethod
    def from_file(cls, path: str | os.PathLike[str]) -> RegressionTransition:
        """Loads coefficients from a TOML or JSON file (layout in ``bbmpc.transition_io``)."""
        d = load_regression(path)
        return cls(d["forward"], d["backward"], d["sideways"])
