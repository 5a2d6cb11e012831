"""Fly bbmpc in RotorPy (UPenn's multirotor simulator: rotor speeds with motor lag, rotor and
parasitic drag), a simulator no one here wrote. Needs ``pip install "bbmpc[rotorpy]"``.

Frames: RotorPy's world is z-up like ours and its quaternions are scalar-last ``[i, j, k, w]``
with the body z axis along the thrust. Our heading-frame tilt (pitch θ toward +x, roll φ
toward +y, thrust direction ``[cosφ·sinθ, sinφ, cosφ·cosθ]``) is the rotation
``R = Rz(ψ)·Ry(θ)·Rx(−φ)``, i.e. scipy's ``from_euler("ZYX", [ψ, θ, −φ])``.

* :class:`RotorPyController` wraps any bbmpc-style controller as a RotorPy controller
  (``update(t, state, flat_output) -> dict`` with ``cmd_thrust`` and ``cmd_q`` for the
  ``cmd_ctatt`` abstraction, plus the keys RotorPy's ``Environment`` plotter reads).
* :func:`fly` steps a RotorPy ``Multirotor`` directly and returns a bbmpc ``FlightRecord``,
  so the metrics, plots and CLI work unchanged.
* :func:`identify` estimates mass, linear drag and the attitude response from RotorPy flights.
* :func:`fly_se3_minsnap` is RotorPy's own SE3 controller tracking its minimum-snap trajectory
  at the same tilt limit, the baseline for the comparison.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .attitude import step_response
from .maneuvers import Maneuver
from .record import FlightRecord, phase_code
from .sim import takes_attitude

VEHICLES = ("hummingbird", "crazyflie")


def _require() -> Any:
    try:
        import rotorpy  # noqa: F401
        from scipy.spatial.transform import Rotation
    except ImportError as e:  # pragma: no cover
        raise ImportError('RotorPy is needed: pip install "bbmpc[rotorpy]" (or pip install rotorpy)') from e
    return Rotation


def quad_params(name: str) -> dict[str, Any]:
    """RotorPy's parameter dict of a named vehicle."""
    if name == "hummingbird":
        from rotorpy.vehicles.hummingbird_params import quad_params as qp
    elif name == "crazyflie":
        from rotorpy.vehicles.crazyflie_params import quad_params as qp
    else:
        raise ValueError(f"unknown RotorPy vehicle {name!r}; known: {', '.join(VEHICLES)}")
    return dict(qp)


def tilt_to_quat(pitch: float, roll: float, yaw: float = 0.0) -> np.ndarray:
    """Our heading-frame (pitch, roll) and yaw as a RotorPy quaternion [i, j, k, w]."""
    Rotation = _require()
    return Rotation.from_euler("ZYX", [yaw, pitch, -roll]).as_quat()


def quat_to_tilt(q: Sequence[float]) -> tuple[float, float, float]:
    """A RotorPy quaternion as our (pitch, roll, yaw)."""
    Rotation = _require()
    yaw, pitch, mroll = Rotation.from_quat(np.asarray(q, float)).as_euler("ZYX")
    return float(pitch), float(-mroll), float(yaw)


class RotorPyController:
    """A bbmpc-style controller as a RotorPy controller (``cmd_ctatt``).

    Targets come from `maneuver` (waypoints with desired speeds, switched within its
    threshold) if given, else from RotorPy's flat output (``flat_output["x"]``, at rest).
    """

    def __init__(self, controller: Any, maneuver: Maneuver | None = None, yaw: float = 0.0) -> None:
        _require()
        self.controller = controller
        self.maneuver = maneuver
        self.yaw = yaw
        self.waypoint = 0
        self.last: Any = None

    def reset(self) -> None:
        self.waypoint = 0
        self.controller.reset()

    def update(
        self, t: float, state: dict[str, Any], flat_output: dict[str, Any] | None = None
    ) -> dict[str, Any]:
        p = np.asarray(state["x"], float)
        v = np.asarray(state["v"], float)
        if self.maneuver is not None:
            self.waypoint, _ = self.maneuver.advance(self.waypoint, p)
            w = self.maneuver.waypoints[self.waypoint]
            target, speed = w.position, w.speed
        else:
            target, speed = tuple(np.asarray((flat_output or {})["x"], float)), 0.0
        extra = {}
        if takes_attitude(self.controller):
            pitch, roll, _ = quat_to_tilt(state["q"])
            extra["attitude"] = (pitch, roll)
        cmd = self.controller.update(p, v, target, speed, self.yaw, **extra)
        self.last = cmd
        q = tilt_to_quat(cmd.pitch, cmd.roll, self.yaw)
        return {
            "cmd_thrust": float(cmd.thrust),
            "cmd_q": q,
            # Read by RotorPy's Environment (its plotter) even under cmd_ctatt; unused here.
            "cmd_motor_speeds": np.zeros(4),
            "cmd_moment": np.zeros(3),
            "cmd_w": np.zeros(3),
            "cmd_v": np.zeros(3),
            "cmd_acc": np.zeros(3),
        }


