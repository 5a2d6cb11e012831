"""The Rust core through the installed Python module: prediction, plans, errors, numpy."""

import math

import numpy as np
import pytest

import bbmpc

VEH = bbmpc.Vehicle(mass=0.42, drag_coefficient=0.56, max_tilt=math.radians(30), g=9.80665)


def rk4(p0, v0, a, k, t, n=20000):
    h = t / n
    x, v = p0, v0
    for _ in range(n):
        k1x, k1v = v, a - k * v
        k2x, k2v = v + 0.5 * h * k1v, a - k * (v + 0.5 * h * k1v)
        k3x, k3v = v + 0.5 * h * k2v, a - k * (v + 0.5 * h * k2v)
        k4x, k4v = v + h * k3v, a - k * (v + h * k3v)
        x += h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        v += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return x, v


@pytest.mark.parametrize("tilt,v0,t", [(0.5, 0.0, 1.0), (-0.3, 2.0, 0.4), (0.0, -3.0, 2.5)])
def test_predict_matches_integration(tilt, v0, t):
    p, v = bbmpc.predict(0.2, v0, tilt, t, VEH)
    xe, ve = rk4(0.2, v0, VEH.g * math.tan(tilt), VEH.drag_rate, t)
    assert p == pytest.approx(xe, rel=1e-9, abs=1e-12)
    assert v == pytest.approx(ve, rel=1e-9, abs=1e-12)


def test_predict_vectorised_and_roll_coupling():
    t = np.linspace(0.0, 2.0, 9)
    p, v = bbmpc.predict(0.0, 1.0, 0.4, t, VEH)
    assert isinstance(p, np.ndarray) and p.shape == (9,) and v.shape == (9,)
    scalar = [bbmpc.predict(0.0, 1.0, 0.4, float(ti), VEH) for ti in t]
    np.testing.assert_allclose(p, [s[0] for s in scalar], rtol=0, atol=1e-15)
    # Eq. 5: roll acceleration grows by 1/cos(pitch).
    _, vr = bbmpc.predict(0.0, 0.0, 0.4, 1e-3, VEH, pitch=0.5)
    _, vp = bbmpc.predict(0.0, 0.0, 0.4, 1e-3, VEH)
    assert vr / vp == pytest.approx(1 / math.cos(0.5), rel=1e-6)


def chain(plan, d, v0, vd):
    """End position of the accelerate + brake segments of a plan (normalised frame)."""
    sign = math.copysign(1.0, plan.accel_tilt)
    tilt = abs(plan.accel_tilt)
    p1, v1 = bbmpc.predict(0.0, v0 * sign, tilt, plan.switch_time, VEH)
    tb = plan.eta - plan.switch_time
    p2, v2 = bbmpc.predict(p1, v1, -tilt, tb, VEH)
    return p2, v2


@pytest.mark.parametrize("d", [0.1, 1.0, 4.5, 12.0, 20.0])
@pytest.mark.parametrize("v0", [-5.0, 0.0, 2.0])
@pytest.mark.parametrize("vd", [0.0, 1.5, 3.0])
def test_plan_arrives_with_desired_speed(d, v0, vd):
    plan = bbmpc.plan_axis(0.0, v0, d, vd, VEH)
    assert plan.eta >= plan.switch_time >= 0
    if plan.status == "nominal":
        p, v = chain(plan, d, v0, vd)
        assert p == pytest.approx(d, abs=1e-5)
        assert v == pytest.approx(vd, abs=1e-5)
    else:
        assert plan.status in ("brake_now", "speed_unreachable")


def test_plan_mirrors_for_negative_direction():
    a = bbmpc.plan_axis(0.0, 0.0, 4.5, 0.0, VEH)
    b = bbmpc.plan_axis(0.0, 0.0, -4.5, 0.0, VEH)
    assert a.switch_time == pytest.approx(b.switch_time)
    assert a.accel_tilt == pytest.approx(-b.accel_tilt)
    assert a.brake_tilt == pytest.approx(-a.accel_tilt)


def test_plan_transition_off_reproduces_uncompensated():
    off = bbmpc.RateLimitedTransition(max_rate=0.0, time_constant=0.0)
    a = bbmpc.plan_axis(0.0, 0.0, 4.5, 0.0, VEH)
    b = bbmpc.plan_axis(0.0, 0.0, 4.5, 0.0, VEH, transition=off)
    assert (a.switch_time, a.eta) == (b.switch_time, b.eta)
    c = bbmpc.plan_axis(0.0, 0.0, 4.5, 0.0, VEH, transition=bbmpc.RateLimitedTransition(6.0, 0.04))
    assert c.switch_time < a.switch_time  # compensation brakes earlier


def test_min_effort_arrives_at_eta():
    tilt = bbmpc.min_effort_tilt(1.0, 0.0, 1.5, VEH, axis="y")
    p, _ = bbmpc.predict(0.0, 0.0, tilt, 1.5, VEH, pitch=0.0)
    assert p == pytest.approx(1.0, abs=1e-9)


