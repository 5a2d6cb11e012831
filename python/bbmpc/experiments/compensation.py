"""Transition-compensation experiments: calibration, the mode comparison and the Fig. 8 sweep."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import replace
from typing import Any, Callable

import numpy as np

from .. import maneuvers as mv
from .._bbmpc import Controller, OnlineTransition, RateLimitedTransition, Vehicle
from ..calibration import calibration_maneuvers, fit_regression, measure_transitions
from ..maneuvers import Maneuver
from ..metrics import along_track, record_arrival_metrics
from ..pid import PidController
from ..presets import TABLE3_SET
from ..record import FlightRecord
from ..sim import SimConfig, Simulator
from ..transition import RegressionTransition
from .common import Row, fly_rows


def forced_braking(duration: float) -> RegressionTransition:
    """Braking forced for `duration` [s] after each switch, with no distance/speed shift."""
    row = [[duration, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    return RegressionTransition(row, row, row)


def calibrate(
    vehicle_for_tilt: Callable[[float], Vehicle],
    sim: SimConfig,
    tilts_deg: Sequence[float] = (25, 30, 35),
    forced: float = 0.4,
) -> tuple[dict[str, list[list[float]]], dict[str, Any], int]:
    """Fly the calibration set at each tilt limit (braking forced for `forced` s so every
    rotation completes), measure every transition and fit Eq. 6."""
    samples = []
    for tilt in tilts_deg:
        veh = vehicle_for_tilt(math.radians(tilt))
        for m in calibration_maneuvers():
            ctrl = Controller(
                veh, transition=forced_braking(forced), dt=1 / sim.control_rate, arrival_margin=0.0
            )
            samples += measure_transitions(Simulator(veh, sim).fly(ctrl, m))
    coeffs, quality = fit_regression(samples)
    return coeffs, {k: vars(q) for k, q in quality.items()}, len(samples)


def model_coefficients(tr: RateLimitedTransition, vehicle: Vehicle) -> list[list[float]]:
    """The model-based losses of a full flip as Eq. 6 rows (ΔΘ column 0)."""
    a = tr.losses(vehicle.max_pitch, 0.0, vehicle)
    b = tr.losses(vehicle.max_pitch, 1.0, vehicle)
    return [[a[i], 0.0, b[i] - a[i]] for i in range(3)]


def scaled(rows: list[list[float]], s: float) -> RegressionTransition:
    r = [[x * s for x in row] for row in rows]
    return RegressionTransition(r, r, r)


def fly_modes(
    vehicle: Vehicle,
    sim: SimConfig,
    modes: dict[str, Any],
    names: Iterable[str] = TABLE3_SET,
    seeds: int = 1,
    online_warmup: int = 2,
) -> list[Row]:
    """Table 3 per compensation mode (the row's ``controller`` is the mode's label). A mode is
    a transition object, ``None`` (uncompensated) or ``"pid"``; an ``OnlineTransition`` first
    flies `online_warmup` rounds of the set."""
    names = list(names)
    dt = 1 / sim.control_rate

    def fly(m: Maneuver, label: str, seed: int) -> FlightRecord:
        cfg = replace(sim, seed=seed)
        mode = modes[label]
        if mode == "pid":
            ctrl: Any = PidController(vehicle, dt=dt)
        else:
            ctrl = Controller(vehicle, transition=mode, dt=dt)
        if isinstance(mode, OnlineTransition):
            for _ in range(online_warmup):
                for warm in names:
                    Simulator(vehicle, cfg).fly(ctrl, mv.get(warm))
        return Simulator(vehicle, cfg).fly(ctrl, m)

    rows = []
    for label in modes:
        rows += fly_rows(names, [label], fly, seeds)[0]
    return rows


def sweep(
    vehicle: Vehicle, sim: SimConfig, factors: Sequence[float], maneuver: str = "forward"
) -> list[dict[str, float]]:
    """Fig. 8: scale the model-based losses (including the forced braking time) by each factor,
    aim exactly at the target (no arrival margin), and measure the result."""
    rows = model_coefficients(
        RateLimitedTransition(sim.attitude_rate_limit, sim.attitude_time_constant), vehicle
    )
    m = mv.get(maneuver)
    out = []
    for s in factors:
        tr = scaled(rows, s) if s > 0 else None
        ctrl = Controller(vehicle, transition=tr, dt=1 / sim.control_rate, arrival_margin=0.0)
        rec = Simulator(vehicle, sim).fly(ctrl, m)
        met = record_arrival_metrics(rec, m.start, m.target.position)
        along, length, u = along_track(rec.position, m.start, m.target.position)
        vel = rec.velocity @ u
        # Speed when the target is passed, or 0 (and the shortfall) if it stops before it.
        first_stop = np.flatnonzero((vel[1:] <= 0) & (vel[:-1] > 0))
        stop_at = float(along[first_stop[0]]) if first_stop.size else float(along.max())
        out.append(
            {
                "factor": float(s),
                "forced_braking_s": float(rows[0][0] * s),
                "velocity_error": met.velocity_error,
                "overshoot": met.overshoot,
                "stop_short": max(0.0, length - stop_at),
                "arrival_time": met.arrival_time,
            }
        )
    return out
