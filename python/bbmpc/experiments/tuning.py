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
"""(kp_pos, kp_vel) grid in this package's simulator."""
ROTORPY_GRID = [(1.4, 3.5), (1.8, 5.0), (2.0, 5.0), (2.0, 6.0), (2.2, 6.0), (2.5, 8.0)]
"""(kp_pos, kp_vel) grid in RotorPy (each flight costs seconds there)."""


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