def _make_vehicle(
    name: str, x0: Sequence[float], abstraction: str
) -> tuple[Any, dict[str, Any], dict[str, Any]]:
    from rotorpy.vehicles.multirotor import Multirotor

    qp = quad_params(name)
    hover = math.sqrt(qp["mass"] * 9.81 / (qp["num_rotors"] * qp["k_eta"]))
    state = {
        "x": np.asarray(x0, float),
        "v": np.zeros(3),
        "q": np.array([0, 0, 0, 1.0]),
        "w": np.zeros(3),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(qp["num_rotors"], hover),
    }
    return Multirotor(qp, initial_state=state, control_abstraction=abstraction), qp, dict(state)


def _columns(n: int) -> dict[str, np.ndarray]:
    """Empty (n, 3) columns of a FlightRecord."""
    return {c: np.empty((n, 3)) for c in ("position", "velocity", "attitude", "command", "target")}


def _log_state(cols: dict[str, np.ndarray], i: int, s: dict[str, Any]) -> None:
    """Row i of position, velocity and (roll, pitch, yaw) from a RotorPy state."""
    cols["position"][i] = s["x"]
    cols["velocity"][i] = s["v"]
    pitch, roll, yaw = quat_to_tilt(s["q"])
    cols["attitude"][i] = (roll, pitch, yaw)


def fly(
    controller: Any,
    maneuver: Maneuver,
    vehicle: str = "hummingbird",
    rate: float = 250.0,
    duration: float | None = None,
    yaw: float = 0.0,
    wind: Sequence[float] = (0.0, 0.0, 0.0),
) -> FlightRecord:
    """Fly `maneuver` in RotorPy with a bbmpc-style controller at `rate` [Hz], in a constant
    `wind` [m/s] (RotorPy's drag acts on the airspeed)."""
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"rate must be positive, got {rate}")
    w = np.asarray(wind, float)
    if w.shape != (3,) or not np.all(np.isfinite(w)):
        raise ValueError(f"wind must be 3 finite numbers [m/s], got {wind!r}")
    duration = maneuver.duration if duration is None else duration
    veh, qp, s = _make_vehicle(vehicle, maneuver.start, "cmd_ctatt")
    s["wind"] = w
    wrapper = RotorPyController(controller, maneuver, yaw)
    wrapper.reset()
    n = int(math.ceil(duration * rate))
    dt = 1.0 / rate
    cols = _columns(n)
    eta = np.full(n, np.nan)
    phase = np.full(n, -1, dtype=int)
    wps = np.empty(n, dtype=int)
    for i in range(n):
        out = wrapper.update(i * dt, s)
        cmd = wrapper.last
        _log_state(cols, i, s)
        cols["command"][i] = (cmd.pitch, cmd.roll, cmd.thrust)
        cols["target"][i] = maneuver.waypoints[wrapper.waypoint].position
        wps[i] = wrapper.waypoint
        e = getattr(cmd, "eta", None)
        eta[i] = e if e is not None else np.nan
        phase[i] = phase_code(getattr(cmd, "phase", None))
        s = veh.step(s, out, dt)
        s["wind"] = w  # the wind is an input to RotorPy's Multirotor, not integrated
    return FlightRecord(
        time=np.arange(n) * dt,
        eta=eta,
        phase=phase,
        waypoint=wps,
        meta={"sim": "rotorpy", "vehicle": vehicle, "maneuver": maneuver.name, "wind": tuple(w)},
        **cols,
    )


