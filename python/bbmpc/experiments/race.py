"""Races through a track's gates: the look-ahead bang-bang controller, the greedy one of the
paper's §6.4, a PID tuned for the track by a coarse grid and a refinement, and (in RotorPy)
RotorPy's SE3 controller on its minimum-snap trajectory, against the CasADi minimum-time
lap (full model, same gates and radius).

Lap times are of flying laps, gate 0 to gate 0, judged on the true path
(:func:`bbmpc.race.score`); a race of N laps starts at rest at the track's start.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from .. import maneuvers as mv
from .. import race as rc
from .._bbmpc import Controller, Vehicle
from ..pid import PidController, PidGains
from ..presets import default_vehicle
from ..record import FlightRecord
from ..sim import SimConfig, Simulator
from ..tracks import Track
from .common import parse_transition

CONTROLLERS = ("bangbang", "bangbang-greedy", "pid")
"""``bangbang``: the compensated controller with look-ahead passing speeds on the racing line
below; ``bangbang-greedy``: the same controller at the paper's fixed 2 m/s, switching 0.7 m
before each gate (§6.4); ``pid``: the PID baseline, tuned per track (:func:`tune_pid`)."""

RACING_LINE: dict[str, float] = {"switch_distance": 1.0, "inside": 0.5, "turn_share": 0.85}
"""The look-ahead runner's line: aim half a radius inside each gate's centre (toward the inside
of the turn) and start on the next gate within 1 m of the current one — when the controller's
own model of that early turn (``Controller.turn_crossing``) still passes the current gate
within 0.85 of its radius. Switch and inside chosen on the three built-in tracks in the own
simulator (switch 0.6/0.8/1.0 m × inside 0.4–0.7: the best worst case with no gate missed);
the check's share on them and ``examples/tracks/slalom-climb.toml`` (1.0 / 0.9 / 0.85 / 0.8 /
0.75 / 0.7: the largest share that keeps the built-ins' laps and misses one slalom gate in 3
laps instead of 6)."""


PID_GRID: dict[str, tuple[float, ...]] = {
    "kp_pos": (1.0, 2.0, 3.0, 4.5, 6.0),
    "kp_vel": (2.0, 4.0, 8.0, 14.0, 20.0, 28.0),
    "switch_distance": (0.5, 0.9, 1.3, 1.7, 2.1),
}
"""The PID's coarse grid: its gains and its switch distance (a PID chasing the next gate
early is a strong racer: the switch is tuned with the gains)."""
PID_GRID_SMALL: dict[str, tuple[float, ...]] = {
    "kp_pos": (1.5, 3.0, 4.5),
    "kp_vel": (3.0, 6.0, 12.0),
    "switch_distance": (0.6, 1.1, 1.6, 2.1),
}
"""The grid for slow simulators (RotorPy)."""


def duration(track: Track, laps: int, speed: float = 2.0) -> float:
    """Flight time that lets a racer averaging `speed` [m/s] finish [s]."""
    return 4.0 + laps * track.length() / speed


@dataclass
class PidTuning:
    gains: PidGains
    switch_distance: float
    lap_time: float
    flights: int
    grid_edges: list[str] = field(default_factory=list)
    """Parameters whose optimum lies on the edge of the searched range (empty: interior)."""


def _race_cost(res: rc.RaceResult) -> float:
    return res.lap_time if res.lap_time is not None and res.missed_gates == 0 else math.inf


REFINE_STARTS = 3
"""The refinement starts from this many of the best coarse points (lap times are a rugged
function of the gains: one start found a 2.6 % slower local optimum on the circle)."""


def tune_pid(
    fly: Callable[[PidGains, float], rc.RaceResult],
    grid: dict[str, tuple[float, ...]] = PID_GRID,
    progress: Callable[[Iterable[Any]], Iterable[Any]] = lambda x: x,
    starts: int = REFINE_STARTS,
) -> PidTuning:
    """The fastest PID over `grid` (gains and switch distance; a race with a missed gate does
    not count), then a refinement around each of the :data:`REFINE_STARTS` best coarse points:
    two rounds of the 27 neighbours at ±15 % then ±7.5 % of the gains and ±0.15 then ±0.075 m
    of the switch distance, each round re-centred on the best so far. If the final optimum sits
    at the coarse grid's edge it is reported in ``grid_edges``."""
    keys = ("kp_pos", "kp_vel", "switch_distance")

    def cost(p: tuple[float, float, float]) -> float:
        return _race_cost(fly(PidGains(kp_pos=p[0], kp_vel=p[1]), p[2]))

    seen: dict[tuple[float, float, float], float] = {}
    coarse = [(a, b, c) for a in grid["kp_pos"] for b in grid["kp_vel"] for c in grid["switch_distance"]]
    for p in progress(coarse):
        seen[p] = cost(p)
    for best in sorted(seen, key=lambda p: seen[p])[:starts]:
        for gain_step, switch_step in ((0.15, 0.15), (0.075, 0.075)):
            around = [
                (
                    round(best[0] * (1 + a * gain_step), 4),
                    round(best[1] * (1 + b * gain_step), 4),
                    round(max(best[2] + c * switch_step, 0.05), 4),
                )
                for a in (-1, 0, 1)
                for b in (-1, 0, 1)
                for c in (-1, 0, 1)
            ]
            for p in around:
                if p not in seen:
                    seen[p] = cost(p)
            best = min(around, key=lambda p: seen[p])
    best = min(seen, key=lambda p: seen[p])
    edges = [k for i, k in enumerate(keys) if best[i] <= min(grid[k]) or best[i] >= max(grid[k])]
    return PidTuning(PidGains(kp_pos=best[0], kp_vel=best[1]), best[2], seen[best], len(seen), edges)


