"""The PID gain sweeps behind the baselines: the fastest mean arrival with PID-level accuracy
(overshoot ≤ 5 cm and velocity error ≤ 0.2 m/s on every maneuver flown) — Table 3's PID — and
the earliest mean settle time (3-D within 5 cm for good, every move settling) over a set of
moves — the yardstick of ``bbmpc directions`` (:func:`tune_settle`). Both are a coarse grid,
then a refinement around its optimum that re-centres until the optimum is inside its grid."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Callable, Protocol, TypeVar

import numpy as np

from .. import maneuvers as mv
from ..maneuvers import Maneuver
from ..metrics import record_arrival_metrics, settle_time
from ..pid import PidGains
from ..record import FlightRecord

MAX_OVERSHOOT = 0.05
"""[m]"""
MAX_VELOCITY_ERROR = 0.2
"""[m/s]"""

OWN_GRID = [
    (kp, kv) for kp in (1.5, 2.0, 2.25, 2.5, 2.75, 3.0, 3.5) for kv in (4.0, 5.0, 6.0, 7.0, 8.0, 10.0)
]
"""(kp_pos, kp_vel) grid in this package's simulator (the historical sweep)."""
COARSE_GRID = [(kp, kv) for kp in (1.0, 2.0, 3.0, 4.0, 5.0, 6.0) for kv in (4.0, 7.0, 10.0, 14.0, 20.0)]
"""The coarse (kp_pos, kp_vel) grid the refinement starts from: wide enough that the
optimum is inside it, not at its edge."""
ALTITUDE_GRID = [(kz, kd) for kz in (4.0, 8.0, 12.0, 16.0, 24.0, 32.0) for kd in (2.0, 4.0, 6.0, 8.0, 12.0)]
"""The coarse (kp_z, kd_z) grid of the altitude loop's settle-time tuning (default 6, 4), also
its bound (ωn = √kp_z ≤ 5.7 rad/s): unbounded, the refinement runs off to kp_z 60–100 for
under 1.5 % of settle time, gains no noisy altitude estimate would allow."""
SLOW_ALTITUDE_GRID = [(kz, kd) for kz in (4.0, 8.0, 14.0, 24.0) for kd in (2.0, 4.0, 7.0, 11.0)]
"""The same, coarser, for RotorPy and Crazyflow (seconds per flight)."""
ROTORPY_GRID = [(kp, kv) for kp in (1.0, 1.5, 2.0, 2.5, 3.0) for kv in (3.0, 5.0, 7.0, 10.0)]
"""The coarse (kp_pos, kp_vel) grid in RotorPy (each flight costs about a second there)."""


@dataclass
class GridPoint:
    kp_pos: float
    kp_vel: float
    mean_arrival: float
    """[s]"""
    worst_overshoot: float
    """[m]"""
    worst_velocity_error: float
    """[m/s]"""

    @property
    def accepted(self) -> bool:
        return bool(
            self.worst_overshoot <= MAX_OVERSHOOT
            and self.worst_velocity_error <= MAX_VELOCITY_ERROR
            and np.isfinite(self.mean_arrival)
        )

    @property
    def score(self) -> float:
        """What the tuning minimises [s]."""
        return self.mean_arrival

    @property
    def coords(self) -> tuple[float, float]:
        """The tuned gain pair."""
        return (self.kp_pos, self.kp_vel)


@dataclass
class SettlePoint:
    """A gain set scored by the settle time over a set of moves; `pair` names the two gains
    searched (``kp_pos``, ``kp_vel`` or the altitude loop's ``kp_z``, ``kd_z``)."""

    gains: PidGains
    pair: tuple[str, str]
    mean_settle: float
    """[s] over the moves (NaN if one never settles)."""
    worst_settle: float
    """[s]"""
    unsettled: int
    """Moves that never settle within the radius."""

    @property
    def accepted(self) -> bool:
        return bool(self.unsettled == 0 and np.isfinite(self.mean_settle))

    @property
    def score(self) -> float:
        return self.mean_settle

    @property
    def coords(self) -> tuple[float, float]:
        return (getattr(self.gains, self.pair[0]), getattr(self.gains, self.pair[1]))


