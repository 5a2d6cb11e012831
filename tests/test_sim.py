"""The simulator against closed forms, and flight records."""

import math

import numpy as np
import pytest

import bbmpc
from bbmpc import maneuvers as mv
from bbmpc.sim import FlightRecord, SimConfig, Simulator

VEH = bbmpc.Vehicle(0.42, 0.56, math.radians(30))
INSTANT = SimConfig(attitude_time_constant=0.0, attitude_rate_limit=0.0)


class Fixed:
    """Constant pitch and roll with altitude-holding thrust (pitch first, then roll)."""

    def __init__(self, pitch=0.0, roll=0.0, thrust=None):
        self.pitch, self.roll = pitch, roll
        self.thrust = thrust

    def reset(self):
        pass

    def update(self, position, velocity, target, target_speed=0.0, yaw=0.0):
        t = (
            self.thrust
            if self.thrust is not None
            else VEH.mass * VEH.g / (math.cos(self.pitch) * math.cos(self.roll))
        )
        return type("C", (), {"pitch": self.pitch, "roll": self.roll, "thrust": t})()


def hop(duration=2.0):
    return mv.Maneuver("hop", (0, 0, 1), [mv.Waypoint((1, 0, 1))], duration=duration)


def test_hover_holds_still():
    rec = Simulator(VEH).fly(Fixed(), hop())
    np.testing.assert_allclose(rec.position, np.tile([0, 0, 1], (len(rec.time), 1)), atol=1e-12)


def test_zero_lag_reproduces_core_prediction():
    rec = Simulator(VEH, INSTANT).fly(Fixed(pitch=0.4, roll=-0.2), hop(1.5))
    t = rec.time
    px, vx = bbmpc.predict(0.0, 0.0, 0.4, t, VEH)
    py, vy = bbmpc.predict(0.0, 0.0, -0.2, t, VEH, pitch=0.4)
    np.testing.assert_allclose(rec.position[:, 0], px, atol=1e-9)
    np.testing.assert_allclose(rec.velocity[:, 0], vx, atol=1e-9)
    np.testing.assert_allclose(rec.position[:, 1], py, atol=1e-9)
    np.testing.assert_allclose(rec.position[:, 2], 1.0, atol=1e-9)


def test_wind_drags_the_vehicle_to_its_speed():
    m = mv.Maneuver("coast", (0, 0, 1), [mv.Waypoint((1, 0, 1))], duration=1.0)
    # Level and at rest in a 2 m/s wind: drag pulls the vehicle toward the wind speed.
    rec = Simulator(VEH, SimConfig(wind=(2.0, 0.0, 0.0))).fly(Fixed(), m)
    assert rec.meta["sim"]["wind"] == (2.0, 0.0, 0.0)
    k = VEH.drag_rate
    np.testing.assert_allclose(rec.velocity[:, 0], 2.0 * (1 - np.exp(-k * rec.time)), atol=1e-9)
    np.testing.assert_allclose(rec.velocity[:, 1:], 0.0, atol=1e-12)
    calm = Simulator(VEH, SimConfig()).fly(Fixed(), m)
    np.testing.assert_allclose(calm.velocity, 0.0, atol=1e-12)


def test_attitude_loop_obeys_rate_limit():
    cfg = SimConfig(attitude_time_constant=0.0, attitude_rate_limit=6.0)
    rec = Simulator(VEH, cfg).fly(Fixed(pitch=0.5), hop(0.3))
    pitch = rec.attitude[:, 1]
    rate = np.diff(pitch) / np.diff(rec.time)
    assert rate.max() <= 6.0 + 1e-9
    i = np.argmax(pitch >= 0.5 - 1e-12)
    assert rec.time[i] == pytest.approx(0.5 / 6.0, abs=2 / 512)
    lag = Simulator(VEH, SimConfig(attitude_time_constant=0.04, attitude_rate_limit=0.0)).fly(
        Fixed(pitch=0.5), hop(0.3)
    )
    j = np.searchsorted(lag.time, 0.04)
    assert lag.attitude[j, 1] == pytest.approx(0.5 * (1 - math.exp(-lag.time[j] / 0.04)), rel=1e-9)


def test_thrust_lags_its_command():
    # Level, with the thrust stepped to 1.5 weights: the thrust's surplus is A = 0.5·g of
    # vertical acceleration, reached as A·(1 − e^(−t/τ)) with a first-order lag τ, against the
    # drag k·v_z. Closed form of v' + k·v = A·(1 − e^(−t/τ)), v(0) = 0:
    # v = A/k·(1 − e^(−kt)) − A/(k − 1/τ)·(e^(−t/τ) − e^(−kt)); at once, A/k·(1 − e^(−kt)).
    tau, a, k = 0.08, 0.5 * VEH.g, VEH.drag_rate
    step = Fixed(thrust=1.5 * VEH.mass * VEH.g)
    rec = Simulator(VEH, SimConfig(thrust_time_constant=tau)).fly(step, hop(0.3))
    t, vz = rec.time, rec.velocity[:, 2]
    lagged = a / k * -np.expm1(-k * t) - a / (k - 1 / tau) * (np.exp(-t / tau) - np.exp(-k * t))
    # The plant steps the lag at 2048 Hz and flies each step's mid-step thrust.
    np.testing.assert_allclose(vz, lagged, atol=1e-4)
    at_once = Simulator(VEH, SimConfig()).fly(step, hop(0.3))
    np.testing.assert_allclose(at_once.velocity[:, 2], a / k * -np.expm1(-k * at_once.time), atol=1e-9)
    assert vz[-1] < at_once.velocity[-1, 2] - 0.2
    # Hover commands hover with or without the lag (the rotors start at hover).
    hover = Simulator(VEH, SimConfig(thrust_time_constant=tau)).fly(Fixed(), hop())
    np.testing.assert_allclose(hover.position[:, 2], 1.0, atol=1e-12)
    with pytest.raises(ValueError, match="thrust_time_constant"):
        Simulator(VEH, SimConfig(thrust_time_constant=-0.01))


def test_record_round_trips(tmp_path):
    rec = Simulator(VEH).fly(bbmpc.Controller(VEH), hop(0.5))
    for suffix in (".npz", ".csv"):
        path = tmp_path / f"r{suffix}"
        rec.save(path)
        back = FlightRecord.load(path)
        np.testing.assert_allclose(back.position, rec.position)
        np.testing.assert_array_equal(back.phase, rec.phase)
    with pytest.raises(ValueError, match="format"):
        rec.save(tmp_path / "r.txt")


def test_bad_config_is_rejected():
    with pytest.raises(ValueError, match="physics_dt"):
        Simulator(VEH, SimConfig(physics_dt=1 / 3000))
    with pytest.raises(ValueError, match="latency"):
        Simulator(VEH, SimConfig(latency=-1))
    with pytest.raises(ValueError, match="wind"):
        Simulator(VEH, SimConfig(wind=(float("inf"), 0.0, 0.0)))
    with pytest.raises(ValueError, match="wind"):
        Simulator(VEH, SimConfig(wind=(1.0, 2.0)))  # type: ignore[arg-type]


def test_noise_is_seeded():
    cfg = SimConfig(position_noise=0.01, velocity_noise=0.05, seed=3)
    a = Simulator(VEH, cfg).fly(bbmpc.Controller(VEH), hop(0.5))
    b = Simulator(VEH, cfg).fly(bbmpc.Controller(VEH), hop(0.5))
    np.testing.assert_array_equal(a.position, b.position)
