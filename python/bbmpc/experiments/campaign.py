"""Monte Carlo campaign under faults, runnable on any ``concurrent.futures.Executor``.

Each flight is drawn from its seed alone (so any failure replays with ``bbmpc campaign
--replay SEED``):

* a move of 0.2–15 m in a random horizontal direction (±1 m vertically), an initial velocity
  of up to 5 m/s in a random horizontal direction, a desired target speed of 0–3 m/s (the
  target is flown through at that speed, then it becomes a rest target to come back to);
* faults: plant mass and Cd each ±30 % from the controller's model, command latency 0–30 ms,
  position noise σ ≤ 1 cm and velocity noise σ ≤ 5 cm/s, a gust of up to 1 m/s, and a
  thrust-to-weight ratio of 1.3–2.5 (1.15 is the least that holds altitude at 30°).

The rest-target overshoot is how far the vehicle runs past the target, horizontally along the
direction it came from, once the rest waypoint is active (the stop after the fly-through; the
vertical axis is not planned). Beside it, the
least any controller could overshoot from that moment (:func:`rest_overshoot_bound`): the
switch comes 0.7 m before the target at the fly-through speed or faster, often too close to
stop.

Success: within 0.15 m of the target at the end and over the whole last second, never a
tilt command beyond the limit, never a non-finite command or a controller error. The arrival
ratio compares the first arrival within 0.15 m with the analytic optimum: the bang-bang plan
of the critical axis on the controller's model from the initial state. The settle time is the
first time from which the vehicle stays within 5 cm of the target to the end of the flight
(:func:`bbmpc.metrics.settle_time`; NaN if it never does).
"""

from __future__ import annotations

import csv
import math
import os
import signal
from collections.abc import Iterable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .. import maneuvers as mv
from .._bbmpc import (
    Controller,
    RateLimitedTransition,
    Vehicle,
    _campaign_summary,
    _rest_overshoot_bound,
    plan_axis,
)
from ..presets import default_vehicle
from ..record import FlightRecord
from ..sim import SimConfig, Simulator, gust_angles
from .common import ADAPTIVE

SUCCESS_RADIUS = 0.15
SETTLE_RADIUS = 0.05
"""[m] of the settle time: within 5 cm of the rest target for good (NaN: never)."""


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


def rest_overshoot_bound(
    rec: FlightRecord, i0: int, target: np.ndarray, spec: FlightSpec, sim: SimConfig, veh: Vehicle
) -> float:
    """The least overshoot past `target` [m], horizontally along the approach at tick `i0`,
    that any controller could fly from the true state of `rec` at `i0` with the vertical
    motion the flight had.

    The plant is the campaign's (first-order rate-limited attitude loop, the flight's latency,
    drag and gust): the commands already sent keep acting for the latency, then both axes
    command full tilt against the approach. That is the least overshoot because each axis'
    attitude (and with it its acceleration, pitch's secant included, Eq. 3–5) is monotone in
    its command, so full braking keeps the position along the approach lowest at every
    instant. Holding altitude, a tilt θ accelerates by g·tanθ: a flight still climbing at the
    switch has more (g + a_z) and can beat the bound by a few centimetres.
    """
    dt = 1.0 / sim.control_rate
    k = veh.drag_coefficient * spec.drag_scale / (veh.mass * spec.mass_scale)
    u = target[:2] - rec.position[i0, :2]
    norm = math.hypot(float(u[0]), float(u[1]))
    if norm < 1e-9:
        return 0.0
    u = u / norm
    lag = -math.expm1(-dt / sim.attitude_time_constant) if sim.attitude_time_constant > 0 else 1.0
    step = sim.attitude_rate_limit * dt if sim.attitude_rate_limit > 0 else math.inf
    late = int(round(spec.latency * sim.control_rate))
    # The commands still in the latency pipeline, oldest first (NaN: before the flight).
    queued = np.full((late, 2), np.nan)
    first = i0 - late
    rows = np.arange(first, i0)
    queued[rows >= 0] = rec.command[rows[rows >= 0], :2]
    direction, phase = gust_angles(np.random.default_rng(sim.seed))
    # The integration is native (`bbmpc_sim::StopBound`; `tests/oracle.py` keeps the Python
    # loop it replaced): 2.6 ms a flight in Python, a fifth of the campaign.
    return _rest_overshoot_bound(
        dt=dt,
        g=veh.g,
        drag_rate=k,
        lag=lag,
        max_step=step,
        approach=(float(u[0]), float(u[1])),
        along=float((rec.position[i0, :2] - target[:2]) @ u),
        velocity=(float(rec.velocity[i0, 0]), float(rec.velocity[i0, 1])),
        attitude=(float(rec.attitude[i0, 1]), float(rec.attitude[i0, 0])),
        brake=(-math.copysign(veh.max_pitch, float(u[0])), -math.copysign(veh.max_roll, float(u[1]))),
        queued=queued,
        gust=(sim.gust_amplitude, sim.gust_frequency, (math.cos(direction), math.sin(direction)), phase),
        time=float(rec.time[i0]),
        max_ticks=int(10.0 / dt),  # 10 s: far beyond any stop from the campaign's speeds
    )


