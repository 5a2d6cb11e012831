"""The PID gain sweep behind the baseline: the fastest mean arrival with PID-level accuracy
(overshoot ≤ 5 cm and velocity error ≤ 0.2 m/s on every maneuver flown)."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .. import maneuvers as mv
from ..maneuvers import Maneuver
from ..metrics import record_arrival_metrics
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


def best(points: Iterable[GridPoint]) -> GridPoint | None:
    """The accepted point with the earliest mean arrival."""
    ok = [p for p in points if p.accepted]
    return min(ok, key=lambda p: p.mean_arrival) if ok else None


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
    best_point = start
    flown: list[GridPoint] = []
    sp, sv = span
    n = points_per_axis
    halvings = 0
    for _ in range(max_rounds):
        if halvings >= rounds:
            break
        offsets = [2 * i / (n - 1) - 1 for i in range(n)]
        grid = [
            (round(best_point.kp_pos + a * sp, 4), round(best_point.kp_vel + b * sv, 4))
            for a in offsets
            for b in offsets
            if (a, b) != (0, 0) and best_point.kp_pos + a * sp > 0 and best_point.kp_vel + b * sv > 0
        ]
        points = sweep(grid, names, fly)
        flown += points
        centre = best_point
        best_point = best([best_point, *points]) or best_point
        on_edge = (
            abs(abs(best_point.kp_pos - centre.kp_pos) - sp) < 1e-9
            or abs(abs(best_point.kp_vel - centre.kp_vel) - sv) < 1e-9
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
