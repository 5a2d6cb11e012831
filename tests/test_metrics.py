"""Metrics on synthetic flights whose answers are known by hand."""

import numpy as np
import pytest

from bbmpc.metrics import arrival_metrics, lap_metrics
from bbmpc.record import FlightRecord


def line(s, v):
    n = len(s)
    p = np.zeros((n, 3))
    p[:, 0] = s
    vel = np.zeros((n, 3))
    vel[:, 0] = v
    return p, vel


def test_overshoot_and_crossing_speed():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    p, v = line([0.0, 2.0, 4.2, 4.0, 4.0], [0.0, 3.0, 1.0, -0.2, 0.0])
    m = arrival_metrics(t, p, v, (0, 0, 0), (4, 0, 0))
    assert m.arrival_time == 2.0
    assert m.overshoot == pytest.approx(0.2)
    assert m.velocity_error == pytest.approx(1.0)  # speed at the first sample past the target
    assert m.final_error == 0.0 and m.settled


def test_stopping_short_uses_closest_approach():
    t = np.arange(5.0)
    p, v = line([0.0, 3.0, 3.97, 3.9, 3.5], [0.0, 2.0, 0.1, -0.1, -0.4])
    m = arrival_metrics(t, p, v, (0, 0, 0), (4, 0, 0))
    assert m.arrival_time == 2.0  # within the 5 cm tolerance
    assert m.overshoot == 0.0
    assert m.velocity_error == pytest.approx(0.1)
    assert not m.settled  # drifted 0.5 m away


def test_fly_through_speed_error_and_shapes():
    t = np.arange(3.0)
    p, v = line([0.0, 1.0, 2.0], [1.0, 1.0, 1.0])
    assert arrival_metrics(t, p, v, (0, 0, 0), (1, 0, 0), target_speed=1.0).velocity_error == 0.0
    with pytest.raises(ValueError, match="expected"):
        arrival_metrics(t, p[:, :2], v, (0, 0, 0), (1, 0, 0))
    with pytest.raises(ValueError, match="coincide"):
        arrival_metrics(t, p, v, (0, 0, 0), (0, 0, 0))


def test_laps():
    wps = [(1, 0, 0), (0, 1, 0), (1, 0, 0), (0, 1, 0)]
    t = np.arange(8.0)
    wp = np.array([0, 0, 1, 1, 2, 2, 3, 3])
    pos = np.array(
        [[0.5, 0, 0], [0.9, 0, 0], [0.2, 0.7, 0], [0, 0.95, 0], [1, 0, 0], [1, 0, 0], [0, 1, 0], [0, 1, 0]],
        dtype=float,
    )
    z = np.zeros(8)
    rec = FlightRecord(
        t, pos, np.zeros((8, 3)), np.zeros((8, 3)), np.zeros((8, 3)), z, z.astype(int), np.zeros((8, 3)), wp
    )
    lm = lap_metrics(rec, wps, 2)
    assert lm.lap_times == [4.0, 2.0]
    assert lm.min_distances[0] == pytest.approx(0.1)
    assert lm.min_distances[1] == pytest.approx(0.05)
