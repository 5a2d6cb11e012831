"""The direction suite (``bbmpc directions``): seeded random rest-to-rest moves in every
direction, the adaptive bang-bang controller against a PID refined for settle time.

Each move is drawn from its seed alone (``numpy.random.default_rng([seed, 360])``): a direction
uniform over 360° (the vehicle's heading stays 0, so a move of 45° drives both axes alike), a
horizontal distance uniform in 1–7 m and an altitude change uniform in ±0.5 m, from
(0, 0, 1.5) m. Flights last 8 s, so that "for good" means several seconds after the arrival.

Simulators (``sim``):

* ``own`` — this package's, with the attitude loop `loop`: ``first`` (the default
  ``SimConfig()``: rate-limited first-order lag, τ 0.04 s, 6 rad/s), ``second`` (a
  second-order loop like RotorPy's identified one: ωn 29.3 rad/s, ζ 1.2, 7.4 rad/s) or
  ``coupled`` (``SimConfig(attitude_coupled=True)``: the tilt vector turns toward the command
  along one great circle, the lag and rate limit acting on the rotation angle). With
  `offmodel` each flight's plant is drawn as :func:`bbmpc.experiments.offmodel.draw` draws it
  (mass ×0.85–1.15, Cd ×0.7–1.3, attitude τ 0.03–0.06 s — the second-order ωn scaled by
  0.04 s/τ — and 5–8 rad/s, latency 0–20 ms, wind 0–1.5 m/s, noise 0.02 m and 0.02 m/s;
  its own seed stream, its move ignored); the controllers are told only the nominal loop.
  ``thrust_lag`` (``--thrust-lag``) makes the plant's thrust lag its command by a first-order
  τ (``SimConfig.thrust_time_constant``), as rotors do: the own simulator otherwise delivers a
  thrust change at once, which RotorPy and Crazyflow do not.
  ``offmodel_factors`` draws only some of these (``--offmodel-only wind,mass``; the others at
  the model's value, ``none`` the nominal plant on the same moves): which mismatch costs what.
* ``rotorpy`` — the Hummingbird at 250 Hz.
* ``crazyflow`` — the cf21B_500 at 500 Hz (no wind: the adapter has none).

Wind (``own`` without `offmodel`, ``rotorpy``): `wind` m/s from a direction drawn per flight
(uniform over 360°), on the flights picked by `wind_share`: flight `seed` is windy when the
fractional part of seed·φ (φ the golden ratio) is below the share — a low-discrepancy
choice, so any run of consecutive seeds has the share to within a flight or two, and a seed
is windy or calm whatever the run. Default share 1: every flight.

Controllers: ``bangbang-adaptive`` — flown the way the README recommends off-model: the
vehicle and the second-order attitude loop :func:`bbmpc.identify` fits to an open-loop record
of the (nominal, calm) simulator (pitch steps of ±30° and a diagonal flip, so a coupled loop
is identified as one: its identification takes ~40 s, the others' ~5 s), the ``ADAPTIVE``
preset (estimation on, overspeed braking), the measured attitude passed each tick (in the own
simulator `model` ``exact`` gives it the nominal loop's own law instead: see ``MODELS``;
``Setup.changes`` — ``bbmpc directions --set NAME=VALUE`` — change options of that preset;
:func:`record` — ``--record SEED PATH`` — saves one move's flights tick by tick);
and ``pid`` — the native cascaded PID with its integral terms (velocity loop ``ki_vel`` 0.5
on ±1 m of integral, altitude ``ki_z`` 3), its ``kp_pos`` / ``kp_vel`` and then its altitude
``kp_z`` / ``kd_z`` refined per simulator for the earliest mean 3-D settle time
(:func:`bbmpc.experiments.tuning.tune_settle`: a coarse grid, then a refinement re-centred
until its optimum is inside its grid; see ``STAGES``) over a training set of calm moves
drawn from another seed stream (``default_rng([seed, 361])``, seeds 0…), so it never sees an
evaluation move. ``PID_GAINS`` holds the refined gains; :func:`tune_pid` re-runs the tuning.
(Table 3's PID, tuned for arrival, is not this one.)

Per flight (:func:`bbmpc.metrics`): the arrival (first within 5 cm along track), the settle
time (within 5 cm for good) in 3-D and horizontally, the horizontal overshoot along track and
the largest horizontal distance beyond the target, the final 3-D error, the settle time's
ratio to the bang-bang optimum on the flight's own plant (:func:`plant_optimum_time`: the
drawn mass, drag and wind off-model — the yardstick beside the PID), the ratio of each time
to the PID's on the same seed, and the settle time of each part of the error (along
the move, across it, vertically: :func:`bbmpc.metrics.settle_components`). Per controller
(:meth:`Suite.summary`): medians, worst cases (over the flights that settle; the others
counted), the mean of each ratio to the PID's, the share of flights where the bang-bang
controller settles no later than the PID (and where it arrives no later),
and, of the flights where it settles later, how many the part along the move, across it or
the vertical made late (``later_by_along``, ``later_by_cross``, ``later_by_vertical``: the part
that settled last).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import asdict, dataclass, replace
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .. import maneuvers as mv
from .._bbmpc import Controller, RateLimitedTransition, SecondOrderTransition, Vehicle, plan_axis
from ..inputs import writable
from ..metrics import arrival_metrics, overshoot_metrics, settle_components
from ..pid import PidController, PidGains
from ..presets import default_vehicle
from ..record import FlightRecord
from ..sim import SimConfig, Simulator
from . import offmodel
from .common import ADAPTIVE, check_adaptive_changes
from .offmodel import FACTORS as OFFMODEL_FACTORS

SIMS = ("own", "rotorpy", "crazyflow")
LOOPS = ("first", "second", "coupled")
CONTROLLERS = ("bangbang-adaptive", "pid")
MODELS = ("identified", "exact", "plant")
"""The bang-bang controller's attitude model in the own simulator: what :func:`bbmpc.identify`
fits (the default, as off-model), the nominal loop's own law (``exact``; ``first``,
``coupled``: the rate-limited first-order model, coupled for ``coupled``; ``second``: the
second-order law, no delay), or the flight's own loop's law (``plant``: off-model, the drawn
time constant, natural frequency and rate limit — a yardstick of what knowing the attitude
loop is worth, not a controller a user could fly; the latency is still learnt)."""
DURATION = 8.0
"""[s] per flight."""
START = (0.0, 0.0, 1.5)
"""[m]"""
EVAL_STREAM, TRAIN_STREAM = 360, 361
"""The seed streams of the evaluation and the PID's training moves (disjoint)."""
TRAIN_MOVES = {"own": 12, "rotorpy": 4, "crazyflow": 4}
"""Training moves per simulator (RotorPy and Crazyflow flights cost seconds each)."""
SECOND_ORDER = SimConfig(attitude_natural_frequency=29.3, attitude_damping=1.2, attitude_rate_limit=7.4)
"""The ``second`` loop: what :func:`bbmpc.identify` fits to RotorPy's Hummingbird (ωn, ζ, rate)."""
ROTORPY_RATE = 250.0
"""[Hz]"""
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0

