"""The PID tuning: a coarse grid, then a refinement that is never left at its grid's edge."""

import pytest

from bbmpc.experiments import tuning


def fake_sweep(grid, names, fly):
    """Synthetic landscape: faster with higher gains, accuracy lost above kp 3.6 or kv 14."""
    out = []
    for kp, kv in grid:
        mean = 5.0 - 0.5 * kp - 0.05 * kv
        over = 0.01 if kp <= 3.6 and kv <= 14.0 else 0.2
        out.append(tuning.GridPoint(kp, kv, mean, over, 0.05))
    return out


def test_refinement_leaves_the_coarse_grid_and_its_own_edges(monkeypatch):
    monkeypatch.setattr(tuning, "sweep", fake_sweep)
    opt, points = tuning.tune(("forward",), fly=None)
    coarse = tuning.best(points[: len(tuning.COARSE_GRID)])
    assert (coarse.kp_pos, coarse.kp_vel) == (3.0, 14.0)  # the coarse optimum
    # Refined: up to the accuracy limits (3.6, 14) within the final grid spacing.
    assert opt.accepted and opt.mean_arrival < coarse.mean_arrival
    assert 3.5 <= opt.kp_pos <= 3.6 and 13.0 <= opt.kp_vel <= 14.0
    assert len(points) > len(tuning.COARSE_GRID)


def test_no_accepted_point_is_an_error(monkeypatch):
    monkeypatch.setattr(
        tuning, "sweep", lambda grid, names, fly: [tuning.GridPoint(kp, kv, 1.0, 1.0, 1.0) for kp, kv in grid]
    )
    with pytest.raises(ValueError, match="no gain pair"):
        tuning.tune(("forward",), fly=None)
