"""The maneuver set and the circle in Crazyflow (cf21B_500, so_rpy_rotor_drag): bang-bang with
the model :func:`bbmpc.identify` fits to one open-loop Crazyflow record (uncompensated, with
the identified second-order loop, and adaptive) against a PID tuned in Crazyflow by a coarse
grid and a refinement. No hand margin anywhere: the default 3 cm arrival margin."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any, Callable

from .. import crazyflow_sim as cs
from .. import maneuvers as mv
from .._bbmpc import Controller, Vehicle, plan_axis
from ..maneuvers import Maneuver
from ..pid import PidController, PidGains
from ..presets import PAPER_SET
from ..record import FlightRecord
from .common import ADAPTIVE, Row, fly_rows, lap_row, relative_to

CONTROLLERS = ("pid", "bangbang", "bangbang-2nd", "bangbang-adaptive")
"""``bangbang``: uncompensated on the identified vehicle; ``bangbang-2nd``: with the
identified second-order attitude loop as transition compensation; ``bangbang-adaptive``: the
same with online estimation of wind, drag and hover thrust (``ADAPTIVE``)."""

GRID = [(kp, kv) for kp in (1.0, 1.5, 2.0, 2.5, 3.0) for kv in (3.0, 4.0, 5.5, 7.0, 9.0)]
"""The coarse PID grid of ``bbmpc tune-pid --sim crazyflow`` (the refinement follows it)."""

PID_GAINS = PidGains(kp_pos=2.0, kp_vel=4.75)
"""``bbmpc tune-pid --sim crazyflow`` (coarse ``GRID`` and a refinement around its optimum,
over forward and sideways, 30°; 2.6 min): mean arrival 1.860 s with overshoot ≤ 0.009 m and
velocity error ≤ 0.048 m/s; the coarse optimum 2.0 / 5.5 took 1.985 s. Its neighbours toward
higher gains (kp_pos 2.125, kp_vel 4.375) break the accuracy limits, so it is the limit, not a
grid edge."""


def vehicle(tilt_deg: float = 30.0) -> Vehicle:
    """The identified vehicle (mass = what a thrust command buys, drag) at `tilt_deg`."""
    return cs.identified().vehicle(math.radians(tilt_deg), g=9.81)


def controller(
    kind: str,
    tilt_deg: float = 30.0,
    pid_gains: PidGains = PID_GAINS,
    adaptive: Mapping[str, Any] = ADAPTIVE,
) -> Any:
    """A controller by name (``CONTROLLERS``); ``bangbang-adaptive`` flies in the `adaptive`
    configuration (default ``ADAPTIVE``)."""
    veh = vehicle(tilt_deg)
    dt = 1.0 / cs.RATE
    if kind == "pid":
        return PidController(veh, pid_gains, dt=dt)
    if kind == "bangbang":
        return Controller(veh, dt=dt)
    if kind in ("bangbang-2nd", "bangbang-adaptive"):
        config = adaptive if kind == "bangbang-adaptive" else {}
        return Controller(veh, transition=cs.identified().transition(), dt=dt, **config)
    raise ValueError(f"unknown controller {kind!r}; known: {', '.join(CONTROLLERS)}")


def fly_set(
    tilt_deg: float = 30.0,
    names: Iterable[str] = PAPER_SET,
    controllers: Iterable[str] = CONTROLLERS,
    duration: float = 5.0,
    progress: Callable[[Iterable[Any]], Iterable[Any]] = lambda x: x,
) -> tuple[list[Row], dict[tuple[str, str], FlightRecord]]:
    """Table 3 in Crazyflow."""

    def fly(m: Maneuver, c: str, seed: int) -> FlightRecord:
        return cs.fly(controller(c, tilt_deg), m, duration=duration)

    return fly_rows(list(names), list(controllers), fly, 1, progress)


def optimum(name: str, tilt_deg: float = 30.0) -> float:
    """The instant-attitude minimum time [s] of the move's critical axis on the identified
    model, from rest (a lower bound no real attitude loop reaches)."""
    m = mv.get(name)
    e = [m.target.position[i] - m.start[i] for i in range(2)]
    i = 0 if abs(e[0]) >= abs(e[1]) else 1
    return float(plan_axis(0.0, 0.0, e[i], 0.0, vehicle(tilt_deg), tolerance=1e-6).eta)


def fly_circle(tilt_deg: float = 30.0, controllers: Iterable[str] = CONTROLLERS) -> list[dict[str, Any]]:
    m = mv.circle()
    out = []
    for c in controllers:
        rec = cs.fly(controller(c, tilt_deg), m)
        out.append(lap_row(c, rec, m))
    return out


def summary(rows: list[Row]) -> dict[str, Any]:
    """``maneuver/controller`` → 1 − arrival / the PID's arrival (positive = earlier)."""
    return {f"{r['maneuver']}/{r['controller']}": r["earlier_than_pid"] for r in relative_to(rows)}
