"""Theoretical references (paper §4, Table 1): minimum-time trajectories by direct multiple
shooting (CasADi + IPOPT) and minimum-snap polynomials, with the same vehicle limits.

Needs the optional extra: ``pip install "bbmpc[reference]"`` (CasADi). Minimum snap needs
only numpy.

Minimum time, two models (``model=``):

* ``"simplified"`` — the paper's: constant altitude, instantaneous attitude, |pitch| ≤ θmax,
  |roll| ≤ φmax, linear drag: ``ẍ = g·tanθ − k·ẋ``, ``ÿ = g·tanφ/cosθ − k·ẏ``. Here the
  bang-bang plan is the optimum.
* ``"full"`` — 3-D translation with collective thrust ≤ thrust-to-weight · m·g, roll and
  pitch driven by rates bounded by ``attitude_rate`` [rad/s] (starting and ending level),
  tilt within the same limits, altitude free within ``altitude_band`` [m] of the start and
  target. This is the "theoretical time optimum" the constant-altitude assumption departs from.

Both go from rest to rest through optional intermediate waypoints, whose speed is free.

:func:`arrival_bound` bounds what the arrival metric can show: the least time any
constant-altitude flight with a given attitude loop takes to first come within the tolerance
of its target, allowing a given overshoot.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._bbmpc import RateLimitedTransition, SecondOrderTransition, Vehicle


class MissingExtra(ImportError):
    """An optional dependency is not installed."""


def _casadi() -> Any:
    try:
        import casadi
    except ImportError as e:  # pragma: no cover - exercised only without the extra
        raise MissingExtra(
            'minimum-time references need CasADi: pip install "bbmpc[reference]" (or pip install casadi)'
        ) from e
    return casadi


@dataclass
class Trajectory:
    """A reference trajectory sampled on a time grid (world frame, z up)."""

    name: str
    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    tilt: np.ndarray
    """(pitch, roll) [rad] per sample."""
    duration: float
    solve_time: float = 0.0
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def switch_time(self) -> float:
        """The bang-bang switch of the pitch [s]: inside the first interval whose (piecewise
        constant) control is not saturated, at the instant that splits it into +max and −max
        with the same mean, ``t_i + h·(u_i + u_max)/(2·u_max)`` in tan-pitch."""
        u = np.tan(self.tilt[:-1, 0])
        umax = float(np.abs(u).max())
        if umax == 0:
            return float("nan")
        first = np.sign(u[0])
        idx = np.flatnonzero(first * u < umax * (1 - 1e-6))
        if idx.size == 0:
            return float("nan")
        i = int(idx[0])
        h = float(self.time[i + 1] - self.time[i])
        return float(self.time[i] + h * (first * u[i] + umax) / (2 * umax))


def _legs(start: Sequence[float], waypoints: Sequence[Sequence[float]]) -> list[np.ndarray]:
    pts = [np.asarray(start, float)] + [np.asarray(w, float) for w in waypoints]
    if any(p.shape != (3,) or not np.all(np.isfinite(p)) for p in pts):
        raise ValueError("start and waypoints must be finite 3-vectors")
    if any(np.linalg.norm(b - a) == 0 for a, b in zip(pts, pts[1:])):
        raise ValueError("consecutive waypoints must differ")
    return pts


def _full_dynamics(ca: Any, k: float, g: float, dx: float = 0.0, dy: float = 0.0) -> Any:
    """The full model's ẋ = f(x, u): x = [px, py, pz, vx, vy, vz, pitch, roll], u = [thrust/m,
    pitch rate, roll rate], linear drag, a constant horizontal disturbance (dx, dy)."""

    def f(x: Any, u: Any) -> Any:
        th, ph = x[6], x[7]
        a = ca.vertcat(
            u[0] * ca.cos(ph) * ca.sin(th) - k * x[3] + dx,
            u[0] * ca.sin(ph) - k * x[4] + dy,
            u[0] * ca.cos(ph) * ca.cos(th) - g - k * x[5],
        )
        return ca.vertcat(x[3], x[4], x[5], a, u[1], u[2])

    return f


def _shoot(opti: Any, f: Any, X: Any, U: Any, duration: Any, intervals: int) -> None:
    """Multiple shooting: one RK4 step per interval ties X[:, i+1] to X[:, i] under U[:, i]."""
    h = duration / intervals
    for i in range(intervals):
        x, u = X[:, i], U[:, i]
        k1 = f(x, u)
        k2 = f(x + h / 2 * k1, u)
        k3 = f(x + h / 2 * k2, u)
        k4 = f(x + h * k3, u)
        opti.subject_to(X[:, i + 1] == x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4))


def _solve(opti: Any, what: str, tol: float) -> tuple[Any, float]:
    """IPOPT, quiet; the solution and the solve time [s]. `expand` evaluates the problem as
    scalar expressions instead of the matrix graph Opti builds: the same NLP, 5× faster (the
    circle's minimum-time lap: 12.3 → 2.4 s)."""
    ipopt = {"print_level": 0, "max_iter": 3000, "tol": tol, "sb": "yes"}
    opti.solver("ipopt", {"print_time": False, "expand": True}, ipopt)
    t0 = time.perf_counter()
    try:
        sol = opti.solve()
    except RuntimeError as e:
        raise RuntimeError(f"{what} failed: {e}") from e
    return sol, time.perf_counter() - t0


def min_time(
    vehicle: Vehicle,
    start: Sequence[float],
    waypoints: Sequence[Sequence[float]],
    model: str = "simplified",
    intervals: int = 60,
    thrust_to_weight: float = 2.5,
    attitude_rate: float = 6.0,
    altitude_band: float = 1.0,
    pass_radius: float = 0.0,
    disturbance: Sequence[float] = (0.0, 0.0),
) -> Trajectory:
    """Minimum-time rest-to-rest trajectory through `waypoints` (the last is the target).

    ``pass_radius`` [m] > 0 lets the path pass intermediate waypoints within that distance, as
    the simulated controllers do when they switch to the next waypoint (§6.4's threshold).
    ``disturbance`` is a constant horizontal acceleration (x, y) [m/s²] acting throughout
    (wind k·w), the model the adaptive controller plans with."""
    ca = _casadi()
    if model not in ("simplified", "full"):
        raise ValueError(f"model must be 'simplified' or 'full', got {model!r}")
    if intervals < 4:
        raise ValueError("intervals must be >= 4")
    pts = _legs(start, waypoints)
    k, g = vehicle.drag_rate, vehicle.g
    if len(disturbance) != 2 or not all(math.isfinite(x) for x in disturbance):
        raise ValueError(f"disturbance must be two finite accelerations (x, y), got {disturbance!r}")
    dx, dy = (float(x) for x in disturbance)
    tp, tr = math.tan(vehicle.max_pitch), math.tan(vehicle.max_roll)
    full = model == "full"
    nx, nu = (8, 3) if full else (4, 2)

    def simplified(x: Any, u: Any) -> Any:
        # x = [px, py, vx, vy]; u = [tan(pitch), tan(roll)] (Eq. 3, 5: 1/cosθ = sqrt(1+tan²θ))
        return ca.vertcat(
            x[2], x[3], g * u[0] - k * x[2] + dx, g * u[1] * ca.sqrt(1 + u[0] ** 2) - k * x[3] + dy
        )

    f = _full_dynamics(ca, k, g, dx, dy) if full else simplified

    opti = ca.Opti()
    legs = len(pts) - 1
    T = opti.variable(legs)
    X = [opti.variable(nx, intervals + 1) for _ in range(legs)]
    U = [opti.variable(nu, intervals) for _ in range(legs)]
    opti.minimize(ca.sum1(T))
    for j in range(legs):
        _shoot(opti, f, X[j], U[j], T[j], intervals)
        opti.subject_to(opti.bounded(0.05, T[j], 60.0))
        pos = slice(0, 3) if full else slice(0, 2)
        dims = 3 if full else 2
        if j == 0:
            opti.subject_to(X[j][pos, 0] == pts[j][:dims])
        if j == legs - 1 or pass_radius <= 0:
            opti.subject_to(X[j][pos, -1] == pts[j + 1][:dims])
        else:
            gap = X[j][pos, -1] - pts[j + 1][:dims]
            opti.subject_to(ca.sumsqr(gap) <= pass_radius**2)
        if j > 0:
            opti.subject_to(X[j][:, 0] == X[j - 1][:, -1])
        if full:
            opti.subject_to(opti.bounded(0.0, U[j][0, :], thrust_to_weight * g))
            opti.subject_to(opti.bounded(-attitude_rate, U[j][1:, :], attitude_rate))
            opti.subject_to(opti.bounded(-vehicle.max_pitch, X[j][6, :], vehicle.max_pitch))
            opti.subject_to(opti.bounded(-vehicle.max_roll, X[j][7, :], vehicle.max_roll))
            lo = min(pts[0][2], pts[-1][2]) - altitude_band
            hi = max(pts[0][2], pts[-1][2]) + altitude_band
            opti.subject_to(opti.bounded(lo, X[j][2, :], hi))
        else:
            opti.subject_to(opti.bounded(-tp, U[j][0, :], tp))
            opti.subject_to(opti.bounded(-tr, U[j][1, :], tr))
    vel = slice(3, 6) if full else slice(2, 4)
    opti.subject_to(X[0][vel, 0] == 0)
    opti.subject_to(X[-1][vel, -1] == 0)
    if full:
        opti.subject_to(X[0][6:, 0] == 0)
    # Initial guess: straight lines at a modest speed, hover thrust.
    for j in range(legs):
        dist = float(np.linalg.norm(pts[j + 1] - pts[j]))
        opti.set_initial(T[j], max(0.5, 2.0 * math.sqrt(dist / (g * tp))))
        s = np.linspace(0, 1, intervals + 1)
        guess = np.zeros((nx, intervals + 1))
        dims = 3 if full else 2
        guess[:dims] = pts[j][:dims, None] + (pts[j + 1] - pts[j])[:dims, None] * s
        opti.set_initial(X[j], guess)
        if full:
            opti.set_initial(U[j][0, :], g)
    sol, solve_time = _solve(opti, f"minimum-time solve ({model})", 1e-9)
    times, P, V, A = [], [], [], []
    t_off = 0.0
    for j in range(legs):
        Tj = float(sol.value(T[j]))
        xs = np.atleast_2d(sol.value(X[j]))
        us = np.atleast_2d(sol.value(U[j]))
        tj = t_off + np.linspace(0, Tj, intervals + 1)
        sl = slice(0 if j == 0 else 1, None)
        times.append(tj[sl])
        if full:
            P.append(xs[0:3, sl].T)
            V.append(xs[3:6, sl].T)
            A.append(xs[6:8, sl].T)
        else:
            z = np.full(intervals + 1, pts[0][2])
            P.append(np.column_stack([xs[0], xs[1], z])[sl])
            V.append(np.column_stack([xs[2], xs[3], np.zeros(intervals + 1)])[sl])
            th = np.arctan(np.append(us[0], us[0, -1]))
            ph = np.arctan(np.append(us[1], us[1, -1]))
            A.append(np.column_stack([th, ph])[sl])
        t_off += Tj
    return Trajectory(
        f"min-time ({model})",
        np.concatenate(times),
        np.vstack(P),
        np.vstack(V),
        np.vstack(A),
        t_off,
        solve_time,
        {"legs": [float(sol.value(T[j])) for j in range(legs)]},
    )


STOP_LIMIT = 2.0
"""[s] Longest stop :func:`arrival_bound` considers after the arrival."""


def arrival_bound(
    vehicle: Vehicle,
    start: Sequence[float],
    target: Sequence[float],
    transition: RateLimitedTransition | SecondOrderTransition | None = None,
    tolerance: float = 0.05,
    overshoot: float = 0.0,
    disturbance: Sequence[float] = (0.0, 0.0),
    intervals: int = 80,
) -> Trajectory:
    """The least time [s] (``duration`` of the result) in which any flight from rest and level
    at `start` first comes within `tolerance` [m] of `target` along the move — the arrival of
    :func:`bbmpc.metrics.arrival_metrics` — and within `tolerance` across it, when it holds its
    altitude (vertical force m·g, the paper's premise), tilts through the attitude loop
    `transition`, and then stops within `tolerance` of the target, at most `overshoot` [m] past
    it. A yardstick for the arrival metric, which rewards overshoot: the bound with a flight's
    own overshoot is what any flight that goes no further could do. (The metric looks along
    the move only; without the condition across it the bound would fly both axes at full tilt
    along a diagonal and sort out the cross-track error after the arrival, which no flight
    that is steered to its target does.)

    `transition`: ``None`` (instantaneous attitude, the simplified model), a
    :class:`RateLimitedTransition` (first-order lag and rate limit) or a
    :class:`SecondOrderTransition` (its natural frequency, damping and rate limit); coupled
    ones bound the rate of the tilt vector's rotation instead of each axis'. The loop's tilt
    command is within the vehicle's limits; its pure delay is left out, so the bound stays a
    bound. Horizontal only: `start` and `target` are (x, y[, z]), z ignored; the heading is the
    world frame's (pitch toward +x). ``meta["stop"]`` is when the stop ends; two phases of
    `intervals` and `intervals` // 2 RK4 steps (direct multiple shooting, IPOPT)."""
    ca = _casadi()
    p0 = np.asarray(start, float)[:2]
    p1 = np.asarray(target, float)[:2]
    if p0.shape != (2,) or p1.shape != (2,) or not np.all(np.isfinite(np.r_[p0, p1])):
        raise ValueError("start and target must be finite (x, y[, z]) positions")
    length = float(np.linalg.norm(p1 - p0))
    for name, v in (("tolerance", tolerance), ("overshoot", overshoot)):
        if not (math.isfinite(v) and v >= 0):
            raise ValueError(f"{name} must be >= 0 m, got {v}")
    if not length > tolerance:
        raise ValueError(f"the move ({length:.3g} m) must be longer than the tolerance ({tolerance:g} m)")
    if len(disturbance) != 2 or not all(math.isfinite(x) for x in disturbance):
        raise ValueError(f"disturbance must be two finite accelerations (x, y), got {disturbance!r}")
    if intervals < 8:
        raise ValueError("intervals must be >= 8")
    if transition is not None and not isinstance(transition, (RateLimitedTransition, SecondOrderTransition)):
        raise ValueError(
            f"transition must be None, a RateLimitedTransition or a SecondOrderTransition, got {transition!r}"
        )
    k, g = vehicle.drag_rate, vehicle.g
    dx, dy = (float(x) for x in disturbance)
    limits = np.array([vehicle.max_pitch, vehicle.max_roll])
    u = (p1 - p0) / length
    across = np.array([-u[1], u[0]])
    second = isinstance(transition, SecondOrderTransition)
    rate = transition.max_rate if transition is not None else 0.0
    tau = transition.time_constant if isinstance(transition, RateLimitedTransition) else 0.0
    # State: position, velocity (relative to start), tilt (pitch, roll), and for a
    # second-order loop the tilt rates. Control: the tilt itself (instantaneous), its rate
    # (first-order), or the loop's command (second-order).
    nx = 8 if second else 6
    instantaneous = transition is None or (not second and rate <= 0 and tau <= 0)

    def f(x: Any, c: Any) -> Any:
        th, ph = (c[0], c[1]) if instantaneous else (x[4], x[5])
        acc = ca.vertcat(g * ca.tan(th) - k * x[2] + dx, g * ca.tan(ph) / ca.cos(th) - k * x[3] + dy)
        if instantaneous:
            return ca.vertcat(x[2], x[3], acc, 0, 0)
        if not second:
            return ca.vertcat(x[2], x[3], acc, c[0], c[1])
        wn, zeta = transition.natural_frequency, transition.damping  # type: ignore[union-attr]
        rates = ca.vertcat(x[6], x[7])
        return ca.vertcat(x[2], x[3], acc, rates, wn**2 * (c - x[4:6]) - 2 * zeta * wn * rates)

    def limits_of(opti: Any, X: Any, C: Any) -> None:
        if instantaneous or second:
            # The control is the tilt, or the loop's command: within the limits.
            for i in range(2):
                opti.subject_to(opti.bounded(-limits[i], C[i, :], limits[i]))
            if instantaneous:
                return
            w = X[6:8, :]
        else:
            # θ̇ = (θc − θ)/τ, rate-limited: the command within the limits keeps θ + τ·θ̇
            # there (exact for the independent loops, a relaxation for the coupled one).
            for i in range(2):
                opti.subject_to(opti.bounded(-limits[i], X[4 + i, :-1] + tau * C[i, :], limits[i]))
                opti.subject_to(opti.bounded(-limits[i], X[4 + i, :], limits[i]))
            w = C
        if rate > 0:
            if transition.coupled:  # type: ignore[union-attr]
                opti.subject_to(ca.sum1(w**2) <= rate**2)
            else:
                opti.subject_to(opti.bounded(-rate, w, rate))

    opti = ca.Opti()
    n, m = intervals, max(4, intervals // 2)
    T, T2 = opti.variable(), opti.variable()
    X, Y = opti.variable(nx, n + 1), opti.variable(nx, m + 1)
    C, D = opti.variable(2, n), opti.variable(2, m)
    for Z, W, dur, steps in ((X, C, T, n), (Y, D, T2, m)):
        _shoot(opti, f, Z, W, dur, steps)
        limits_of(opti, Z, W)
        opti.subject_to(opti.bounded(-1.2, Z[4:6, :], 1.2))  # tan stays finite
    opti.subject_to(X[:, 0] == 0)
    opti.subject_to(Y[:, 0] == X[:, n])
    rel = length - tolerance
    opti.subject_to(ca.dot(X[0:2, n], u) == rel)
    opti.subject_to(opti.bounded(-tolerance, ca.dot(X[0:2, n], across), tolerance))
    for i in range(m + 1):
        opti.subject_to(ca.dot(Y[0:2, i], u) <= length + overshoot)
    opti.subject_to(ca.dot(Y[0:2, m], u) >= rel)
    opti.subject_to(opti.bounded(-tolerance, ca.dot(Y[0:2, m], across), tolerance))
    opti.subject_to(Y[2:4, m] == 0)
    opti.subject_to(opti.bounded(0.01, T, 60.0))
    # The stop: short (from the speeds a 5 cm stop allows, well under a second), bounded so
    # that its steps stay fine enough to check the overshoot between them.
    opti.subject_to(opti.bounded(0.01, T2, STOP_LIMIT))
    opti.minimize(T)
    guess_t = max(0.3, 2.0 * math.sqrt(length / (g * math.tan(limits.min()))))
    opti.set_initial(T, guess_t)
    opti.set_initial(T2, 0.3 * guess_t)
    gx = np.zeros((nx, n + 1))
    gx[0:2] = np.outer(u * rel, np.linspace(0, 1, n + 1))
    opti.set_initial(X, gx)
    gy = np.zeros((nx, m + 1))
    gy[0:2] = (u * rel)[:, None]
    opti.set_initial(Y, gy)
    sol, solve_time = _solve(opti, "arrival bound", 1e-9)
    t1, t2 = float(sol.value(T)), float(sol.value(T2))
    xs = np.hstack([np.atleast_2d(sol.value(X)), np.atleast_2d(sol.value(Y))[:, 1:]])
    times = np.concatenate([np.linspace(0, t1, n + 1), t1 + np.linspace(0, t2, m + 1)[1:]])
    if instantaneous:
        cs = np.hstack([np.atleast_2d(sol.value(C)), np.atleast_2d(sol.value(D))])
        tilt = np.column_stack([np.append(cs[0], cs[0, -1]), np.append(cs[1], cs[1, -1])])
    else:
        tilt = xs[4:6].T
    z = float(np.asarray(start, float)[2]) if len(start) > 2 else 0.0
    return Trajectory(
        "arrival bound",
        times,
        np.column_stack([p0[0] + xs[0], p0[1] + xs[1], np.full(times.size, z)]),
        np.column_stack([xs[2], xs[3], np.zeros(times.size)]),
        tilt,
        t1,
        solve_time,
        {"stop": t1 + t2, "tolerance": tolerance, "overshoot": overshoot},
    )


def min_time_lap(
    vehicle: Vehicle,
    gates: Sequence[Sequence[float]] | np.ndarray,
    radii: Sequence[float] | np.ndarray,
    normals: Sequence[Sequence[float]] | np.ndarray | None = None,
    intervals: int = 20,
    thrust_to_weight: float = 2.5,
    attitude_rate: float = 6.0,
    altitude_band: float = 1.0,
    hold_altitude: bool = False,
) -> Trajectory:
    """The minimum-time *flying* lap through closed-loop `gates` (full model, see the module
    docs): leg i runs from gate i to gate i+1 (the last back to gate 0), each gate is passed
    within its radius (a ball around the centre; moving along its normal, if given), and the
    lap is periodic — position, velocity, attitude at its end equal those at its start — so
    its duration is what every lap of a long race can take at best. `intervals` per leg.

    The altitude stays within `altitude_band` [m] of the lowest and highest gate; with
    `hold_altitude`, each leg stays between the altitudes of its two gates instead (no dip or
    climb beyond them: a flat track is flown at its altitude) — the lap of a controller whose
    altitude hold aims at each gate's altitude, as the bang-bang controller's does."""
    ca = _casadi()
    pts = [np.asarray(g, float) for g in gates]
    n = len(pts)
    if n < 2 or any(p.shape != (3,) or not np.all(np.isfinite(p)) for p in pts):
        raise ValueError("gates must be at least 2 finite 3-vectors")
    if len(radii) != n or not all(math.isfinite(r) and r > 0 for r in radii):
        raise ValueError("radii must be one positive radius per gate")
    if intervals < 4:
        raise ValueError("intervals must be >= 4")
    if not (math.isfinite(altitude_band) and altitude_band >= 0):
        raise ValueError(f"altitude_band must be >= 0 m, got {altitude_band}")
    k, g = vehicle.drag_rate, vehicle.g
    nx = 8
    f = _full_dynamics(ca, k, g)

    opti = ca.Opti()
    T = opti.variable(n)
    X = [opti.variable(nx, intervals + 1) for _ in range(n)]
    U = [opti.variable(3, intervals) for _ in range(n)]
    opti.minimize(ca.sum1(T))
    zs = [p[2] for p in pts]
    lo, hi = min(zs) - altitude_band, max(zs) + altitude_band
    for j in range(n):
        _shoot(opti, f, X[j], U[j], T[j], intervals)
        opti.subject_to(opti.bounded(0.05, T[j], 60.0))
        # Gate j at the start of leg j; the next leg starts where this one ends (the last
        # leg's end is the first's start: a periodic lap).
        opti.subject_to(ca.sumsqr(X[j][0:3, 0] - pts[j]) <= float(radii[j]) ** 2)
        if normals is not None:
            opti.subject_to(ca.dot(X[j][3:6, 0], np.asarray(normals[j], float)) >= 0)
        opti.subject_to(X[(j + 1) % n][:, 0] == X[j][:, -1])
        opti.subject_to(opti.bounded(0.0, U[j][0, :], thrust_to_weight * g))
        opti.subject_to(opti.bounded(-attitude_rate, U[j][1:, :], attitude_rate))
        opti.subject_to(opti.bounded(-vehicle.max_pitch, X[j][6, :], vehicle.max_pitch))
        opti.subject_to(opti.bounded(-vehicle.max_roll, X[j][7, :], vehicle.max_roll))
        if hold_altitude:
            z0, z1 = zs[j], zs[(j + 1) % n]
            opti.subject_to(opti.bounded(min(z0, z1), X[j][2, :], max(z0, z1)))
        else:
            opti.subject_to(opti.bounded(lo, X[j][2, :], hi))
    # Initial guess: the polygon at 3 m/s, hover thrust, level.
    for j in range(n):
        a, b = pts[j], pts[(j + 1) % n]
        d = float(np.linalg.norm(b - a))
        opti.set_initial(T[j], max(0.2, d / 3.0))
        s = np.linspace(0, 1, intervals + 1)
        guess = np.zeros((nx, intervals + 1))
        guess[0:3] = a[:, None] + (b - a)[:, None] * s
        guess[3:6] = ((b - a) / max(d, 1e-9) * 3.0)[:, None]
        opti.set_initial(X[j], guess)
        opti.set_initial(U[j][0, :], g)
    sol, solve_time = _solve(opti, "minimum-time lap solve", 1e-8)
    times, P, V, A = [], [], [], []
    t_off = 0.0
    for j in range(n):
        Tj = float(sol.value(T[j]))
        xs = np.atleast_2d(sol.value(X[j]))
        sl = slice(0 if j == 0 else 1, None)
        times.append((t_off + np.linspace(0, Tj, intervals + 1))[sl])
        P.append(xs[0:3, sl].T)
        V.append(xs[3:6, sl].T)
        A.append(xs[6:8, sl].T)
        t_off += Tj
    return Trajectory(
        "min-time lap (full, altitude held)" if hold_altitude else "min-time lap (full)",
        np.concatenate(times),
        np.vstack(P),
        np.vstack(V),
        np.vstack(A),
        t_off,
        solve_time,
        {"legs": [float(sol.value(T[j])) for j in range(n)]},
    )


# ---------------------------------------------------------------------------------------------
# Minimum snap: piecewise 7th-order polynomials, equality-constrained QP solved via its KKT system.
# ---------------------------------------------------------------------------------------------

_ORDER = 8  # coefficients per segment (degree 7)


def _basis(t: float, deriv: int) -> np.ndarray:
    """Row of d^deriv/dt^deriv [1, t, ..., t^7]."""
    row = np.zeros(_ORDER)
    for n in range(deriv, _ORDER):
        row[n] = math.factorial(n) / math.factorial(n - deriv) * t ** (n - deriv)
    return row


def _snap_cost(T: float) -> np.ndarray:
    """Hessian of ∫0^T (x'''')² dt for one segment."""
    Q = np.zeros((_ORDER, _ORDER))
    for i in range(4, _ORDER):
        for j in range(4, _ORDER):
            ci = math.factorial(i) / math.factorial(i - 4)
            cj = math.factorial(j) / math.factorial(j - 4)
            p = i + j - 7
            Q[i, j] = ci * cj * T**p / p
    return Q


def _min_snap_1d(points: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Coefficients (segments × 8) of the minimum-snap curve through `points` at segment
    durations `times`, at rest (v = a = j = 0) at both ends, C^6 at interior waypoints."""
    n = len(times)
    N = n * _ORDER
    Q = np.zeros((N, N))
    for s, T in enumerate(times):
        Q[s * _ORDER : (s + 1) * _ORDER, s * _ORDER : (s + 1) * _ORDER] = _snap_cost(T)
    rows, rhs = [], []

    def add(
        seg: int, t: float, d: int, value: float, sign: float = 1.0, other: tuple[int, float] | None = None
    ) -> None:
        r = np.zeros(N)
        r[seg * _ORDER : (seg + 1) * _ORDER] = sign * _basis(t, d)
        if other is not None:
            r[other[0] * _ORDER : (other[0] + 1) * _ORDER] -= _basis(other[1], d)
        rows.append(r)
        rhs.append(value)

    for d in range(4):
        add(0, 0.0, d, points[0] if d == 0 else 0.0)
        add(n - 1, times[-1], d, points[-1] if d == 0 else 0.0)
    for s in range(n - 1):
        add(s, times[s], 0, points[s + 1])
        for d in range(0, 7):
            add(s, times[s], d, 0.0, other=(s + 1, 0.0))
    A = np.array(rows)
    b = np.array(rhs)
    kkt = np.block([[2 * Q, A.T], [A, np.zeros((len(b), len(b)))]])
    sol = np.linalg.lstsq(kkt, np.concatenate([np.zeros(N), b]), rcond=None)[0]
    return sol[:N].reshape(n, _ORDER)


def _evaluate(coef: np.ndarray, times: np.ndarray, t: np.ndarray, deriv: int) -> np.ndarray:
    edges = np.concatenate([[0.0], np.cumsum(times)])
    seg = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(times) - 1)
    tau = t - edges[seg]
    out = np.zeros_like(t)
    for n in range(deriv, _ORDER):
        out += coef[seg, n] * math.factorial(n) / math.factorial(n - deriv) * tau ** (n - deriv)
    return out


def _tilts(acc: np.ndarray, vel: np.ndarray, vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray]:
    """Pitch, roll (heading = world) and specific thrust needed to fly acc with drag."""
    f = acc + vehicle.drag_rate * vel + np.array([0.0, 0.0, vehicle.g])
    norm = np.linalg.norm(f, axis=1)
    b = f / norm[:, None]
    roll = np.arcsin(np.clip(b[:, 1], -1, 1))
    pitch = np.arctan2(b[:, 0], b[:, 2])
    return np.column_stack([pitch, roll]), norm


def min_snap(
    vehicle: Vehicle,
    start: Sequence[float],
    waypoints: Sequence[Sequence[float]],
    thrust_to_weight: float = 2.5,
    samples_per_second: int = 500,
    rel_tol: float = 1e-4,
) -> Trajectory:
    """Minimum-snap trajectory through `waypoints`, time-scaled to the shortest duration that
    keeps pitch, roll and thrust within the limits at every sample. Segment times are
    proportional to leg length (the allocation is fixed; only the total time is optimised)."""
    pts = np.array(_legs(start, waypoints))
    lengths = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    shape = lengths / lengths.sum()
    coef0 = [_min_snap_1d(pts[:, d], shape) for d in range(3)]  # unit total time

    def sample(total: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        times = shape * total
        t = np.linspace(0, total, max(50, int(total * samples_per_second)))
        tt = t / total  # evaluate the unit-time curve, then scale derivatives
        P = np.column_stack([_evaluate(coef0[d], shape, tt, 0) for d in range(3)])
        V = np.column_stack([_evaluate(coef0[d], shape, tt, 1) for d in range(3)]) / total
        A = np.column_stack([_evaluate(coef0[d], shape, tt, 2) for d in range(3)]) / total**2
        del times
        return t, P, V, A

    def feasible(total: float) -> bool:
        _, _, V, A = sample(total)
        tilt, thrust = _tilts(A, V, vehicle)
        return bool(
            np.all(np.abs(tilt[:, 0]) <= vehicle.max_pitch)
            and np.all(np.abs(tilt[:, 1]) <= vehicle.max_roll)
            and np.all(thrust <= thrust_to_weight * vehicle.g)
        )

    t0 = time.perf_counter()
    lo, hi = 0.05, 1.0
    while not feasible(hi):
        lo, hi = hi, hi * 2
        if hi > 1e4:
            raise RuntimeError("no feasible minimum-snap duration below 10^4 s")
    for _ in range(200):
        if hi - lo <= rel_tol * hi:
            break
        mid = 0.5 * (lo + hi)
        if feasible(mid):
            hi = mid
        else:
            lo = mid
    t, P, V, A = sample(hi)
    tilt, _ = _tilts(A, V, vehicle)
    return Trajectory(
        "min-snap",
        t,
        P,
        V,
        tilt,
        hi,
        time.perf_counter() - t0,
        {"feasible": feasible, "segment_times": list(shape * hi)},
    )
