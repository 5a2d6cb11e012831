"""What every experiment shares: controllers by name, transition specs, and the one
fly-and-average loop that turns flights into table rows."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Union

import numpy as np

from .. import maneuvers as mv
from .._bbmpc import Controller, OnlineTransition, RateLimitedTransition, Vehicle
from ..maneuvers import Maneuver
from ..metrics import ArrivalMetrics, lap_metrics, record_arrival_metrics
from ..pid import PidController
from ..presets import default_vehicle
from ..record import FlightRecord
from ..sim import SimConfig
from ..transition import RegressionTransition

CONTROLLERS = ("pid", "bangbang", "bangbang-comp")
"""``pid``: the cascaded PID baseline; ``bangbang``: the paper's uncompensated controller;
``bangbang-comp``: with transition compensation (by default the model of the simulator)."""

Transition = Union[RateLimitedTransition, RegressionTransition, OnlineTransition, None]

TRANSITION_SPECS = "none, model, bebop, rate:MAX_RATE:TAU, online[:DURATION] or a TOML/JSON file"

ADAPTIVE: dict[str, Any] = {
    "estimation": True,
    "overspeed_brake": 0.3,
    "hold_gains": (16.0, 8.0, 1.5),
    "brake_reserve": 0.03,
    "altitude_gains": (12.0, 7.0),
    "altitude_ki": 10.0,
    "plan_climbs": True,
}
"""The adaptive configuration of a bang-bang controller for plants off its model: online
estimation of wind, drag and hover thrust; full braking through a target crossed more than
0.3 m/s too fast (`bbmpc offmodel -n 50`: overshoot max 0.36 → 0.22 m, median 0.026 → 0.010
m; arrivals unchanged); a stiffer hold, ω 4 rad/s critically damped instead of the paper's
low-gain (2, 2.5) (the same 50 flights: settle median 1.79 → 1.68 s, max 4.2 → 3.1 s; RotorPy
6 m diagonals settle 0.7–1.0 s sooner: the hold closes what the plan leaves); and 3 % of the
braking authority kept in hand for stops (a coupled loop's off-model overshoot max 0.032 →
0.007 m, settle unchanged; RotorPy's 6 m diagonals, which brake ~7 % weaker at speed than
linear drag predicts, 0.155 → 0.087 m).

The altitude hold (12, 7) with integral gain 10 instead of (6, 4) and 3: the 3-D settle was
the altitude's (off-model, `bbmpc directions --sim own --offmodel -n 50`: 3-D settle median
3.23 s against 1.58 s horizontally). It became 2.10 s, and `bbmpc campaign -n 2000` settles
earlier too (median 4.59 → 3.65 s, arrival/optimum 1.19 → 0.99) — the integral is what
helped there: (12, 7) with the old integral gain 3 had settled later (4.59 → 5.12 s), as had
a stiffer (32, 11) off-model (the noisy thrust it commands enters the horizontal model). A
narrower integral band (0.15 m) left campaign plants with 30 % mass error outside it (79 %
success); integrating during climbs (|v_z| ≤ 1 m/s) wound up (settle 2.10 → 2.84 s).

Climbs plan their vertical with the move (``plan_climbs``; descents keep the PD): a climb's
hold decelerates it while the horizontal axes brake, taking the braking authority the plans
count on. `bbmpc directions` (24 random moves; README, *Any direction*): RotorPy half in wind
flights beyond 5 cm 5 → 0, Crazyflow 6 → 2, their held-out seeds 4 → 1 and 5 → 1; the cost is
the own simulator's steep climbs (`bbmpc compare --estimation` forward-up 2.029 → 2.463 s)."""


def check_adaptive_changes(changes: Mapping[str, Any]) -> None:
    """Checks changes to ``ADAPTIVE`` (keyword arguments of :class:`bbmpc.Controller`), as
    ``bbmpc directions --set NAME=VALUE`` gives them: a name the controller does not take or a
    value out of its range is a ``ValueError`` that names it (checked on the reference
    vehicle, so a suite fails before its first flight, not in a worker)."""
    for name, value in changes.items():
        try:
            Controller(default_vehicle(), **{name: value})
        except TypeError:
            raise ValueError(f"set: {name!r} is not a Controller option") from None
        except ValueError as e:
            raise ValueError(f"set: {name}={value!r}: {e}") from None


ONLINE_DURATION = 0.335
"""Forced braking of the online mode [s] when ``online`` is given without a duration: the
rate-limited model's full-flip duration in the default simulator."""


class Named:
    """A controller with a display name (``name`` is what records and rows show)."""

    def __init__(self, name: str, inner: Any) -> None:
        self.name = name
        self.inner = inner

    @property
    def native(self) -> Any:
        """What the simulator flies natively (see :func:`bbmpc.sim.native_controller`)."""
        return getattr(self.inner, "native", self.inner)

    def update(self, *a: Any, **k: Any) -> Any:
        return self.inner.update(*a, **k)

    def reset(self) -> None:
        self.inner.reset()


def parse_transition(spec: str, sim: SimConfig) -> Transition:
    """A transition spec (see ``TRANSITION_SPECS``) as a compensation mode; ``model`` is the
    rate-limited model of `sim`'s attitude loop."""
    if spec == "none":
        return None
    if spec == "model":
        return RateLimitedTransition(sim.attitude_rate_limit, sim.attitude_time_constant)
    if spec == "bebop":
        return RegressionTransition.preset("bebop")
    if spec.startswith("rate:"):
        parts = spec.split(":")
        if len(parts) != 3:
            raise ValueError("rate transition: use rate:MAX_RATE:TIME_CONSTANT, e.g. rate:6:0.04")
        return RateLimitedTransition(float(parts[1]), float(parts[2]))
    if spec == "online" or spec.startswith("online:"):
        parts = spec.split(":")
        if len(parts) > 2:
            raise ValueError("online transition: use online or online:DURATION, e.g. online:0.3")
        return OnlineTransition(float(parts[1]) if len(parts) == 2 else ONLINE_DURATION)
    return RegressionTransition.from_file(spec)