# --- the simulators --------------------------------------------------------------------------


def _maneuver(track: Track, laps: int) -> mv.Maneuver:
    return mv.Maneuver(
        f"race-{track.name}",
        track.start_position,
        [mv.Waypoint(track.gates[0].position)],
        duration=duration(track, laps),
    )


def runner(
    kind: str,
    track: Track,
    laps: int,
    bangbang: Controller,
    pid: PidController,
    tuning: PidTuning | None = None,
) -> rc.GateRunner:
    """The runner of controller `kind`: `bangbang` and `pid` are fresh controllers of the
    simulator's model."""
    if kind == "pid":
        switch = tuning.switch_distance if tuning else rc.GREEDY_SWITCH
        return rc.GateRunner(pid, track, laps, speed=0.0, switch_distance=switch, name=kind)
    if kind == "bangbang":
        return rc.GateRunner(bangbang, track, laps, name=kind, **RACING_LINE)
    if kind == "bangbang-greedy":
        return rc.GateRunner(
            bangbang, track, laps, speed=rc.GREEDY_SPEED, switch_distance=rc.GREEDY_SWITCH, name=kind
        )
    raise ValueError(f"unknown controller {kind!r}; known: {', '.join(CONTROLLERS)}")


@dataclass
class Sim:
    """One simulator: the model the controllers are given, how to build them, how to fly."""

    name: str
    vehicle: Vehicle
    bangbang: Callable[[], Controller]
    pid: Callable[[PidGains], PidController]
    fly: Callable[[rc.GateRunner, mv.Maneuver], FlightRecord]
    grid: dict[str, tuple[float, ...]]
    thrust_to_weight: float = 2.5
    attitude_rate: float = 6.0
    refine_starts: int = REFINE_STARTS
    """Refinement starts of the PID tuning (1 in the slow simulators)."""


