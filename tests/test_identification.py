"""`bbmpc.identify` recovers a simulated plant's parameters from an open-loop record."""

import math

import numpy as np
import pytest

import bbmpc
from bbmpc import maneuvers as mv
from bbmpc.record import FlightRecord
from bbmpc.sim import SimConfig, Simulator

VEH = bbmpc.Vehicle(0.42, 0.56, math.radians(30))


class Steps:
    """Open loop: pitch steps ±0.4, ±0.3 rad with thrust that holds a 0.5 kg vehicle up."""

    def __init__(self, mass: float = 0.5) -> None:
        self.mass = mass

    def reset(self) -> None:
        self.i = -1

    def update(self, p, v, t, ts=0.0, yaw=0.0):
        self.i += 1
        pitch = [0.0, 0.4, -0.4, 0.3, -0.3, 0.0][min(int(self.i / 512 / 0.6), 5)]
        thrust = self.mass * 9.80665 / math.cos(pitch)
        return type("C", (), {"pitch": pitch, "roll": 0.0, "thrust": thrust})()


def record(cfg: SimConfig) -> FlightRecord:
    m = mv.Maneuver("id", (0, 0, 5), [mv.Waypoint((1, 0, 5))], duration=3.5)
    return Simulator(VEH, cfg).fly(Steps(), m, yaw=0.3)


def test_second_order_plant_is_recovered():
    cfg = SimConfig(attitude_natural_frequency=12.5, attitude_damping=0.65, plant_mass=0.5, plant_drag=0.6)
    idn = bbmpc.identify(record(cfg))
    assert idn.mass == pytest.approx(0.5, rel=0.01)
    assert idn.drag_rate == pytest.approx(0.6 / 0.5, rel=0.02)
    assert idn.drag_coefficient == pytest.approx(0.6, rel=0.03)
    a = idn.attitude
    assert a.natural_frequency == pytest.approx(12.5, rel=0.02)
    assert a.damping == pytest.approx(0.65, rel=0.02)
    assert a.static_gain == pytest.approx(1.0, abs=0.01) and a.delay < 0.005
    assert a.max_rate == 0.0  # never reached in this flight: reported as unidentified
    tr = idn.transition()
    assert isinstance(tr, bbmpc.SecondOrderTransition) and tr.natural_frequency == a.natural_frequency


def test_first_order_plant_is_identified_as_first_order():
    idn = bbmpc.identify(record(SimConfig(plant_mass=0.5, plant_drag=0.6)))
    assert idn.mass == pytest.approx(0.5, rel=0.01)
    assert idn.drag_rate == pytest.approx(1.2, rel=0.02)
    # A 40 ms lag with a 6 rad/s limit: the first-order law fits it better than any
    # second-order one, and the compensation models it as what it is.
    assert idn.attitude.rms < 0.002
    tr = idn.transition()
    assert isinstance(tr, bbmpc.RateLimitedTransition) and not tr.coupled
    assert tr.time_constant == pytest.approx(0.04, rel=0.03)
    assert tr.max_rate == pytest.approx(6.0, rel=0.03)


def test_bad_records_are_rejected():
    rec = record(SimConfig())
    short = FlightRecord(**{c: getattr(rec, c)[:10] for c in FlightRecord.COLUMNS})
    with pytest.raises(ValueError, match="too short"):
        bbmpc.identify(short)
    nan = FlightRecord(**{c: getattr(rec, c).copy() for c in FlightRecord.COLUMNS})
    nan.velocity[5, 0] = np.nan
    with pytest.raises(ValueError, match="velocity"):
        bbmpc.identify(nan)


def test_second_order_compensation_in_a_second_order_plant():
    """Compensating with the identified loop flies the forward move in a second-order plant
    as accurately as the first-order model does in its own."""
    cfg = SimConfig(attitude_natural_frequency=12.5, attitude_damping=0.65, attitude_rate_limit=8.0)
    tr = bbmpc.SecondOrderTransition(12.5, 0.65, 8.0)
    assert tr.losses(VEH.max_pitch, 3.0, VEH)[0] > 0.2
    m = mv.get("forward")
    from bbmpc.metrics import record_arrival_metrics

    on = record_arrival_metrics(
        Simulator(VEH, cfg).fly(bbmpc.Controller(VEH, transition=tr), m), m.start, m.target.position
    )
    off = record_arrival_metrics(
        Simulator(VEH, cfg).fly(bbmpc.Controller(VEH), m), m.start, m.target.position
    )
    assert on.overshoot < 0.02 and on.velocity_error < 0.1
    assert off.overshoot > 0.2
    with pytest.raises(bbmpc.BbmpcError, match="damping"):
        bbmpc.SecondOrderTransition(12.5, 0.0)


def test_cli_identify(tmp_path, capsys):
    from bbmpc.cli import main

    path = tmp_path / "steps.npz"
    record(SimConfig(attitude_natural_frequency=12.5, attitude_damping=0.65)).save(path)
    assert main(["identify", str(path)]) == 0
    out = capsys.readouterr().out
    assert "natural frequency 12.50 rad/s" in out and "SecondOrderTransition(" in out
    assert main(["identify", str(tmp_path / "missing.npz")]) != 0


@pytest.mark.parametrize("coupled", [False, True])
def test_the_native_attitude_laws_equal_the_python_loops(coupled):
    """`simulate_tilt`, `simulate_first_order` and `simulate_attitude` run natively
    (`bbmpc_sim::tilt_response`); the Python loops they replaced (`tests/oracle.py`) agree on a
    record of random steps, diagonal flips included, with an irregular time base."""
    from oracle import simulate_attitude_python, simulate_first_order_python, simulate_tilt_python

    from bbmpc.identification import simulate_attitude, simulate_first_order, simulate_tilt

    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(0.0015, 0.0025, 3000))
    command = np.repeat(rng.uniform(-0.5, 0.5, (30, 2)), 100, axis=0)
    start = np.array([0.05, -0.02])
    for args in [(14.0, 0.7, 6.0, 0.012, 0.95), (30.0, 1.2, 0.0, 0.0, 1.0)]:
        native = simulate_tilt(t, command, start, *args, coupled=coupled)
        python = simulate_tilt_python(t, command, start, *args, coupled=coupled)
        np.testing.assert_allclose(native, python, atol=1e-12)
        np.testing.assert_allclose(
            simulate_attitude(t, command[:, 0], 0.05, *args),
            simulate_attitude_python(t, command[:, 0], 0.05, *args),
            atol=1e-12,
        )
    for args in [(0.04, 6.0, 0.95), (0.01, 40.0, 1.1)]:
        np.testing.assert_allclose(
            simulate_first_order(t, command, start, *args, coupled=coupled),
            simulate_first_order_python(t, command, start, *args, coupled=coupled),
            atol=1e-12,
        )
    with pytest.raises(ValueError, match=r"command must be \(N, 2\)"):
        simulate_first_order(t, command[:-1], start, 0.04, 6.0)
