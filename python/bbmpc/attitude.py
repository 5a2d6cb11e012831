"""The inner attitude loop's response, the one place the plant's attitude laws live.

First order (the default simulator): each of roll and pitch tracks its command as
``θ̇ = clamp((θ_cmd − θ)/τ, −r, r)``: a first-order lag τ [s] (0 = none) bounded by a rate
limit r [rad/s] (0 = unlimited). The core's :class:`bbmpc.RateLimitedTransition` models the
same law for compensation.

Second order (RotorPy-, Crazyflie-like PD loops): ``θ̈ = ωn²·(θ_cmd − θ) − 2ζωn·θ̇`` with the
rate bounded by r; :class:`bbmpc.SecondOrderTransition` models it for compensation.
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


def track_second_order(
    angle: float, rate: float, cmd: float, natural_frequency: float, damping: float, max_rate: float, h: float
) -> tuple[float, float]:
    """Advance one attitude angle [rad] and its rate [rad/s] by `h` [s] under the
    second-order law (semi-implicit Euler; accurate for ωn·h ≪ 1)."""
    acc = natural_frequency**2 * (cmd - angle) - 2.0 * damping * natural_frequency * rate
    rate += h * acc
    if max_rate > 0:
        rate = max(-max_rate, min(max_rate, rate))
    return angle + h * rate, rate
