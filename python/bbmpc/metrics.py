"""Flight metrics, as in paper §6.3-6.4, defined precisely.

For a point-to-point flight from ``start`` to ``target`` (distance L, unit direction u, all
3-D), the along-track progress is ``s(t) = (p(t) − start)·u``.

* **arrival time**: the first sample time with ``s ≥ L − tolerance`` (default 5 cm).
* **overshoot**: ``max(0, max_t s(t) − L)`` [m].
* **velocity error**: ``‖v(t_p) − v_d·u‖`` [m/s] at the *passing* sample t_p: the first sample
  with ``s ≥ L`` if the target is crossed, else the sample of largest progress (where the
  vehicle stopped short). ``v_d`` is the desired target speed.
* **final error**: distance to the target at the last sample [m].
* **settled**: the final error ≤ 0.1 m and the distance stays ≤ 0.15 m over the last second.
* **arrival within a radius** (:func:`first_within`, the campaign's): the first sample time
  within ``radius`` of the target in 3-D distance.
* **settle time** (:func:`settle_time`): the first sample time from which the vehicle stays
  within ``radius`` (default 5 cm) of the target to the end of the record — "within 5 cm for
  good" — in 3-D or horizontal distance; NaN if the last sample is outside. A record that
  ends too soon after the move cannot show a later departure: fly well past the arrival.
* **settle time per component** (:func:`settle_components`): the settle time of each part of
  the error on its own — horizontally along the move, horizontally across it, vertically —
  so a late 3-D settle can be told apart: the component that settles last is what made it
  late.
* **overshoot beyond the target** (:func:`overshoot_metrics`, horizontal): along track,
  ``max(0, max_t s_h(t) − L_h)`` with the horizontal progress s_h and distance L_h; and the
  largest horizontal distance to the target over the samples past it (``s_h ≥ L_h``; 0 if
  it is never passed), which also counts the cross-track error there.

For waypoint flights (``bbmpc.maneuvers.circle``): a lap ends when the first waypoint of the
next lap becomes active (or the last waypoint is reached); **lap time** is the time between
lap ends (the first lap starts at t = 0); **minimum distance** to a waypoint is the smallest
distance to it while it is the active waypoint.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .record import FlightRecord


@dataclass
class ArrivalMetrics:
    arrival_time: float
    """[s]; NaN if never arrived."""
    overshoot: float
    """[m]"""
    velocity_error: float
    """[m/s]"""
    final_error: float
    """[m]"""
    settled: bool
    settle_time: float = float("nan")
    """[s] 3-D within the tolerance for good (:func:`settle_time`); NaN if never."""
    settle_time_horizontal: float = float("nan")
    """[s] the same, horizontally."""

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def along_track(
    position: np.ndarray, start: Sequence[float], target: Sequence[float]
) -> tuple[np.ndarray, float, np.ndarray]:
    """The along-track progress ``s`` [m] of each (N, 3) position, the track length L [m] and
    the unit direction u (see the module docs)."""
    p0 = np.asarray(start, dtype=float)
    pt = np.asarray(target, dtype=float)
    length = float(np.linalg.norm(pt - p0))
    if length == 0:
        raise ValueError("start and target coincide")
    u = (pt - p0) / length
    return (np.asarray(position, dtype=float) - p0) @ u, length, u


def first_within(time: np.ndarray, position: np.ndarray, target: Sequence[float], radius: float) -> float:
    """The first sample time [s] within `radius` [m] of `target` (NaN if never)."""
    d = np.linalg.norm(np.asarray(position, dtype=float) - np.asarray(target, dtype=float), axis=1)
    within = np.flatnonzero(d <= radius)
    return float(np.asarray(time)[within[0]]) if within.size else float("nan")


def _settle(time: np.ndarray, distance: np.ndarray, radius: float) -> float:
    """The first time of `time` from which every `distance` is ≤ `radius` (NaN if the last is not)."""
    outside = np.flatnonzero(distance > radius)
    if outside.size == 0:
        return float(time[0])
    last = int(outside[-1])
    return float(time[last + 1]) if last + 1 < time.size else float("nan")


def _settle_inputs(time: np.ndarray, position: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """`time` (N,) and `position` (N, 3) as float arrays, checked with `radius` > 0."""
    t = np.asarray(time, dtype=float)
    p = np.asarray(position, dtype=float)
    if t.ndim != 1 or p.shape != (t.size, 3) or t.size == 0:
        raise ValueError(f"expected time (N,) and position (N, 3), N >= 1; got {t.shape}, {p.shape}")
    if not (np.isfinite(radius) and radius > 0):
        raise ValueError(f"radius must be positive, got {radius}")
    return t, p


def settle_time(
    time: np.ndarray,
    position: np.ndarray,
    target: Sequence[float],
    radius: float = 0.05,
    horizontal: bool = False,
) -> float:
    """The first sample time [s] from which the (N, 3) `position` stays within `radius` [m] of
    `target` to the end of the record, in 3-D distance or, `horizontal`, in x-y; NaN if the
    last sample is outside (see the module docs)."""
    t, p = _settle_inputs(time, position, radius)
    k = 2 if horizontal else 3
    d = np.linalg.norm(p[:, :k] - np.asarray(target, dtype=float)[:k], axis=1)
    return _settle(t, d, radius)


@dataclass
class SettleComponents:
    """Settle times [s] of the parts of a move's error (NaN: that part never settles)."""

    along: float
    """Horizontally along the move (start to target)."""
    cross: float
    """Horizontally across the move."""
    vertical: float

    def last(self) -> str:
        """The part that settles last: "along", "cross" or "vertical" (one that never settles
        is last)."""
        times = {"along": self.along, "cross": self.cross, "vertical": self.vertical}
        return max(times, key=lambda k: times[k] if np.isfinite(times[k]) else np.inf)


