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

Both loops have integral action (``ki_vel`` on the speed error, its integral clamped to ±1 m;
``ki_z`` on the altitude error, integrated near the target only), so a constant wind or a
mass error leaves no steady-state offset. ``bbmpc directions`` flies this PID with
``kp_pos`` / ``kp_vel`` refined per simulator for settle time instead
(``bbmpc.experiments.directions.PID_GAINS``); these defaults stay Table 3's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

from ._bbmpc import Pid, Vehicle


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
    """Cascaded PID with the controller interface of the simulator. The arithmetic is native
    (``bbmpc._bbmpc.Pid``, the same numbers as the former Python implementation, kept in
    ``tests/oracle.py``), so the simulator flies it with no Python per tick."""

    name = "pid"

    def __init__(self, vehicle: Vehicle, gains: PidGains | None = None, dt: float = 1.0 / 512.0) -> None:
        self.vehicle = vehicle
        self.gains = gains or PidGains()
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be positive, got {dt}")
        self.dt = dt
        self.native = Pid(vehicle, dt=dt, **asdict(self.gains))
        """The native PID the simulator flies (its integrators are this controller's)."""

    def reset(self) -> None:
        self.native.reset()

    def update(
        self,
        position: Sequence[float],
        velocity: Sequence[float],
        target: Sequence[float],
        target_speed: float = 0.0,
        yaw: float = 0.0,
    ) -> PidCommand:
        pitch, roll, thrust = self.native.update(position, velocity, target, target_speed, yaw)
        return PidCommand(pitch, roll, thrust)