def test_controller_api():
    ctrl = bbmpc.Controller(VEH)
    cmd = ctrl.update([-2, 0, 1.5], [0, 0, 0], [2.5, 0, 1.5])
    assert cmd.pitch == pytest.approx(VEH.max_pitch)
    assert cmd.roll == pytest.approx(0.0, abs=1e-12)
    assert cmd.thrust == pytest.approx(VEH.mass * VEH.g / math.cos(cmd.pitch))
    assert cmd.phase == "accelerate" and cmd.critical == "x" and cmd.eta > 1.0
    cmd = ctrl.update(np.array([0.0, -2.0, 1.5]), (0, 0, 0), [0, 2, 1.5], target_speed=0.0, yaw=0.0)
    assert cmd.critical == "y" and cmd.roll > 0
    ctrl.reset()
    assert ctrl.phase == "accelerate"


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"mass": -1.0, "drag_coefficient": 0.5, "max_tilt": 0.5}, "mass"),
        ({"mass": 0.4, "drag_coefficient": 0.0, "max_tilt": 0.5}, "drag_coefficient"),
        ({"mass": 0.4, "drag_coefficient": 0.5, "max_tilt": math.pi / 2}, "max_pitch"),
        ({"mass": 0.4, "drag_coefficient": 0.5, "max_tilt": float("nan")}, "max_pitch"),
        ({"mass": float("inf"), "drag_coefficient": 0.5, "max_tilt": 0.5}, "mass"),
    ],
)
def test_vehicle_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        bbmpc.Vehicle(**kwargs)


def test_thrust_to_weight():
    v = bbmpc.Vehicle.from_thrust_to_weight(0.42, 0.56, 2.0)
    assert v.max_tilt == pytest.approx(math.pi / 3)
    with pytest.raises(bbmpc.BbmpcError, match="thrust"):
        bbmpc.Vehicle.from_thrust_to_weight(0.42, 0.56, 1.1, margin=0.2)


def test_controller_errors_keep_state():
    ctrl = bbmpc.Controller(VEH)
    ctrl.update([0, 0, 0], [0, 0, 0], [3, 0, 0])
    with pytest.raises(bbmpc.BbmpcError, match=r"position\[0\]"):
        ctrl.update([float("nan"), 0, 0], [0, 0, 0], [3, 0, 0])
    with pytest.raises(bbmpc.BbmpcError, match="position: expected 3 components"):
        ctrl.update([0, 0], [0, 0, 0], [3, 0, 0])
    with pytest.raises(bbmpc.BbmpcError, match="target_speed"):
        ctrl.update([0, 0, 0], [0, 0, 0], [3, 0, 0], target_speed=-1)
    with pytest.raises(bbmpc.BbmpcError, match="transition"):
        bbmpc.Controller(VEH, transition="fast")
    with pytest.raises(bbmpc.BbmpcError, match="t: value is out of range"):
        bbmpc.predict(0, 0, 0.1, np.array([0.0, -1.0]), VEH)
    with pytest.raises(bbmpc.BbmpcError, match="prediction"):
        bbmpc.predict(0, 0, 0.5, 1e308, VEH)
    assert ctrl.update([0, 0, 0], [0, 0, 0], [3, 0, 0]).phase == "accelerate"


def test_regression_presets_and_files(tmp_path):
    r = bbmpc.RegressionTransition.preset("bebop")
    assert r.forward[0] == pytest.approx([0.29214, -0.029929, -0.011755])
    with pytest.raises(ValueError, match="preset"):
        bbmpc.RegressionTransition.preset("crazyflie")
    from bbmpc.transition_io import save_regression

    for suffix in (".toml", ".json"):
        f = tmp_path / f"c{suffix}"
        save_regression(f, r.to_dict())
        back = bbmpc.RegressionTransition.from_file(f)
        assert back.to_dict() == r.to_dict()
    bad = tmp_path / "bad.toml"
    bad.write_text("[forward]\ndt = [1, 2]\n")
    with pytest.raises(ValueError, match="forward"):
        bbmpc.RegressionTransition.from_file(bad)
    assert isinstance(back, bbmpc.RegressionTransition)
    bbmpc.Controller(VEH, transition=r)


def test_unset_keywords_take_the_core_defaults():
    d = bbmpc.default_config()
    assert d["dt"] == 1 / 512 and d["tolerance"] == 1e-4 and d["root_finder"] == "newton"
    explicit = bbmpc.Controller(VEH, **d)
    implicit = bbmpc.Controller(VEH)
    assert implicit.dt == explicit.dt
    for _ in range(600):
        a = implicit.update([-2, 0, 1], [0, 0, 0], [2.5, 0, 1])
        b = explicit.update([-2, 0, 1], [0, 0, 0], [2.5, 0, 1])
        assert (a.pitch, a.roll, a.thrust, a.eta) == (b.pitch, b.roll, b.thrust, b.eta)