PID_GAINS: dict[str, PidGains] = {
    # tune_pid over the 12 training moves, 2–25 s each. Horizontal: COARSE_GRID, then 5 × 5
    # rounds (78–102 gain pairs), every optimum inside its last grid; mean 3-D settle 2.418,
    # 2.749, 2.471 s with the default altitude loop. Altitude: ALTITUDE_GRID and its rounds
    # (46–52 pairs), kp_z at the grid's bound 32 (settle falls on slowly beyond it); mean
    # settle 1.666, 1.659, 1.677 s.
    "own-first": PidGains(kp_pos=3.5, kp_vel=9.25, kp_z=32.0, kd_z=11.0),
    "own-second": PidGains(kp_pos=3.25, kp_vel=6.25, kp_z=32.0, kd_z=11.0),
    "own-coupled": PidGains(kp_pos=3.5, kp_vel=10.0, kp_z=32.0, kd_z=10.0),
    # 4 training moves, CRAZYFLOW GRID then 5 × 5 rounds (73 pairs, 17 min): the arrival
    # tuning's gains again, interior, mean settle 1.712 s; altitude: SLOW_ALTITUDE_GRID and
    # 3 × 3 rounds (31 pairs, 6 min), kp_z at the grid's bound 24, mean settle 1.621 s.
    "crazyflow": PidGains(kp_pos=2.0, kp_vel=4.75, kp_z=24.0, kd_z=5.0),
    # 4 training moves, ROTORPY_GRID then 5 × 5 rounds (68 pairs, 28 min): interior, mean
    # settle 1.850 s (the arrival tuning's 2.125 / 5.5 are its neighbours); altitude:
    # SLOW_ALTITUDE_GRID and 3 × 3 rounds (40 pairs, 10 min), interior, mean settle 1.745 s.
    "rotorpy": PidGains(kp_pos=2.25, kp_vel=5.0, kp_z=8.0, kd_z=2.5),
}
"""Settle-time PID gains per simulator key (:func:`sim_key`), from :func:`tune_pid` (the
integral gains are :class:`PidGains`' defaults); a key missing here is tuned on first use."""


@dataclass
class Move:
    seed: int
    direction: float
    """[rad] of the horizontal move, world frame."""
    distance: float
    """[m] horizontal."""
    climb: float
    """[m]"""
    wind_direction: float
    """[rad] the wind blows toward, if the flight is windy."""

    @property
    def target(self) -> tuple[float, float, float]:
        return (
            START[0] + self.distance * math.cos(self.direction),
            START[1] + self.distance * math.sin(self.direction),
            START[2] + self.climb,
        )

    def maneuver(self) -> mv.Maneuver:
        return mv.Maneuver(f"direction-{self.seed}", START, [mv.Waypoint(self.target)], duration=DURATION)


