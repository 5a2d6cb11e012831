"""The paper's baseline (§6.1.1): a high-gain cascaded position → velocity → tilt PID.

Per horizontal axis of the heading frame: the position error sets a desired speed (gain
``kp_pos``, saturated at ``max_speed``), the speed error sets an acceleration (PI, gains
``kp_vel``, ``ki_vel``), converted to tilt by the same Eq. 3/5 and clamped to the same tilt
limits as the bang-bang controller. One gain set for every maneuver.

Defaults: ``bbmpc tune-pid`` in this repository's default simulator — a coarse grid, then a
refinement around its optimum that re-centres until the optimum is inside its grid — as the
fastest mean arrival over the six paper maneuvers with PID-level accuracy on every one
(overshoot ≤ 5 cm, velocity error ≤ 0.2 m/s): kp_pos = 3.5, kp_vel = 13.75 (mean arrival
1.924 s; the earlier grid-edge optimum 3.5 / 10 took 1.969 s). The paper's PID was likewise
"high-gain" and "slightly overdamped" (§6.3.1).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ._bbmpc import Vehicle


@dataclass
class PidCommand:
    pitch: float
    roll: float
    thrust: float
    eta: float = float("nan")
    phase: str = ""


@dataclass
class PidGains:
    kp_pos: float = 3.5
    """Desired speed per metre of error [1/s]."""
    kp_vel: float = 13.75
    """Acceleration per m/s of speed error [1/s]."""
    ki_vel: float = 0.5
    """Integral gain on the speed error [1/s²]."""
    max_speed: float = 10.0
    """Speed saturation [m/s]."""
    kp_z: float = 6.0
    kd_z: float = 4.0
    ki_z: float = 3.0
    """Altitude loop: the same PID as the bang-bang controller's altitude hold."""


class PidController:
    """Cascaded PID with the controller interface of the simulator."""

    name = "pid"

    def __init__(self, vehicle: Vehicle, gains: PidGains | None = None, dt: float = 1.0 / 512.0) -> None:
        self.vehicle = vehicle
        self.gains = gains or PidGains()
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be positive, got {dt}")
        self.dt = dt
        self.reset()

    def reset(self) -> None:
        self._integral = [0.0, 0.0]
        self._z_integral = 0.0

    def update(
        self,
        position: Sequence[float],
        velocity: Sequence[float],
        target: Sequence[float],
        target_speed: float = 0.0,
        yaw: float = 0.0,
    ) -> PidCommand:
        g = self.gains
        veh = self.vehicle
        vals = list(position) + list(velocity) + list(target) + [target_speed, yaw]
        if len(vals) != 11 or not all(math.isfinite(x) for x in vals):
            raise ValueError("position, velocity, target must be 3 finite numbers; target_speed, yaw finite")
        c, s = math.cos(yaw), math.sin(yaw)
        ex, ey = target[0] - position[0], target[1] - position[1]
        e = (c * ex + s * ey, -s * ex + c * ey)
        v = (c * velocity[0] + s * velocity[1], -s * velocity[0] + c * velocity[1])
        acc = [0.0, 0.0]
        for i in range(2):
            vd = max(-g.max_speed, min(g.max_speed, g.kp_pos * e[i]))
            err = vd - v[i]
            self._integral[i] = max(-1.0, min(1.0, self._integral[i] + err * self.dt))
            acc[i] = g.kp_vel * err + g.ki_vel * self._integral[i]
        pitch = max(-veh.max_pitch, min(veh.max_pitch, math.atan(acc[0] / veh.g)))
        roll = max(-veh.max_roll, min(veh.max_roll, math.atan(acc[1] * math.cos(pitch) / veh.g)))
        ez = target[2] - position[2]
        if abs(ez) <= 1.0 and abs(velocity[2]) <= 0.25:  # conditional, as in the bang-bang controller
            self._z_integral = max(-1.0, min(1.0, self._z_integral + ez * self.dt))
        az = g.kp_z * ez - g.kd_z * velocity[2] + g.ki_z * self._z_integral
        az = max(-0.8 * veh.g, min(veh.g, az))
        thrust = veh.mass * (veh.g + az) / (math.cos(pitch) * math.cos(roll))
        return PidCommand(pitch, roll, thrust)
