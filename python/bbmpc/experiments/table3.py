"""The main job: the paper's maneuver set and the circle with the PID, the bang-bang MPC and
the compensated bang-bang MPC in this package's simulator (Table 3 and the lap comparison)."""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import replace
from typing import Any, Callable

from .. import maneuvers as mv
from .._bbmpc import Vehicle
from ..maneuvers import Maneuver
from ..presets import PAPER_SET
from ..record import FlightRecord
from ..sim import SimConfig, Simulator
from .common import CONTROLLERS, Row, check_adaptive_changes, fly_rows, lap_row, make_controller


def fly_point_to_point(
    vehicle: Vehicle,
    sim: SimConfig,
    names: Iterable[str] = PAPER_SET,
    controllers: Iterable[str] = CONTROLLERS,
    seeds: int = 1,
    transition: str | None = None,
    progress: Callable[[Iterable[Any]], Iterable[Any]] = lambda x: x,
    estimation: bool = False,
    changes: tuple[tuple[str, Any], ...] = (),
) -> tuple[list[Row], dict[tuple[str, str], FlightRecord]]:
    """Each maneuver with each controller `seeds` times (noise seeds 0..seeds-1), mean metrics.
    `transition`, `estimation` and `changes` configure the bang-bang controllers
    (``make_controller``)."""
    check_adaptive_changes(dict(changes))

    def fly(m: Maneuver, c_name: str, seed: int) -> FlightRecord:
        cfg = replace(sim, seed=seed)
        ctrl = make_controller(c_name, vehicle, cfg, transition, estimation, changes)
        return Simulator(vehicle, cfg).fly(ctrl, m)

    return fly_rows(names, controllers, fly, seeds, progress, workers=os.cpu_count() or 1)


def fly_circle(
    vehicle: Vehicle,
    sim: SimConfig,
    controllers: Iterable[str] = CONTROLLERS,
    transition: str | None = None,
    estimation: bool = False,
    changes: tuple[tuple[str, Any], ...] = (),
) -> tuple[list[dict[str, Any]], dict[str, FlightRecord]]:
    """Three laps of the circle per controller: lap times and waypoint distances."""
    check_adaptive_changes(dict(changes))
    m = mv.circle()
    out = []
    recs = {}
    for c_name in controllers:
        ctrl = make_controller(c_name, vehicle, sim, transition, estimation, changes)
        rec = Simulator(vehicle, sim).fly(ctrl, m)
        recs[c_name] = rec
        out.append(lap_row(c_name, rec, m))
    return out, recs