def draw(seed: int, stream: int = EVAL_STREAM) -> Move:
    """The move of `seed` (see the module docs); `stream` ``TRAIN_STREAM`` for training moves."""
    rng = np.random.default_rng([seed, stream])
    return Move(
        seed=seed,
        direction=float(rng.uniform(0, 2 * math.pi)),
        distance=float(rng.uniform(1.0, 7.0)),
        climb=float(rng.uniform(-0.5, 0.5)),
        wind_direction=float(rng.uniform(0, 2 * math.pi)),
    )


def windy(seed: int, share: float) -> bool:
    """Whether flight `seed` flies in the wind for a windy `share` (see the module docs)."""
    return (seed * GOLDEN) % 1.0 < share


@dataclass(frozen=True)
class Setup:
    """What a suite flies in: the simulator and its options."""

    sim: str = "own"
    loop: str = "first"
    offmodel: bool = False
    wind: float = 0.0
    """[m/s]"""
    wind_share: float = 1.0
    model: str = "identified"
    """See ``MODELS``; own simulator only."""
    changes: tuple[tuple[str, Any], ...] = ()
    """(name, value) changes to the bang-bang controller's ``ADAPTIVE`` configuration
    (``--set NAME=VALUE``): keyword arguments of :class:`bbmpc.Controller`."""
    offmodel_factors: tuple[str, ...] = OFFMODEL_FACTORS
    """With `offmodel`: the factors drawn off the model (``offmodel.FACTORS``), the others at
    the model's value (:func:`bbmpc.experiments.offmodel.only`; ``--offmodel-only``)."""
    thrust_lag: float = 0.0
    """Own simulator: the plant's thrust lags its command by this first-order τ [s]
    (``SimConfig.thrust_time_constant``; ``--thrust-lag``), on every flight and both
    controllers; neither models it, and the identification record and the PID's gains are
    the lag-free loop's."""

    def adaptive(self) -> dict[str, Any]:
        """The bang-bang controller's configuration: ``ADAPTIVE`` with the changes (checked
        by :meth:`check`)."""
        return {**ADAPTIVE, **dict(self.changes)}

    def check(self) -> None:
        if self.sim not in SIMS:
            raise ValueError(f"sim: expected one of {', '.join(SIMS)}, got {self.sim!r}")
        if self.loop not in LOOPS:
            raise ValueError(f"loop: expected one of {', '.join(LOOPS)}, got {self.loop!r}")
        if self.sim != "own" and self.loop != "first":
            raise ValueError(f"loop: the attitude loop is chosen for the own simulator only, not {self.sim}")
        if self.sim != "own" and self.offmodel:
            raise ValueError(f"offmodel: drawn plants are for the own simulator only, not {self.sim}")
        if not (math.isfinite(self.wind) and 0 <= self.wind <= 20):
            raise ValueError(f"wind must be in [0, 20] m/s, got {self.wind}")
        if not (math.isfinite(self.wind_share) and 0 <= self.wind_share <= 1):
            raise ValueError(f"wind_share must be in [0, 1], got {self.wind_share}")
        if self.model not in MODELS:
            raise ValueError(f"model: expected one of {', '.join(MODELS)}, got {self.model!r}")
        if self.model == "plant" and not self.offmodel:
            raise ValueError("model: 'plant' is the drawn plant's loop; give offmodel too (else use 'exact')")
        if self.sim != "own" and self.model != "identified":
            raise ValueError(f"model: {self.sim} flies the identified model only")
        unknown = sorted(set(self.offmodel_factors) - set(offmodel.FACTORS))
        if unknown:
            known = ", ".join(offmodel.FACTORS)
            raise ValueError(f"offmodel_factors: expected some of {known}, got {unknown}")
        if not self.offmodel and set(self.offmodel_factors) != set(offmodel.FACTORS):
            raise ValueError("offmodel_factors: chooses among the off-model factors; give offmodel too")
        if self.wind > 0 and self.offmodel:
            raise ValueError("wind: offmodel draws its own wind (0-1.5 m/s); give one or the other")
        if self.wind > 0 and self.sim == "crazyflow":
            raise ValueError("wind: the Crazyflow adapter has no wind")
        if not (math.isfinite(self.thrust_lag) and 0 <= self.thrust_lag <= MAX_THRUST_LAG):
            raise ValueError(f"thrust_lag must be in [0, {MAX_THRUST_LAG:g}] s, got {self.thrust_lag}")
        if self.thrust_lag > 0 and self.sim != "own":
            raise ValueError(f"thrust_lag: a lag added to the own simulator's thrust, not {self.sim}'s")
        check_adaptive_changes(dict(self.changes))

    def wind_of(self, move: Move) -> tuple[float, float, float]:
        if self.wind == 0 or not windy(move.seed, self.wind_share):
            return (0.0, 0.0, 0.0)
        return (self.wind * math.cos(move.wind_direction), self.wind * math.sin(move.wind_direction), 0.0)


MAX_THRUST_LAG = 0.5
"""Longest thrust lag a suite takes [s] (rotors spin up in tens of milliseconds)."""


def sim_key(setup: Setup) -> str:
    """The key of the PID's gains: the simulator (and the own simulator's loop; the PID does
    not depend on the bang-bang controller's model)."""
    return f"own-{setup.loop}" if setup.sim == "own" else setup.sim