def settle_components(
    time: np.ndarray,
    position: np.ndarray,
    start: Sequence[float],
    target: Sequence[float],
    radius: float = 0.05,
) -> SettleComponents:
    """The settle time (within `radius` [m] for good, see :func:`settle_time`) of each part of
    the error of a move from `start` to `target`: along and across its horizontal direction,
    and vertically. Each is at most the 3-D settle time. A move without horizontal extent
    counts its whole horizontal error as across."""
    t, p = _settle_inputs(time, position, radius)
    pt = np.asarray(target, dtype=float)
    e = p - pt
    d = pt[:2] - np.asarray(start, dtype=float)[:2]
    length = float(np.linalg.norm(d))
    u = d / length if length > 0 else np.array([1.0, 0.0])
    along = e[:, :2] @ u if length > 0 else np.zeros(t.size)
    cross = e[:, 1] * u[0] - e[:, 0] * u[1] if length > 0 else np.linalg.norm(e[:, :2], axis=1)
    return SettleComponents(
        _settle(t, np.abs(along), radius),
        _settle(t, np.abs(cross), radius),
        _settle(t, np.abs(e[:, 2]), radius),
    )


@dataclass
class Overshoot:
    along_track: float
    """[m] horizontally along the move past the target (0 if never past)."""
    beyond: float
    """[m] the largest horizontal distance to the target while past it (0 if never past)."""


def overshoot_metrics(position: np.ndarray, start: Sequence[float], target: Sequence[float]) -> Overshoot:
    """The horizontal overshoot of a move from `start` to `target` (see the module docs);
    `position` (N, 3). A move with no horizontal extent has none."""
    p = np.asarray(position, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"expected position (N, 3), got {p.shape}")
    p0 = np.asarray(start, dtype=float)[:2]
    pt = np.asarray(target, dtype=float)[:2]
    length = float(np.linalg.norm(pt - p0))
    if length == 0:
        return Overshoot(0.0, 0.0)
    s = (p[:, :2] - p0) @ ((pt - p0) / length)
    past = s >= length
    if not past.any():
        return Overshoot(0.0, 0.0)
    beyond = float(np.linalg.norm(p[past, :2] - pt, axis=1).max())
    return Overshoot(float(s.max() - length), beyond)


