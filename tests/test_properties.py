"""Hypothesis over the public API: finite commands within limits, or a ValueError."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st

import bbmpc

finite = st.floats(min_value=-1e4, max_value=1e4, allow_nan=False)
anyfloat = st.floats(allow_nan=True, allow_infinity=True)
vec = st.lists(finite, min_size=3, max_size=3)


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


@settings(max_examples=200, deadline=None)
@given(x=anyfloat, y=anyfloat)
def test_bad_values_raise_value_error(x, y):
    ctrl = bbmpc.Controller(bbmpc.Vehicle(0.42, 0.56, 0.5))
    try:
        cmd = ctrl.update([x, 0, 0], [0, y, 0], [1, 1, 1])
    except ValueError as e:
        assert str(e)
    else:
        assert math.isfinite(cmd.pitch) and math.isfinite(cmd.roll)


@settings(max_examples=300, deadline=None)
@given(p0=anyfloat, v0=anyfloat, target=anyfloat, vd=anyfloat, tilt=st.floats(0.05, 1.4))
def test_plan_axis_is_total(p0, v0, target, vd, tilt):
    veh = bbmpc.Vehicle(0.42, 0.56, tilt)
    try:
        plan = bbmpc.plan_axis(p0, v0, target, vd, veh)
    except ValueError as e:
        assert str(e)
    else:
        assert math.isfinite(plan.switch_time) and math.isfinite(plan.eta)
        assert 0.0 <= plan.switch_time <= plan.eta + 1e-9 or plan.status == "brake_now"


@settings(max_examples=200, deadline=None)
@given(p0=anyfloat, v0=anyfloat, tilt=anyfloat, t=anyfloat)
def test_predict_is_total(p0, v0, tilt, t):
    veh = bbmpc.Vehicle(0.42, 0.56, 0.5)
    try:
        p, v = bbmpc.predict(p0, v0, tilt, t, veh)
    except ValueError as e:
        assert str(e)
    else:
        assert not (math.isnan(p) or math.isnan(v))


@settings(max_examples=100, deadline=None)
@given(mass=anyfloat, cd=anyfloat, tilt=anyfloat, g=anyfloat)
def test_vehicle_rejects_or_accepts_cleanly(mass, cd, tilt, g):
    try:
        veh = bbmpc.Vehicle(mass, cd, tilt, g)
    except ValueError as e:
        assert str(e)
    else:
        assert veh.mass > 0 and veh.drag_coefficient > 0 and 0 < veh.max_tilt < math.pi / 2