def make_controller(
    kind: str,
    vehicle: Vehicle,
    sim: SimConfig,
    transition: str | None = None,
    estimation: bool = False,
    changes: Iterable[tuple[str, Any]] = (),
) -> Named:
    """A controller by name (see ``CONTROLLERS``) for `sim`'s control rate. `transition`, a
    spec for :func:`parse_transition`, sets the compensation of either bang-bang controller;
    without it ``bangbang`` flies uncompensated and ``bangbang-comp`` with ``model``.
    `estimation` flies the bang-bang controllers in the ``ADAPTIVE`` configuration;
    `changes` (keyword, value) pairs of :class:`bbmpc.Controller` go on top of either."""
    dt = 1.0 / sim.control_rate
    if kind == "pid":
        return Named("pid", PidController(vehicle, dt=dt))
    defaults = {"bangbang": "none", "bangbang-comp": "model"}
    if kind not in defaults:
        raise ValueError(f"unknown controller {kind!r}; known: {', '.join(CONTROLLERS)}")
    tr = parse_transition(transition or defaults[kind], sim)
    options: dict[str, Any] = {**(ADAPTIVE if estimation else {}), **dict(changes)}
    return Named(kind, Controller(vehicle, transition=tr, dt=dt, **options))


@dataclass
class Row:
    """Arrival metrics of one maneuver and controller, averaged over `n` flights (the settle
    times too: see :func:`bbmpc.metrics.settle_time`)."""

    maneuver: str
    controller: str
    n: int
    arrival_time: float
    overshoot: float
    velocity_error: float
    final_error: float
    settled: bool
    settle_time: float = float("nan")
    """[s] 3-D within 5 cm for good (mean; NaN if a flight never settles)."""
    settle_time_horizontal: float = float("nan")
    extra: dict[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d.update(d.pop("extra"))
        return d

    @classmethod
    def mean(cls, maneuver: str, controller: str, results: list[ArrivalMetrics]) -> Row:
        return cls(
            maneuver,
            controller,
            len(results),
            float(np.mean([r.arrival_time for r in results])),
            float(np.mean([r.overshoot for r in results])),
            float(np.mean([r.velocity_error for r in results])),
            float(np.mean([r.final_error for r in results])),
            all(r.settled for r in results),
            float(np.mean([r.settle_time for r in results])),
            float(np.mean([r.settle_time_horizontal for r in results])),
        )


FlyOne = Callable[[Maneuver, str, int], FlightRecord]
"""(maneuver, controller label, seed) → the flight's record."""


def fly_rows(
    maneuvers: Iterable[str],
    controllers: Iterable[str],
    fly: FlyOne,
    seeds: int = 1,
    progress: Callable[[Iterable[Any]], Iterable[Any]] = lambda x: x,
    workers: int = 1,
) -> tuple[list[Row], dict[tuple[str, str], FlightRecord]]:
    """Flies every maneuver with every controller `seeds` times and averages the arrival
    metrics into one row each; also returns the seed-0 record of each pair. With `workers`
    > 1 the flights run on that many threads (for a `fly` that is thread-safe and releases
    the GIL, as the native simulator does); rows are the same either way."""
    if seeds < 1:
        raise ValueError(f"seeds must be >= 1, got {seeds}")
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    rows = []
    records: dict[tuple[str, str], FlightRecord] = {}
    jobs = [(m, c) for m in maneuvers for c in controllers]
    with ThreadPoolExecutor(max_workers=workers) as ex:
        flights = {(m, c): [ex.submit(fly, mv.get(m), c, seed) for seed in range(seeds)] for m, c in jobs}
        for m_name, c_name in progress(jobs):
            m = mv.get(m_name)
            results = []
            for seed, future in enumerate(flights[(m_name, c_name)]):
                rec = future.result()
                if seed == 0:
                    records[(m_name, c_name)] = rec
                results.append(record_arrival_metrics(rec, m.start, m.target.position, m.target.speed))
            rows.append(Row.mean(m_name, c_name, results))
    return rows, records


def lap_row(controller: str, rec: FlightRecord, maneuver: Maneuver) -> dict[str, Any]:
    """One controller's row of a waypoint (circle) flight: laps completed of those flown, mean
    lap time and the closest approach to the waypoints (see :func:`bbmpc.metrics.lap_metrics`)."""
    lm = lap_metrics(rec, [w.position for w in maneuver.waypoints], maneuver.lap_length)
    return {
        "controller": controller,
        "laps": len(lm.lap_times),
        "laps_flown": maneuver.laps,
        "lap_times": lm.lap_times,
        "mean_lap_time": lm.mean_lap_time,
        "mean_min_distance": lm.mean_min_distance,
        "min_distances": lm.min_distances,
    }


def relative_to(rows: list[Row], reference: str = "pid") -> list[dict[str, Any]]:
    """Per maneuver and controller: 1 − arrival / the reference's arrival (positive = earlier)."""
    ref = {r.maneuver: r.arrival_time for r in rows if r.controller == reference}
    return [
        {
            "maneuver": r.maneuver,
            "controller": r.controller,
            "earlier_than_pid": 1.0 - r.arrival_time / ref[r.maneuver],
        }
        for r in rows
        if r.controller != reference and r.maneuver in ref and math.isfinite(r.arrival_time)
    ]