def nominal(loop: str) -> SimConfig:
    """The own simulator's nominal configuration of `loop` (calm, no noise)."""
    if loop == "first":
        return SimConfig()
    if loop == "second":
        return replace(SECOND_ORDER)
    if loop == "coupled":
        return SimConfig(attitude_coupled=True)
    raise ValueError(f"loop: expected one of {', '.join(LOOPS)}, got {loop!r}")


class _Steps:
    """An open-loop identification flight: pitch steps of ±`tilt` (flips included), then a
    diagonal flip (pitch ±`tilt` with roll ±0.7·`tilt`, as
    ``rotorpy_sim.identification_record(diagonal=True)``: from it :func:`bbmpc.identify` tells
    a coupled loop from a per-axis one), each held for 0.6 s, with the thrust that holds
    altitude."""

    STEPS: tuple[tuple[float, float], ...] = (
        *((p, 0.0) for p in (0.0, 1.0, -1.0, 0.6, -0.6, 0.0)),
        *((1.0, 0.7), (-1.0, -0.7), (0.0, 0.0)),
    )
    HOLD = 0.6
    """[s]"""

    def __init__(self, veh: Vehicle, dt: float, tilt: float) -> None:
        self.veh, self.dt, self.tilt, self.i = veh, dt, tilt, 0

    def reset(self) -> None:
        self.i = 0

    def update(self, *args: Any, **kwargs: Any) -> Any:
        p, r = self.STEPS[min(int(self.i * self.dt / self.HOLD), len(self.STEPS) - 1)]
        pitch, roll = self.tilt * p, self.tilt * r
        self.i += 1
        return _Command(pitch, roll, self.veh.mass * self.veh.g / (math.cos(pitch) * math.cos(roll)))


@dataclass
class _Command:
    pitch: float
    roll: float
    thrust: float


@lru_cache(maxsize=8)
def own_model(loop: str) -> tuple[Vehicle, Any]:
    """The vehicle and second-order transition :func:`bbmpc.identify` fits to an open-loop
    record of the own simulator's nominal `loop` (cached)."""
    from ..identification import identify

    veh, cfg = default_vehicle(), nominal(loop)
    rec = Simulator(veh, cfg).fly(
        _Steps(veh, 1.0 / cfg.control_rate, veh.max_pitch),
        mv.Maneuver("identification", (0, 0, 5), [mv.Waypoint((0, 0, 5))]),
        len(_Steps.STEPS) * _Steps.HOLD,
    )
    idn = identify(rec)
    return idn.vehicle(veh.max_pitch, g=veh.g), idn.transition()


def loop_law(cfg: SimConfig) -> Any:
    """The attitude loop of `cfg` as a transition model: its second-order law (no delay) or
    its rate-limited first-order one (coupled if the loop is)."""
    if cfg.attitude_natural_frequency > 0:
        return SecondOrderTransition(
            cfg.attitude_natural_frequency, cfg.attitude_damping, cfg.attitude_rate_limit, 0.0
        )
    return RateLimitedTransition(
        cfg.attitude_rate_limit, cfg.attitude_time_constant, coupled=cfg.attitude_coupled
    )


def exact_model(loop: str) -> Any:
    """The nominal `loop`'s own law as a transition model (the coupled loop's: the
    rate-limited first-order model turning the tilt as one rotation)."""
    return loop_law(nominal(loop))


def own_plant(setup: Setup, move: Move) -> SimConfig:
    """The plant of `move`: the nominal loop, or with `offmodel` the drawn one (with the
    setup's thrust lag either way)."""
    cfg = replace(nominal(setup.loop), wind=setup.wind_of(move), thrust_time_constant=setup.thrust_lag)
    if not setup.offmodel:
        return cfg
    spec = offmodel.only(offmodel.draw(move.seed), setup.offmodel_factors)
    veh = default_vehicle()
    drawn = offmodel.plant(spec, veh, noise="noise" in setup.offmodel_factors)
    # Scale a second-order loop's speed as the drawn τ scales the first-order one.
    wn = cfg.attitude_natural_frequency * SimConfig().attitude_time_constant / spec.attitude_time_constant
    return replace(
        drawn,
        attitude_natural_frequency=wn,
        attitude_damping=cfg.attitude_damping,
        attitude_coupled=cfg.attitude_coupled,
        thrust_time_constant=setup.thrust_lag,
    )


def _fly_own(setup: Setup, kind: str, gains: PidGains, m: mv.Maneuver, plant: SimConfig) -> FlightRecord:
    veh = default_vehicle()
    dt = 1.0 / plant.control_rate
    if kind == "pid":
        ctrl: Any = PidController(veh, gains, dt=dt)
    elif setup.model == "plant":
        ctrl = Controller(veh, transition=loop_law(plant), dt=dt, **setup.adaptive())
    elif setup.model == "exact":
        ctrl = Controller(veh, transition=exact_model(setup.loop), dt=dt, **setup.adaptive())
    else:
        gveh, tr = own_model(setup.loop)
        ctrl = Controller(gveh, transition=tr, dt=dt, **setup.adaptive())
    return Simulator(veh, plant).fly(ctrl, m)


