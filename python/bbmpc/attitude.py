"""The inner attitude loop's response, the one place the plant's attitude law lives.

Each of roll and pitch tracks its command as ``θ̇ = clamp((θ_cmd − θ)/τ, −r, r)``: a
first-order lag τ [s] (0 = none) bounded by a rate limit r [rad/s] (0 = unlimited). The core's
:class:`bbmpc.RateLimitedTransition` models the same law analytically for compensation.
"""

from __future__ import annotations

import math

import numpy as np


def track(angle: float, cmd: float, tau: float, rate: float, h: float) -> float:
    """Advance one attitude angle [rad] by `h` [s] toward `cmd`: the lag exactly, then the
    rate limit."""
    err = cmd - angle
    step = err * -math.expm1(-h / tau) if tau > 0 else err
    if rate > 0:
        lim = rate * h
        step = max(-lim, min(lim, step))
    return angle + step


def step_response(start: float, cmd: float, tau: float, rate: float, h: float, n: int) -> np.ndarray:
    """The angle after each of `n` steps of `h` [s] from `start` toward a held `cmd`."""
    out = np.empty(n)
    angle = start
    for i in range(n):
        angle = track(angle, cmd, tau, rate, h)
        out[i] = angle
    return out
