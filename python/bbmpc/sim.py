"""A 3-D quadcopter simulator for flying position controllers.

Plant (world frame, z up):

* translation: ``m·a = R(yaw)·T·[cosφ·sinθ, sinφ, cosφ·cosθ] − m·g·ẑ − Cd·(v − wind)``, i.e. the
  controller's Eq. 3-5 model in every axis, with the collective thrust limited by the
  thrust-to-weight ratio (and, with ``thrust_time_constant``, lagging its command by a
  first-order lag: the rotors' spin-up);
* attitude (the inner INDI loop of the paper's flights): each of roll and pitch tracks its
  command as ``θ̇ = clamp((θ_cmd − θ)/τ, −r, r)``. ``τ = 0`` removes the lag, ``r = 0`` the rate
  limit; with both zero the attitude equals the command and the simulator reproduces the
  instantaneous-attitude model of the controller exactly. ``attitude_coupled=True`` turns the
  tilt as one rotation instead (the thrust direction along a great circle, the law acting on
  the rotation angle), as SO(3)/quaternion attitude controllers (PX4, RotorPy) do.

Between attitude updates the acceleration is constant, so each physics step propagates the
translation in closed form (exact for linear drag) with the core's own prediction (one
implementation for the plant and the controller); the attitude is advanced by the laws of
:mod:`bbmpc.attitude` (exact for the first-order lag, then the rate limit), and the step uses
the mid-step attitude.

The flight loop and the plant are native (the ``bbmpc-sim`` crate): a :class:`bbmpc.Controller`
or :class:`bbmpc.pid.PidController` (or any object whose ``native`` attribute is one) flies
with no Python per tick and the GIL released, ~1–2 ms for a 6 s flight. Any other object with
``update(position, velocity, target, target_speed, yaw)`` returning something with ``pitch``,
``roll``, ``thrust`` (and optionally ``eta``, ``phase``), plus ``reset()``, is called back every
tick (slower: the Python call costs more than the physics). Measurement noise comes from the
native generator (xoshiro256++, ziggurat normals) seeded from ``SimConfig.seed``; given the same
normals the former pure-Python loop (``tests/oracle.py``) gives the same numbers bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any, Protocol

import numpy as np

from ._bbmpc import Controller, Pid, Vehicle, _fly
from .maneuvers import Maneuver
from .record import PHASES, FlightRecord

__all__ = ["MAX_DURATION", "PHASES", "FlightRecord", "PositionController", "SimConfig", "Simulator"]

MAX_DURATION = 3600.0
"""Longest flight [s] (an hour at 512 Hz is ~1.8 M ticks, ~200 MB of record)."""


class PositionController(Protocol):
    """The one small interface the simulator flies."""

    def update(
        self,
        position: Sequence[float],
        velocity: Sequence[float],
        target: Sequence[float],
        target_speed: float = 0.0,
        yaw: float = 0.0,
    ) -> Any: ...

    def reset(self) -> None: ...


@dataclass
class SimConfig:
    """Simulation options (SI units, radians)."""

    physics_dt: float = 1.0 / 2048.0
    """Physics step [s]; must divide the control period."""
    control_rate: float = 512.0
    """Controller rate [Hz] (the paper ran at 512 Hz)."""
    attitude_time_constant: float = 0.04
    """First-order attitude response time constant τ [s]; 0 = no lag."""
    attitude_rate_limit: float = 6.0
    """Attitude rate limit r [rad/s]; 0 = unlimited."""
    attitude_natural_frequency: float = 0.0
    """> 0: a second-order attitude loop with this ωn [rad/s] (and ``attitude_damping``,
    the rate limit above) instead of the first-order lag."""
    attitude_damping: float = 0.7
    """ζ of the second-order attitude loop."""
    attitude_coupled: bool = False
    """True: the loop turns the tilt as one rotation, as an SO(3)/quaternion attitude
    controller does — the thrust direction turns toward the commanded one along their great
    circle, the lag and rate limit (or the second-order law) acting on the rotation angle, so a
    flip of both axes takes as long as the whole rotation. False: each angle on its own."""
    latency: float = 0.0
    """Command latency [s], rounded to physics steps."""
    position_noise: float = 0.0
    """Standard deviation of the measured position [m]."""
    velocity_noise: float = 0.0
    """Standard deviation of the measured velocity [m/s]."""
    seed: int | None = None
    wind: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Constant wind [m/s] (drag acts on the airspeed)."""
    gust_amplitude: float = 0.0
    """Amplitude [m/s] of a horizontal sinusoidal gust with a seeded random direction and phase."""
    gust_frequency: float = 0.5
    """Gust frequency [Hz]."""
    plant_mass: float | None = None
    """Plant mass [kg]; None = the controller's vehicle mass."""
    plant_drag: float | None = None
    """Plant Cd [N·s/m]; None = the controller's."""
    thrust_to_weight: float = 2.5
    """Maximum thrust / weight of the plant."""
    thrust_time_constant: float = 0.0
    """First-order lag τ [s] of the collective thrust behind its command (the rotors'
    spin-up and -down; 0 = none, the thrust is the command): a flip's change of thrust then
    comes late, as on a real vehicle and in RotorPy's and Crazyflow's rotor models."""

    def validate(self) -> None:
        def pos(name: str, v: float) -> None:
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"SimConfig.{name} must be positive and finite, got {v}")

        def nonneg(name: str, v: float) -> None:
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"SimConfig.{name} must be >= 0 and finite, got {v}")

        pos("physics_dt", self.physics_dt)
        pos("attitude_damping", self.attitude_damping)
        pos("control_rate", self.control_rate)
        pos("thrust_to_weight", self.thrust_to_weight)
        for n in (
            "attitude_time_constant",
            "attitude_rate_limit",
            "attitude_natural_frequency",
            "latency",
            "position_noise",
            "velocity_noise",
            "gust_amplitude",
            "gust_frequency",
            "thrust_time_constant",
        ):
            nonneg(n, getattr(self, n))
        if not isinstance(self.attitude_coupled, bool):
            raise ValueError(
                f"SimConfig.attitude_coupled must be True or False, got {self.attitude_coupled!r}"
            )
        if len(self.wind) != 3 or not all(math.isfinite(w) for w in self.wind):
            raise ValueError(f"SimConfig.wind must be 3 finite speeds [m/s], got {self.wind!r}")
        if self.plant_mass is not None:
            pos("plant_mass", self.plant_mass)
        if self.plant_drag is not None:
            pos("plant_drag", self.plant_drag)
        ratio = 1.0 / (self.control_rate * self.physics_dt)
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ValueError(
                f"physics_dt ({self.physics_dt}) must divide the control period (1/{self.control_rate})"
            )