def _fly_rotorpy(
    kind: str, gains: PidGains, m: mv.Maneuver, wind: Sequence[float], adaptive: dict[str, Any]
) -> FlightRecord:
    from .. import rotorpy_sim as rs
    from . import rotorpy as rc

    veh, idn = _rotorpy_setup()
    if kind == "pid":
        ctrl: Any = PidController(veh, gains, dt=1.0 / ROTORPY_RATE)
    else:
        ctrl = rc.controller("bangbang-adaptive", veh, idn, ROTORPY_RATE, "hummingbird", adaptive=adaptive)
    return rs.fly(ctrl, m, vehicle="hummingbird", rate=ROTORPY_RATE, duration=m.duration, wind=wind)


@lru_cache(maxsize=1)
def _rotorpy_setup() -> tuple[Vehicle, Any]:
    from . import rotorpy as rc

    return rc.setup("hummingbird", 30.0)


def _fly_crazyflow(kind: str, gains: PidGains, m: mv.Maneuver, adaptive: dict[str, Any]) -> FlightRecord:
    from .. import crazyflow_sim as cs
    from . import crazyflow as cc

    ctrl = (
        cc.controller(kind, 30.0, gains)
        if kind == "pid"
        else cc.controller("bangbang-adaptive", adaptive=adaptive)
    )
    return cs.fly(ctrl, m, duration=m.duration)


def fly_record(setup: Setup, kind: str, move: Move, gains: PidGains | None = None) -> FlightRecord:
    """One move with one controller (``CONTROLLERS``) in `setup`'s simulator."""
    if kind not in CONTROLLERS:
        raise ValueError(f"controller: expected one of {', '.join(CONTROLLERS)}, got {kind!r}")
    g = gains or PidGains()
    m = move.maneuver()
    if setup.sim == "own":
        return _fly_own(setup, kind, g, m, own_plant(setup, move))
    if setup.sim == "rotorpy":
        return _fly_rotorpy(kind, g, m, setup.wind_of(move), setup.adaptive())
    return _fly_crazyflow(kind, g, m, setup.adaptive())


def optimum_time(setup: Setup, move: Move) -> float:
    """The analytic optimum of the move's critical (larger) horizontal axis [s]: the bang-bang
    plan on the simulator's nominal model (the own simulator's vehicle, RotorPy's and
    Crazyflow's identified ones), instantaneous attitude, no wind — the yardstick beside the
    PID (as :func:`bbmpc.experiments.offmodel.optimum_time`; the heading is 0)."""
    critical = max(abs(math.cos(move.direction)), abs(math.sin(move.direction))) * move.distance
    return float(plan_axis(0.0, 0.0, critical, 0.0, _nominal_vehicle(setup), tolerance=1e-6).eta)


def _nominal_vehicle(setup: Setup) -> Vehicle:
    """The simulator's nominal vehicle: the own simulator's, RotorPy's and Crazyflow's
    identified ones (30° tilt)."""
    if setup.sim == "own":
        return default_vehicle()
    if setup.sim == "rotorpy":
        from . import rotorpy as rc

        return rc.generic_model("hummingbird", 30.0)[0]
    from .. import crazyflow_sim as cs

    return cs.identified().vehicle(math.radians(30.0), g=9.81)


def plant_vehicle(setup: Setup, move: Move) -> tuple[Vehicle, tuple[float, float, float]]:
    """The vehicle and wind [m/s] of `move`'s plant: off-model the drawn mass and drag, else
    the nominal or identified vehicle (:func:`_nominal_vehicle`); the flight's wind."""
    nominal = _nominal_vehicle(setup)
    if setup.sim == "own" and setup.offmodel:
        plant = own_plant(setup, move)
        mass = plant.plant_mass if plant.plant_mass is not None else nominal.mass
        drag = plant.plant_drag if plant.plant_drag is not None else nominal.drag_coefficient
        veh = Vehicle(mass, drag, max_pitch=nominal.max_pitch, max_roll=nominal.max_roll, g=nominal.g)
        return veh, plant.wind
    return nominal, setup.wind_of(move)


def plant_optimum_time(setup: Setup, move: Move) -> float:
    """The bang-bang optimum of the move on the flight's own plant [s]: each horizontal axis'
    plan from rest to rest (Eq. 3–5: instantaneous attitude, constant altitude) under the
    flight's wind (k·w), the later of the two — on the drawn mass and drag off-model, on the
    nominal or identified model elsewhere (as :func:`optimum_time`). What a controller that
    knew the plant could do at best horizontally; it leaves out the attitude loop, the latency
    and the altitude change, so flights take longer (a settle within 5 cm can come a little
    sooner: the stop may end inside the tolerance)."""
    veh, wind = plant_vehicle(setup, move)
    k = veh.drag_rate
    e = (move.target[0] - START[0], move.target[1] - START[1])
    return max(
        float(plan_axis(0.0, 0.0, e[i], 0.0, veh, axis=axis, disturbance=k * wind[i], tolerance=1e-6).eta)
        for i, axis in enumerate(("x", "y"))
    )


