"""A 3-D quadcopter simulator for flying position controllers.

Plant (world frame, z up):

* translation: ``m·a = R(yaw)·T·[cosφ·sinθ, sinφ, cosφ·cosθ] − m·g·ẑ − Cd·(v − wind)``, i.e. the
  controller's Eq. 3-5 model in every axis, with the collective thrust limited by the
  thrust-to-weight ratio;
* attitude (the inner INDI loop of the paper's flights): each of roll and pitch tracks its
  command as ``θ̇ = clamp((θ_cmd − θ)/τ, −r, r)``. ``τ = 0`` removes the lag, ``r = 0`` the rate
  limit; with both zero the attitude equals the command and the simulator reproduces the
  instantaneous-attitude model of the controller exactly.

Between attitude updates the acceleration is constant, so each physics step propagates the
translation in closed form (exact for linear drag) with the core's own prediction
(``bbmpc._bbmpc.propagate``: one implementation for the plant and the controller); the
attitude is advanced by :func:`bbmpc.attitude.track` (exact for the first-order lag, then the
rate limit), and the step uses the mid-step attitude.

Any object with ``update(position, velocity, target, target_speed, yaw)`` returning something
with ``pitch``, ``roll``, ``thrust`` (and optionally ``eta``, ``phase``) can be flown, plus
``reset()``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any, Protocol

import numpy as np

from ._bbmpc import Vehicle, propagate
from .attitude import track, track_second_order
from .maneuvers import Maneuver
from .record import PHASES, FlightRecord, phase_code

__all__ = ["PHASES", "FlightRecord", "PositionController", "SimConfig", "Simulator"]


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
        ):
            nonneg(n, getattr(self, n))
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
        if not (math.isfinite(duration) and duration > 0):
            raise ValueError(f"duration must be positive, got {duration}")
        if not math.isfinite(yaw):
            raise ValueError(f"yaw must be finite, got {yaw}")
        mass = cfg.plant_mass if cfg.plant_mass is not None else veh.mass
        cd = cfg.plant_drag if cfg.plant_drag is not None else veh.drag_coefficient
        k = cd / mass
        g = veh.g
        t_max = cfg.thrust_to_weight * mass * g
        h = cfg.physics_dt
        sub = round(1.0 / (cfg.control_rate * h))
        n_ticks = int(math.ceil(duration * cfg.control_rate - 1e-9))
        delay = round(cfg.latency / h)
        rng = np.random.default_rng(cfg.seed)
        gust_dir = rng.uniform(0, 2 * math.pi)
        gust_phase = rng.uniform(0, 2 * math.pi)
        tau, rate = cfg.attitude_time_constant, cfg.attitude_rate_limit
        wn, zeta = cfg.attitude_natural_frequency, cfg.attitude_damping
        pitch_rate = roll_rate = 0.0
        cy, sy = math.cos(yaw), math.sin(yaw)

        p = [float(x) for x in maneuver.start]
        v = [float(x) for x in initial_velocity]
        if len(v) != 3 or not all(math.isfinite(x) for x in v):
            raise ValueError(f"initial_velocity must be 3 finite numbers, got {initial_velocity!r}")
        roll = pitch = 0.0
        hover = mass * g
        queue: deque[tuple[float, float, float]] = deque([(0.0, 0.0, hover)] * delay)
        controller.reset()
        wp = 0
        lap_switches: list[float] = []

        rec = {c: np.empty((n_ticks, 3)) for c in ("position", "velocity", "attitude", "command", "target")}
        eta = np.full(n_ticks, np.nan)
        phase = np.full(n_ticks, -1, dtype=int)
        wps = np.empty(n_ticks, dtype=int)
        times = np.arange(n_ticks) / cfg.control_rate
        cmd_now = (0.0, 0.0, hover)
        noisy = cfg.position_noise > 0 or cfg.velocity_noise > 0
        for i in range(n_ticks):
            t = times[i]
            # Waypoint logic: switch within the threshold (fly-through waypoints only).
            wp, switched = maneuver.advance(wp, p)
            if switched:
                lap_switches.append(t)
            target = maneuver.waypoints[wp]
            if noisy:
                pm = [p[j] + rng.normal(0, cfg.position_noise) for j in range(3)]
                vm = [v[j] + rng.normal(0, cfg.velocity_noise) for j in range(3)]
            else:
                pm, vm = p, v
            out = controller.update(pm, vm, target.position, target.speed, yaw)
            cmd = (float(out.pitch), float(out.roll), float(out.thrust))
            if not all(math.isfinite(c) for c in cmd):
                raise ValueError(f"controller returned a non-finite command {cmd} at t={t:.4f}s")
            rec["position"][i] = p
            rec["velocity"][i] = v
            rec["attitude"][i] = (roll, pitch, yaw)
            rec["command"][i] = cmd
            rec["target"][i] = target.position
            wps[i] = wp
            e = getattr(out, "eta", None)
            if e is not None:
                eta[i] = e
            phase[i] = phase_code(getattr(out, "phase", None))
            for s in range(sub):
                if delay:
                    queue.append(cmd)
                    cmd_now = queue.popleft()
                else:
                    cmd_now = cmd
                pc, rc, thrust = cmd_now
                if wn > 0:
                    new_pitch, pitch_rate = track_second_order(pitch, pitch_rate, pc, wn, zeta, rate, h)
                    new_roll, roll_rate = track_second_order(roll, roll_rate, rc, wn, zeta, rate, h)
                else:
                    new_pitch = track(pitch, pc, tau, rate, h)
                    new_roll = track(roll, rc, tau, rate, h)
                pm_, rm_ = 0.5 * (pitch + new_pitch), 0.5 * (roll + new_roll)
                if tau == 0 and rate == 0 and wn == 0:
                    pm_, rm_ = new_pitch, new_roll
                pitch, roll = new_pitch, new_roll
                f = min(max(thrust, 0.0), t_max) / mass
                cr = math.cos(rm_)
                bx, by, bz = cr * math.sin(pm_), math.sin(rm_), cr * math.cos(pm_)
                wind = list(cfg.wind)
                if cfg.gust_amplitude > 0:
                    ts = t + s * h
                    gust = cfg.gust_amplitude * math.sin(2 * math.pi * cfg.gust_frequency * ts + gust_phase)
                    wind[0] += gust * math.cos(gust_dir)
                    wind[1] += gust * math.sin(gust_dir)
                acc = (
                    f * (cy * bx - sy * by) + k * wind[0],
                    f * (sy * bx + cy * by) + k * wind[1],
                    f * bz - g + k * wind[2],
                )
                for j in range(3):
                    p[j], v[j] = propagate(p[j], v[j], acc[j], k, h)
        meta = {
            "maneuver": maneuver.name,
            "controller": getattr(controller, "name", type(controller).__name__),
            "sim": asdict(cfg),
            "lap_switches": lap_switches,
        }
        return FlightRecord(time=times, eta=eta, phase=phase, waypoint=wps, meta=meta, **rec)
