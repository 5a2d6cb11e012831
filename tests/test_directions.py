"""The direction suite: reproducible draws, a small own-simulator suite, its JSON, the CLI's
errors, the settle-time tuning's refinement; RotorPy and Crazyflow smoke runs (skipped
without their extras)."""

import json
import math

try:  # Crazyflow must be imported before anything imports scipy (it sets SCIPY_ARRAY_API)
    import crazyflow  # noqa: F401

    HAVE_CRAZYFLOW = True
except (ImportError, RuntimeError):
    HAVE_CRAZYFLOW = False

import numpy as np
import pytest

from bbmpc import cli
from bbmpc import maneuvers as mv
from bbmpc.experiments import directions as dr
from bbmpc.experiments import offmodel, tuning
from bbmpc.pid import PidGains
from bbmpc.record import FlightRecord


def test_draws_are_reproducible_in_range_and_training_is_disjoint():
    assert dr.draw(5) == dr.draw(5) and dr.draw(6) != dr.draw(5)
    moves = [dr.draw(s) for s in range(200)]
    for m in moves:
        assert 1.0 <= m.distance <= 7.0 and abs(m.climb) <= 0.5 and 0 <= m.direction < 2 * math.pi
        assert math.hypot(m.target[0], m.target[1]) == pytest.approx(m.distance)
    # Directions cover the circle (every 45° sector).
    assert len({int(m.direction // (math.pi / 4)) for m in moves}) == 8
    train = {(m.distance, m.direction) for m in dr.training_moves("own", 50)}
    assert not train & {(m.distance, m.direction) for m in moves}


def test_the_wind_share_is_met_on_any_run_of_seeds():
    for share in (0.25, 0.5, 0.8):
        for start in (0, 137):
            n = sum(dr.windy(s, share) for s in range(start, start + 40))
            assert abs(n - share * 40) <= 2
    s = dr.Setup(wind=1.0, wind_share=0.5)
    winds = [s.wind_of(dr.draw(k)) for k in range(8)]
    speeds = [math.hypot(w[0], w[1]) for w in winds]
    assert sorted(set(np.round(speeds, 12))) == [0.0, 1.0]
    assert dr.Setup().wind_of(dr.draw(0)) == (0.0, 0.0, 0.0)


def test_the_plant_optimum_is_the_bang_bang_plan_on_the_flights_own_plant():
    from bbmpc import Vehicle, plan_axis
    from bbmpc.experiments import offmodel
    from bbmpc.presets import default_vehicle

    move = dr.draw(3)
    e = (move.target[0] - dr.START[0], move.target[1] - dr.START[1])
    # Calm and nominal: the later axis' plan, which is the critical axis' (the old yardstick).
    assert dr.plant_optimum_time(dr.Setup(), move) == pytest.approx(dr.optimum_time(dr.Setup(), move))
    # Off-model: the drawn mass, drag and wind (k·w per axis).
    spec = offmodel.draw(3)
    nominal = default_vehicle()
    veh = Vehicle(
        nominal.mass * spec.mass_scale, nominal.drag_coefficient * spec.drag_scale, nominal.max_pitch
    )
    k = veh.drag_rate
    expected = max(
        plan_axis(0.0, 0.0, e[i], 0.0, veh, axis=a, disturbance=k * spec.wind[i], tolerance=1e-6).eta
        for i, a in enumerate("xy")
    )
    assert dr.plant_optimum_time(dr.Setup(offmodel=True), move) == pytest.approx(expected, rel=1e-9)
    # A tailwind along the whole move shortens it, a headwind lengthens it.
    calm = dr.plant_optimum_time(dr.Setup(), move)
    wind = dr.Setup(wind=1.0)
    along = math.cos(move.wind_direction - move.direction)
    assert (dr.plant_optimum_time(wind, move) - calm) * along < 0


@pytest.fixture(scope="module")
def suite():
    return dr.run(dr.Setup(), n=4)


def test_a_small_own_suite_has_finite_metrics(suite):
    assert len(suite.flights) == 8 and {f["controller"] for f in suite.flights} == set(dr.CONTROLLERS)
    keys = (
        "arrival_time",
        "settle_time",
        "settle_time_horizontal",
        "overshoot_along_track",
        "overshoot_beyond",
        "final_error",
        "arrival_ratio",
        "settle_ratio",
        "arrival_optimum_ratio",
    )
    for f in suite.flights:
        for k in keys:
            assert math.isfinite(f[k]), (f["seed"], f["controller"], k)
        assert f["settle_time_horizontal"] <= f["settle_time"] + 1e-12  # 3-D is the stricter
        assert f["final_error"] < 0.05
    for f in suite.of("pid"):
        assert f["settle_ratio"] == 1.0
    # Nothing beats the instantaneous-attitude optimum of the critical axis by much (arrival
    # counts within 5 cm, and the aim-short margin is 3 cm).
    for f in suite.flights:
        assert 0.9 < f["arrival_optimum_ratio"] < 2.0, (f["seed"], f["controller"])
        assert 0.9 < f["settle_optimum_ratio"] < 3.0, (f["seed"], f["controller"])
    for f in suite.flights:
        parts = [f[f"settle_time_{part}"] for part in dr.PARTS]
        assert max(parts) <= f["settle_time"] + 1e-12  # each part is within the 3-D error
        assert f["settles_last"] in dr.PARTS
    s = suite.summary()
    assert 0.0 <= s["bangbang-adaptive"]["settles_no_later"] <= 1.0
    # Arrival against the PID (issue 23's Crazyflow bar: never later, >= 5 % earlier on
    # average): the share no later and the mean ratio, from the per-flight ratios.
    ratios = [f["arrival_ratio"] for f in suite.of("bangbang-adaptive")]
    assert all(math.isfinite(r) for r in ratios)
    assert s["bangbang-adaptive"]["arrives_no_later"] == pytest.approx(np.mean([r <= 1.0 for r in ratios]))
    assert s["bangbang-adaptive"]["arrival_ratio_mean"] == pytest.approx(np.mean(ratios))
    assert s["bangbang-adaptive"]["arrival_ratio_max"] == pytest.approx(max(ratios))
    assert "arrives_no_later" not in s["pid"] and s["pid"]["arrival_ratio_mean"] == 1.0
    # The flights settling later than the PID are counted once, by the part that settled last.
    bb = s["bangbang-adaptive"]
    late = round((1.0 - bb["settles_no_later"]) * bb["flights"])
    assert sum(bb[f"later_by_{part}"] for part in dr.PARTS) == late
    assert s["pid"]["never_settled"] == 0
    assert suite.pid_gains == dr.PID_GAINS["own-first"]


def test_threads_fly_the_same_flights(suite):
    assert cli.to_json(dr.run(dr.Setup(), n=4, workers=2).flights) == cli.to_json(suite.flights)


def test_json_round_trip(suite, capsys):
    assert cli.main(["directions", "-n", "4", "--json", "--quiet"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got == json.loads(cli.to_json(suite.as_json()))
    assert got["setup"]["sim"] == "own" and got["pid_gains"]["kp_pos"] == dr.PID_GAINS["own-first"].kp_pos
    assert len(got["flights"]) == 8


def test_bounds_are_below_every_arrival_and_summarised(suite, capsys):
    pytest.importorskip("casadi", reason="the [reference] extra (CasADi) is not installed")
    bounded = dr.with_bounds(suite)
    assert [f["seed"] for f in bounded.flights] == [f["seed"] for f in suite.flights]
    for f in bounded.flights:
        # The bound holds (2 ms for the discretisation) and is not trivially low.
        assert 0.5 * f["arrival_time"] < f["arrival_bound"] <= f["arrival_time"] + 2e-3
        assert f["arrival_bound_ratio"] == pytest.approx(f["arrival_time"] / f["arrival_bound"])
    s = bounded.summary()
    for kind in dr.CONTROLLERS:
        ratios = [f["arrival_bound_ratio"] for f in bounded.of(kind)]
        assert s[kind]["arrival_bound_ratio_median"] == pytest.approx(np.median(ratios))
        assert s[kind]["arrival_bound_ratio_min"] == pytest.approx(min(ratios))
    assert "arrival_bound_ratio_median" not in suite.summary()["pid"]  # only when bounded
    assert cli.main(["directions", "-n", "1", "--bound", "--per-flight", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "arrival/bound p50" in out and "bound[s]" in out


def test_other_loops_and_offmodel_plants_fly():
    for setup in (dr.Setup(loop="second", model="exact"), dr.Setup(offmodel=True, model="exact")):
        s = dr.run(setup, n=2)
        assert all(math.isfinite(f["arrival_time"]) for f in s.flights)
    plant = dr.own_plant(dr.Setup(loop="second", offmodel=True), dr.draw(3))
    assert plant.attitude_natural_frequency > 0 and plant.plant_mass is not None


def test_offmodel_factors_draw_only_what_they_name():
    move = dr.draw(3)
    drawn = dr.own_plant(dr.Setup(offmodel=True), move)
    nominal = dr.own_plant(dr.Setup(offmodel=True, offmodel_factors=()), move)
    calm = dr.own_plant(dr.Setup(), move)
    # No factor: the nominal loop, calm and noiseless, on the model's mass and drag.
    for field in ("attitude_time_constant", "attitude_rate_limit", "latency", "wind", "position_noise"):
        assert getattr(nominal, field) == getattr(calm, field), field
    veh = dr.default_vehicle()
    assert nominal.plant_mass == pytest.approx(veh.mass)
    assert nominal.plant_drag == pytest.approx(veh.drag_coefficient)
    # Wind only: the drawn wind, the rest nominal.
    windy = dr.own_plant(dr.Setup(offmodel=True, offmodel_factors=("wind",)), move)
    assert windy.wind == drawn.wind != (0.0, 0.0, 0.0)
    assert windy.plant_mass == nominal.plant_mass and windy.velocity_noise == 0.0
    # Every factor named: the full draw.
    full = dr.own_plant(dr.Setup(offmodel=True, offmodel_factors=tuple(reversed(offmodel.FACTORS))), move)
    assert full == drawn
    # The plant's optimum follows the plant drawn.
    assert dr.plant_optimum_time(dr.Setup(offmodel=True, offmodel_factors=()), move) == pytest.approx(
        dr.optimum_time(dr.Setup(), move), rel=1e-6
    )
    with pytest.raises(ValueError, match="offmodel_factors"):
        dr.Setup(offmodel=True, offmodel_factors=("gusts",)).check()
    with pytest.raises(ValueError, match="give offmodel"):
        dr.Setup(offmodel_factors=("wind",)).check()
    with pytest.raises(ValueError, match="off-model factors"):
        offmodel.only(offmodel.draw(0), ("gusts",))


def test_the_plant_model_is_the_drawn_loop():
    setup = dr.Setup(offmodel=True, model="plant", offmodel_factors=("attitude",))
    plant = dr.own_plant(setup, dr.draw(5))
    law = dr.loop_law(plant)
    assert (law.max_rate, law.time_constant) == (plant.attitude_rate_limit, plant.attitude_time_constant)
    assert law.max_rate != dr.exact_model("first").max_rate
    second = dr.own_plant(dr.Setup(loop="second", offmodel=True, model="plant"), dr.draw(5))
    assert dr.loop_law(second).natural_frequency == second.attitude_natural_frequency
    s = dr.run(setup, n=1)
    assert all(math.isfinite(f["settle_time"]) for f in s.flights)
    with pytest.raises(ValueError, match="give offmodel"):
        dr.Setup(model="plant").check()


def test_cli_offmodel_only_says_what_it_drew(capsys):
    args = ["directions", "-n", "1", "--model", "exact", "--offmodel", "--offmodel-only"]
    assert cli.main([*args, "wind, mass"]) == 0
    assert "off-model plants (only wind, mass drawn)" in capsys.readouterr().out
    assert cli.main([*args, "none", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["setup"]["offmodel_factors"] == []


@pytest.mark.parametrize(
    "args,message",
    [
        (["--offmodel-only", "wind"], "--offmodel"),
        (["--offmodel", "--offmodel-only", "wnd"], "--offmodel-only"),
        (["--offmodel", "--offmodel-only", ","], "--offmodel-only"),
        (["--sim", "crazyflow", "--wind", "1"], "wind"),
        (["--sim", "rotorpy", "--offmodel"], "offmodel"),
        (["--sim", "rotorpy", "--loop", "second"], "loop"),
        (["--offmodel", "--wind", "1"], "wind"),
        (["--pid-gains", "3", "9", "6", "4", "--tune-pid"], "--pid-gains"),
        (["--sim", "rotorpy", "--model", "exact"], "model"),
        (["--sim", "rotorpy", "--thrust-lag", "0.05"], "thrust_lag"),
        (["--thrust-lag", "-0.01"], "thrust_lag"),
        (["--thrust-lag", "nan"], "thrust_lag"),
    ],
)
def test_cli_errors_name_the_argument(args, message, capsys):
    assert cli.main(["directions", "-n", "1", *args]) == 2
    err = capsys.readouterr().err
    assert "error" in err and message in err


@pytest.mark.parametrize(
    "args", [["--wind-share", "1.5"], ["-n", "0"], ["--loop", "third"], ["--wind", "-1"]]
)
def test_bad_values_are_usage_errors(args):
    with pytest.raises(SystemExit) as e:
        cli.main(["directions", *args])
    assert e.value.code == 2


def test_set_changes_the_bang_bang_configuration_only(suite, capsys):
    # Holding half the braking authority in reserve stops short and later; the PID is untouched.
    reserved = dr.run(dr.Setup(changes=(("brake_reserve", 0.5),)), n=4)
    for kind, slower in (("bangbang-adaptive", True), ("pid", False)):
        for a, b in zip(suite.of(kind), reserved.of(kind)):
            assert (b["arrival_time"] > a["arrival_time"]) if slower else (cli.to_json(b) == cli.to_json(a))
    assert cli.main(["directions", "-n", "4", "--json", "--quiet", "--set", "brake_reserve=0.5"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["setup"]["changes"] == [["brake_reserve", 0.5]]
    assert got["flights"] == json.loads(cli.to_json(reserved.flights))
    # A tuple option, and the unchanged preset for the rest.
    cfg = dr.Setup(changes=(("altitude_gains", (10.0, 6.0)),)).adaptive()
    assert cfg["altitude_gains"] == (10.0, 6.0) and cfg["brake_reserve"] == 0.03


@pytest.mark.parametrize(
    "setting,message",
    [
        ("brake_reserve", "expected NAME=VALUE"),
        ("=1", "expected NAME=VALUE"),
        ("brake_reserve=fast", "is not a number"),
        ("warp_drive=1", "not a Controller option"),
        ("brake_reserve=0.9", "brake_reserve"),
        ("altitude_gains=(1,)", "altitude_gains"),
    ],
)
def test_set_errors_name_the_setting(setting, message, capsys):
    assert cli.main(["directions", "-n", "1", "--set", setting]) == 2
    err = capsys.readouterr().err
    assert "error" in err and message in err


def test_record_saves_both_flights_of_one_move(suite, tmp_path, capsys):
    path = tmp_path / "move3.npz"
    rows = dr.record(dr.Setup(), 3, str(path))
    got = {r["controller"]: r for r in rows}
    for kind in dr.CONTROLLERS:
        want = next(f for f in suite.of(kind) if f["seed"] == 3)
        assert cli.to_json(got[kind]) == cli.to_json(want)
    bb, pid = FlightRecord.load(path), FlightRecord.load(tmp_path / "move3-pid.npz")
    assert bb.time.size == pid.time.size > 0
    assert set(np.unique(bb.phase)) == {0, 1, 2} and set(np.unique(pid.phase)) == {-1}
    assert cli.main(["directions", "--record", "3", str(tmp_path / "m.csv"), "--quiet"]) == 0
    assert "m-pid.csv" in capsys.readouterr().out
    assert (tmp_path / "m.csv").exists() and (tmp_path / "m-pid.csv").exists()
    for args, message in (
        (["x", str(tmp_path / "m.csv")], "SEED"),
        (["3", str(tmp_path / "m.txt")], ".csv or .npz"),
        (["3", str(tmp_path / "no" / "m.csv")], "does not exist"),
    ):
        assert cli.main(["directions", "--record", *args]) == 2
        assert message in capsys.readouterr().err


def test_a_thrust_lag_reaches_every_plant_and_the_stops_still_hold():
    move = dr.draw(3)
    for setup in (dr.Setup(thrust_lag=0.08), dr.Setup(offmodel=True, thrust_lag=0.08)):
        assert dr.own_plant(setup, move).thrust_time_constant == 0.08
    assert dr.own_plant(dr.Setup(), move).thrust_time_constant == 0.0
    lagged = dr.run(dr.Setup(thrust_lag=0.08), n=4)
    calm = dr.run(dr.Setup(), n=4)
    keys = ("arrival_time", "settle_time", "overshoot_beyond", "final_error")
    pairs = list(zip(lagged.of("bangbang-adaptive"), calm.of("bangbang-adaptive")))
    assert all(a["seed"] == b["seed"] for a, b in pairs)
    assert all(any(a[k] != b[k] for k in keys) for a, b in pairs)  # the lag is flown
    for a, _ in pairs:
        # Rotors that lag by 80 ms: the nominal plant's stops still stop within 5 cm.
        assert a["overshoot_beyond"] < 0.05 and a["final_error"] < 0.05


def test_api_errors_are_value_errors():
    with pytest.raises(ValueError, match="sim"):
        dr.run(dr.Setup(sim="gazebo"), n=1)
    with pytest.raises(ValueError, match="n must be"):
        dr.run(dr.Setup(), n=0, gains=PidGains())
    with pytest.raises(ValueError, match="wind_share"):
        dr.Setup(wind=1.0, wind_share=-0.1).check()
    with pytest.raises(ValueError, match="controller"):
        dr.fly_record(dr.Setup(), "mpc", dr.draw(0))


class _Rec:
    def __init__(self, settle: float) -> None:
        self.time = np.linspace(0.0, 8.0, 801)
        self.position = np.where(self.time[:, None] < settle, 1.0, 0.0) * np.array([1.0, 0.0, 0.0])


def test_the_settle_tuning_refines_to_an_interior_optimum():
    """A made-up settle time with its minimum at kp_pos 2.7, kp_vel 8.3 (inside the coarse grid,
    between its points): the refinement finds it to its last spacing, not on an edge."""

    def fly(g, m):
        return _Rec(1.0 + (g.kp_pos - 2.7) ** 2 + 0.01 * (g.kp_vel - 8.3) ** 2)

    moves = [mv.Maneuver("made-up", (1.0, 0.0, 0.0), [mv.Waypoint((0.0, 0.0, 0.0))])]
    opt, points = tuning.tune_settle(moves, fly)
    assert abs(opt.gains.kp_pos - 2.7) <= 0.125 and abs(opt.gains.kp_vel - 8.3) <= 1.0
    assert tuning.on_edge(opt, points) == []
    assert opt.accepted and opt.unsettled == 0
    with pytest.raises(ValueError, match="settles every move"):
        tuning.tune_settle(moves, lambda g, m: _Rec(99.0))


def test_a_bounded_altitude_tuning_stops_at_its_grid():
    """Faster the stiffer: the bounded search ends at the coarse grid's largest kp_z and says so."""

    def fly(g, m):
        return _Rec(1.0 + 10.0 / g.kp_z + 0.01 * (g.kd_z - 5.0) ** 2)

    moves = [mv.Maneuver("made-up", (1.0, 0.0, 0.0), [mv.Waypoint((0.0, 0.0, 0.0))])]
    opt, points = tuning.tune_settle(
        moves, fly, tuning.ALTITUDE_GRID, PidGains(), ("kp_z", "kd_z"), bounded=True
    )
    assert opt.gains.kp_z == 32.0 and abs(opt.gains.kd_z - 5.0) <= 0.5
    assert max(p.gains.kp_z for p in points) == 32.0
    assert tuning.on_edge(opt, points, ("kp_z", "kd_z")) == ["kp_z"]


def test_rotorpy_suite_in_half_wind():
    pytest.importorskip("rotorpy", reason="the [rotorpy] extra is not installed")
    s = dr.run(dr.Setup("rotorpy", wind=1.0, wind_share=0.5), n=2, gains=dr.pid_gains(dr.Setup("rotorpy")))
    assert len(s.flights) == 4
    assert sorted({f["wind"] for f in s.flights}) == [0.0, 1.0]  # seed 0 windy, seed 1 calm
    for f in s.flights:
        assert math.isfinite(f["arrival_time"]) and f["final_error"] < 0.1


@pytest.mark.skipif(not HAVE_CRAZYFLOW, reason="the [crazyflow] extra is not installed (or scipy came first)")
@pytest.mark.filterwarnings("ignore::UserWarning", "ignore::DeprecationWarning")
def test_crazyflow_suite():
    s = dr.run(dr.Setup("crazyflow"), n=2, gains=dr.pid_gains(dr.Setup("crazyflow")))
    for f in s.flights:
        assert math.isfinite(f["arrival_time"]) and f["final_error"] < 0.1


def test_planning_the_vertical_with_the_move_stops_climbing_diagonals_within_5_cm():
    """`plan_vertical=True` (the altitude change's acceleration budgeted, the plans at the
    lift left after it): the coupled loop's climbing and descending diagonals of the suite's
    first moves stop within 5 cm and settle there."""
    planned = dr.run(dr.Setup(loop="coupled", changes=(("plan_vertical", True),)), n=6)
    flights = planned.of("bangbang-adaptive")
    assert any(abs(f["climb"]) > 0.3 for f in flights)
    for f in flights:
        assert f["overshoot_beyond"] <= 0.05 and f["final_error"] < 0.05, f
        assert math.isfinite(f["settle_time"])


def test_a_lagging_non_critical_axis_stops_on_its_own_plan():
    """The second-order loop's diagonals whose non-critical axis has less speed for about the
    same distance (it cannot make the critical ETA): it flies its own time-optimal stop and
    re-optimises its braking through the loop's lag. Move 0 (2.2 m at 46°) overshot 0.094 m,
    move 8 (2.1 m at 48°) 0.096 m before."""
    s = dr.run(dr.Setup(loop="second"), n=9)
    flights = {f["seed"]: f for f in s.of("bangbang-adaptive")}
    for seed in (0, 8):
        f = flights[seed]
        assert f["overshoot_beyond"] <= 0.03 and f["final_error"] < 0.02, f
        assert f["settle_time"] < 1.4, f


@pytest.mark.skipif(not HAVE_CRAZYFLOW, reason="the [crazyflow] extra is not installed (or scipy came first)")
@pytest.mark.filterwarnings("ignore::UserWarning", "ignore::DeprecationWarning")
def test_crazyflows_diagonals_stop_within_5_cm():
    """Crazyflow's moves 0 (2.2 m at 46°, +0.43 m: x, non-critical, could not make y's ETA)
    and 18 (6.1 m at 222°: the critical braking fell behind at 28°) went 0.198 / 0.054 m past
    their targets before the non-critical axis' own stop and the saturated braking's full
    tilt."""
    for seed in (0, 18):
        f = dr.fly(dr.Setup("crazyflow"), "bangbang-adaptive", seed)
        assert f["overshoot_beyond"] <= 0.05 and f["final_error"] < 0.02, f
