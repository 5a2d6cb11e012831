"""Stops on a lagging attitude loop. A braking tilt does not vanish when level is commanded:
the braking levels out early by what the loop's lag still costs (``LevelOut`` in the core,
from ``AttitudeModel::step_moments``), and the hold feeds back the acceleration the loop
delivers, so its gains keep their designed poles (``hold::hold_accel``). Flown in the own
simulator with the controller's model exact, one loop as slow as Crazyflow's (τ 0.1 s)."""

import numpy as np
import pytest

from bbmpc import Controller, RateLimitedTransition, SecondOrderTransition
from bbmpc import maneuvers as mv
from bbmpc.experiments.common import ADAPTIVE
from bbmpc.presets import default_vehicle
from bbmpc.sim import SimConfig, Simulator

VEH = default_vehicle()
START = np.array((0.0, 0.0, 5.0))

LOOPS = {
    "first-order, tau 0.1 s": (
        SimConfig(attitude_time_constant=0.1, attitude_rate_limit=6.0),
        RateLimitedTransition(6.0, 0.1),
    ),
    "second-order, Crazyflow's": (
        SimConfig(attitude_natural_frequency=12.6, attitude_damping=0.64, attitude_rate_limit=6.6),
        SecondOrderTransition(12.6, 0.64, 6.6, 0.0),
    ),
}


def stop(loop: str, target: tuple[float, float, float]) -> tuple[float, float, float]:
    """(first within 5 cm, settled within 5 cm for good, largest distance past the target)
    of a rest-to-rest move flown by the adaptive preset on `loop`."""
    cfg, tr = LOOPS[loop]
    m = mv.Maneuver("stop", tuple(START), [mv.Waypoint(target)], duration=4.0)
    rec = Simulator(VEH, cfg).fly(Controller(VEH, transition=tr, dt=1 / 512, **ADAPTIVE), m)
    t = np.array(target)
    way = (t - START)[:2]
    dist = float(np.linalg.norm(way))
    along = (rec.position[:, :2] - START[:2]) @ (way / dist) - dist
    eh = np.linalg.norm(rec.position[:, :2] - t[:2], axis=1)
    out = np.nonzero(eh >= 0.05)[0]
    arrival = float(rec.time[int(np.argmax(eh < 0.05))])
    settle = float(rec.time[out[-1] + 1])
    return arrival, settle, float(along.max())


@pytest.mark.parametrize("loop", LOOPS)
@pytest.mark.parametrize("target", [(2.0, 1.2, 5.0), (-1.5, 2.5, 5.0), (3.0, 0.0, 5.0)])
def test_a_stop_on_a_lagging_loop_stays_where_it_arrives(loop, target):
    arrival, settle, beyond = stop(loop, target)
    # Without the level-out and the lag-aware hold these stops backed up 5-13 cm after
    # arriving and settled 1.6-2.5 s later (the paper's hold) or 0.45-0.7 s later (the
    # preset's); now they stay.
    assert settle - arrival <= 0.1
    assert beyond <= 0.03
