"""The maneuver set and the circle in RotorPy: bang-bang (uncompensated, model-based from
identified parameters, online RLS) against a PID tuned in RotorPy and RotorPy's own SE3
controller on its minimum-snap trajectory at the same tilt limit."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any, Callable

from .. import maneuvers as mv
from .. import rotorpy_sim as rs
from .._bbmpc import Controller, OnlineTransition, RateLimitedTransition, Vehicle
from ..maneuvers import Maneuver
from ..pid import PidController, PidGains
from ..presets import PAPER_SET
from ..record import FlightRecord
from .common import ADAPTIVE, Row, fly_rows, lap_row, relative_to

CONTROLLERS = (
    "pid",
    "bangbang",
    "bangbang-comp",
    "bangbang-online",
    "bangbang-2nd",
    "bangbang-adaptive",
    "se3-minsnap",
)
"""``bangbang-comp``: the first-order model with the 0.15 m hand margin; ``bangbang-2nd``:
the second-order loop ``bbmpc.identify`` fits to an open-loop RotorPy record, at the default
margin; ``bangbang-adaptive``: the same with online estimation of wind, drag and hover thrust."""

# Found by `bbmpc tune-pid --sim rotorpy` (Hummingbird, 30°; coarse grid and refinement, ~4 min):
# the fastest gains with overshoot <= 5 cm and velocity error <= 0.2 m/s on forward and
# sideways, mean arrival 1.870 s (the earlier small-grid choice 2.0 / 5.0: 1.978 s). The
# Crazyflie entry is untuned (its attitude loop is too slow for this comparison).
PID_GAINS = {"hummingbird": PidGains(kp_pos=2.125, kp_vel=5.5), "crazyflie": PidGains(kp_pos=1.1, kp_vel=3.5)}


def setup(vehicle: str, tilt_deg: float) -> tuple[Vehicle, rs.Identified]:
    """Identify the RotorPy vehicle and build the controller's model from it."""
    idn = rs.identify(vehicle, tilt=math.radians(tilt_deg))
    return Vehicle(idn.mass, idn.drag_coefficient, math.radians(tilt_deg), 9.81), idn


# Aim-short margin of the compensated controllers in RotorPy [m]. RotorPy's attitude loop is a
# second-order PD that the rate-limited first-order model captures only roughly, so the braking
# prediction keeps ~0.2 m of error; measured on forward/sideways: 0.03 m (the default
# elsewhere) overshoots 0.20 m, 0.15 m overshoots 0.002 m and costs 0.08–0.10 s. Applies to
# the model-based mode only.
ARRIVAL_MARGIN = 0.15


_GENERIC: dict[tuple[str, float], Any] = {}


def generic_model(vehicle: str, tilt_deg: float) -> tuple[Vehicle, Any]:
    """The vehicle and second-order transition that :func:`bbmpc.identify` fits to an
    open-loop RotorPy record (cached per vehicle and tilt)."""
    from ..identification import identify

    key = (vehicle, tilt_deg)
    if key not in _GENERIC:
        idn = identify(rs.identification_record(vehicle, math.radians(tilt_deg)))
        _GENERIC[key] = (idn.vehicle(math.radians(tilt_deg), g=9.81), idn.transition())
    return _GENERIC[key]


def controller(
    kind: str,
    veh: Vehicle,
    idn: rs.Identified,
    rate: float,
    vehicle: str,
    arrival_margin: float = ARRIVAL_MARGIN,
    adaptive: Mapping[str, Any] = ADAPTIVE,
) -> Any:
    """A controller by name (``CONTROLLERS``); ``bangbang-adaptive`` flies in the `adaptive`
    configuration (default ``ADAPTIVE``)."""
    dt = 1.0 / rate
    if kind in ("bangbang-2nd", "bangbang-adaptive"):
        gveh, tr = generic_model(vehicle, math.degrees(veh.max_pitch))
        config = adaptive if kind == "bangbang-adaptive" else {}
        return Controller(gveh, transition=tr, dt=dt, **config)
    if kind == "pid":
        return PidController(veh, PID_GAINS.get(vehicle, PidGains()), dt=dt)
    if kind == "bangbang":
        return Controller(veh, dt=dt)
    if kind == "bangbang-comp":
        return Controller(
            veh,
            transition=RateLimitedTransition(idn.max_rate, idn.time_constant),
            dt=dt,
            arrival_margin=arrival_margin,
        )
    if kind == "bangbang-online":
        duration = RateLimitedTransition(idn.max_rate, idn.time_constant).losses(veh.max_pitch, 0.0, veh)[0]
        # The learnt losses need no extra margin (measured: 0.15 m made it stop short and crawl).
        return Controller(veh, transition=OnlineTransition(duration), dt=dt)
    raise ValueError(f"unknown controller {kind!r}")


def fly_set(
    vehicle: str = "hummingbird",
    tilt_deg: float = 30.0,
    names: Iterable[str] = PAPER_SET,
    controllers: Iterable[str] = CONTROLLERS,
    rate: float = 250.0,
    duration: float = 5.0,
    progress: Callable[[Iterable[Any]], Iterable[Any]] = lambda x: x,
    wind: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> tuple[list[Row], dict[tuple[str, str], FlightRecord], rs.Identified]:
    """Table 3 in RotorPy, in a constant `wind` [m/s]. The online controller first flies one
    warm-up round of the set."""
    veh, idn = setup(vehicle, tilt_deg)
    names = list(names)
    controllers = list(controllers)
    online = None
    for c in controllers:
        if c == "bangbang-online":
            online = controller(c, veh, idn, rate, vehicle)
            for n in names:
                rs.fly(online, mv.get(n), vehicle=vehicle, rate=rate, duration=duration, wind=wind)

    def fly(m: Maneuver, c: str, seed: int) -> FlightRecord:
        if c == "se3-minsnap":
            rec, _ = rs.fly_se3_minsnap(
                m, math.radians(tilt_deg), vehicle=vehicle, rate=rate, duration=duration
            )
            return rec
        ctrl = online if c == "bangbang-online" else controller(c, veh, idn, rate, vehicle)
        return rs.fly(ctrl, m, vehicle=vehicle, rate=rate, duration=duration, wind=wind)

    rows, recs = fly_rows(names, controllers, fly, 1, progress)
    return rows, recs, idn


def fly_circle(
    vehicle: str = "hummingbird",
    tilt_deg: float = 30.0,
    rate: float = 250.0,
    controllers: Iterable[str] = ("pid", "bangbang-comp", "bangbang-2nd"),
    wind: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> list[dict[str, Any]]:
    veh, idn = setup(vehicle, tilt_deg)
    m = mv.circle()
    out = []
    for c in controllers:
        ctrl = controller(c, veh, idn, rate, vehicle)
        rec = rs.fly(ctrl, m, vehicle=vehicle, rate=rate, wind=wind)
        out.append(lap_row(c, rec, m))
    return out


def summary(rows: list[Row]) -> dict[str, Any]:
    """``maneuver/controller`` → 1 − arrival / the PID's arrival (positive = earlier)."""
    return {f"{r['maneuver']}/{r['controller']}": r["earlier_than_pid"] for r in relative_to(rows)}
