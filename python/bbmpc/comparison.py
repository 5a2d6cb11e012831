"""Fly the maneuver set with several controllers and tabulate the metrics (the main job)."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from typing import Any, Callable

import numpy as np

from . import maneuvers as mv
from ._bbmpc import Controller, RateLimitedTransition, Vehicle
from .metrics import lap_metrics, record_arrival_metrics
from .pid import PidController
from .sim import FlightRecord, SimConfig, Simulator
from .transition import RegressionTransition

PAPER_SET = ("forward", "backward", "sideways", "forward-sideways", "forward-up", "forward-down")


def default_vehicle(max_tilt_deg: float = 30.0) -> Vehicle:
    """A Bebop-sized vehicle: 0.42 kg, Cd 0.56 N·s/m (k = 1.33 /s), 30° tilt limit."""
    return Vehicle(mass=0.42, drag_coefficient=0.56, max_tilt=math.radians(max_tilt_deg))


class _Named:
    """Wraps a controller to give it a display name."""

    def __init__(self, name: str, inner: Any) -> None:
        self.name = name
        self.inner = inner

    def update(self, *a: Any, **k: Any) -> Any:
        return self.inner.update(*a, **k)

    def reset(self) -> None:
        self.inner.reset()


def make_controller(kind: str, vehicle: Vehicle, sim: SimConfig, transition: Any = None) -> Any:
    """``pid``, ``bangbang`` (uncompensated) or ``bangbang-comp`` (compensated; by default the
    model-based transition with the simulator's attitude rate limit and time constant)."""
    dt = 1.0 / sim.control_rate
    if kind == "pid":
        return _Named("pid", PidController(vehicle, dt=dt))
    if kind == "bangbang":
        return _Named("bangbang", Controller(vehicle, dt=dt))
    if kind == "bangbang-comp":
        tr = transition or RateLimitedTransition(sim.attitude_rate_limit, sim.attitude_time_constant)
        return _Named("bangbang-comp", Controller(vehicle, transition=tr, dt=dt))
    raise ValueError(f"unknown controller {kind!r}; known: pid, bangbang, bangbang-comp")


def parse_transition(spec: str | None) -> Any:
    """``none``, ``rate:MAX_RATE:TIME_CONSTANT``, ``bebop`` or a TOML/JSON coefficient file."""
    if spec is None or spec == "model":
        return None
    if spec == "none":
        return None
    if spec == "bebop":
        return RegressionTransition.preset("bebop")
    if spec.startswith("rate:"):
        parts = spec.split(":")
        if len(parts) != 3:
            raise ValueError("rate transition: use rate:MAX_RATE:TIME_CONSTANT, e.g. rate:6:0.04")
        return RateLimitedTransition(float(parts[1]), float(parts[2]))
    return RegressionTransition.from_file(spec)


@dataclass
class Row:
    maneuver: str
    controller: str
    n: int
    arrival_time: float
    overshoot: float
    velocity_error: float
    final_error: float
    settled: bool
    extra: dict[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        d = {
            k: getattr(self, k)
            for k in (
                "maneuver",
                "controller",
                "n",
                "arrival_time",
                "overshoot",
                "velocity_error",
                "final_error",
                "settled",
            )
        }
        d.update(self.extra)
        return d


def fly_point_to_point(
    vehicle: Vehicle,
    sim: SimConfig,
    names: Iterable[str] = PAPER_SET,
    controllers: Iterable[str] = ("pid", "bangbang", "bangbang-comp"),
    seeds: int = 1,
    transition: Any = None,
    progress: Callable[[Iterable[Any]], Iterable[Any]] = lambda x: x,
) -> tuple[list[Row], dict[tuple[str, str], FlightRecord]]:
    """Fly each maneuver with each controller `seeds` times (noise seeds 0..seeds-1); mean metrics."""
    rows = []
    records: dict[tuple[str, str], FlightRecord] = {}
    jobs = [(m, c) for m in names for c in controllers]
    for m_name, c_name in progress(jobs):
        m = mv.get(m_name)
        results = []
        for seed in range(seeds):
            cfg = replace(sim, seed=seed)
            ctrl = make_controller(c_name, vehicle, cfg, transition)
            rec = Simulator(vehicle, cfg).fly(ctrl, m)
            if seed == 0:
                records[(m_name, c_name)] = rec
            results.append(record_arrival_metrics(rec, m.start, m.target.position, m.target.speed))
        rows.append(
            Row(
                m_name,
                c_name,
                seeds,
                float(np.mean([r.arrival_time for r in results])),
                float(np.mean([r.overshoot for r in results])),
                float(np.mean([r.velocity_error for r in results])),
                float(np.mean([r.final_error for r in results])),
                all(r.settled for r in results),
            )
        )
    return rows, records


def fly_circle(
    vehicle: Vehicle,
    sim: SimConfig,
    controllers: Iterable[str] = ("pid", "bangbang", "bangbang-comp"),
    transition: Any = None,
) -> tuple[list[dict[str, Any]], dict[str, FlightRecord]]:
    m = mv.circle()
    out = []
    recs = {}
    for c_name in controllers:
        ctrl = make_controller(c_name, vehicle, sim, transition)
        rec = Simulator(vehicle, sim).fly(ctrl, m)
        lm = lap_metrics(rec, [w.position for w in m.waypoints], m.lap_length)
        recs[c_name] = rec
        out.append(
            {
                "controller": c_name,
                "laps": len(lm.lap_times),
                "lap_times": lm.lap_times,
                "mean_lap_time": lm.mean_lap_time,
                "mean_min_distance": lm.mean_min_distance,
                "min_distances": lm.min_distances,
            }
        )
    return out, recs


def format_table(rows: list[Row]) -> str:
    """Plain-text Table 3: controllers × maneuvers."""
    lines = [
        f"{'maneuver':<17} {'controller':<14} {'n':>2} {'arrival[s]':>10} {'overshoot[m]':>12} "
        f"{'vel.err[m/s]':>12} {'final[m]':>9} {'settled':>7}"
    ]
    for r in rows:
        lines.append(
            f"{r.maneuver:<17} {r.controller:<14} {r.n:>2} {r.arrival_time:>10.3f} {r.overshoot:>12.3f} "
            f"{r.velocity_error:>12.3f} {r.final_error:>9.3f} {('yes' if r.settled else 'NO'):>7}"
        )
    return "\n".join(lines)


def speedup_summary(rows: list[Row], reference: str = "pid") -> list[dict[str, Any]]:
    """Per maneuver and controller: arrival time relative to the reference (negative = earlier)."""
    ref = {r.maneuver: r.arrival_time for r in rows if r.controller == reference}
    return [
        {
            "maneuver": r.maneuver,
            "controller": r.controller,
            "earlier_than_pid": 1.0 - r.arrival_time / ref[r.maneuver],
        }
        for r in rows
        if r.controller != reference and r.maneuver in ref
    ]
