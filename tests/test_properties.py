"""Hypothesis over the public API: inside the documented ranges a finite result within
limits; outside them, exactly the error that names the offending argument."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import bbmpc

finite = st.floats(min_value=-1e4, max_value=1e4, allow_nan=False)
anyfloat = st.floats(allow_nan=True, allow_infinity=True)
vec = st.lists(finite, min_size=3, max_size=3)


def range_error(name: str, x: float, limit: float) -> str | None:
    """The message prefix the core gives for `x` against |x| <= limit, or None if valid."""
    if not math.isfinite(x):
        return f"{name}: value is NaN or infinite"
    if abs(x) > limit:
        return f"{name}: value is out of range"
    return None


@settings(max_examples=300, deadline=None)
@given(
    p=vec,
    v=st.lists(st.floats(-50, 50), min_size=3, max_size=3),
    t=vec,
    vd=st.floats(0, 5),
    yaw=st.floats(-10, 10),
    tilt=st.floats(0.05, 1.4),
)
def test_controller_total(p, v, t, vd, yaw, tilt):
    veh = bbmpc.Vehicle(0.42, 0.56, tilt)
    ctrl = bbmpc.Controller(veh, transition=bbmpc.RateLimitedTransition(6.0, 0.04))
    cmd = ctrl.update(p, v, t, vd, yaw)
    for x in (cmd.pitch, cmd.roll, cmd.thrust, cmd.eta):
        assert math.isfinite(x)
    assert abs(cmd.pitch) <= tilt + 1e-12 and abs(cmd.roll) <= tilt + 1e-12
    assert cmd.phase in ("accelerate", "brake", "hold") and cmd.critical in ("x", "y")


@settings(max_examples=200, deadline=None)
@given(x=anyfloat, y=anyfloat)
def test_bad_values_name_the_field_and_keep_the_state(x, y):
    ctrl = bbmpc.Controller(bbmpc.Vehicle(0.42, 0.56, 0.5))
    first = ctrl.update([0, 0, 0], [0, 0, 0], [1, 1, 1])
    expected = range_error(r"position\[0\]", x, 1e5) or range_error(r"velocity\[1\]", y, 1e3)
    if expected is None:
        cmd = ctrl.update([x, 0, 0], [0, y, 0], [1, 1, 1])
        assert math.isfinite(cmd.pitch) and math.isfinite(cmd.roll)
        return
    with pytest.raises(bbmpc.BbmpcError, match=expected):
        ctrl.update([x, 0, 0], [0, y, 0], [1, 1, 1])
    # The failed tick left the controller as it was: the next good tick repeats the first.
    again = ctrl.update([0, 0, 0], [0, 0, 0], [1, 1, 1])
    assert (again.phase, again.critical) == (first.phase, first.critical)


@settings(max_examples=400, deadline=None)
@given(
    p0=st.one_of(finite, st.floats(-2e6, 2e6), anyfloat),
    v0=st.one_of(st.floats(-20, 20), st.floats(-2e4, 2e4), anyfloat),
    target=st.one_of(finite, anyfloat),
    vd=st.one_of(st.floats(-1, 5), anyfloat),
    tilt=st.floats(0.05, 1.4),
)
def test_plan_axis_is_total(p0, v0, target, vd, tilt):
    veh = bbmpc.Vehicle(0.42, 0.56, tilt)
    a = veh.g * math.tan(tilt)
    expected = None
    if not (math.isfinite(p0) and math.isfinite(target)):
        expected = "p0/target: value is NaN or infinite"
    else:
        expected = range_error("error", target - p0, 1e6) or range_error("velocity", v0, 1e4)
    if expected is None:
        if not math.isfinite(vd):
            expected = "target_speed: value is NaN or infinite"
        elif vd < 0:
            expected = r"target_speed: value is out of range \(expected >= 0\)"
        elif vd * veh.drag_rate >= a:
            expected = "target speed is at or above the terminal speed"
    if expected is not None:
        with pytest.raises(bbmpc.BbmpcError, match=expected):
            bbmpc.plan_axis(p0, v0, target, vd, veh)
        return
    plan = bbmpc.plan_axis(p0, v0, target, vd, veh)
    assert math.isfinite(plan.switch_time) and math.isfinite(plan.eta)
    assert plan.status in ("nominal", "brake_now", "speed_unreachable", "at_target")
    assert 0.0 <= plan.switch_time <= plan.eta + 1e-9 or plan.status == "brake_now"
    assert abs(plan.accel_tilt) == pytest.approx(tilt) and plan.brake_tilt == -plan.accel_tilt


@settings(max_examples=200, deadline=None)
@given(p0=anyfloat, v0=anyfloat, tilt=anyfloat, t=anyfloat)
def test_predict_is_total(p0, v0, tilt, t):
    veh = bbmpc.Vehicle(0.42, 0.56, 0.5)
    if not math.isfinite(tilt):
        expected = "tilt/pitch: value is NaN or infinite"
    elif not math.isfinite(p0):
        expected = "position: value is NaN or infinite"
    elif not math.isfinite(v0):
        expected = "velocity: value is NaN or infinite"
    elif not (math.isfinite(t) and t >= 0):
        expected = r"t: value is out of range \(expected finite and >= 0 s\)"
    else:
        expected = None
    if expected is not None:
        with pytest.raises(bbmpc.BbmpcError, match=expected):
            bbmpc.predict(p0, v0, tilt, t, veh)
        return
    try:
        p, v = bbmpc.predict(p0, v0, tilt, t, veh)
    except bbmpc.BbmpcError as e:
        assert str(e).startswith("prediction: value is NaN or infinite")
        scale = max(abs(p0), abs(v0) * t, abs(veh.g * math.tan(tilt)) * t * t / 2, abs(v0), t)
        assert scale > 1e150, (p0, v0, tilt, t)
    else:
        assert math.isfinite(p) and math.isfinite(v)


@settings(max_examples=100, deadline=None)
@given(mass=anyfloat, cd=anyfloat, tilt=anyfloat, g=anyfloat)
def test_vehicle_rejects_or_accepts_cleanly(mass, cd, tilt, g):
    # The documented ranges (Vehicle::validate), checked in this order.
    ranges = (
        ("mass", mass, 1e-3, 1e4),
        ("drag_coefficient", cd, 1e-6, 1e4),
        ("g", g, 0.1, 100.0),
        ("drag_coefficient", cd / mass if mass else math.nan, 1e-4, 1e3),  # the drag rate
        ("max_pitch", tilt, 0.01, math.radians(89.5)),
    )
    expected = None
    for name, x, lo, hi in ranges:
        if not math.isfinite(x):
            expected = f"{name}: value is NaN or infinite"
        elif not lo <= x <= hi:
            expected = f"{name}: value is out of range"
        if expected:
            break
    if expected is not None:
        with pytest.raises(bbmpc.BbmpcError, match=expected):
            bbmpc.Vehicle(mass, cd, tilt, g)
        return
    veh = bbmpc.Vehicle(mass, cd, tilt, g)
    assert (veh.mass, veh.drag_coefficient, veh.g, veh.max_tilt) == (mass, cd, g, tilt)
