"""Type stubs of the Rust extension (crates/bbmpc-py)."""

from collections.abc import Sequence
from typing import Any, final, overload

import numpy as np
import numpy.typing as npt
from typing_extensions import Self, disjoint_base

_Vec3 = Sequence[float] | npt.NDArray[np.float64]
_Set = list[list[float]]

__all__ = [
    "_bench_update",
    "_fly",
    "_normals",
    "_rest_overshoot_bound",
    "_campaign_summary",
    "_tilt_first_order",
    "_tilt_second_order",
    "AxisPlan",
    "BbmpcError",
    "Command",
    "Controller",
    "OnlineTransition",
    "Pid",
    "RateLimitedTransition",
    "RegressionTransition",
    "SecondOrderTransition",
    "Vehicle",
    "default_config",
    "min_effort_tilt",
    "plan_axis",
    "predict",
    "propagate",
]

class BbmpcError(ValueError): ...

@final
class Vehicle:
    def __new__(
        cls,
        mass: float,
        drag_coefficient: float,
        max_tilt: float | None = None,
        g: float = 9.80665,
        *,
        max_pitch: float | None = None,
        max_roll: float | None = None,
    ) -> Self: ...
    @staticmethod
    def from_thrust_to_weight(
        mass: float, drag_coefficient: float, thrust_to_weight: float, margin: float = 0.0, g: float = 9.80665
    ) -> Vehicle: ...
    @property
    def mass(self) -> float: ...
    @property
    def drag_coefficient(self) -> float: ...
    @property
    def g(self) -> float: ...
    @property
    def max_pitch(self) -> float: ...
    @property
    def max_roll(self) -> float: ...
    @property
    def max_tilt(self) -> float: ...
    @property
    def drag_rate(self) -> float: ...
    @property
    def terminal_speed(self) -> float: ...

@final
class RateLimitedTransition:
    def __new__(cls, max_rate: float, time_constant: float = 0.0, coupled: bool = False) -> Self: ...
    @property
    def max_rate(self) -> float: ...
    @property
    def time_constant(self) -> float: ...
    @property
    def coupled(self) -> bool: ...
    def losses(self, tilt: float, speed: float, vehicle: Vehicle) -> tuple[float, float, float]: ...

@disjoint_base
class RegressionTransition:
    def __new__(cls, forward: _Set, backward: _Set, sideways: _Set) -> Self: ...
    @staticmethod
    def preset(name: str) -> RegressionTransition: ...
    def to_dict(self) -> dict[str, _Set]: ...
    @property
    def forward(self) -> _Set: ...
    @property
    def backward(self) -> _Set: ...
    @property
    def sideways(self) -> _Set: ...

@final
class SecondOrderTransition:
    def __new__(
        cls,
        natural_frequency: float,
        damping: float,
        max_rate: float = 0.0,
        delay: float = 0.0,
        coupled: bool = False,
    ) -> Self: ...
    @property
    def coupled(self) -> bool: ...
    @property
    def natural_frequency(self) -> float: ...
    @property
    def damping(self) -> float: ...
    @property
    def max_rate(self) -> float: ...
    @property
    def delay(self) -> float: ...
    def losses(self, tilt: float, speed: float, vehicle: Vehicle) -> tuple[float, float, float]: ...

@final
class OnlineTransition:
    def __new__(cls, duration: float, forgetting: float = 1.0) -> Self: ...
    @property
    def duration(self) -> float: ...
    @property
    def forgetting(self) -> float: ...

_Transition = RateLimitedTransition | SecondOrderTransition | RegressionTransition | OnlineTransition | None

@final
class AxisPlan:
    switch_time: float
    eta: float
    accel_tilt: float
    brake_tilt: float
    status: str
    iterations: int

@final
class Command:
    pitch: float
    roll: float
    thrust: float
    eta: float
    phase: str
    critical: str
    status: str
    iterations: int

@final
class Controller:
    def __new__(
        cls,
        vehicle: Vehicle,
        *,
        transition: _Transition = None,
        dt: float | None = None,
        tolerance: float | None = None,
        max_iterations: int | None = None,
        axis_hysteresis: float | None = None,
        capture_radius: float | None = None,
        arrival_margin: float | None = None,
        hold_gains: tuple[float, float, float] | None = None,
        altitude_gains: tuple[float, float] | None = None,
        altitude_ki: float | None = None,
        max_thrust: float | None = None,
        root_finder: str | None = None,
        latency: float | None = None,
        estimation: bool | None = None,
        velocity_noise: float | None = None,
        estimate_drag: bool | None = None,
        overspeed_brake: float | None = None,
        delay_limit: float | None = None,
        brake_reserve: float | None = None,
        plan_vertical: bool | None = None,
        plan_climbs: bool | None = None,
    ) -> Self: ...
    def update(
        self,
        position: _Vec3,
        velocity: _Vec3,
        target: _Vec3,
        target_speed: float = 0.0,
        yaw: float = 0.0,
        attitude: tuple[float, float] | None = None,
    ) -> Command: ...
    def passing_speed(
        self,
        position: _Vec3,
        velocity: _Vec3,
        gate: _Vec3,
        next_gate: _Vec3,
        next_speed: float = 0.0,
        radius: float = 0.5,
        yaw: float = 0.0,
        previous: float | None = None,
    ) -> dict[str, Any]: ...
    def turn_crossing(
        self,
        position: _Vec3,
        velocity: _Vec3,
        gate: _Vec3,
        normal: _Vec3,
        next_gate: _Vec3,
        next_speed: float = 0.0,
        yaw: float = 0.0,
    ) -> float | None: ...
    def reset(self) -> None: ...
    @property
    def vehicle(self) -> Vehicle: ...
    @property
    def dt(self) -> float: ...
    @property
    def transition(self) -> _Transition: ...
    @property
    def phase(self) -> str: ...
    @property
    def estimates(self) -> dict[str, Any] | None: ...
    def transition_losses(self) -> dict[str, dict[str, list[float]]]: ...