class Simulator:
    """Flies a controller through a maneuver. See the module docs for the model."""

    def __init__(self, vehicle: Vehicle, config: SimConfig | None = None) -> None:
        self.vehicle = vehicle
        self.config = config or SimConfig()
        self.config.validate()

    def fly(
        self,
        controller: PositionController,
        maneuver: Maneuver,
        duration: float | None = None,
        yaw: float = 0.0,
        initial_velocity: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> FlightRecord:
        """Fly `maneuver` with `controller` for `duration` seconds (default: the maneuver's),
        starting at the maneuver's start with `initial_velocity` [m/s] and level attitude."""
        cfg = self.config
        veh = self.vehicle
        duration = maneuver.duration if duration is None else duration
        if not (math.isfinite(duration) and 0 < duration <= MAX_DURATION):
            raise ValueError(f"duration must be in (0, {MAX_DURATION:g}] s, got {duration}")
        if not math.isfinite(yaw):
            raise ValueError(f"yaw must be finite, got {yaw}")
        v0 = [float(x) for x in initial_velocity]
        if len(v0) != 3 or not all(math.isfinite(x) for x in v0):
            raise ValueError(f"initial_velocity must be 3 finite numbers, got {initial_velocity!r}")
        mass = cfg.plant_mass if cfg.plant_mass is not None else veh.mass
        h = cfg.physics_dt
        n_ticks = int(math.ceil(duration * cfg.control_rate - 1e-9))
        # From the seed: the gust's direction and phase, and the seed of the native noise
        # generator (numpy's normals would cost more than the flight's physics).
        rng = np.random.default_rng(cfg.seed)
        gust_direction, gust_phase = gust_angles(rng)
        noise_seed = noise_seed_of(rng)
        plant = {
            "physics_dt": h,
            "substeps": round(1.0 / (cfg.control_rate * h)),
            "mass": mass,
            "drag": cfg.plant_drag if cfg.plant_drag is not None else veh.drag_coefficient,
            "g": veh.g,
            "max_thrust": cfg.thrust_to_weight * mass * veh.g,
            "thrust_time_constant": cfg.thrust_time_constant,
            "attitude_time_constant": cfg.attitude_time_constant,
            "attitude_rate_limit": cfg.attitude_rate_limit,
            "attitude_natural_frequency": cfg.attitude_natural_frequency,
            "attitude_damping": cfg.attitude_damping,
            "attitude_coupled": bool(cfg.attitude_coupled),
            "latency_steps": round(cfg.latency / h),
            "wind": tuple(float(w) for w in cfg.wind),
            "gust_amplitude": cfg.gust_amplitude,
            "gust_frequency": cfg.gust_frequency,
            "gust_direction": gust_direction,
            "gust_phase": gust_phase,
        }
        # A gate runner around a native controller flies natively too (bbmpc.race).
        native_race = getattr(controller, "native_race", None)
        race = native_race() if callable(native_race) else None
        out = _fly(
            plant,
            maneuver.start,
            [(*w.position, w.speed) for w in maneuver.waypoints],
            maneuver.threshold,
            race[1] if race else native_controller(controller) or controller,
            n_ticks,
            cfg.control_rate,
            yaw,
            v0,
            (cfg.position_noise, cfg.velocity_noise),
            noise_seed,
            race[0] if race else None,
        )
        switch_ticks, speeds = out.pop("gate_switch_ticks"), out.pop("gate_speeds")
        if race:
            controller.native_flown(switch_ticks, speeds, n_ticks)  # type: ignore[attr-defined]
        meta = {
            "maneuver": maneuver.name,
            "controller": getattr(controller, "name", type(controller).__name__),
            "sim": {f.name: getattr(cfg, f.name) for f in fields(cfg)},
            "lap_switches": out.pop("lap_switches"),
        }
        times = np.arange(n_ticks) / cfg.control_rate
        return FlightRecord(time=times, meta=meta, **out)


def gust_angles(rng: np.random.Generator) -> tuple[float, float]:
    """The gust's direction and phase [rad], the first two draws of a flight's
    ``SimConfig.seed`` generator: the gust blows along (cos, sin) of the direction with speed
    ``gust_amplitude·sin(2π·gust_frequency·t + phase)``."""
    return float(rng.uniform(0, 2 * math.pi)), float(rng.uniform(0, 2 * math.pi))


def noise_seed_of(rng: np.random.Generator) -> int:
    """The seed of a flight's measurement noise, the third draw of its ``SimConfig.seed``
    generator (after the gust's direction and phase)."""
    return int(rng.integers(0, 2**63))


def native_controller(controller: Any) -> Controller | Pid | None:
    """The native controller to fly for `controller`: itself if it is a ``Controller`` or
    ``Pid``, else its ``native`` attribute if that is one (wrappers such as
    :class:`bbmpc.pid.PidController`), else None (flown by a per-tick Python call)."""
    if isinstance(controller, (Controller, Pid)):
        return controller
    inner = getattr(controller, "native", None)
    return inner if isinstance(inner, (Controller, Pid)) else None


def takes_attitude(controller: Any) -> bool:
    """Whether `controller` is (or wraps) a :class:`bbmpc.Controller`, whose ``update`` takes
    the measured ``attitude`` (pitch, roll) [rad] in the heading frame: the simulators pass it,
    and with estimation on the controller learns its attitude loop's delay from it."""
    return isinstance(native_controller(controller), Controller)