ARRIVAL_TOLERANCE = 0.05
"""[m] The arrival's tolerance along the move (:func:`bbmpc.metrics.arrival_metrics`)."""


def horizontal_tolerance(move: Move, tolerance: float = ARRIVAL_TOLERANCE) -> float:
    """The horizontal distance short of the target at which a flight whose altitude has
    arrived counts as arrived along the 3-D move: `tolerance` · (3-D length / horizontal
    length) — the most lenient, so that a horizontal bound stays a bound of the 3-D arrival."""
    return tolerance * math.hypot(move.distance, move.climb) / move.distance


def bound_model(setup: Setup, move: Move) -> tuple[Vehicle, Any, tuple[float, float]]:
    """What :func:`arrival_bound` knows of `move`'s plant: the vehicle (:func:`plant_vehicle`:
    the drawn mass and drag off-model), the attitude loop (the own
    plant's law, off-model the drawn loop; RotorPy's and Crazyflow's identified one) and the
    wind's acceleration k·w."""
    veh, wind = plant_vehicle(setup, move)
    if setup.sim == "own":
        loop = loop_law(own_plant(setup, move))
    elif setup.sim == "rotorpy":
        from . import rotorpy as rc

        loop = rc.generic_model("hummingbird", 30.0)[1]
    else:
        from .. import crazyflow_sim as cs

        loop = cs.identified().transition()
    k = veh.drag_rate
    return veh, loop, (k * wind[0], k * wind[1])


def arrival_bound(setup: Setup, move: Move, overshoot: float = 0.0) -> float:
    """The least arrival [s] of any flight of `move` that holds its altitude, tilts through
    the plant's attitude loop and goes no further than `overshoot` [m] past the target
    (:func:`bbmpc.reference.arrival_bound` on :func:`bound_model`, the horizontal tolerance of
    :func:`horizontal_tolerance`; latency, noise and the loop's delay left out). Needs CasADi."""
    from ..reference import arrival_bound as bound

    veh, loop, disturbance = bound_model(setup, move)
    tol = horizontal_tolerance(move)
    return bound(veh, START, move.target, loop, tol, max(0.0, overshoot), disturbance).duration


def with_bounds(suite: Suite, progress: Callable[[Iterable[Any]], Iterable[Any]] = lambda x: x) -> Suite:
    """`suite` with each flight's ``arrival_bound`` (its own overshoot past the target
    allowed) and ``arrival_bound_ratio`` (arrival / bound), one CasADi solve a flight."""
    flights = []
    for f in progress(suite.flights):
        b = arrival_bound(suite.setup, draw(f["seed"]), f["overshoot_beyond"])
        flights.append(f | {"arrival_bound": b, "arrival_bound_ratio": f["arrival_time"] / b})
    return replace(suite, flights=flights)


def fly(setup: Setup, kind: str, seed: int, gains: PidGains | None = None) -> dict[str, Any]:
    """One evaluation flight: its move and metrics (the ratios to the PID come in :class:`Suite`)."""
    return flight_metrics(setup, kind, seed, fly_record(setup, kind, draw(seed), gains))


def flight_metrics(setup: Setup, kind: str, seed: int, rec: FlightRecord) -> dict[str, Any]:
    """The move of `seed` and the metrics of `rec`, its flight with controller `kind`."""
    move = draw(seed)
    target = move.target
    met = arrival_metrics(rec.time, rec.position, rec.velocity, START, target)
    over = overshoot_metrics(rec.position, START, target)
    parts = settle_components(rec.time, rec.position, START, target)
    best = plant_optimum_time(setup, move)
    wind = setup.wind_of(move)
    return {
        "seed": seed,
        "controller": kind,
        "direction": move.direction,
        "distance": move.distance,
        "climb": move.climb,
        "wind": math.hypot(wind[0], wind[1]),
        "wind_direction": move.wind_direction if wind != (0.0, 0.0, 0.0) else float("nan"),
        "arrival_time": met.arrival_time,
        "settle_time": met.settle_time,
        "settle_time_horizontal": met.settle_time_horizontal,
        "settle_time_along": parts.along,
        "settle_time_cross": parts.cross,
        "settle_time_vertical": parts.vertical,
        "settles_last": parts.last(),
        "overshoot_along_track": over.along_track,
        "overshoot_beyond": over.beyond,
        "final_error": met.final_error,
        "arrival_optimum_ratio": met.arrival_time / optimum_time(setup, move),
        "plant_optimum_time": best,
        "settle_optimum_ratio": met.settle_time / best,
    }


TIMES = ("arrival_time", "settle_time", "settle_time_horizontal")
PARTS = ("along", "cross", "vertical")
"""The parts of a move's error (:func:`bbmpc.metrics.settle_components`): a flight settling
later than the PID counts in the summary's ``later_by_<part>`` for the part that settled last."""
RATIOS = {k: k.replace("_time", "") + "_ratio" for k in TIMES}
"""Per time, the key of its ratio to the PID's."""


