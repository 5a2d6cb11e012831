"""Fly bbmpc in Crazyflow (the LSY lab's JAX/MuJoCo simulator, with Crazyflie models
identified from real flights), a second simulator no one here wrote. Needs
``pip install "bbmpc[crazyflow]"``.

The model flown is ``Drone.cf21B_500`` with ``Dynamics.so_rpy_rotor_drag``: a second-order
attitude loop per axis identified on the real vehicle (with a static tilt gain below 1), a
first-order thrust lag and linear drag, under ``Control.attitude`` at 500 Hz.

Frames, checked by flying both signs (``tests/test_crazyflow.py``): Crazyflow's world is z-up
like ours; its attitude command is ``[roll, pitch, yaw, thrust N]`` in scipy's extrinsic
"xyz" Euler angles, and its state quaternion is scalar-last. A positive pitch command
accelerates toward +x, a positive roll command toward −y, so our heading-frame (pitch θ,
roll φ) is the command ``[−φ, θ, ψ, T]``.

* :func:`fly` flies a bbmpc-style controller and returns a :class:`bbmpc.record.FlightRecord`.
  Every controller's tilt command is divided by the loop's static gain (identified once from
  an open-loop record), so a held command settles at the angle the controller asked for.
* :func:`identification_record` is an open-loop flight for :func:`bbmpc.identify`.
"""

from __future__ import annotations

import contextlib
import math
import sys
from collections.abc import Sequence
from functools import lru_cache
from typing import Any

import numpy as np

from .maneuvers import Maneuver
from .record import FlightRecord, phase_code
from .sim import takes_attitude

RATE = 500.0
"""Crazyflow's dynamics and attitude-controller rate [Hz], and the controller's here."""


def _require() -> Any:
    try:
        # Crazyflow's import prints its optional back-ends it did not find ("Failed to import
        # warp") to stdout, which would corrupt `--json` output: send it to stderr.
        with contextlib.redirect_stdout(sys.stderr):
            import crazyflow  # noqa: F401
        import jax.numpy as jnp
    except ImportError as e:  # pragma: no cover
        raise ImportError(
            'Crazyflow is needed: pip install "bbmpc[crazyflow]" (or pip install crazyflow)'
        ) from e
    return jnp


