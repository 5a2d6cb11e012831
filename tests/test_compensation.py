"""Transition compensation: measuring, fitting, online learning, the sweep."""

import math

import numpy as np
import pytest

import bbmpc
from bbmpc import maneuvers as mv
from bbmpc.calibration import TransitionSample, fit_regression, measure_transitions
from bbmpc.experiments.compensation import fly_modes, forced_braking, model_coefficients, sweep
from bbmpc.metrics import record_arrival_metrics
from bbmpc.presets import default_vehicle
from bbmpc.sim import SimConfig, Simulator

VEH = default_vehicle()
SIM = SimConfig()


def test_fit_recovers_known_coefficients():
    rng = np.random.default_rng(0)
    truth = {"dt": [0.29, -0.03, -0.012], "dy": [0.18, 0.11, 0.156], "dv": [-0.13, 0.59, -0.094]}
    samples = []
    for name in ("forward", "backward", "sideways"):
        for _ in range(40):
            v, th = rng.uniform(0.5, 5.0), rng.uniform(0.8, 1.3)
            vals = {q: c[0] + c[1] * th + c[2] * v + rng.normal(0, 1e-4) for q, c in truth.items()}
            samples.append(TransitionSample(name, v, th, vals["dt"], vals["dy"], vals["dv"]))
    coeffs, quality = fit_regression(samples)
    for name in coeffs:
        for row, q in zip(coeffs[name], ("dt", "dy", "dv")):
            np.testing.assert_allclose(row, truth[q], atol=2e-3)
        assert min(quality[name].r2.values()) > 0.99
    with pytest.raises(ValueError, match="at least 2"):
        fit_regression(samples[:1])


def test_measured_transition_matches_model():
    m = mv.point_to_point("hop", (0, 0, 1.5), (4.5, 0, 1.5), duration=3.0)
    ctrl = bbmpc.Controller(VEH, transition=forced_braking(0.4), arrival_margin=0.0)
    rec = Simulator(VEH, SIM).fly(ctrl, m)
    (s,) = measure_transitions(rec)
    assert s.set == "forward" and s.d_theta == pytest.approx(2 * VEH.max_pitch)
    dt, dx, dv = bbmpc.RateLimitedTransition(6.0, 0.04).losses(VEH.max_pitch, s.v_i, VEH)
    # Same attitude law: a 6 rad/s ramp until the error is r·tau, then e^(-t/tau) down to 5 %.
    step, r, tau = 2 * VEH.max_pitch, 6.0, 0.04
    settle = (step - r * tau) / r + tau * math.log(r * tau / (0.05 * step))
    assert s.dt == pytest.approx(settle, abs=2 / 512)
    assert dt > s.dt  # the model's transition runs 5 time constants, past the 5 % point
    # Continue the measured state at full braking to the model's end: the speeds agree.
    a = VEH.g * math.tan(VEH.max_pitch) + VEH.drag_rate * (s.v_i + s.dv)
    assert s.dv - a * (dt - s.dt) == pytest.approx(dv, abs=0.15)


def test_compensation_off_is_uncompensated():
    m = mv.get("forward")
    off = bbmpc.RateLimitedTransition(0.0, 0.0)
    a = Simulator(VEH, SIM).fly(bbmpc.Controller(VEH), m)
    b = Simulator(VEH, SIM).fly(bbmpc.Controller(VEH, transition=off), m)
    np.testing.assert_array_equal(a.command, b.command)


def test_online_learns_and_then_compensates():
    ctrl = bbmpc.Controller(VEH, transition=bbmpc.OnlineTransition(0.335))
    m = mv.get("forward")
    first = record_arrival_metrics(Simulator(VEH, SIM).fly(ctrl, m), m.start, m.target.position)
    assert first.overshoot > 0.3  # starts uncompensated
    learnt = ctrl.transition_losses()["x+"]
    dt, dx, dv = bbmpc.RateLimitedTransition(6.0, 0.04).losses(VEH.max_pitch, 3.6, VEH)
    assert learnt["dx"][0] + learnt["dx"][1] * 3.6 == pytest.approx(dx, abs=0.05)
    second = record_arrival_metrics(Simulator(VEH, SIM).fly(ctrl, m), m.start, m.target.position)
    assert second.overshoot < 0.01 and second.velocity_error < 0.05
    with pytest.raises(ValueError, match="forgetting"):
        bbmpc.OnlineTransition(0.3, forgetting=0.0)


def test_modes_table_and_sweep():
    rows = fly_modes(
        VEH, SIM, {"model": bbmpc.RateLimitedTransition(6.0, 0.04), "none": None}, names=["sideways"]
    )
    assert [r.controller for r in rows] == ["model", "none"]
    assert rows[0].overshoot * 3 < rows[1].overshoot
    out = sweep(VEH, SIM, [0.0, 1.0, 2.0])
    assert out[0]["velocity_error"] > 3 * out[1]["velocity_error"]
    assert out[2]["stop_short"] > 0.2  # over-compensation stops before the target
    rows = model_coefficients(bbmpc.RateLimitedTransition(6.0, 0.04), VEH)
    assert rows[0][0] == pytest.approx(
        bbmpc.RateLimitedTransition(6.0, 0.04).losses(VEH.max_pitch, 0.0, VEH)[0]
    )


