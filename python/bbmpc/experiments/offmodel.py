"""Off-model flights: a seeded suite of rest-to-rest moves on a plant that differs from the
controller's model in every way the adaptive controller must absorb.

Each flight is drawn from its seed alone:

* a horizontal move of 1–6 m in a random direction, at a random heading (yaw);
* a constant wind of 0–1.5 m/s from any horizontal direction;
* plant drag and mass each off the model: Cd ×0.7–1.3, mass ×0.85–1.15;
* the attitude loop: time constant 0.03–0.06 s, rate limit 5–8 rad/s;
* command latency 0–20 ms; measurement noise σ = 0.02 m and 0.02 m/s.

Every controller is told only the nominal model: the default vehicle, the attitude model of
the default simulator (6 rad/s, 0.04 s) and no latency. Flights last 8 s.

Per flight: the arrival (first time within 5 cm along track), the settle time (within 5 cm of
the target for good, in 3-D and horizontally: :func:`bbmpc.metrics.settle_time`), the overshoot
along track and the final distance to the target, for the bang-bang controller with estimation, without it,
and the PID.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any, Callable

import numpy as np

from .. import maneuvers as mv
from .._bbmpc import Controller, RateLimitedTransition, Vehicle, plan_axis
from ..metrics import arrival_metrics
from ..pid import PidController, PidGains
from ..presets import default_vehicle
from ..sim import SimConfig, Simulator
from .common import ADAPTIVE

DURATION = 8.0
"""[s]"""
NOMINAL = SimConfig()
"""The simulator the controllers are told about."""
CONTROLLERS = ("bangbang-adaptive", "bangbang-comp", "pid")


@dataclass
class OffModelSpec:
    seed: int
    distance: float
    direction: float
    yaw: float
    wind: tuple[float, float, float]
    drag_scale: float
    mass_scale: float
    attitude_time_constant: float
    attitude_rate_limit: float
    latency: float


def draw(seed: int) -> OffModelSpec:
    """The flight of `seed` (see the module docs)."""
    rng = np.random.default_rng([seed, 12])
    ws, wa = float(rng.uniform(0, 1.5)), float(rng.uniform(0, 2 * math.pi))
    return OffModelSpec(
        seed=seed,
        distance=float(rng.uniform(1.0, 6.0)),
        direction=float(rng.uniform(0, 2 * math.pi)),
        yaw=float(rng.uniform(-math.pi, math.pi)),
        wind=(ws * math.cos(wa), ws * math.sin(wa), 0.0),
        drag_scale=float(rng.uniform(0.7, 1.3)),
        mass_scale=float(rng.uniform(0.85, 1.15)),
        attitude_time_constant=float(rng.uniform(0.03, 0.06)),
        attitude_rate_limit=float(rng.uniform(5.0, 8.0)),
        latency=float(rng.uniform(0.0, 0.02)),
    )


FACTORS = ("wind", "drag", "mass", "attitude", "latency", "noise")
"""What a drawn plant differs from the model in (:func:`only`)."""


def only(spec: OffModelSpec, factors: Iterable[str]) -> OffModelSpec:
    """`spec` with every factor not in `factors` (names of ``FACTORS``) at the model's value:
    no wind, the model's drag and mass, the nominal attitude loop, no latency (``noise`` acts
    in :func:`plant`). The move is kept. An ablation: which mismatch costs what."""
    keep = set(factors)
    unknown = keep - set(FACTORS)
    if unknown:
        raise ValueError(f"off-model factors: expected some of {', '.join(FACTORS)}, got {sorted(unknown)}")
    nominal: dict[str, dict[str, Any]] = {
        "wind": {"wind": (0.0, 0.0, 0.0)},
        "drag": {"drag_scale": 1.0},
        "mass": {"mass_scale": 1.0},
        "attitude": {
            "attitude_time_constant": NOMINAL.attitude_time_constant,
            "attitude_rate_limit": NOMINAL.attitude_rate_limit,
        },
        "latency": {"latency": 0.0},
    }
    changes: dict[str, Any] = {}
    for factor, values in nominal.items():
        if factor not in keep:
            changes.update(values)
    return replace(spec, **changes)


def plant(spec: OffModelSpec, veh: Vehicle, noise: bool = True) -> SimConfig:
    """The simulator of `spec`; `noise`: the measurement noise (σ 0.02 m, 0.02 m/s) or none."""
    sigma = 0.02 if noise else 0.0
    return SimConfig(
        attitude_time_constant=spec.attitude_time_constant,
        attitude_rate_limit=spec.attitude_rate_limit,
        latency=spec.latency,
        position_noise=sigma,
        velocity_noise=sigma,
        seed=spec.seed,
        wind=spec.wind,
        plant_mass=veh.mass * spec.mass_scale,
        plant_drag=veh.drag_coefficient * spec.drag_scale,
    )


def maneuver(spec: OffModelSpec) -> mv.Maneuver:
    start = (0.0, 0.0, 1.5)
    target = (spec.distance * math.cos(spec.direction), spec.distance * math.sin(spec.direction), 1.5)
    return mv.Maneuver(f"offmodel-{spec.seed}", start, [mv.Waypoint(target)], duration=DURATION)


def controller(
    kind: str,
    veh: Vehicle,
    pid_gains: PidGains | None = None,
    arrival_margin: float | None = None,
    delay_limit: float | None = None,
) -> Any:
    """A controller told only the nominal model (`arrival_margin` [m]: the bang-bang
    controllers' aim-short margin, default the core's 0.03 m; `delay_limit` [s]: the adaptive
    one's bound on the learnt attitude delay, 0 = not learnt, default the core's 0.1 s)."""
    dt = 1.0 / NOMINAL.control_rate
    model = RateLimitedTransition(NOMINAL.attitude_rate_limit, NOMINAL.attitude_time_constant)
    if kind == "bangbang-adaptive":
        return Controller(
            veh, transition=model, dt=dt, arrival_margin=arrival_margin, delay_limit=delay_limit, **ADAPTIVE
        )
    if kind == "bangbang-comp":
        return Controller(veh, transition=model, dt=dt, estimation=False, arrival_margin=arrival_margin)
    if kind == "pid":
        return PidController(veh, pid_gains, dt=dt)
    raise ValueError(f"unknown controller {kind!r}; known: {', '.join(CONTROLLERS)}")


def optimum_time(spec: OffModelSpec, veh: Vehicle) -> float:
    """The analytic optimum of the move: the bang-bang plan of its critical heading-frame axis
    on the nominal model (instantaneous attitude, no wind) [s] — the yardstick beside the PID."""
    rel = spec.direction - spec.yaw
    critical = max(abs(math.cos(rel)), abs(math.sin(rel))) * spec.distance
    return float(plan_axis(0.0, 0.0, critical, 0.0, veh, tolerance=1e-6).eta)


def fly(
    seed: int,
    kind: str,
    pid_gains: PidGains | None = None,
    arrival_margin: float | None = None,
    delay_limit: float | None = None,
) -> dict[str, Any]:
    """One drawn flight with one controller: its spec and metrics."""
    spec = draw(seed)
    veh = default_vehicle()
    m = maneuver(spec)
    ctrl = controller(kind, veh, pid_gains, arrival_margin, delay_limit)
    rec = Simulator(veh, plant(spec, veh)).fly(ctrl, m, yaw=spec.yaw)
    met = arrival_metrics(rec.time, rec.position, rec.velocity, m.start, m.target.position)
    return {
        "seed": seed,
        "controller": kind,
        "arrival_time": met.arrival_time,
        "arrival_over_optimum": met.arrival_time / optimum_time(spec, veh),
        "settle_time": met.settle_time,
        "settle_time_horizontal": met.settle_time_horizontal,
        "overshoot": met.overshoot,
        "final_error": met.final_error,
        **{k: v for k, v in asdict(spec).items() if k != "seed"},
    }


@dataclass
class Suite:
    flights: list[dict[str, Any]]

    def of(self, kind: str) -> list[dict[str, Any]]:
        return [f for f in self.flights if f["controller"] == kind]

    def summary(self, reference: str = "pid") -> dict[str, dict[str, float]]:
        """Per controller: final-error max, overshoot median and max, the share of flights
        arriving no later than `reference`, the median arrival ratio to it, and the median ratio
        to the analytic optimum (:func:`optimum_time`); the settle time's median, the flights that
        never settle, and its median ratio to `reference` (over flights where both settle)."""
        ref = {f["seed"]: f["arrival_time"] for f in self.of(reference)}
        ref_settle = {f["seed"]: f["settle_time"] for f in self.of(reference)}
        out = {}
        for kind in dict.fromkeys(f["controller"] for f in self.flights):
            fs = self.of(kind)
            arr = np.array([f["arrival_time"] for f in fs])
            r = np.array([ref.get(f["seed"], np.nan) for f in fs])
            ok = np.isfinite(arr) & (~np.isfinite(r) | (arr <= r))
            ratio = arr / r
            ratio = ratio[np.isfinite(ratio)]
            out[kind] = {
                "flights": float(len(fs)),
                "final_error_max": float(max(f["final_error"] for f in fs)),
                "final_error_over_5cm": float(sum(f["final_error"] > 0.05 for f in fs)),
                "overshoot_median": float(np.median([f["overshoot"] for f in fs])),
                "overshoot_max": float(max(f["overshoot"] for f in fs)),
                "never_arrived": float(np.sum(~np.isfinite(arr))),
                "no_later_than_" + reference: float(np.mean(ok)),
                "arrival_ratio_median": float(np.median(ratio)) if ratio.size else float("nan"),
                "arrival_over_optimum_median": float(
                    np.nanmedian([f["arrival_over_optimum"] for f in fs])
                    if any(np.isfinite(f["arrival_over_optimum"]) for f in fs)
                    else float("nan")
                ),
                **_settle_summary(fs, ref_settle),
            }
        return out


def _settle_summary(fs: list[dict[str, Any]], ref: dict[int, float]) -> dict[str, float]:
    st = np.array([f["settle_time"] for f in fs], dtype=float)
    ratio = st / np.array([ref.get(f["seed"], np.nan) for f in fs], dtype=float)
    ratio = ratio[np.isfinite(ratio)]
    settled = st[np.isfinite(st)]
    return {
        "settle_time_median": float(np.median(settled)) if settled.size else float("nan"),
        "never_settled": float(np.sum(~np.isfinite(st))),
        "settle_ratio_median": float(np.median(ratio)) if ratio.size else float("nan"),
    }


def run(
    n: int = 50,
    base_seed: int = 0,
    controllers: Sequence[str] = CONTROLLERS,
    pid_gains: PidGains | None = None,
    progress: Callable[[Iterable[Any]], Iterable[Any]] = lambda x: x,
    arrival_margin: float | None = None,
    delay_limit: float | None = None,
) -> Suite:
    """Flies seeds base_seed … base_seed+n−1 with each controller."""
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    jobs = [(s, k) for s in range(base_seed, base_seed + n) for k in controllers]
    return Suite([fly(s, k, pid_gains, arrival_margin, delay_limit) for s, k in progress(jobs)])
