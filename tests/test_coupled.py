"""The tilt as one rotation: the own simulator's coupled attitude loop, its identification
from a record with a diagonal flip, and moves in random directions flown on it."""

import math

import numpy as np
import pytest

import bbmpc
from bbmpc import maneuvers as mv
from bbmpc.presets import default_vehicle
from bbmpc.record import FlightRecord
from bbmpc.sim import SimConfig, Simulator

VEH = default_vehicle()
TILT = 0.45


class DiagonalSteps:
    """Open loop: a pitch flip, then a flip of both axes at once; thrust holds altitude."""

    SEQ = [(0.0, 0.0), (TILT, 0.0), (-TILT, 0.0), (TILT, 0.8 * TILT), (-TILT, -0.8 * TILT), (0.0, 0.0)]

    def reset(self) -> None:
        self.i = -1

    def update(self, p, v, t, ts=0.0, yaw=0.0):
        self.i += 1
        pitch, roll = self.SEQ[min(int(self.i / 512 / 0.5), len(self.SEQ) - 1)]
        az = 6.0 * (t[2] - p[2]) - 4.0 * v[2]
        thrust = VEH.mass * (9.80665 + az) / (math.cos(pitch) * math.cos(roll))
        return type("C", (), {"pitch": pitch, "roll": roll, "thrust": thrust})()


def record(coupled: bool) -> FlightRecord:
    cfg = SimConfig(
        attitude_natural_frequency=25.0,
        attitude_damping=0.9,
        attitude_rate_limit=5.0,
        attitude_coupled=coupled,
    )
    m = mv.Maneuver("id", (0, 0, 5), [mv.Waypoint((0, 0, 5))], duration=3.0)
    return Simulator(VEH, cfg).fly(DiagonalSteps(), m)


def test_coupled_loop_flips_both_axes_together():
    rec = record(True)
    t, pitch, roll = rec.time, rec.attitude[:, 1], rec.attitude[:, 0]
    # The diagonal flip starts at 2.0 s: (0.45, 0.36) -> (-0.45, -0.36). One rotation, a
    # great circle through the vertical: the thrust direction's n_y/n_x = tanφ/sinθ stays
    # put, and the two angles arrive together.
    w = (t > 2.0) & (t < 2.5)
    moving = w & (np.abs(pitch + TILT) > 0.02) & (np.abs(pitch) > 0.05)
    plane = np.tan(roll[moving]) / np.sin(pitch[moving])
    assert np.allclose(plane, math.tan(0.8 * TILT) / math.sin(TILT), rtol=0.01)
    per_axis = record(False)

    # Per axis the roll (smaller step) finishes first; coupled it waits for the pitch.
    def done(angle, target):
        # Within 2 % of its flip (2·|target|) of the end.
        return float(t[w][np.argmax(np.abs(angle[w] - target) < 0.04 * abs(target))])

    assert done(per_axis.attitude[:, 0], -0.8 * TILT) < done(per_axis.attitude[:, 1], -TILT) - 0.02
    assert done(roll, -0.8 * TILT) == pytest.approx(done(pitch, -TILT), abs=0.01)


def test_identify_tells_a_coupled_loop_from_a_per_axis_one():
    idn = bbmpc.identify(record(True))
    coupled = idn.attitude
    # Stated tolerances: ωn and ζ within 3 %, the rate limit within 3 %, no delay.
    assert coupled.coupled
    assert coupled.natural_frequency == pytest.approx(25.0, rel=0.03)
    assert coupled.damping == pytest.approx(0.9, rel=0.03)
    assert coupled.max_rate == pytest.approx(5.0, rel=0.03)
    assert coupled.delay < 0.003
    assert coupled.coupling_rms is not None and coupled.coupling_rms[1] < 0.5 * coupled.coupling_rms[0]
    per_axis = bbmpc.identify(record(False)).attitude
    assert not per_axis.coupled
    assert per_axis.max_rate == pytest.approx(5.0, rel=0.01)
    tr = idn.transition()
    assert tr.coupled and "coupled=True" in repr(tr)


def random_moves(n: int, seed: int) -> list[mv.Maneuver]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        d, a, dz = rng.uniform(1, 7), rng.uniform(0, 2 * math.pi), rng.uniform(-0.5, 0.5)
        target = (d * math.cos(a), d * math.sin(a), 1.5 + dz)
        out.append(mv.Maneuver(f"r{i}", (0.0, 0.0, 1.5), [mv.Waypoint(target)], duration=6.0))
    return out


@pytest.mark.parametrize("second_order", [False, True])
def test_random_directions_on_a_coupled_loop_stop_within_5_cm(second_order):
    if second_order:
        cfg = SimConfig(attitude_natural_frequency=25.0, attitude_damping=0.9, attitude_coupled=True)
        tr = bbmpc.SecondOrderTransition(25.0, 0.9, 6.0, coupled=True)
    else:
        cfg = SimConfig(attitude_coupled=True)
        tr = bbmpc.RateLimitedTransition(6.0, 0.04, coupled=True)
    for m in random_moves(8, 23):
        rec = Simulator(VEH, cfg).fly(bbmpc.Controller(VEH, transition=tr), m)
        target = np.array(m.target.position)
        err = np.linalg.norm(rec.position[:, :2] - target[:2], axis=1)
        u = (target[:2] - np.array(m.start[:2])) / np.linalg.norm(target[:2] - np.array(m.start[:2]))
        beyond = float(np.max((rec.position[:, :2] - np.array(m.start[:2])) @ u)) - float(
            np.linalg.norm(target[:2] - np.array(m.start[:2]))
        )
        assert beyond < 0.05, (m.target.position, beyond)
        assert err[-1] < 0.05, (m.target.position, err[-1])


def test_coupled_arguments_are_checked():
    with pytest.raises(ValueError, match="attitude_coupled"):
        SimConfig(attitude_coupled=1).validate()  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="True or False"):
        bbmpc.RateLimitedTransition(6.0, 0.04, coupled=1)  # type: ignore[arg-type]
    assert not bbmpc.RateLimitedTransition(6.0).coupled