class Point(Protocol):
    @property
    def accepted(self) -> bool: ...

    @property
    def score(self) -> float: ...

    @property
    def coords(self) -> tuple[float, float]: ...


P = TypeVar("P", bound=Point)


def sweep(
    grid: Iterable[tuple[float, float]],
    names: Sequence[str],
    fly: Callable[[PidGains, Maneuver], FlightRecord],
) -> list[GridPoint]:
    """Flies every maneuver of `names` with every gain pair of `grid`."""
    out = []
    for kp, kv in grid:
        arr, over, verr = [], [], []
        for name in names:
            m = mv.get(name)
            met = record_arrival_metrics(fly(PidGains(kp_pos=kp, kp_vel=kv), m), m.start, m.target.position)
            arr.append(met.arrival_time)
            over.append(met.overshoot)
            verr.append(met.velocity_error)
        out.append(GridPoint(kp, kv, float(np.mean(arr)), float(np.max(over)), float(np.max(verr))))
    return out


def best(points: Iterable[P]) -> P | None:
    """The accepted point with the lowest score (the earliest mean arrival or settle time)."""
    ok = [p for p in points if p.accepted]
    return min(ok, key=lambda p: p.score) if ok else None


def refine(
    start: GridPoint,
    names: Sequence[str],
    fly: Callable[[PidGains, Maneuver], FlightRecord],
    span: tuple[float, float],
    rounds: int = 2,
    points_per_axis: int = 5,
    max_rounds: int = 8,
) -> tuple[GridPoint, list[GridPoint]]:
    """Refinement around `start`: a `points_per_axis`² grid over ± `span` (absolute, per
    gain) centred on the best accepted point so far. The span halves after each round whose
    optimum is inside its grid; an optimum on the grid's edge re-centres the next round at the
    same span, so the result is never at an edge (at most `max_rounds` rounds in all). Returns
    the optimum and every point flown."""

    def evaluate(grid: list[tuple[float, float]]) -> list[GridPoint]:
        return sweep(grid, names, fly)

    return refine_points(start, evaluate, span, rounds, points_per_axis, max_rounds)


def refine_points(
    start: P,
    evaluate: Callable[[list[tuple[float, float]]], list[P]],
    span: tuple[float, float],
    rounds: int = 2,
    points_per_axis: int = 5,
    max_rounds: int = 8,
    upper: tuple[float, float] = (math.inf, math.inf),
) -> tuple[P, list[P]]:
    """:func:`refine` for any scored point type: `evaluate` flies a list of gain pairs (the
    points' ``coords``), none above `upper`; an optimum at that bound counts as inside."""
    best_point = start
    flown: list[P] = []
    sp, sv = span
    n = points_per_axis
    halvings = 0
    for _ in range(max_rounds):
        if halvings >= rounds:
            break
        offsets = [2 * i / (n - 1) - 1 for i in range(n)]
        x, y = best_point.coords
        grid = [
            (round(x + a * sp, 4), round(y + b * sv, 4))
            for a in offsets
            for b in offsets
            if (a, b) != (0, 0) and 0 < x + a * sp <= upper[0] + 1e-9 and 0 < y + b * sv <= upper[1] + 1e-9
        ]
        points = evaluate(grid)
        flown += points
        centre = best_point
        best_point = best([best_point, *points]) or best_point
        (bx, by), (cx, cy) = best_point.coords, centre.coords
        on_edge = (abs(abs(bx - cx) - sp) < 1e-9 and bx < upper[0] - 1e-9) or (
            abs(abs(by - cy) - sv) < 1e-9 and by < upper[1] - 1e-9
        )
        if not on_edge:
            sp, sv = sp / 2, sv / 2
            halvings += 1
    return best_point, flown


