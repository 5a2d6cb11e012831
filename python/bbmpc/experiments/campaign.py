"""Monte Carlo campaign under faults, runnable on any ``concurrent.futures.Executor``.

Each flight is drawn from its seed alone (so any failure replays with ``bbmpc campaign
--replay SEED``):

* a move of 0.2–15 m in a random horizontal direction (±1 m vertically), an initial velocity
  of up to 5 m/s in a random horizontal direction, a desired target speed of 0–3 m/s (the
  target is flown through at that speed, then it becomes a rest target to come back to);
* faults: plant mass and Cd each ±30 % from the controller's model, command latency 0–30 ms,
  position noise σ ≤ 1 cm and velocity noise σ ≤ 5 cm/s, a gust of up to 1 m/s, and a
  thrust-to-weight ratio of 1.3–2.5 (1.15 is the least that holds altitude at 30°).

The rest-target overshoot is how far the vehicle runs past the target, along the direction it
came from, once the rest waypoint is active (the stop after the fly-through).

Success: within 0.15 m of the target at the end and over the whole last second, never a
tilt command beyond the limit, never a non-finite command or a controller error. The arrival
ratio compares the first arrival within 0.15 m with the analytic optimum: the bang-bang plan
of the critical axis on the controller's model from the initial state.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import asdict, dataclass
from functools import partial
from typing import Any, Callable

import numpy as np

from .. import maneuvers as mv
from .._bbmpc import Controller, RateLimitedTransition, Vehicle, plan_axis
from ..metrics import along_track, first_within
from ..presets import default_vehicle
from ..sim import SimConfig, Simulator

SUCCESS_RADIUS = 0.15


@dataclass
class FlightSpec:
    seed: int
    start: tuple[float, float, float]
    target: tuple[float, float, float]
    initial_velocity: tuple[float, float, float]
    target_speed: float
    mass_scale: float
    drag_scale: float
    latency: float
    position_noise: float
    velocity_noise: float
    gust: float
    thrust_to_weight: float


def draw(seed: int) -> FlightSpec:
    """The flight of `seed` (see the module docs)."""
    rng = np.random.default_rng(seed)
    d = float(rng.uniform(0.2, 15.0))
    a = rng.uniform(0, 2 * math.pi)
    dz = float(rng.uniform(-1.0, 1.0))
    start = (0.0, 0.0, 2.0)
    target = (d * math.cos(a), d * math.sin(a), 2.0 + dz)
    vs, va = float(rng.uniform(0, 5.0)), rng.uniform(0, 2 * math.pi)
    return FlightSpec(
        seed=seed,
        start=start,
        target=target,
        initial_velocity=(vs * math.cos(va), vs * math.sin(va), 0.0),
        target_speed=float(rng.uniform(0, 3.0)),
        mass_scale=float(rng.uniform(0.7, 1.3)),
        drag_scale=float(rng.uniform(0.7, 1.3)),
        latency=float(rng.uniform(0, 0.03)),
        position_noise=float(rng.uniform(0, 0.01)),
        velocity_noise=float(rng.uniform(0, 0.05)),
        gust=float(rng.uniform(0, 1.0)),
        thrust_to_weight=float(rng.uniform(1.3, 2.5)),
    )


def optimum_time(spec: FlightSpec, veh: Vehicle) -> float:
    """The analytic optimum of the critical axis from the initial state (instantaneous model)."""
    e = np.subtract(spec.target[:2], spec.start[:2])
    i = int(np.argmax(np.abs(e)))
    plan = plan_axis(0.0, spec.initial_velocity[i], float(e[i]), 0.0, veh, tolerance=1e-6)
    return float(plan.eta)


def fly(seed: int, estimation: bool = False) -> dict[str, Any]:
    """Fly one drawn flight with the compensated bang-bang controller (with online estimation
    of wind, drag and hover thrust if `estimation`); a result dict."""
    spec = draw(seed)
    veh = default_vehicle()
    sim = SimConfig(
        latency=spec.latency,
        position_noise=spec.position_noise,
        velocity_noise=spec.velocity_noise,
        seed=seed,
        gust_amplitude=spec.gust,
        plant_mass=veh.mass * spec.mass_scale,
        plant_drag=veh.drag_coefficient * spec.drag_scale,
        thrust_to_weight=spec.thrust_to_weight,
    )
    dist = math.dist(spec.start, spec.target)
    # Fly through the target at the desired speed, then come back and stop there: the
    # runner switches to the rest waypoint within the usual 0.7 m threshold.
    wps = [mv.Waypoint(spec.target, spec.target_speed)] if spec.target_speed > 0 else []
    m = mv.Maneuver("campaign", spec.start, wps + [mv.Waypoint(spec.target, 0.0)], duration=8.0 + dist / 2.5)
    ctrl = Controller(
        veh,
        transition=RateLimitedTransition(sim.attitude_rate_limit, sim.attitude_time_constant),
        estimation=estimation,
    )
    out: dict[str, Any] = {
        "seed": seed,
        "distance": dist,
        **{k: v for k, v in asdict(spec).items() if k not in ("start", "target", "initial_velocity")},
    }
    try:
        rec = Simulator(veh, sim).fly(ctrl, m, initial_velocity=spec.initial_velocity)
    except ValueError as e:  # a non-finite command or a controller error
        return out | {
            "success": False,
            "crash": True,
            "error": str(e),
            "arrival_ratio": float("nan"),
            "overshoot": float("nan"),
            "rest_overshoot": float("nan"),
            "max_tilt": float("nan"),
        }
    d = np.linalg.norm(rec.position - np.asarray(spec.target), axis=1)
    last = rec.time >= rec.time[-1] - 1.0
    tilt = float(np.abs(rec.command[:, :2]).max())
    finite = bool(np.all(np.isfinite(rec.command)))
    arrival = first_within(rec.time, rec.position, spec.target, SUCCESS_RADIUS)
    along, length, _ = along_track(rec.position, spec.start, spec.target)
    overshoot = max(0.0, float(along.max() - length))
    ok = bool(d[last].max() <= SUCCESS_RADIUS and tilt <= veh.max_pitch + 1e-9 and finite)
    # The stop: once the rest waypoint is active, how far the vehicle runs past the target
    # along the direction it approached it from.
    rest = np.flatnonzero(rec.waypoint == len(m.waypoints) - 1)
    rest_overshoot = float("nan")
    if rest.size:
        i0 = int(rest[0])
        approach = np.asarray(spec.target) - rec.position[i0]
        if float(np.linalg.norm(approach)) > 1e-9:
            u = approach / np.linalg.norm(approach)
            past = (rec.position[i0:] - np.asarray(spec.target)) @ u
            rest_overshoot = max(0.0, float(past.max()))
    return out | {
        "success": ok,
        "crash": not finite,
        "error": "",
        "arrival_ratio": arrival / optimum_time(spec, veh),
        "overshoot": overshoot,
        "rest_overshoot": rest_overshoot,
        "max_tilt": tilt,
        "final_error": float(d[-1]),
    }


@dataclass
class CampaignResult:
    flights: list[dict[str, Any]]

    @property
    def n(self) -> int:
        return len(self.flights)

    @property
    def success_rate(self) -> float:
        return float(np.mean([f["success"] for f in self.flights])) if self.flights else float("nan")

    @property
    def crashes(self) -> int:
        return int(sum(f["crash"] for f in self.flights))

    @property
    def failing_seeds(self) -> list[int]:
        return [int(f["seed"]) for f in self.flights if not f["success"]]

    def percentiles(self, key: str, q: Iterable[float] = (5, 50, 95)) -> list[float]:
        vals = np.array([f[key] for f in self.flights if np.isfinite(f[key])])
        return [float(np.percentile(vals, p)) for p in q] if vals.size else [float("nan")] * len(list(q))


def run(
    n: int,
    executor: Executor | None = None,
    base_seed: int = 0,
    chunksize: int = 16,
    progress: Callable[[Iterable[Any], int], Iterable[Any]] | None = None,
    estimation: bool = False,
) -> CampaignResult:
    """Fly seeds base_seed … base_seed+n−1 on `executor` (default: a process pool over all
    cores). Pass a Dask or Ray ``concurrent.futures``-compatible executor to scale out."""
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    seeds = range(base_seed, base_seed + n)
    own = executor is None
    ex = executor or ProcessPoolExecutor(max_workers=os.cpu_count() or 1)
    try:
        it: Iterable[dict[str, Any]] = ex.map(partial(fly, estimation=estimation), seeds, chunksize=chunksize)
        if progress is not None:
            it = progress(it, n)
        flights = list(it)
    finally:
        if own:
            ex.shutdown()
    return CampaignResult(flights)
