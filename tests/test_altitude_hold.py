"""The adaptive altitude hold on a plant heavier or lighter than the model: once the position
holds, the learnt hover error (the estimator's d_z, filtered) trims the thrust in place of the
altitude integral, so the altitude settles with the horizontal instead of sagging for seconds."""

import math

import pytest

from bbmpc import Controller, RateLimitedTransition
from bbmpc import maneuvers as mv
from bbmpc.experiments.common import ADAPTIVE
from bbmpc.metrics import settle_time
from bbmpc.presets import default_vehicle
from bbmpc.sim import SimConfig, Simulator

MOVE = mv.Maneuver("descent", (0.0, 0.0, 1.5), [mv.Waypoint((1.5, 1.4, 1.2))], duration=6.0)


def fly(mass_scale: float, estimation: bool):
    veh = default_vehicle()
    plant = SimConfig(plant_mass=veh.mass * mass_scale)
    config = {**ADAPTIVE, "estimation": estimation}
    ctrl = Controller(veh, transition=RateLimitedTransition(6.0, 0.04), dt=1.0 / plant.control_rate, **config)
    return ctrl, Simulator(veh, plant).fly(ctrl, MOVE)


@pytest.mark.parametrize("mass_scale", [0.88, 1.12])
def test_the_altitude_settles_with_the_horizontal_on_an_off_mass_plant(mass_scale):
    ctrl, rec = fly(mass_scale, estimation=True)
    target = MOVE.waypoints[-1].position
    horizontal = settle_time(rec.time, rec.position, target, horizontal=True)
    full = settle_time(rec.time, rec.position, target)
    # Within 0.8 s (0.34 s on the heavier plant while the tilt divided by the steady lift: the
    # descent's deceleration thrust then braked harder than planned, so the hold, and with it
    # the trim, began 0.15 s sooner; until then the PD alone lets a 12 % heavier plant sag 8 cm).
    assert math.isfinite(horizontal) and full <= horizontal + 0.8
    # The hold learnt the hover error it trims with: m·g/(g + d_z) within 2 % of the plant's weight.
    veh = default_vehicle()
    assert ctrl.estimates["hover_thrust"] == pytest.approx(veh.mass * mass_scale * veh.g, rel=0.02)


def test_the_integral_alone_takes_seconds_longer_on_a_heavier_plant():
    target = MOVE.waypoints[-1].position
    _, learnt = fly(1.12, estimation=True)
    _, integral = fly(1.12, estimation=False)
    # 2.95 s against 1.95 s here.
    assert (
        settle_time(integral.time, integral.position, target)
        > settle_time(learnt.time, learnt.position, target) + 0.8
    )