class _World:
    """One compiled Crazyflow world (building and compiling takes seconds: done once)."""

    def __init__(self) -> None:
        _require()
        from crazyflow.control import Control
        from crazyflow.drones import Drone
        from crazyflow.dynamics import Dynamics
        from crazyflow.sim import Sim

        self.sim = Sim(
            n_worlds=1,
            n_drones=1,
            drone=Drone.cf21B_500,
            dynamics=Dynamics.so_rpy_rotor_drag,
            control=Control.attitude,
            freq=int(RATE),
            attitude_freq=int(RATE),
        )
        self.sim.reset()
        self.mass = float(np.asarray(self.sim.data.params.mass).ravel()[0])
        self.thrust_scale = float(np.asarray(self.sim.data.params.cmd_f_coef).ravel()[0])
        # The lagged thrust states at hover: fly level at the hover command for 2 s, high up.
        self._place((0.0, 0.0, 10.0), (0.0, 0.0, 0.0))
        cmd = np.zeros((1, 1, 4))
        cmd[..., 3] = self.hover_command
        for _ in range(int(2 * RATE)):
            self.sim.attitude_control(cmd)
            self.sim.step(1)
        self.hover_rotor = np.asarray(self.sim.data.states.rotor_vel).copy()

    @property
    def hover_command(self) -> float:
        """The thrust command [N] that holds altitude (the sim scales commands by ~0.96)."""
        return self.mass * 9.81 / self.thrust_scale

    def _place(self, position: Sequence[float], velocity: Sequence[float], rotor: Any = None) -> None:
        jnp = _require()
        st = self.sim.data.states
        changes: dict[str, Any] = {
            "pos": jnp.asarray(np.reshape(np.asarray(position, float), (1, 1, 3))),
            "vel": jnp.asarray(np.reshape(np.asarray(velocity, float), (1, 1, 3))),
            "quat": jnp.asarray(np.array([[[0.0, 0.0, 0.0, 1.0]]])),
            "ang_vel": jnp.zeros((1, 1, 3)),
        }
        if rotor is not None:
            changes["rotor_vel"] = jnp.asarray(rotor)
        self.sim.data = self.sim.data.replace(states=st.replace(**changes))

    def start(self, position: Sequence[float], velocity: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        """At `position` with `velocity`, level, rotors at hover."""
        self.sim.reset()
        self._place(position, velocity, self.hover_rotor)

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and (roll, pitch, yaw) in our convention."""
        from scipy.spatial.transform import Rotation

        st = self.sim.data.states
        p = np.asarray(st.pos, float).reshape(3)
        v = np.asarray(st.vel, float).reshape(3)
        cf_roll, pitch, yaw = Rotation.from_quat(np.asarray(st.quat, float).reshape(4)).as_euler("xyz")
        return p, v, np.array([-cf_roll, pitch, yaw])

    def command(self, pitch: float, roll: float, yaw: float, thrust: float) -> None:
        """One step with our (pitch, roll, yaw, thrust) as Crazyflow's attitude command."""
        cmd = np.array([[[-roll, pitch, yaw, thrust]]], float)
        self.sim.attitude_control(cmd)
        self.sim.step(1)


@lru_cache(maxsize=1)
def world() -> _World:
    """The process's Crazyflow world (built on first use, ~5–8 s with its compilation)."""
    return _World()


def fly(
    controller: Any,
    maneuver: Maneuver,
    duration: float | None = None,
    yaw: float = 0.0,
    tilt_gain: float | None = None,
) -> FlightRecord:
    """Fly `maneuver` in Crazyflow with a bbmpc-style controller at 500 Hz. Tilt commands are
    divided by `tilt_gain` (default: the identified static gain of the attitude loop)."""
    w = world()
    gain = static_gain() if tilt_gain is None else tilt_gain
    if not (math.isfinite(gain) and 0.2 < gain <= 2.0):
        raise ValueError(f"tilt_gain must be in (0.2, 2], got {gain}")
    duration = maneuver.duration if duration is None else duration
    if not (math.isfinite(duration) and 0 < duration <= 600):
        raise ValueError(f"duration must be in (0, 600] s, got {duration}")
    w.start(maneuver.start)
    controller.reset()
    n = int(math.ceil(duration * RATE))
    cols = {c: np.empty((n, 3)) for c in ("position", "velocity", "attitude", "command", "target")}
    eta = np.full(n, np.nan)
    phase = np.full(n, -1, dtype=int)
    wps = np.empty(n, dtype=int)
    wp = 0
    for i in range(n):
        p, v, att = w.state()
        wp, _ = maneuver.advance(wp, p)
        target = maneuver.waypoints[wp]
        # The measured attitude, as the controller sees it (the tilt gain divided back out:
        # the commands are scaled by 1/gain on the way in).
        extra = {"attitude": (att[1] / gain, att[0] / gain)} if takes_attitude(controller) else {}
        cmd = controller.update(p, v, target.position, target.speed, yaw, **extra)
        pitch, roll, thrust = float(cmd.pitch), float(cmd.roll), float(cmd.thrust)
        if not all(math.isfinite(x) for x in (pitch, roll, thrust)):
            raise ValueError(f"controller returned a non-finite command at t={i / RATE:.3f} s")
        cols["position"][i], cols["velocity"][i], cols["attitude"][i] = p, v, att
        cols["command"][i] = (pitch, roll, thrust)
        cols["target"][i] = target.position
        wps[i] = wp
        e = getattr(cmd, "eta", None)
        eta[i] = e if e is not None else np.nan
        phase[i] = phase_code(getattr(cmd, "phase", None))
        w.command(pitch / gain, roll / gain, yaw, thrust)
    return FlightRecord(
        time=np.arange(n) / RATE,
        eta=eta,
        phase=phase,
        waypoint=wps,
        meta={"sim": "crazyflow", "drone": "cf21B_500", "maneuver": maneuver.name, "tilt_gain": gain},
        **cols,
    )


IDENTIFICATION_TILT = math.radians(35)
"""Step size of the identification record: at least the largest command the flights send
(30° divided by the static gain 0.894 is 33.6°). Fitted on smaller steps (±25°), the loop's
apparent rate limit came out at 4.71 rad/s instead of 6.33 (not binding in flight): the model
then predicted too slow a flip, switched early, stopped short and crawled the last 0.2 m
(forward 2.014 s instead of 1.790 s)."""


def identification_record(
    tilt: float = IDENTIFICATION_TILT, axis: str = "pitch", diagonal: bool = True
) -> FlightRecord:
    """An open-loop Crazyflow flight for :func:`bbmpc.identify`: hover, then steps of the
    tilt command to ±`tilt` and back (flips included) with altitude-holding thrust, raw
    commands (no gain correction). `diagonal` (the default): then a flip of both axes at once
    (±`tilt` on `axis`, ±0.7·`tilt` on the other), from which :func:`bbmpc.identify` tells
    whether the attitude loop turns the tilt as one rotation."""
    if axis not in ("pitch", "roll"):
        raise ValueError(f"axis must be 'pitch' or 'roll', got {axis!r}")
    w = world()
    w.start((0.0, 0.0, 20.0))
    steps = [(a, 0.0) for a in (0.0, tilt, -tilt, 0.6 * tilt, -0.6 * tilt, 0.0)]
    if diagonal:
        steps += [(tilt, 0.7 * tilt), (-tilt, -0.7 * tilt), (0.0, 0.0)]
    hold = 0.6
    n = int(len(steps) * hold * RATE)
    cols = {c: np.empty((n, 3)) for c in ("position", "velocity", "attitude", "command", "target")}
    for i in range(n):
        a, b = steps[min(int(i / RATE / hold), len(steps) - 1)]
        pitch, roll = (a, b) if axis == "pitch" else (b, a)
        thrust = w.hover_command / (math.cos(pitch) * math.cos(roll))
        p, v, att = w.state()
        cols["position"][i], cols["velocity"][i], cols["attitude"][i] = p, v, att
        cols["command"][i] = (pitch, roll, thrust)
        cols["target"][i] = p
        w.command(pitch, roll, 0.0, thrust)
    return FlightRecord(
        time=np.arange(n) / RATE,
        eta=np.full(n, np.nan),
        phase=np.full(n, -1, dtype=int),
        waypoint=np.zeros(n, dtype=int),
        meta={"sim": "crazyflow", "maneuver": "identification"},
        **cols,
    )


@lru_cache(maxsize=1)
def identified() -> Any:
    """:func:`bbmpc.identify` on :func:`identification_record` (once per process)."""
    from .identification import identify

    return identify(identification_record())


def static_gain() -> float:
    """The attitude loop's static tilt gain (a held command θ settles at G·θ)."""
    return float(identified().attitude.static_gain)