def fly_se3_minsnap(
    maneuver: Maneuver,
    max_tilt: float,
    vehicle: str = "hummingbird",
    rate: float = 250.0,
    duration: float | None = None,
) -> tuple[FlightRecord, float]:
    """RotorPy's SE3 controller on RotorPy's minimum-snap trajectory through the maneuver's
    points, with the average speed (time allocation) raised until the trajectory's tilt
    reaches `max_tilt`. Returns the record and the trajectory's duration [s]."""
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.trajectories.minsnap import MinSnap

    pts = np.array([maneuver.start] + [w.position for w in maneuver.waypoints], float)

    def traj_for(v_avg: float) -> Any:
        return MinSnap(points=pts, v_avg=v_avg, v_max=1e3, verbose=False)

    def peak_tilt(tr: Any) -> float:
        ts = np.linspace(0, float(np.sum(tr.delta_t)), 400)
        a = np.array([tr.update(t)["x_ddot"] for t in ts])
        f = a + np.array([0, 0, 9.81])
        return float(np.max(np.arccos(np.clip(f[:, 2] / np.linalg.norm(f, axis=1), -1, 1))))

    lo, hi = 0.2, 0.4
    while peak_tilt(traj_for(hi)) < max_tilt and hi < 50:
        lo, hi = hi, hi * 1.5
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if peak_tilt(traj_for(mid)) <= max_tilt:
            lo = mid
        else:
            hi = mid
    traj = traj_for(lo)
    t_traj = float(np.sum(traj.delta_t))
    duration = maneuver.duration if duration is None else duration
    veh, qp, s = _make_vehicle(vehicle, maneuver.start, "cmd_motor_speeds")
    ctrl = SE3Control(qp)
    n = int(math.ceil(duration * rate))
    dt = 1.0 / rate
    cols = _columns(n)
    for i in range(n):
        flat = traj.update(i * dt)
        out = ctrl.update(i * dt, s, flat)
        _log_state(cols, i, s)
        cp, cr, _ = quat_to_tilt(out["cmd_q"])
        cols["command"][i] = (cp, cr, out["cmd_thrust"])
        cols["target"][i] = flat["x"]
        s = veh.step(s, out, dt)
    rec = FlightRecord(
        time=np.arange(n) * dt,
        eta=np.full(n, np.nan),
        phase=np.full(n, -1, dtype=int),
        waypoint=np.zeros(n, dtype=int),
        meta={"sim": "rotorpy", "controller": "se3-minsnap"},
        **cols,
    )
    return rec, t_traj


def identification_record(
    vehicle: str = "hummingbird", tilt: float = math.radians(30), rate: float = 250.0, diagonal: bool = True
) -> FlightRecord:
    """An open-loop RotorPy flight for :func:`bbmpc.identify`: hover, then pitch steps to
    ±`tilt` and back (flips included) with altitude-holding thrust for the nominal mass.
    `diagonal` (the default): then also a flip of both axes at once (pitch ±`tilt`, roll
    ±0.7·`tilt`), from which :func:`bbmpc.identify` tells whether the attitude loop turns the
    tilt as one rotation (RotorPy's SO(3) loop: it does, coupled RMS 0.78 of per-axis)."""
    veh, qp, s = _make_vehicle(vehicle, (0.0, 0.0, 5.0), "cmd_ctatt")
    dt = 1.0 / rate
    steps = [(p, 0.0) for p in (0.0, tilt, -tilt, 0.6 * tilt, -0.6 * tilt, 0.0)]
    if diagonal:
        steps += [(tilt, 0.7 * tilt), (-tilt, -0.7 * tilt), (0.0, 0.0)]
    hold = 0.6
    n = int(len(steps) * hold * rate)
    cols = _columns(n)
    for i in range(n):
        pitch, roll = steps[min(int(i * dt / hold), len(steps) - 1)]
        thrust = qp["mass"] * 9.81 / (math.cos(pitch) * math.cos(roll))
        _log_state(cols, i, s)
        cols["command"][i] = (pitch, roll, thrust)
        cols["target"][i] = s["x"]
        s = veh.step(s, {"cmd_thrust": thrust, "cmd_q": tilt_to_quat(pitch, roll)}, dt)
    return FlightRecord(
        time=np.arange(n) * dt,
        eta=np.full(n, np.nan),
        phase=np.full(n, -1, dtype=int),
        waypoint=np.zeros(n, dtype=int),
        meta={"sim": "rotorpy", "vehicle": vehicle, "maneuver": "identification"},
        **cols,
    )


