"""bbmpc in RotorPy: frame map, adapter, identification, a flight. Skipped without the extra."""

import math

import numpy as np
import pytest

pytest.importorskip("rotorpy", reason="the [rotorpy] extra is not installed")

import bbmpc  # noqa: E402
from bbmpc import maneuvers as mv  # noqa: E402
from bbmpc import rotorpy_sim as rs  # noqa: E402
from bbmpc.metrics import record_arrival_metrics  # noqa: E402


@pytest.mark.parametrize(
    "pitch,roll,yaw", [(0.3, 0.0, 0.0), (0.0, -0.4, 0.0), (0.25, 0.2, 0.8), (-0.5, 0.3, -2.0)]
)
def test_frame_map(pitch, roll, yaw):
    from scipy.spatial.transform import Rotation

    q = rs.tilt_to_quat(pitch, roll, yaw)
    assert q.shape == (4,)  # scalar-last
    b = Rotation.from_quat(q).as_matrix()[:, 2]  # thrust direction, world frame
    c, s = math.cos(yaw), math.sin(yaw)
    h = np.array([math.cos(roll) * math.sin(pitch), math.sin(roll), math.cos(roll) * math.cos(pitch)])
    np.testing.assert_allclose(b, [c * h[0] - s * h[1], s * h[0] + c * h[1], h[2]], atol=1e-12)
    np.testing.assert_allclose(rs.quat_to_tilt(q), (pitch, roll, yaw), atol=1e-12)


def test_adapter_returns_rotorpy_keys():
    veh = bbmpc.Vehicle(0.5, 0.3, math.radians(30), 9.81)
    ctl = rs.RotorPyController(bbmpc.Controller(veh))
    state = {"x": np.array([0.0, 0, 1]), "v": np.zeros(3), "q": np.array([0, 0, 0, 1.0]), "w": np.zeros(3)}
    out = ctl.update(0.0, state, {"x": np.array([3.0, 0, 1])})
    for key in ("cmd_thrust", "cmd_q", "cmd_motor_speeds", "cmd_moment"):
        assert key in out
    assert rs.quat_to_tilt(out["cmd_q"])[0] == pytest.approx(veh.max_pitch)


def test_identify_and_fly_hummingbird():
    idn = rs.identify("hummingbird")
    assert idn.mass == pytest.approx(0.5, rel=0.02)  # RotorPy's own parameter
    assert 0.05 < idn.drag_coefficient < 1.0
    assert idn.max_rate > 0 and idn.time_constant >= 0
    veh = bbmpc.Vehicle(idn.mass, idn.drag_coefficient, math.radians(30), 9.81)
    ctrl = bbmpc.Controller(
        veh, transition=bbmpc.RateLimitedTransition(idn.max_rate, idn.time_constant), dt=1 / 200
    )
    m = mv.point_to_point("fwd", (-2, 0, 1.5), (2.5, 0, 1.5))
    rec = rs.fly(ctrl, m, rate=200.0, duration=5.0)
    met = record_arrival_metrics(rec, m.start, m.target.position)
    assert met.arrival_time < 2.5
    assert met.overshoot < 0.4 and met.final_error < 0.05
    with pytest.raises(ValueError, match="unknown RotorPy vehicle"):
        rs.quad_params("blimp")


def test_generic_identification_and_a_windy_flight_with_the_second_order_model():
    """`bbmpc.identify` on an open-loop RotorPy record gives the mass and a second-order
    attitude loop; compensated with it at the default margin, a move into a 1 m/s crosswind
    ends on the target without the old 0.15 m hand margin."""
    idn = bbmpc.identify(rs.identification_record("hummingbird"))
    assert idn.mass == pytest.approx(0.5, rel=0.02)
    assert 5.0 < idn.attitude.natural_frequency < 60.0 and idn.attitude.rms < 0.01
    veh = idn.vehicle(math.radians(30), g=9.81)
    ctrl = bbmpc.Controller(veh, transition=idn.transition(), dt=1 / 250, estimation=True)
    m = mv.get("sideways")
    rec = rs.fly(ctrl, m, rate=250.0, duration=5.0, wind=(0.0, -1.0, 0.0))
    met = record_arrival_metrics(rec, m.start, m.target.position)
    assert met.final_error < 0.05 and met.overshoot < 0.1 and met.arrival_time < 2.0
    e = ctrl.estimates
    assert e is not None and e["disturbance"][1] < -0.2  # the headwind, seen as drag x wind
    with pytest.raises(ValueError, match="wind"):
        rs.fly(ctrl, m, wind=(1.0, 2.0))