def tune(
    names: Sequence[str],
    fly: Callable[[PidGains, Maneuver], FlightRecord],
    grid: Sequence[tuple[float, float]] = COARSE_GRID,
) -> tuple[GridPoint, list[GridPoint]]:
    """The refined-tuned PID: the coarse grid's optimum, then :func:`refine` around it over
    one coarse spacing each way (two rounds of 5 × 5). Raises if no coarse point is accepted."""
    coarse = sweep(grid, names, fly)
    start = best(coarse)
    if start is None:
        raise ValueError("no gain pair of the coarse grid meets the accuracy limits")
    kps = sorted({g[0] for g in grid})
    kvs = sorted({g[1] for g in grid})
    span = (_spacing(kps, start.kp_pos), _spacing(kvs, start.kp_vel))
    opt, fine = refine(start, names, fly, span)
    return opt, coarse + fine


def _spacing(values: list[float], at: float) -> float:
    """The larger grid spacing next to `at` in the sorted `values`."""
    i = values.index(at)
    gaps = [values[j + 1] - values[j] for j in (i - 1, i) if 0 <= j < len(values) - 1]
    return max(gaps) if gaps else abs(at) / 2


SETTLE_RADIUS = 0.05
"""[m] of the settle-time tuning: 3-D within 5 cm for good."""


def sweep_settle(
    grid: Iterable[tuple[float, float]],
    moves: Sequence[Maneuver],
    fly: Callable[[PidGains, Maneuver], FlightRecord],
    base: PidGains | None = None,
    pair: tuple[str, str] = ("kp_pos", "kp_vel"),
    radius: float = SETTLE_RADIUS,
) -> list[SettlePoint]:
    """Flies every move with `base` (default :class:`PidGains`: the native PID's integral
    terms included) with the two gains `pair` set to each point of `grid`, and scores the 3-D
    settle time within `radius`."""
    base = base or PidGains()
    out = []
    for a, b in grid:
        gains = replace(base, **{pair[0]: a, pair[1]: b})
        st = np.array([settle_time(*_tp(fly(gains, m)), m.target.position, radius) for m in moves])
        unsettled = int(np.sum(~np.isfinite(st)))
        worst = float(np.max(st)) if unsettled == 0 else float("nan")
        out.append(SettlePoint(gains, pair, float(np.mean(st)), worst, unsettled))
    return out


def tune_settle(
    moves: Sequence[Maneuver],
    fly: Callable[[PidGains, Maneuver], FlightRecord],
    grid: Sequence[tuple[float, float]] = COARSE_GRID,
    base: PidGains | None = None,
    pair: tuple[str, str] = ("kp_pos", "kp_vel"),
    points_per_axis: int = 5,
    bounded: bool = False,
) -> tuple[SettlePoint, list[SettlePoint]]:
    """The settle-time PID over `moves`: the gains `pair` of `base` set to the coarse `grid`'s
    point with the earliest mean settle time (every move settling), then :func:`refine_points`
    around it over one coarse spacing each way (at least two rounds of `points_per_axis`²,
    re-centred while the optimum is on the round's edge; `bounded`: never above the coarse
    grid's largest gains). Raises if no coarse point settles every move."""
    if not moves:
        raise ValueError("moves: give at least one maneuver to tune on")
    coarse = sweep_settle(grid, moves, fly, base, pair)
    start = best(coarse)
    if start is None:
        raise ValueError("no gain pair of the coarse grid settles every move")
    xs = sorted({g[0] for g in grid})
    ys = sorted({g[1] for g in grid})
    x, y = start.coords
    span = (_spacing(xs, x), _spacing(ys, y))

    def evaluate(g: list[tuple[float, float]]) -> list[SettlePoint]:
        return sweep_settle(g, moves, fly, base, pair)

    upper = (xs[-1], ys[-1]) if bounded else (math.inf, math.inf)
    opt, fine = refine_points(start, evaluate, span, points_per_axis=points_per_axis, upper=upper)
    return opt, coarse + fine


def on_edge(opt: Point, points: Iterable[Point], names: Sequence[str] = ("kp_pos", "kp_vel")) -> list[str]:
    """The gains (`names` of the pair) of `opt` at the bound of every point searched (empty:
    interior)."""
    pts = list(points)
    out = []
    for i, name in enumerate(names):
        values = [p.coords[i] for p in pts]
        if opt.coords[i] in (min(values), max(values)):
            out.append(name)
    return out


def _tp(rec: FlightRecord) -> tuple[np.ndarray, np.ndarray]:
    return rec.time, rec.position
