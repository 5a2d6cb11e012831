"""Metrics on synthetic flights whose answers are known by hand."""

import numpy as np
import pytest

from bbmpc.metrics import arrival_metrics, lap_metrics, overshoot_metrics, settle_components, settle_time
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


def test_settle_time_is_the_last_entry_for_good():
    t = np.arange(7.0)
    p = np.zeros((7, 3))
    p[:, 0] = [2.0, 0.04, 0.0, 0.08, 0.03, 0.0, 0.01]  # in at 1 s, out at 3 s, in for good at 4 s
    assert settle_time(t, p, (0, 0, 0)) == 4.0
    assert settle_time(t, p, (0, 0, 0), radius=0.1) == 1.0
    p[:, 2] = 0.06  # 6 cm high throughout: never within 5 cm in 3-D, always horizontally
    assert np.isnan(settle_time(t, p, (0, 0, 0)))
    assert settle_time(t, p, (0, 0, 0), horizontal=True) == 4.0
    p[-1, 0] = 1.0  # outside at the last sample: never settled
    assert np.isnan(settle_time(t, p, (0, 0, 0), horizontal=True))
    assert settle_time(t, np.zeros((7, 3)), (0, 0, 0)) == 0.0  # within from the start
    with pytest.raises(ValueError, match="expected"):
        settle_time(t, p[:, :2], (0, 0, 0))
    with pytest.raises(ValueError, match="radius"):
        settle_time(t, p, (0, 0, 0), radius=0.0)


def test_arrival_metrics_report_both_settle_times():
    t = np.arange(5.0)
    p, v = line([0.0, 3.0, 4.1, 4.0, 4.0], [0.0] * 5)
    p[:, 2] = [0.0, 0.0, 0.0, 0.07, 0.0]  # a vertical excursion at 3 s
    m = arrival_metrics(t, p, v, (0, 0, 0), (4, 0, 0))
    assert m.settle_time == 4.0 and m.settle_time_horizontal == 3.0


def test_horizontal_overshoot_along_track_and_beyond():
    # A move along +x to (4, 0): passes by 0.3 m with 0.4 m of cross-track error at the worst.
    p = np.array([[0, 0, 1], [3, 0, 1], [4.3, 0.4, 1], [4.1, 0.1, 1], [4, 0, 1.2]], dtype=float)
    o = overshoot_metrics(p, (0, 0, 1), (4, 0, 1))
    assert o.along_track == pytest.approx(0.3)
    assert o.beyond == pytest.approx(0.5)  # hypot(0.3, 0.4)
    short = overshoot_metrics(p[:2], (0, 0, 1), (4, 0, 1))
    assert short.along_track == 0.0 and short.beyond == 0.0
    assert overshoot_metrics(p, (4, 0, 0), (4, 0, 1)).beyond == 0.0  # a purely vertical move


def test_settle_components_split_the_error_along_across_and_vertically():
    # A diagonal move from the origin to (3, 3, 0): along its direction the vehicle is in from
    # 2 s, across it from 3 s, vertically from 4 s; the 3-D settle is the last of them.
    t = np.arange(6.0)
    u = np.array([1.0, 1.0]) / np.sqrt(2.0)
    n = np.array([-u[1], u[0]])
    along = np.array([-2.0, -0.5, 0.04, -0.03, 0.0, 0.0])
    across = np.array([0.0, 0.2, 0.1, 0.04, 0.0, 0.01])
    up = np.array([0.3, 0.2, 0.1, 0.06, 0.02, 0.0])
    p = np.zeros((6, 3))
    p[:, :2] = np.array([3.0, 3.0]) + along[:, None] * u + across[:, None] * n
    p[:, 2] = up
    c = settle_components(t, p, (0, 0, 0), (3, 3, 0))
    assert (c.along, c.cross, c.vertical) == (2.0, 3.0, 4.0)
    assert c.last() == "vertical"
    assert settle_time(t, p, (3, 3, 0)) >= max(c.along, c.cross, c.vertical)
    p[-1, 2] = 0.2  # leaves vertically at the end: never settles, and is what settled last
    c = settle_components(t, p, (0, 0, 0), (3, 3, 0))
    assert np.isnan(c.vertical) and c.last() == "vertical"
    # A purely vertical move: the horizontal error counts as across.
    c = settle_components(t, p, (3, 3, 1), (3, 3, 0))
    assert c.along == 0.0 and c.cross == settle_time(t, p, (3, 3, 0), horizontal=True)
    with pytest.raises(ValueError, match="radius"):
        settle_components(t, p, (0, 0, 0), (3, 3, 0), radius=-1.0)
    with pytest.raises(ValueError, match="expected"):
        settle_components(t, p[:, :2], (0, 0, 0), (3, 3, 0))