def plant(spec: FlightSpec, seed: int, veh: Vehicle) -> SimConfig:
    """The simulator of flight `seed` drawn as `spec`, for the nominal vehicle `veh`."""
    return SimConfig(
        latency=spec.latency,
        position_noise=spec.position_noise,
        velocity_noise=spec.velocity_noise,
        seed=seed,
        gust_amplitude=spec.gust,
        plant_mass=veh.mass * spec.mass_scale,
        plant_drag=veh.drag_coefficient * spec.drag_scale,
        thrust_to_weight=spec.thrust_to_weight,
    )


def summary(
    rec: FlightRecord, spec: FlightSpec, m: mv.Maneuver
) -> tuple[float, float, float, float, bool, float, int, float, float]:
    """The row's figures of flight `rec` of `spec` flown as `m`, in one native pass over the
    record (`bbmpc_sim::summarise`; the numpy expressions it replaced took 1.3 ms a flight and
    `tests/test_campaign.py` keeps them): (first arrival within ``SUCCESS_RADIUS`` [s], the
    last second's largest distance [m], final distance [m], largest tilt command [rad], every
    command finite, overshoot along the move [m], first tick of the rest waypoint or −1,
    overshoot past the rest target [m], settle time within ``SETTLE_RADIUS`` [s])."""
    return _campaign_summary(
        time=rec.time,
        position=rec.position,
        command=rec.command,
        waypoint=rec.waypoint,
        start=spec.start,
        target=spec.target,
        rest_waypoint=len(m.waypoints) - 1,
        arrival_radius=SUCCESS_RADIUS,
        settle_radius=SETTLE_RADIUS,
        window=1.0,
    )