def own_sim(config: SimConfig | None = None) -> Sim:
    """This package's simulator (default settings): the compensated controller is told its
    rate-limited attitude model."""
    cfg = config or SimConfig()
    veh = default_vehicle()
    dt = 1.0 / cfg.control_rate
    return Sim(
        "own",
        veh,
        lambda: Controller(veh, transition=parse_transition("model", cfg), dt=dt),
        lambda g: PidController(veh, g, dt=dt),
        lambda r, m: Simulator(veh, cfg).fly(r, m),
        PID_GRID,
        cfg.thrust_to_weight,
        cfg.attitude_rate_limit or 6.0,
    )


def rotorpy_sim(rate: float = 250.0, tilt_deg: float = 30.0) -> Sim:
    """RotorPy's Hummingbird: the controller gets what :func:`bbmpc.identify` fits to an
    open-loop record (vehicle and second-order attitude loop)."""
    from .. import rotorpy_sim as rs
    from .rotorpy import generic_model

    veh, tr = generic_model("hummingbird", tilt_deg)
    dt = 1.0 / rate
    return Sim(
        "rotorpy",
        veh,
        lambda: Controller(veh, transition=tr, dt=dt),
        lambda g: PidController(veh, g, dt=dt),
        lambda r, m: rs.fly(r, m, rate=rate),
        PID_GRID_SMALL,
        refine_starts=1,
    )


def crazyflow_sim(tilt_deg: float = 30.0) -> Sim:
    """Crazyflow's cf21B_500 (so_rpy_rotor_drag, 500 Hz): the identified second-order model."""
    from .. import crazyflow_sim as cs
    from . import crazyflow as cx

    bb = cx.controller("bangbang-2nd", tilt_deg)
    veh = bb.vehicle
    return Sim(
        "crazyflow",
        veh,
        lambda: cx.controller("bangbang-2nd", tilt_deg),
        lambda g: PidController(veh, g, dt=1.0 / cs.RATE),
        lambda r, m: cs.fly(r, m),
        PID_GRID_SMALL,
        refine_starts=1,
    )


def fly(sim: Sim, kind: str, track: Track, laps: int, tuning: PidTuning | None = None) -> rc.RaceResult:
    """One race of controller `kind` in `sim`."""
    if kind == "se3-minsnap":
        if sim.name != "rotorpy":
            raise ValueError("se3-minsnap flies in RotorPy only")
        return fly_se3_minsnap(track, laps)
    gains = tuning.gains if tuning else PidGains()
    r = runner(kind, track, laps, sim.bangbang(), sim.pid(gains), tuning)
    rec = sim.fly(r, _maneuver(track, laps))
    rec.meta["controller"] = kind
    return rc.score(rec, track, laps, r.switch_ticks, kind)


def fly_se3_minsnap(track: Track, laps: int, rate: float = 250.0, tilt_deg: float = 30.0) -> rc.RaceResult:
    """RotorPy's SE3 controller on RotorPy's minimum-snap trajectory through the gate centres
    (speed raised until its tilt reaches the limit)."""
    from .. import rotorpy_sim as rs

    seq = track.sequence(laps)
    m = mv.Maneuver(
        f"race-{track.name}",
        track.start_position,
        [mv.Waypoint(track.gates[i].position, 1.0) for i in seq[:-1]]
        + [mv.Waypoint(track.gates[seq[-1]].position)],
        duration=duration(track, laps),
    )
    rec, _ = rs.fly_se3_minsnap(m, math.radians(tilt_deg), rate=rate, duration=duration(track, laps, 1.0))
    return rc.score(rec, track, laps, None, "se3-minsnap")


# --- the race --------------------------------------------------------------------------------