def arrival_metrics(
    time: np.ndarray,
    position: np.ndarray,
    velocity: np.ndarray,
    start: Sequence[float],
    target: Sequence[float],
    target_speed: float = 0.0,
    tolerance: float = 0.05,
) -> ArrivalMetrics:
    """Metrics of a point-to-point flight (see the module docs). Arrays: (N,), (N,3), (N,3)."""
    t = np.asarray(time, dtype=float)
    p = np.asarray(position, dtype=float)
    v = np.asarray(velocity, dtype=float)
    if t.ndim != 1 or p.shape != (t.size, 3) or v.shape != (t.size, 3):
        raise ValueError(
            f"expected time (N,), position and velocity (N, 3); got {t.shape}, {p.shape}, {v.shape}"
        )
    if t.size == 0:
        raise ValueError("empty flight")
    pt = np.asarray(target, dtype=float)
    s, length, u = along_track(p, start, target)
    reached = np.flatnonzero(s >= length - tolerance)
    arrival = float(t[reached[0]]) if reached.size else float("nan")
    crossed = np.flatnonzero(s >= length)
    i_pass = int(crossed[0]) if crossed.size else int(np.argmax(s))
    verr = float(np.linalg.norm(v[i_pass] - target_speed * u))
    dist = np.linalg.norm(p - pt, axis=1)
    last = t >= t[-1] - 1.0
    settled = bool(dist[-1] <= 0.1 and dist[last].max() <= 0.15)
    return ArrivalMetrics(
        arrival,
        max(0.0, float(s.max() - length)),
        verr,
        float(dist[-1]),
        settled,
        _settle(t, dist, tolerance),
        _settle(t, np.linalg.norm(p[:, :2] - pt[:2], axis=1), tolerance),
    )


def record_arrival_metrics(
    rec: FlightRecord,
    start: Sequence[float],
    target: Sequence[float],
    target_speed: float = 0.0,
    tolerance: float = 0.05,
) -> ArrivalMetrics:
    return arrival_metrics(rec.time, rec.position, rec.velocity, start, target, target_speed, tolerance)


@dataclass
class LapMetrics:
    lap_times: list[float]
    """[s] per completed lap."""
    min_distances: list[float]
    """[m] per waypoint, in flight order."""

    @property
    def mean_lap_time(self) -> float:
        return float(np.mean(self.lap_times)) if self.lap_times else float("nan")

    @property
    def mean_min_distance(self) -> float:
        return float(np.mean(self.min_distances)) if self.min_distances else float("nan")


def lap_metrics(rec: FlightRecord, waypoints: Sequence[Sequence[float]], lap_length: int) -> LapMetrics:
    """Lap times and per-waypoint minimum distances of a waypoint flight."""
    if lap_length < 1:
        raise ValueError("lap_length must be >= 1")
    wp = np.asarray(rec.waypoint)
    pts = np.asarray(waypoints, dtype=float)
    mins = []
    for i in range(len(pts)):
        active = np.flatnonzero(wp == i)
        if active.size == 0:
            break
        # Include the sample at which the next waypoint took over.
        idx = np.append(active, min(active[-1] + 1, len(wp) - 1))
        mins.append(float(np.linalg.norm(rec.position[idx] - pts[i], axis=1).min()))
    ends = []
    for lap in range(1, len(pts) // lap_length + 1):
        first_next = lap * lap_length
        if first_next < len(pts):
            hit = np.flatnonzero(wp >= first_next)
            if hit.size:
                ends.append(float(rec.time[hit[0]]))
        else:
            d = np.linalg.norm(rec.position - pts[-1], axis=1)
            hit = np.flatnonzero((wp == len(pts) - 1) & (d <= 0.1))
            if hit.size:
                ends.append(float(rec.time[hit[0]]))
    laps = list(np.diff([0.0] + ends))
    return LapMetrics([float(x) for x in laps], mins)