def fly(seed: int, estimation: bool = True) -> dict[str, Any]:
    """Fly one drawn flight with the compensated bang-bang controller, adaptive
    (``experiments.common.ADAPTIVE``: online estimation of wind, drag, hover thrust and the
    attitude delay, full braking through a target crossed too fast) unless `estimation` is
    off; a result dict."""
    spec = draw(seed)
    veh = default_vehicle()
    sim = plant(spec, seed, veh)
    dist = math.dist(spec.start, spec.target)
    # Fly through the target at the desired speed, then come back and stop there: the
    # runner switches to the rest waypoint within the usual 0.7 m threshold.
    wps = [mv.Waypoint(spec.target, spec.target_speed)] if spec.target_speed > 0 else []
    m = mv.Maneuver("campaign", spec.start, wps + [mv.Waypoint(spec.target, 0.0)], duration=8.0 + dist / 2.5)
    ctrl = Controller(
        veh,
        transition=RateLimitedTransition(sim.attitude_rate_limit, sim.attitude_time_constant),
        **(ADAPTIVE if estimation else {}),
    )
    out: dict[str, Any] = {
        "seed": seed,
        "distance": dist,
        **{k: v for k, v in vars(spec).items() if k not in ("start", "target", "initial_velocity")},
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
            "rest_overshoot_bound": float("nan"),
            "max_tilt": float("nan"),
        }
    arrival, last_max, final, tilt, finite, overshoot, i0, rest_overshoot, settle = summary(rec, spec, m)
    ok = bool(last_max <= SUCCESS_RADIUS and tilt <= veh.max_pitch + 1e-9 and finite)
    # The stop: once the rest waypoint is active, how far the vehicle runs past the target
    # horizontally along the direction it approached it from, and the least it could.
    bound = float("nan")
    if i0 >= 0:
        bound = rest_overshoot_bound(rec, i0, np.asarray(spec.target), spec, sim, veh)
    return out | {
        "success": ok,
        "crash": not finite,
        "error": "",
        "arrival_ratio": arrival / optimum_time(spec, veh),
        "overshoot": overshoot,
        "rest_overshoot": rest_overshoot,
        "rest_overshoot_bound": bound,
        "max_tilt": tilt,
        "final_error": final,
        "settle_time": settle,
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


EXECUTORS = ("process", "thread", "dask", "ray")
"""Where ``run`` flies: a local process pool (default), threads (the native flights release
the GIL), a Dask cluster (``--scheduler tcp://HOST:8786``, or a LocalCluster) or a Ray cluster
(``--scheduler ray://HOST:10001`` / ``auto``, or a local Ray)."""

MAX_CHUNK = 8
"""Flights per task at most: small enough that a campaign of a few hundred flights keeps every
worker busy to the end, large enough that a task is a few tens of ms."""


def chunk_size(n: int, workers: int) -> int:
    """Flights per task for `n` flights on `workers`: about 32 tasks per worker, ≤ MAX_CHUNK."""
    return max(1, min(MAX_CHUNK, math.ceil(n / (32 * max(1, workers)))))


COLUMNS = (
    "seed",
    "distance",
    "target_speed",
    "mass_scale",
    "drag_scale",
    "latency",
    "position_noise",
    "velocity_noise",
    "gust",
    "thrust_to_weight",
    "success",
    "crash",
    "error",
    "arrival_ratio",
    "overshoot",
    "rest_overshoot",
    "rest_overshoot_bound",
    "max_tilt",
    "final_error",
    "settle_time",
)
"""The fixed columns of a campaign row (and of ``--csv``), whatever the flight did."""


def fly_chunk(seeds: list[int], estimation: bool = True) -> list[dict[str, Any]]:
    """Fly several seeds in one task; every row has exactly ``COLUMNS``. A flight that raises
    (a bug, not a controller error: those are rows already) is a failed row with its error,
    so one flight never loses its chunk."""
    rows = []
    for seed in seeds:
        try:
            row = fly(seed, estimation)
        except Exception as e:  # noqa: BLE001 — kept as the row's error, see the docstring
            row = {"seed": seed, "success": False, "crash": True, "error": f"{type(e).__name__}: {e}"}
        rows.append({c: row.get(c, float("nan")) for c in COLUMNS})
    return rows


def _ignore_interrupts() -> None:
    """Pool workers leave Ctrl-C and SIGTERM to the parent, which stops the pool."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def read_csv(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The rows of a campaign CSV (what ``--resume`` continues from), typed as ``fly``
    returns them. A last line cut off by a kill (no newline, or missing fields) is dropped;
    a file with other columns is an error."""
    with open(path, newline="") as f:
        text = f.read()
    if not text:
        return []
    lines = text.splitlines(keepends=True)
    if not lines[-1].endswith("\n"):
        lines = lines[:-1]
    reader = csv.DictReader(lines)
    if tuple(reader.fieldnames or ()) != COLUMNS:
        raise ValueError(f"{path}: not a campaign CSV of this version (columns differ)")
    rows = []
    for r in reader:
        if None in r or any(v is None for v in r.values()):
            continue  # a cut-off row
        rows.append({c: _parse(c, r[c]) for c in COLUMNS})
    return rows


def _parse(column: str, text: str) -> Any:
    if column == "seed":
        return int(text)
    if column in ("success", "crash"):
        return text == "True"
    if column == "error":
        return text
    return float(text)


def write_csv(path: str | os.PathLike[str], rows: Iterable[dict[str, Any]]) -> None:
    """Writes `rows` sorted by seed, atomically (a temporary file renamed over `path`)."""
    tmp = f"{os.fspath(path)}.tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(sorted(rows, key=lambda r: int(r["seed"])))
    os.replace(tmp, path)


class RayExecutor(Executor):
    """A ``concurrent.futures.Executor`` on a Ray cluster (Ray ships none): each ``submit``
    is a Ray task whose ``ObjectRef.future()`` is the returned future. ``address`` is given to
    ``ray.init`` (None: a local Ray; "auto": the running cluster; "ray://HOST:10001")."""

    def __init__(self, address: str | None = None, workers: int | None = None) -> None:
        import ray

        self._ray = ray
        if not ray.is_initialized():
            ray.init(address=address, num_cpus=workers if address is None else None, log_to_driver=False)
        self._remote = ray.remote(_call)

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        return self._remote.remote(fn, args, kwargs).future()

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._ray.shutdown()


def _call(fn: Callable[..., Any], args: tuple[Any, ...], kwargs: dict[str, Any]) -> Any:
    return fn(*args, **kwargs)


@contextmanager
def make_executor(
    kind: str = "process", workers: int | None = None, scheduler: str | None = None
) -> Iterator[Executor]:
    """An executor of `kind` (see ``EXECUTORS``) with `workers` (default: the cores here),
    connected to `scheduler` for dask and ray; shut down on exit."""
    if kind not in EXECUTORS:
        raise ValueError(f"executor: expected one of {', '.join(EXECUTORS)}, got {kind!r}")
    if workers is not None and workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if scheduler is not None and kind not in ("dask", "ray"):
        raise ValueError(f"--scheduler is for the dask and ray executors, not {kind!r}")
    n = workers or os.cpu_count() or 1
    if kind == "process":
        with ProcessPoolExecutor(max_workers=n, initializer=_ignore_interrupts) as pool:
            yield pool
    elif kind == "thread":
        with ThreadPoolExecutor(max_workers=n) as threads:
            yield threads
    elif kind == "dask":
        try:
            from distributed import Client, LocalCluster
        except ImportError as e:
            raise ValueError("the dask executor needs dask.distributed: pip install 'bbmpc[dask]'") from e
        if scheduler is None:
            with LocalCluster(
                n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None
            ) as lc:
                with Client(lc) as client:
                    yield client.get_executor()
        else:
            with Client(scheduler) as client:
                yield client.get_executor()
    else:
        try:
            ex = RayExecutor(scheduler, workers)
        except ImportError as e:
            raise ValueError("the ray executor needs ray: pip install 'bbmpc[ray]'") from e
        try:
            yield ex
        finally:
            ex.shutdown()


def run(
    n: int,
    executor: Executor | None = None,
    base_seed: int = 0,
    chunksize: int | None = None,
    progress: Callable[[Iterable[Any], int], Iterable[Any]] | None = None,
    estimation: bool = True,
    workers: int | None = None,
    seeds: Iterable[int] | None = None,
    on_rows: Callable[[list[dict[str, Any]]], None] | None = None,
) -> CampaignResult:
    """Fly seeds base_seed … base_seed+n−1 (or the given `seeds`) on `executor` (default: a
    process pool over `workers`, default all cores) in chunks of `chunksize` flights
    (default :func:`chunk_size`); rows come back in seed order whatever the executor.
    `on_rows` gets each chunk's rows as it finishes (to stream them to a file); `progress`
    wraps an iterable of flights that moves as each chunk finishes. On an exception
    (Ctrl-C, SIGTERM) the chunks not started are cancelled before it propagates."""
    todo = list(range(base_seed, base_seed + n)) if seeds is None else list(seeds)
    if seeds is None and n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    if not todo:
        return CampaignResult([])
    size = chunksize or chunk_size(len(todo), workers or os.cpu_count() or 1)
    chunks = [todo[i : i + size] for i in range(0, len(todo), size)]
    rows: list[dict[str, Any]] = []
    with ExitStack() as stack:
        ex = executor or stack.enter_context(make_executor("process", workers))
        futures = [ex.submit(fly_chunk, c, estimation) for c in chunks]

        def finished() -> Iterator[dict[str, Any]]:
            for fut in as_completed(futures):
                chunk = fut.result()
                if on_rows is not None:
                    on_rows(chunk)
                yield from chunk

        flights: Iterable[dict[str, Any]] = finished()
        if progress is not None:
            flights = progress(flights, len(todo))
        try:
            rows = sorted(flights, key=lambda f: int(f["seed"]))
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise
    return CampaignResult(rows)