@dataclass
class Race:
    track: Track
    laps: int
    sim: str
    results: dict[str, rc.RaceResult]
    min_time: Any | None
    """The minimum-time lap (a :class:`bbmpc.reference.Trajectory`), None without CasADi."""
    pid: PidTuning | None
    min_time_held: Any | None = None
    """The minimum-time lap with each leg between its gates' altitudes (as the controllers'
    altitude holds fly), None without CasADi."""

    @property
    def min_lap_time(self) -> float | None:
        return float(self.min_time.duration) if self.min_time is not None else None

    @property
    def min_lap_time_held(self) -> float | None:
        return float(self.min_time_held.duration) if self.min_time_held is not None else None

    def as_json(self) -> dict[str, Any]:
        """The schema of ``bbmpc race --json``: per controller the lap time, the gates
        missed and the ratio to the minimum-time lap; ``min-time-held`` is the minimum-time
        lap with the altitude held between the gates' (its ratio: to the free one)."""
        mt, held = self.min_lap_time, self.min_lap_time_held
        out = {name: r.as_dict(mt) for name, r in self.results.items()}
        out["min-time"] = {"lap_time": mt, "missed_gates": 0, "ratio_to_min_time": 1.0 if mt else None}
        if held is not None:
            out["min-time-held"] = {
                "lap_time": held,
                "missed_gates": 0,
                "ratio_to_min_time": held / mt if mt else None,
            }
        return {"track": self.track.name, "laps": self.laps, "controllers": out}


def min_time_lap(track: Track, sim: Sim, hold_altitude: bool = False) -> Any | None:
    """The CasADi minimum-time flying lap (full model with the simulator's vehicle, thrust
    and attitude-rate limits; with `hold_altitude` each leg between its gates' altitudes), or
    None if CasADi is not installed."""
    from .. import reference

    try:
        reference._casadi()
    except reference.MissingExtra:
        return None
    return reference.min_time_lap(
        sim.vehicle,
        track.positions,
        track.radii,
        track.normals,
        thrust_to_weight=sim.thrust_to_weight,
        attitude_rate=sim.attitude_rate,
        hold_altitude=hold_altitude,
    )


SIMULATORS: dict[str, Callable[[], Sim]] = {
    "own": own_sim,
    "rotorpy": rotorpy_sim,
    "crazyflow": crazyflow_sim,
}


def run(
    track: Track,
    laps: int = 3,
    sim: str = "own",
    controllers: Iterable[str] | None = None,
    tuning: PidTuning | None = None,
    progress: Callable[[Iterable[Any]], Iterable[Any]] = lambda x: x,
) -> Race:
    """Flies the race in `sim` with each controller (the PID tuned for the track first unless
    `tuning` is given; RotorPy adds its SE3 + minimum snap)."""
    if laps < 1:
        raise ValueError(f"laps must be >= 1, got {laps}")
    if sim not in SIMULATORS:
        raise ValueError(f"sim must be one of {', '.join(SIMULATORS)}, got {sim!r}")
    s = SIMULATORS[sim]()
    names = (
        list(controllers)
        if controllers is not None
        else [*CONTROLLERS, *(("se3-minsnap",) if sim == "rotorpy" else ())]
    )
    if "pid" in names and tuning is None:
        tuning = tune_pid(
            lambda g, d: fly(s, "pid", track, laps, PidTuning(g, d, math.nan, 0)),
            s.grid,
            progress,
            s.refine_starts,
        )
    results = {kind: fly(s, kind, track, laps, tuning) for kind in names}
    return Race(
        track, laps, sim, results, min_time_lap(track, s), tuning, min_time_lap(track, s, hold_altitude=True)
    )


def lap_slice(result: rc.RaceResult, gates: int, lap: int = 1) -> slice:
    """Record rows of lap `lap` (0-based) of a finished race on a track of `gates` gates."""
    rec = result.record
    if rec is None or len(result.lap_times) <= lap:
        return slice(0, 0)
    n = gates
    t0 = result.passes[lap * n].time
    t1 = result.passes[(lap + 1) * n].time
    return slice(int(np.searchsorted(rec.time, t0)), int(np.searchsorted(rec.time, t1)) + 1)


def speed_along(record: FlightRecord, rows: slice) -> tuple[np.ndarray, np.ndarray]:
    """(distance travelled [m], speed [m/s]) over `rows`."""
    p = np.asarray(record.position)[rows]
    v = np.asarray(record.velocity)[rows]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    return s, np.linalg.norm(v, axis=1)