def test_cli_calibrate_round_trip(tmp_path, capsys):
    from bbmpc.cli import main

    out = tmp_path / "t.toml"
    assert main(["calibrate", "--out", str(out), "--tilts-deg", "30"]) == 0
    assert "R2=" in capsys.readouterr().out
    tr = bbmpc.RegressionTransition.from_file(out)
    m = mv.get("forward")
    rec = Simulator(VEH, SIM).fly(bbmpc.Controller(VEH, transition=tr), m)
    assert record_arrival_metrics(rec, m.start, m.target.position).overshoot < 0.02


def test_latency_compensation():
    m = mv.get("forward")
    sim = SimConfig(latency=0.03)
    tr = bbmpc.RateLimitedTransition(6.0, 0.04)
    blind = record_arrival_metrics(
        Simulator(VEH, sim).fly(bbmpc.Controller(VEH, transition=tr), m), m.start, m.target.position
    )
    aware = record_arrival_metrics(
        Simulator(VEH, sim).fly(bbmpc.Controller(VEH, transition=tr, latency=0.03), m),
        m.start,
        m.target.position,
    )
    assert blind.overshoot > 0.1  # 30 ms of delay undoes the compensation ...
    assert aware.overshoot < 0.01 and aware.velocity_error < 0.05  # ... unless it is predicted across
    with pytest.raises(ValueError, match="latency"):
        bbmpc.Controller(VEH, latency=-0.01)


def test_estimation_holds_the_target_in_wind():
    """A 1.5 m/s wind: without estimation the controller stops a metre off; with it the target
    is held, the estimate is drag x wind, and the estimates read back from Python."""
    m = mv.get("sideways")
    cfg = SimConfig(wind=(0.0, 1.5, 0.0), position_noise=0.02, velocity_noise=0.02, seed=1)
    tr = bbmpc.RateLimitedTransition(6.0, 0.04)
    plain = bbmpc.Controller(VEH, transition=tr)
    assert plain.estimates is None
    off = record_arrival_metrics(Simulator(VEH, cfg).fly(plain, m, duration=8.0), m.start, m.target.position)
    assert off.final_error > 0.5
    ctrl = bbmpc.Controller(VEH, transition=tr, estimation=True)
    on = record_arrival_metrics(Simulator(VEH, cfg).fly(ctrl, m, duration=8.0), m.start, m.target.position)
    assert on.final_error < 0.03 and on.overshoot < 0.1
    e = ctrl.estimates
    assert e["disturbance"][1] == pytest.approx(VEH.drag_rate * 1.5, abs=0.1)
    assert abs(e["disturbance"][0]) < 0.1 and e["drag_rate"] == pytest.approx(VEH.drag_rate, rel=0.2)
    assert e["hover_thrust"] == pytest.approx(VEH.mass * VEH.g, rel=0.05) and e["updates"] > 1000
    with pytest.raises(bbmpc.BbmpcError, match="velocity_noise"):
        bbmpc.Controller(VEH, estimation=True, velocity_noise=0.0)


def test_offmodel_suite_smoke(capsys):
    """Three off-model flights: the adaptive controller ends within 5 cm in each; the CLI prints
    its table."""
    from bbmpc.cli import main
    from bbmpc.experiments import offmodel
    from bbmpc.pid import PidGains

    s = offmodel.run(3, pid_gains=PidGains(kp_pos=3.5, kp_vel=13.75))
    assert len(s.flights) == 9
    assert all(f["final_error"] < 0.05 for f in s.of("bangbang-adaptive"))
    assert s.summary()["pid"]["no_later_than_pid"] == 1.0
    assert offmodel.draw(7) == offmodel.draw(7)
    assert main(["offmodel", "-n", "2", "--pid-gains", "3.5", "13.75", "--quiet"]) == 0
    assert "bangbang-adaptive" in capsys.readouterr().out


def test_overspeed_brake_stops_a_fast_crossing():
    """The uncompensated controller crosses the forward target at ~2 m/s; with
    `overspeed_brake` it keeps braking at full tilt instead of handing over to the low-gain
    hold (measured overshoot 0.449 → 0.346 m); at 0 (default) the paper's hand-over is kept."""
    m = mv.get("forward")
    plain = record_arrival_metrics(
        Simulator(VEH, SIM).fly(bbmpc.Controller(VEH), m), m.start, m.target.position
    )
    braked = record_arrival_metrics(
        Simulator(VEH, SIM).fly(bbmpc.Controller(VEH, overspeed_brake=0.3), m), m.start, m.target.position
    )
    assert plain.overshoot > 0.4
    assert braked.overshoot < 0.85 * plain.overshoot and braked.final_error < 0.05
    assert bbmpc.default_config()["overspeed_brake"] == 0.0
    with pytest.raises(bbmpc.BbmpcError, match="overspeed_brake"):
        bbmpc.Controller(VEH, overspeed_brake=-1.0)
