"""The native flight loop (``bbmpc-sim``) against the pure-Python oracle it replaced
(``tests/oracle.py``): every recorded array, tick by tick, over plants × controllers ×
maneuvers, including noise, latency, gusts, wind, mismatch, a thrust limit, the second-order
attitude loop and a Python-object controller called back per tick."""

from __future__ import annotations

import math

import numpy as np
import pytest
from oracle import PythonPid, fly_python

import bbmpc
from bbmpc import maneuvers as mv
from bbmpc.experiments.common import ADAPTIVE, Named
from bbmpc.pid import PidController
from bbmpc.presets import default_vehicle
from bbmpc.sim import SimConfig, Simulator

TOL = 1e-9

PLANTS = {
    "ideal": SimConfig(attitude_time_constant=0.0, attitude_rate_limit=0.0),
    "default": SimConfig(),
    "second-order": SimConfig(attitude_natural_frequency=12.5, attitude_damping=0.65),
    "faults": SimConfig(
        latency=0.02,
        position_noise=0.01,
        velocity_noise=0.05,
        seed=7,
        wind=(0.8, -0.5, 0.1),
        gust_amplitude=0.6,
        plant_mass=0.5,
        plant_drag=0.45,
        thrust_to_weight=1.4,
    ),
}


def controllers(veh: bbmpc.Vehicle) -> dict[str, object]:
    tr = bbmpc.RateLimitedTransition(6.0, 0.04)
    return {
        "bangbang": bbmpc.Controller(veh, transition=tr),
        "adaptive": Named("adaptive", bbmpc.Controller(veh, transition=tr, **ADAPTIVE)),
        "pid": PidController(veh),
    }


def assert_same(a: bbmpc.sim.FlightRecord, b: bbmpc.sim.FlightRecord) -> None:
    for c in a.COLUMNS:
        x, y = np.asarray(getattr(a, c)), np.asarray(getattr(b, c))
        assert x.shape == y.shape, c
        np.testing.assert_allclose(x, y, rtol=0, atol=TOL, equal_nan=True, err_msg=c)
    assert a.meta == b.meta


@pytest.mark.parametrize("plant", list(PLANTS))
@pytest.mark.parametrize("maneuver", ["forward-sideways", "corners"])
def test_native_equals_the_python_loop(plant: str, maneuver: str) -> None:
    veh = default_vehicle()
    m = mv.get(maneuver)
    sim = Simulator(veh, PLANTS[plant])
    for name, ctrl in controllers(veh).items():
        # The oracle flies the Python PID, the native path the native one: same numbers.
        ref_ctrl = PythonPid(veh) if name == "pid" else ctrl
        ref = fly_python(sim, ref_ctrl, m, duration=4.0, yaw=0.3)
        got = sim.fly(ctrl, m, duration=4.0, yaw=0.3)
        ref.meta["controller"] = got.meta["controller"]
        assert_same(got, ref)


class Recorder:
    """A Python controller (called back every tick) that counts its calls."""

    name = "recorder"

    def __init__(self, inner: PythonPid) -> None:
        self.inner = inner
        self.calls = 0

    def update(self, *a: object) -> object:
        self.calls += 1
        return self.inner.update(*a)

    def reset(self) -> None:
        self.inner.reset()


def test_python_controllers_fly_by_callback() -> None:
    veh = default_vehicle()
    m = mv.get("forward")
    sim = Simulator(veh, PLANTS["faults"])
    rec_ctrl = Recorder(PythonPid(veh))
    got = sim.fly(rec_ctrl, m, duration=2.0, initial_velocity=(0.5, 0.0, 0.0))
    assert rec_ctrl.calls == 1024
    ref = fly_python(sim, Recorder(PythonPid(veh)), m, duration=2.0, initial_velocity=(0.5, 0.0, 0.0))
    assert_same(got, ref)
    # And the native PID gives the same flight as the Python one.
    native = sim.fly(PidController(veh), m, duration=2.0, initial_velocity=(0.5, 0.0, 0.0))
    for c in ("position", "command"):
        np.testing.assert_allclose(getattr(native, c), getattr(got, c), rtol=0, atol=TOL)


def test_controller_errors_reach_python_unchanged() -> None:
    veh = default_vehicle()

    class Broken:
        def update(self, *a: object) -> object:
            raise ZeroDivisionError("inside the controller")

        def reset(self) -> None:
            pass

    with pytest.raises(ZeroDivisionError, match="inside the controller"):
        Simulator(veh).fly(Broken(), mv.get("forward"), duration=0.1)

    class NaN:
        pitch, roll, thrust = math.nan, 0.0, 4.0

    class ReturnsNaN(Broken):
        def update(self, *a: object) -> object:
            return NaN()

    with pytest.raises(bbmpc.BbmpcError, match="non-finite command"):
        Simulator(veh).fly(ReturnsNaN(), mv.get("forward"), duration=0.1)


def test_native_flight_keeps_the_controller_state() -> None:
    """As the Python loop did: after a flight the controller is where the flight left it."""
    veh = default_vehicle()
    ctrl = bbmpc.Controller(veh)
    Simulator(veh).fly(ctrl, mv.get("forward"), duration=4.0)
    assert ctrl.phase == "hold"
