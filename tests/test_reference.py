"""Theoretical references: CasADi minimum time against the core's plan; minimum snap limits."""

import math

import numpy as np
import pytest

import bbmpc

casadi = pytest.importorskip("casadi", reason="the [reference] extra (CasADi) is not installed")
from bbmpc import reference as ref  # noqa: E402


@pytest.mark.parametrize(
    "distance,cd,tilt_deg",
    [(4.5, 0.56, 30.0), (1.5, 0.56, 30.0), (10.0, 0.3, 25.0), (3.0, 1.2, 35.0)],
)
def test_simplified_min_time_equals_bang_bang_plan(distance, cd, tilt_deg):
    veh = bbmpc.Vehicle(0.42, cd, math.radians(tilt_deg))
    tr = ref.min_time(veh, (0, 0, 1), [(distance, 0, 1)], intervals=80)
    plan = bbmpc.plan_axis(0.0, 0.0, distance, 0.0, veh, tolerance=1e-9)
    assert tr.duration == pytest.approx(plan.eta, rel=5e-3)
    assert abs(tr.switch_time - plan.switch_time) < 3 / 512  # within a few control steps
    # The optimum is bang-bang: saturated everywhere but in the interval holding the switch.
    u = np.tan(tr.tilt[:-1, 0]) / math.tan(veh.max_pitch)
    assert np.sum(np.abs(u) < 0.999) <= 1
    assert u[0] == pytest.approx(1.0, abs=1e-6) and u[-1] == pytest.approx(-1.0, abs=1e-6)


@pytest.mark.parametrize("d", [1.3, -1.3, 2.0])
def test_disturbed_plan_equals_casadi_min_time_with_the_same_disturbance(d):
    """A constant wind-like acceleration along the move: the asymmetric bang-bang plan is the
    minimum time of the simplified model with that disturbance."""
    veh = bbmpc.Vehicle(0.42, 0.56, math.radians(30))
    tr = ref.min_time(veh, (0, 0, 1), [(4.5, 0, 1)], intervals=80, disturbance=(d, 0.0))
    plan = bbmpc.plan_axis(0.0, 0.0, 4.5, 0.0, veh, tolerance=1e-9, disturbance=d)
    nominal = bbmpc.plan_axis(0.0, 0.0, 4.5, 0.0, veh, tolerance=1e-9)
    assert tr.duration == pytest.approx(plan.eta, rel=5e-3)
    assert abs(plan.eta - nominal.eta) > 0.05  # the disturbance matters at this size
    assert abs(tr.switch_time - plan.switch_time) < 3 / 512
    with pytest.raises(ValueError, match="disturbance"):
        ref.min_time(veh, (0, 0, 1), [(1, 0, 1)], disturbance=(1.0,))


def test_full_model_and_waypoints():
    veh = bbmpc.Vehicle(0.42, 0.56, math.radians(30))
    simp = ref.min_time(veh, (0, 0, 1.5), [(4.5, 0, 1.5)], intervals=40)
    full = ref.min_time(veh, (0, 0, 1.5), [(4.5, 0, 1.5)], model="full", intervals=40)
    # More thrust and free altitude beat the constant-altitude assumption (paper §7).
    assert full.duration < simp.duration
    assert np.all(np.abs(full.tilt) <= veh.max_pitch + 1e-6)
    corner = ref.min_time(veh, (0, 0, 1.5), [(3, 0, 1.5), (3, 3, 1.5)], intervals=30, pass_radius=0.5)
    assert len(corner.meta["legs"]) == 2
    assert np.linalg.norm(corner.position[-1] - [3, 3, 1.5]) < 1e-6
    with pytest.raises(ValueError, match="model"):
        ref.min_time(veh, (0, 0, 1), [(1, 0, 1)], model="magic")


def test_min_snap_is_tilt_limited_and_tight():
    veh = bbmpc.Vehicle(0.42, 0.56, math.radians(30))
    wps = [(2, -2, 1.5), (2, 2, 1.5)]
    tr = ref.min_snap(veh, (-2, -2, 1.5), wps)
    assert np.all(np.abs(tr.tilt[:, 0]) <= veh.max_pitch + 1e-12)
    assert np.all(np.abs(tr.tilt[:, 1]) <= veh.max_roll + 1e-12)
    np.testing.assert_allclose(tr.position[0], (-2, -2, 1.5), atol=1e-9)
    np.testing.assert_allclose(tr.position[-1], wps[-1], atol=1e-9)
    feasible = tr.meta["feasible"]
    assert feasible(tr.duration) and not feasible(0.99 * tr.duration)