def _finite(values: Iterable[float]) -> np.ndarray:
    a = np.asarray(list(values), dtype=float)
    return a[np.isfinite(a)]


def _median(values: Iterable[float]) -> float:
    a = _finite(values)
    return float(np.median(a)) if a.size else float("nan")


def _max(values: Iterable[float]) -> float:
    a = _finite(values)
    return float(a.max()) if a.size else float("nan")


def _mean(values: Iterable[float]) -> float:
    a = _finite(values)
    return float(a.mean()) if a.size else float("nan")


@dataclass
class Suite:
    setup: Setup
    pid_gains: PidGains
    flights: list[dict[str, Any]]
    """Per flight, with the ratios of its times to the PID's (NaN where either is NaN)."""

    def of(self, kind: str) -> list[dict[str, Any]]:
        return [f for f in self.flights if f["controller"] == kind]

    def summary(self, reference: str = "pid") -> dict[str, dict[str, float]]:
        """Per controller: the median and worst (largest, over the finite values) of every
        metric and ratio (with :func:`with_bounds`, the arrival's ratio to its bound too, and
        its least, ``arrival_bound_ratio_min``), the mean of each ratio to `reference` (``<ratio>_mean``), the
        flights that never arrive or settle, the share that settles (3-D, and horizontally)
        and that arrives no later than `reference` (a flight settling where the reference never
        does counts; one never settling does not), and of the late settles how many each part
        of the error made late (``later_by_<part>``, see ``PARTS``)."""
        ref = {f["seed"]: f for f in self.of(reference)}
        out: dict[str, dict[str, float]] = {}
        keys = (
            *TIMES,
            *(f"settle_time_{part}" for part in PARTS),
            "overshoot_along_track",
            "overshoot_beyond",
            "final_error",
            "arrival_optimum_ratio",
            "settle_optimum_ratio",
            *RATIOS.values(),
            *(("arrival_bound_ratio",) if all("arrival_bound_ratio" in f for f in self.flights) else ()),
        )
        for kind in dict.fromkeys(f["controller"] for f in self.flights):
            fs = self.of(kind)
            row: dict[str, float] = {"flights": float(len(fs))}
            for k in keys:
                row[f"{k}_median"] = _median(f[k] for f in fs)
                row[f"{k}_max"] = _max(f[k] for f in fs)
            for k in RATIOS.values():
                row[f"{k}_mean"] = _mean(f[k] for f in fs)
            if "arrival_bound_ratio_median" in row:
                row["arrival_bound_ratio_min"] = -_max(-f["arrival_bound_ratio"] for f in fs)
            row["never_arrived"] = float(sum(not math.isfinite(f["arrival_time"]) for f in fs))
            row["never_settled"] = float(sum(not math.isfinite(f["settle_time"]) for f in fs))
            if kind != reference:
                for k, name in (
                    ("settle_time", "settles_no_later"),
                    ("settle_time_horizontal", "settles_xy_no_later"),
                    ("arrival_time", "arrives_no_later"),
                ):
                    ok = [_no_later(f[k], ref[f["seed"]][k]) for f in fs if f["seed"] in ref]
                    row[name] = float(np.mean(ok)) if ok else float("nan")
                # What made the late 3-D settles late: the part of the error settling last.
                late = [
                    f
                    for f in fs
                    if f["seed"] in ref and not _no_later(f["settle_time"], ref[f["seed"]]["settle_time"])
                ]
                for part in PARTS:
                    row[f"later_by_{part}"] = float(sum(f["settles_last"] == part for f in late))
            out[kind] = row
        return out

    def as_json(self) -> dict[str, Any]:
        return {
            "setup": asdict(self.setup),
            "pid_gains": asdict(self.pid_gains),
            "summary": self.summary(),
            "flights": self.flights,
        }


def _no_later(t: float, ref: float) -> bool:
    return math.isfinite(t) and (not math.isfinite(ref) or t <= ref)


def _with_ratios(flights: list[dict[str, Any]], reference: str = "pid") -> list[dict[str, Any]]:
    ref = {f["seed"]: f for f in flights if f["controller"] == reference}
    out = []
    for f in flights:
        r = ref.get(f["seed"])
        ratios = {RATIOS[k]: (f[k] / r[k] if r is not None and r[k] > 0 else float("nan")) for k in TIMES}
        out.append(f | ratios)
    return out


def training_moves(sim: str, n: int | None = None) -> list[Move]:
    """The PID's training set: `n` (default ``TRAIN_MOVES[sim]``) calm moves of ``TRAIN_STREAM``."""
    count = TRAIN_MOVES[sim] if n is None else n
    if count < 1:
        raise ValueError(f"n_moves must be >= 1, got {count}")
    return [draw(s, TRAIN_STREAM) for s in range(count)]


STAGES = ("horizontal", "vertical")
"""The settle-time tuning's stages, in order: (kp_pos, kp_vel), then the altitude loop's
(kp_z, kd_z) from the first stage's optimum, within its coarse grid's bounds — one pass of
coordinate descent (a second horizontal pass in the own simulator moved kp_vel by 1–3 for
under 1 % of settle time)."""


