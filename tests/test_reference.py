"""Theoretical references: CasADi minimum time against the core's plan; minimum snap limits."""

import math

import numpy as np
import pytest

import bbmpc

casadi = pytest.importorskip("casadi", reason="the [reference] extra (CasADi) is not installed")
from bbmpc import reference as ref  # noqa: E402
from bbmpc._bbmpc import propagate  # noqa: E402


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


def _crossing(plan: bbmpc.AxisPlan, veh: bbmpc.Vehicle, level: float) -> float:
    """When the rest-to-rest bang-bang plan first passes `level` (bisection in its braking)."""
    a, k = veh.g * math.tan(veh.max_pitch), veh.drag_rate
    p1, v1 = propagate(0.0, 0.0, a, k, plan.switch_time)
    assert p1 < level
    lo, hi = 0.0, plan.eta - plan.switch_time
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if propagate(p1, v1, -a, k, mid)[0] < level else (lo, mid)
    return plan.switch_time + lo


def test_arrival_bound_with_instantaneous_attitude_is_the_bang_bang_plans_crossing():
    """Without an attitude loop and without overshoot, the fastest arrival within 5 cm is the
    rest-to-rest plan onto the target itself, when it passes 5 cm short."""
    veh = bbmpc.Vehicle(0.42, 0.56, math.radians(30))
    plan = bbmpc.plan_axis(0.0, 0.0, 3.0, 0.0, veh, tolerance=1e-9)
    b = ref.arrival_bound(veh, (0, 0, 1), (3, 0, 1), None, intervals=120)
    assert b.duration == pytest.approx(_crossing(plan, veh, 2.95), abs=3e-3)
    assert b.duration < plan.eta
    assert np.linalg.norm(b.position[-1, :2] - [3, 0]) <= 0.05 + 1e-6  # stopped within it
    assert np.all(b.position[:, 0] <= 3.0 + 1e-6)
    assert np.all(np.abs(b.tilt) <= veh.max_pitch + 1e-6)


def test_arrival_bound_grows_with_a_slower_loop_and_shrinks_with_overshoot():
    veh = bbmpc.Vehicle(0.42, 0.56, math.radians(30))
    start, target = (0.0, 0.0), (2.0, -2.5)
    times = [
        ref.arrival_bound(veh, start, target, t).duration
        for t in (
            None,
            bbmpc.SecondOrderTransition(40.0, 0.8, 12.0),
            bbmpc.SecondOrderTransition(15.0, 0.8, 6.0),
            bbmpc.RateLimitedTransition(3.0, 0.05),
        )
    ]
    assert times == sorted(times) and times[-1] > times[0] + 0.05
    loop = bbmpc.RateLimitedTransition(6.0, 0.04)
    coupled = bbmpc.RateLimitedTransition(6.0, 0.04, coupled=True)
    assert (
        ref.arrival_bound(veh, start, target, coupled).duration
        >= ref.arrival_bound(veh, start, target, loop).duration - 1e-4
    )  # one rotation of the tilt vector is slower than two independent ones
    tight = ref.arrival_bound(veh, start, target, loop).duration
    loose = ref.arrival_bound(veh, start, target, loop, overshoot=0.2).duration
    assert loose < tight


def test_no_simulated_flight_arrives_before_its_bound():
    """The own simulator's default loop (first-order, rate-limited) and an off-model plant,
    under the adaptive bang-bang controller and the integral PID: each flight arrives no
    earlier than its bound with its own overshoot (the suite's `directions.arrival_bound`)."""
    from bbmpc.experiments import directions as dr

    for setup, seed in [(dr.Setup(), 3), (dr.Setup(), 9), (dr.Setup(offmodel=True), 4)]:
        move = dr.draw(seed)
        for kind in ("bangbang-adaptive", "pid"):
            f = dr.fly(setup, kind, seed)
            b = dr.arrival_bound(setup, move, f["overshoot_beyond"])
            assert 0.5 < b <= f["arrival_time"] + 2e-3, (seed, kind, f["arrival_time"], b)


def test_arrival_bound_refuses_bad_input():
    veh = bbmpc.Vehicle(0.42, 0.56, math.radians(30))
    for kwargs, match in [
        (dict(tolerance=-0.1), "tolerance"),
        (dict(overshoot=math.nan), "overshoot"),
        (dict(transition="fast"), "transition"),
        (dict(disturbance=(1.0,)), "disturbance"),
        (dict(intervals=4), "intervals"),
    ]:
        with pytest.raises(ValueError, match=match):
            ref.arrival_bound(veh, (0, 0), (2, 0), **kwargs)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="longer than the tolerance"):
        ref.arrival_bound(veh, (0, 0), (0.03, 0))
    with pytest.raises(ValueError, match="finite"):
        ref.arrival_bound(veh, (0, 0), (math.inf, 0))
