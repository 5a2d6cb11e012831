"""Identification of the controller's model from any flight record with commanded and
measured attitude: RotorPy, Crazyflow, this package's simulator or a real log.

From a :class:`bbmpc.record.FlightRecord` (z up; attitude = measured roll, pitch, yaw;
command = commanded pitch, roll, thrust):

* **drag rate and disturbance**: the horizontal accelerations (finite differences of the
  velocity, in the heading frame) against Eq. 3/5 with the climb, ``a = (g + a_z)·tanθ − k·v
  + d``: linear least squares for k and a constant d per axis;
* **mass** (hover thrust): the vertical balance ``a_z = T·cosθ·cosφ/m − g − k·v_z``, linear
  least squares for 1/m;
* **attitude response**: per axis, the second-order loop of
  :class:`bbmpc.SecondOrderTransition` — ``θ̈ = ωn²·(G·θ_cmd(t − delay) − θ) − 2ζωn·θ̇``, the
  rate bounded — simulated along the recorded commands and fitted to the measured attitude by
  ``scipy.optimize.least_squares`` (trust-region reflective, bounded, several starts). The
  static gain G is reported; the compensation models G = 1 (a tilt-gain bias shows up as a
  disturbance instead);
* **coupling**: where the record flips both axes at once (a diagonal step), the same law is
  fitted to both axes together twice — each angle rate-limited on its own, and the rate
  vector (θ̇, φ̇) limited as one (the tilt turned as one rotation, as SO(3)/quaternion
  attitude controllers do) — and the loop is called coupled when that fits clearly better
  (:data:`COUPLING_MARGIN`). A record without such a step cannot tell the two apart: the
  loop is then reported as per-axis. ``rotorpy_sim.identification_record(diagonal=True)``
  and the simulator records here include one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ._bbmpc import (
    RateLimitedTransition,
    SecondOrderTransition,
    Vehicle,
    _tilt_first_order,
    _tilt_second_order,
)
from .record import FlightRecord

G = 9.80665


@dataclass
class AttitudeFit:
    natural_frequency: float
    """ωn [rad/s]"""
    damping: float
    """ζ"""
    max_rate: float
    """[rad/s]; 0 if the fit found no binding limit"""
    delay: float
    """[s]"""
    static_gain: float
    """G: a held command θ settles at G·θ"""
    rms: float
    """[rad]"""
    coupled: bool = False
    """The loop turns the tilt as one rotation (see the module docs)."""
    coupling_rms: tuple[float, float] | None = None
    """(per-axis, coupled) RMS [rad] of the two-axis fits, where the record decides it."""
    time_constant: float = 0.0
    """> 0: the loop is first order with this lag τ [s] and the rate limit `max_rate` (it
    fitted clearly better than the second-order law; ωn, ζ and the delay are then the
    second-order fit's, for reference)."""


COUPLING_MARGIN = 0.8
"""The coupled two-axis fit must leave at most this fraction of the per-axis fit's RMS."""

FIRST_ORDER_MARGIN = 1.0
"""A first-order rate-limited fit (three parameters) replaces the second-order one (five)
when it leaves at most this fraction of its RMS: the simpler law where it fits as well. An
overdamped second-order law imitates a lag, but its rate limit acts on another state: flown
with it, a first-order loop's moves overshot 10 cm (`bbmpc directions`)."""


@dataclass
class Identified:
    mass: float
    """[kg]"""
    drag_rate: float
    """k = Cd/m [1/s]"""
    disturbance: tuple[float, float]
    """Constant horizontal acceleration in the heading frame [m/s²] (wind·k, biases)."""
    attitude: AttitudeFit
    fit_rms: dict[str, float] = field(default_factory=dict)

    @property
    def drag_coefficient(self) -> float:
        """Cd [N·s/m]"""
        return self.drag_rate * self.mass

    def vehicle(self, max_tilt: float, g: float = G) -> Vehicle:
        return Vehicle(self.mass, self.drag_coefficient, max_tilt, g)

    def transition(self) -> SecondOrderTransition | RateLimitedTransition:
        """The compensation for the identified loop: rate-limited first order where that
        fitted (:data:`FIRST_ORDER_MARGIN`), else second order."""
        a = self.attitude
        if a.time_constant > 0:
            return RateLimitedTransition(a.max_rate, a.time_constant, coupled=a.coupled)
        return SecondOrderTransition(a.natural_frequency, a.damping, a.max_rate, a.delay, coupled=a.coupled)


def _heading(rec: FlightRecord, x: np.ndarray) -> np.ndarray:
    """World (N, 2) vectors in the heading frame of each sample."""
    yaw = rec.attitude[:, 2]
    c, s = np.cos(yaw), np.sin(yaw)
    return np.column_stack([c * x[:, 0] + s * x[:, 1], -s * x[:, 0] + c * x[:, 1]])


def _translation(rec: FlightRecord, g: float) -> tuple[float, float, tuple[float, float], dict[str, float]]:
    t, v = rec.time, rec.velocity
    a = np.gradient(v, t, axis=0)
    roll, pitch = rec.attitude[:, 0], rec.attitude[:, 1]
    lift = g + a[:, 2]
    vh, ah = _heading(rec, v[:, :2]), _heading(rec, a[:, :2])
    ux = lift * np.tan(pitch)
    uy = lift * np.tan(roll) / np.cos(pitch)
    # [k, dx, dy] from a − u = −k·v + d on both axes.
    n = len(t)
    A = np.zeros((2 * n, 3))
    A[:n, 0], A[n:, 0] = -vh[:, 0], -vh[:, 1]
    A[:n, 1], A[n:, 2] = 1.0, 1.0
    b = np.concatenate([ah[:, 0] - ux, ah[:, 1] - uy])
    (k, dx, dy), *_ = np.linalg.lstsq(A, b, rcond=None)
    horiz_rms = float(np.sqrt(np.mean((A @ np.array([k, dx, dy]) - b) ** 2)))
    # 1/m from a_z + g + k·v_z = T·cosθ·cosφ·(1/m).
    f = rec.command[:, 2] * np.cos(pitch) * np.cos(roll)
    y = a[:, 2] + g + k * v[:, 2]
    inv_m = float(f @ y / (f @ f))
    vert_rms = float(np.sqrt(np.mean((f * inv_m - y) ** 2)))
    return 1.0 / inv_m, float(k), (float(dx), float(dy)), {"horizontal": horiz_rms, "vertical": vert_rms}


def simulate_attitude(
    t: np.ndarray,
    command: np.ndarray,
    start: float,
    natural_frequency: float,
    damping: float,
    max_rate: float,
    delay: float,
    gain: float = 1.0,
) -> np.ndarray:
    """The second-order loop's angle at each sample time of `t`, driven by `command` delayed
    by `delay` (semi-implicit Euler with 4 sub-steps per sample): one axis of
    :func:`simulate_tilt`, per-axis bounded."""
    both = np.column_stack([command, np.zeros_like(command)])
    angles = simulate_tilt(t, both, np.array([start, 0.0]), natural_frequency, damping, max_rate, delay, gain)
    return angles[:, 0]


def simulate_tilt(
    t: np.ndarray,
    command: np.ndarray,
    start: np.ndarray,
    natural_frequency: float,
    damping: float,
    max_rate: float,
    delay: float,
    gain: float = 1.0,
    coupled: bool = False,
) -> np.ndarray:
    """Both angles (N, 2) of the second-order loop driven by `command` (N, 2) = (pitch, roll)
    delayed by `delay`: each rate bounded by `max_rate` on its own, or (`coupled`) the rate
    vector's norm (semi-implicit Euler with 4 sub-steps per sample; native,
    `bbmpc_sim::tilt_response`, which the fits call thousands of times — the Python loop it
    replaced is `tests/oracle.py::simulate_tilt_python`)."""
    delayed = np.column_stack([np.interp(t - delay, t, command[:, j], left=command[0, j]) for j in range(2)])
    return _tilt_second_order(
        np.ascontiguousarray(t, dtype=float),
        np.ascontiguousarray(delayed, dtype=float),
        (float(start[0]), float(start[1])),
        float(natural_frequency),
        float(damping),
        float(max_rate),
        float(gain),
        bool(coupled),
    )


def simulate_first_order(
    t: np.ndarray,
    command: np.ndarray,
    start: np.ndarray,
    time_constant: float,
    max_rate: float,
    gain: float = 1.0,
    coupled: bool = False,
) -> np.ndarray:
    """Both angles (N, 2) of the first-order loop ``θ̇ = clamp((G·θ_cmd − θ)/τ)`` driven by
    `command` (N, 2): the lag exactly over 4 sub-steps per sample, then the rate limit on each
    angle or (`coupled`) on the norm of the step (native, as :func:`simulate_tilt`; the Python
    loop is `tests/oracle.py::simulate_first_order_python`)."""
    return _tilt_first_order(
        np.ascontiguousarray(t, dtype=float),
        np.ascontiguousarray(command, dtype=float),
        (float(start[0]), float(start[1])),
        float(time_constant),
        float(max_rate),
        float(gain),
        bool(coupled),
    )


def fit_first_order(
    t: np.ndarray, command: np.ndarray, measured: np.ndarray, coupled_too: bool
) -> tuple[float, np.ndarray, bool]:
    """The first-order rate-limited law fitted to both axes: (RMS [rad], [τ, r, G], coupled),
    coupled only if `coupled_too` and by :data:`COUPLING_MARGIN`."""
    from scipy.optimize import least_squares

    fits = []
    for coupled in (False, True) if coupled_too else (False,):

        def residual(p: np.ndarray, coupled: bool = coupled) -> np.ndarray:
            tau, rate, gain = p
            return (
                simulate_first_order(t, command, measured[0], tau, rate, gain, coupled) - measured
            ).ravel()

        lo, hi = np.array([0.002, 0.5, 0.5]), np.array([0.5, 60.0, 1.5])
        r = least_squares(residual, np.array([0.04, 6.0, 1.0]), bounds=(lo, hi), x_scale=[0.02, 5, 0.1])
        fits.append((float(np.sqrt(np.mean(r.fun**2))), r.x, coupled))
    best = fits[0]
    if len(fits) == 2 and fits[1][0] <= COUPLING_MARGIN * fits[0][0]:
        best = fits[1]
    return best


def _shared_flips(command: np.ndarray, threshold: float = 0.1) -> bool:
    """Whether some sample steps both commanded angles by more than `threshold` [rad]."""
    step = np.abs(np.diff(command, axis=0))
    return bool(np.any((step[:, 0] > threshold) & (step[:, 1] > threshold)))


def fit_coupling(t: np.ndarray, command: np.ndarray, measured: np.ndarray, start: AttitudeFit) -> AttitudeFit:
    """Both axes of a record with diagonal flips: the per-axis and the coupled law fitted
    from `start` (the one-axis fit); the better one, coupled only by :data:`COUPLING_MARGIN`."""
    from scipy.optimize import least_squares

    fits = []
    for coupled in (False, True):

        def residual(p: np.ndarray, coupled: bool = coupled) -> np.ndarray:
            wn, zeta, rate, delay, gain = p
            sim = simulate_tilt(t, command, measured[0], wn, zeta, rate, delay, gain, coupled)
            return (sim - measured).ravel()

        lo = np.array([1.0, 0.1, 0.5, 0.0, 0.5])
        hi = np.array([120.0, 3.0, 60.0, 0.2, 1.5])
        rate0 = start.max_rate if start.max_rate > 0 else 20.0
        x0 = np.clip([start.natural_frequency, start.damping, rate0, start.delay, start.static_gain], lo, hi)
        r = least_squares(residual, x0, bounds=(lo, hi), x_scale=[10, 0.5, 5, 0.02, 0.1])
        fits.append((float(np.sqrt(np.mean(r.fun**2))), r.x))
    (rms_axis, x_axis), (rms_coupled, x_coupled) = fits
    coupled = rms_coupled <= COUPLING_MARGIN * rms_axis
    wn, zeta, rate, delay, gain = (float(v) for v in (x_coupled if coupled else x_axis))
    peak = float(np.max(np.linalg.norm(np.gradient(measured, t, axis=0), axis=1)))
    if rate > 1.5 * peak:
        rate = 0.0
    return AttitudeFit(
        wn, zeta, rate, delay, gain, min(rms_axis, rms_coupled), coupled, (rms_axis, rms_coupled)
    )


def fit_attitude(t: np.ndarray, command: np.ndarray, measured: np.ndarray) -> AttitudeFit:
    """Least-squares fit of the second-order loop (see the module docs) to one axis."""
    from scipy.optimize import least_squares

    def residual(p: np.ndarray) -> np.ndarray:
        wn, zeta, rate, delay, gain = p
        return simulate_attitude(t, command, measured[0], wn, zeta, rate, delay, gain) - measured

    lo = np.array([1.0, 0.1, 0.5, 0.0, 0.5])
    hi = np.array([120.0, 3.0, 60.0, 0.2, 1.5])
    best: Any = None
    for start in ([10.0, 0.7, 6.0, 0.01, 1.0], [25.0, 1.0, 20.0, 0.0, 1.0], [5.0, 0.5, 3.0, 0.05, 1.0]):
        r = least_squares(residual, np.array(start), bounds=(lo, hi), x_scale=[10, 0.5, 5, 0.02, 0.1])
        if best is None or r.cost < best.cost:
            best = r
    wn, zeta, rate, delay, gain = (float(x) for x in best.x)
    # A limit the flight never reached is not identified: report "none".
    peak = float(np.max(np.abs(np.gradient(measured, t))))
    if rate > 1.5 * peak:
        rate = 0.0
    rms = float(np.sqrt(np.mean(best.fun**2)))
    return AttitudeFit(wn, zeta, rate, delay, gain, rms)


def identify(rec: FlightRecord, g: float = G) -> Identified:
    """The controller's model of the vehicle that flew `rec` (see the module docs). The record
    needs tilt steps (flips) for the attitude fit and some horizontal speed for the drag."""
    n = len(rec.time)
    if n < 50:
        raise ValueError(f"identify: the record is too short ({n} samples, need >= 50)")
    for name in ("position", "velocity", "attitude", "command"):
        arr = getattr(rec, name)
        if arr.shape != (n, 3) or not np.all(np.isfinite(arr)):
            raise ValueError(f"identify: record.{name} must be ({n}, 3) and finite")
    if not (np.all(np.diff(rec.time) > 0) and math.isfinite(float(rec.time[-1]))):
        raise ValueError("identify: record.time must increase")
    mass, k, d, rms = _translation(rec, g)
    if not (mass > 0 and k > 0):
        raise ValueError(
            f"identify: the record does not determine mass and drag (got {mass:.3g} kg, k={k:.3g})"
        )
    # Fit the axis whose command moved most (the flips); pitch is command[:, 0], roll [:, 1].
    spans = [np.ptp(rec.command[:, 0]), np.ptp(rec.command[:, 1])]
    axis = int(np.argmax(spans))
    measured = rec.attitude[:, 1] if axis == 0 else rec.attitude[:, 0]
    att = fit_attitude(rec.time, rec.command[:, axis], measured)
    both, tilt = rec.command[:, :2], rec.attitude[:, [1, 0]]
    shared = _shared_flips(both)
    if shared:
        # The record decides whether the loop turns the tilt as one rotation.
        att = fit_coupling(rec.time, both, tilt, att)
    else:
        # The second-order fit on both axes, to compare like with like.
        att = replace(
            att,
            rms=float(
                np.sqrt(
                    np.mean(
                        (
                            simulate_tilt(
                                rec.time,
                                both,
                                tilt[0],
                                att.natural_frequency,
                                att.damping,
                                att.max_rate,
                                att.delay,
                                att.static_gain,
                            )
                            - tilt
                        )
                        ** 2
                    )
                )
            ),
        )
    fo_rms, (tau, rate, gain), fo_coupled = fit_first_order(rec.time, both, tilt, shared)
    if fo_rms <= FIRST_ORDER_MARGIN * att.rms:
        peak = float(np.max(np.abs(np.gradient(tilt, rec.time, axis=0))))
        att = replace(
            att,
            time_constant=float(tau),
            max_rate=0.0 if rate > 1.5 * peak else float(rate),
            static_gain=float(gain),
            rms=fo_rms,
            coupled=fo_coupled,
        )
    rms["attitude"] = att.rms
    return Identified(mass, k, d, att, rms)