@overload
def predict(
    p0: float, v0: float, tilt: float, t: float, vehicle: Vehicle, *, pitch: float | None = None
) -> tuple[float, float]: ...
@overload
def predict(
    p0: float,
    v0: float,
    tilt: float,
    t: npt.NDArray[np.float64],
    vehicle: Vehicle,
    *,
    pitch: float | None = None,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def plan_axis(
    p0: float,
    v0: float,
    target: float,
    target_speed: float,
    vehicle: Vehicle,
    *,
    axis: str = "x",
    transition: _Transition = None,
    tolerance: float = 1e-6,
    max_iterations: int = 100,
    root_finder: str = "newton",
    disturbance: float = 0.0,
) -> AxisPlan: ...
def min_effort_tilt(
    error: float, velocity: float, eta: float, vehicle: Vehicle, *, axis: str = "y", pitch: float = 0.0
) -> float: ...
def default_config() -> dict[str, Any]: ...
def propagate(
    position: float, velocity: float, accel: float, drag_rate: float, t: float
) -> tuple[float, float]: ...
def _bench_update(
    controller: Controller,
    positions: npt.NDArray[np.float64],
    velocities: npt.NDArray[np.float64],
    target: _Vec3,
    target_speed: float = 0.0,
    repeat: int = 5,
    per_pass: bool = False,
) -> npt.NDArray[np.float64]: ...

@final
class Pid:
    def __new__(
        cls,
        vehicle: Vehicle,
        *,
        kp_pos: float,
        kp_vel: float,
        ki_vel: float,
        max_speed: float,
        kp_z: float,
        kd_z: float,
        ki_z: float,
        dt: float,
    ) -> Self: ...
    def update(
        self, position: _Vec3, velocity: _Vec3, target: _Vec3, target_speed: float = 0.0, yaw: float = 0.0
    ) -> tuple[float, float, float]: ...
    def reset(self) -> None: ...
    @property
    def dt(self) -> float: ...

def _fly(
    plant: dict[str, Any],
    start: _Vec3,
    waypoints: Sequence[tuple[float, float, float, float]],
    threshold: float,
    controller: Any,
    ticks: int,
    control_rate: float,
    yaw: float,
    initial_velocity: _Vec3,
    noise_std: tuple[float, float],
    noise_seed: int,
    race: dict[str, Any] | None = None,
) -> dict[str, Any]: ...
def _normals(seed: int, n: int) -> npt.NDArray[np.float64]: ...
def _campaign_summary(
    *,
    time: npt.NDArray[np.float64],
    position: npt.NDArray[np.float64],
    command: npt.NDArray[np.float64],
    waypoint: npt.NDArray[np.int64],
    start: tuple[float, float, float],
    target: tuple[float, float, float],
    rest_waypoint: int,
    arrival_radius: float,
    settle_radius: float,
    window: float,
) -> tuple[float, float, float, float, bool, float, int, float, float]: ...
def _rest_overshoot_bound(
    *,
    dt: float,
    g: float,
    drag_rate: float,
    lag: float,
    max_step: float,
    approach: tuple[float, float],
    along: float,
    velocity: tuple[float, float],
    attitude: tuple[float, float],
    brake: tuple[float, float],
    queued: npt.NDArray[np.float64],
    gust: tuple[float, float, tuple[float, float], float],
    time: float,
    max_ticks: int,
) -> float: ...
def _tilt_second_order(
    time: npt.NDArray[np.float64],
    command: npt.NDArray[np.float64],
    start: tuple[float, float],
    natural_frequency: float,
    damping: float,
    max_rate: float,
    gain: float,
    coupled: bool,
) -> npt.NDArray[np.float64]: ...
def _tilt_first_order(
    time: npt.NDArray[np.float64],
    command: npt.NDArray[np.float64],
    start: tuple[float, float],
    time_constant: float,
    max_rate: float,
    gain: float,
    coupled: bool,
) -> npt.NDArray[np.float64]: ...