@dataclass
class Identified:
    """Controller-model parameters identified from RotorPy flights."""

    mass: float
    """[kg], from the vertical acceleration under a known thrust."""
    drag_coefficient: float
    """Linear Cd [N·s/m], from the speed rise under a constant tilt."""
    max_rate: float
    """Attitude rate limit [rad/s] of the best-fitting rate-limited first-order response."""
    time_constant: float
    """Its time constant [s]."""
    fit_rms: dict[str, float]


def identify(vehicle: str = "hummingbird", tilt: float = math.radians(30), rate: float = 500.0) -> Identified:
    """Three short open-loop RotorPy flights: a thrust step (mass, from the initial vertical
    acceleration, before drag builds up), a constant tilt held for 2 s (drag: the speed rise
    ``v(t) = v∞·(1 − e^{−kt})``, fitted), then a flip to the opposite tilt (the transition
    the controller compensates; the rate-limited first-order model is fitted on a grid)."""
    from scipy.optimize import curve_fit

    dt = 1.0 / rate
    level = np.array([0, 0, 0, 1.0])
    # 1. Mass: 1.2x nominal hover thrust, level; m = T / (a_z + g) from a quadratic fit of v_z.
    veh, qp, s = _make_vehicle(vehicle, (0, 0, 0), "cmd_ctatt")
    thrust = 1.2 * qp["mass"] * 9.81
    vz = []
    for _ in range(int(0.3 * rate)):
        s = veh.step(s, {"cmd_thrust": thrust, "cmd_q": level}, dt)
        vz.append(s["v"][2])
    t = np.arange(1, len(vz) + 1) * dt
    c2, c1, _ = np.polyfit(t, np.array(vz), 2)
    az = float(c1 + 2 * c2 * 0.02)
    mass = thrust / (az + 9.81)
    # 2. Drag under a held tilt (thrust holds altitude for the tilt), then 3. the flip.
    veh, qp, s = _make_vehicle(vehicle, (0, 0, 0), "cmd_ctatt")
    vx = []
    q_pos, q_neg = tilt_to_quat(tilt, 0.0), tilt_to_quat(-tilt, 0.0)
    hold = int(2.0 * rate)
    for _ in range(hold):
        s = veh.step(s, {"cmd_thrust": mass * 9.81 / math.cos(tilt), "cmd_q": q_pos}, dt)
        vx.append(s["v"][0])
    pitch = []
    for _ in range(int(1.0 * rate)):
        s = veh.step(s, {"cmd_thrust": mass * 9.81 / math.cos(tilt), "cmd_q": q_neg}, dt)
        pitch.append(quat_to_tilt(s["q"])[0])
    t = np.arange(1, hold + 1) * dt
    a_h = 9.81 * math.tan(tilt)
    settled = t > 0.5

    def speed(tt: np.ndarray, k: float, t0: float) -> np.ndarray:
        return a_h / k * (1 - np.exp(-k * np.clip(tt - t0, 0, None)))

    (k, t0), _ = curve_fit(speed, t[settled], np.array(vx)[settled], p0=(0.5, 0.05))
    drag_rms = float(np.sqrt(np.mean((speed(t[settled], k, t0) - np.array(vx)[settled]) ** 2)))
    pitch_a = np.array(pitch)
    tf = np.arange(1, len(pitch_a) + 1) * dt

    def response(r: float, tau: float) -> np.ndarray:
        return step_response(tilt, -tilt, tau, r, dt, len(tf))

    # Fit the tilt response through the flip. (Fitting the speed lost through it instead was
    # tried: it matched the speed better but compensated worse in closed loop.)
    window = tf < 0.8
    best = (float("inf"), 0.0, 0.0)
    for r in np.linspace(1.0, 30.0, 59):
        for tau in np.linspace(0.0, 0.2, 41):
            err = float(np.sqrt(np.mean((response(r, tau)[window] - pitch_a[window]) ** 2)))
            if err < best[0]:
                best = (err, float(r), float(tau))
    return Identified(
        mass=float(mass),
        drag_coefficient=float(k * mass),
        max_rate=best[1],
        time_constant=best[2],
        fit_rms={"drag_speed": drag_rms, "attitude": best[0]},
    )