def tune_pid(
    setup: Setup, n_moves: int | None = None, base: PidGains | None = None, stages: Sequence[str] = STAGES
) -> tuple[PidGains, list[tuple[Any, list[Any]]]]:
    """The settle-time PID of `setup`'s simulator (nominal plant, calm), refined over the
    training moves from `base` (default :class:`PidGains`) by each of `stages`: the gains and,
    per stage, the optimum's :class:`~bbmpc.experiments.tuning.SettlePoint` and every point
    flown."""
    from . import tuning

    for st in stages:
        if st not in STAGES:
            raise ValueError(f"stages: expected some of {', '.join(STAGES)}, got {st!r}")
    # The PID does not depend on the bang-bang controller's model.
    calm = Setup(setup.sim, setup.loop, model="exact" if setup.model == "plant" else setup.model)
    moves = {m.maneuver().name: m for m in training_moves(setup.sim, n_moves)}

    def fly_gains(gains: PidGains, m: mv.Maneuver) -> FlightRecord:
        return fly_record(calm, "pid", moves[m.name], gains)

    slow = setup.sim != "own"
    if setup.sim == "rotorpy":
        grid = tuning.ROTORPY_GRID
    elif setup.sim == "crazyflow":
        from .crazyflow import GRID as grid
    else:
        grid = tuning.COARSE_GRID
    gains = base or PidGains()
    done = []
    maneuvers = [m.maneuver() for m in moves.values()]
    for st in stages:
        if st == "horizontal":
            opt, points = tuning.tune_settle(maneuvers, fly_gains, grid, gains)
        else:
            # Fewer points per refinement round where flights cost seconds.
            zgrid = tuning.SLOW_ALTITUDE_GRID if slow else tuning.ALTITUDE_GRID
            opt, points = tuning.tune_settle(
                maneuvers, fly_gains, zgrid, gains, ("kp_z", "kd_z"), 3 if slow else 5, bounded=True
            )
        gains = opt.gains
        done.append((opt, points))
    return gains, done


def pid_gains(setup: Setup) -> PidGains:
    """``PID_GAINS`` of `setup`'s simulator, tuned now (:func:`tune_pid`) if it has none."""
    key = sim_key(setup)
    if key not in PID_GAINS:
        PID_GAINS[key] = tune_pid(setup)[0]
    return PID_GAINS[key]


def pid_record_path(path: str | Path) -> Path:
    """Where :func:`record` saves the PID's flight beside the bang-bang one's `path`."""
    p = Path(path)
    return p.with_name(f"{p.stem}-pid{p.suffix}")


def record(setup: Setup, seed: int, path: str, gains: PidGains | None = None) -> list[dict[str, Any]]:
    """Flies the move of `seed` with both controllers and saves each flight's record
    (:meth:`FlightRecord.save`: every tick's position, velocity, attitude, command, ETA and
    phase): the bang-bang controller's to `path` (``.csv`` or ``.npz``), the PID's beside it
    with ``-pid`` before the suffix. Returns both flights' metrics (ratios to the PID's
    included), as a suite row."""
    setup.check()
    p = Path(path)
    if p.suffix not in (".csv", ".npz"):
        raise ValueError(f"record: {p}: expected a .csv or .npz path")
    paths = {CONTROLLERS[0]: p, "pid": pid_record_path(p)}
    for q in paths.values():
        writable(q)
    g = gains or pid_gains(setup)
    flights = []
    for kind in CONTROLLERS:
        rec = fly_record(setup, kind, draw(seed), g)
        rec.save(paths[kind])
        flights.append(flight_metrics(setup, kind, seed, rec))
    return _with_ratios(flights)


def _fly_job(setup: Setup, kind: str, seed: int, gains: PidGains) -> dict[str, Any]:
    return fly(setup, kind, seed, gains)


def run(
    setup: Setup,
    n: int = 50,
    base_seed: int = 0,
    gains: PidGains | None = None,
    workers: int = 1,
    progress: Callable[[Iterable[Any]], Iterable[Any]] = lambda x: x,
) -> Suite:
    """Flies seeds base_seed … base_seed+n−1 with both controllers. `gains`: the PID's
    (default :func:`pid_gains`). With `workers` > 1 the flights run on threads in the own
    simulator (its flights release the GIL) and on processes in RotorPy and Crazyflow (each
    worker identifies and builds its simulator once)."""
    setup.check()
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    if base_seed < 0:
        raise ValueError(f"seed must be >= 0, got {base_seed}")
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    g = gains or pid_gains(setup)
    jobs = [(setup, k, s, g) for s in range(base_seed, base_seed + n) for k in CONTROLLERS]
    if workers == 1:
        flights = [_fly_job(*j) for j in progress(jobs)]
    else:
        ex: Executor = (
            ThreadPoolExecutor(max_workers=workers)
            if setup.sim == "own"
            else ProcessPoolExecutor(max_workers=workers)
        )
        with ex:
            futures = [ex.submit(_fly_job, *j) for j in jobs]
            flights = [f.result() for f in progress(futures)]
    return Suite(setup, g, _with_ratios(flights))
