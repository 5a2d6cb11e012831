"""Every maneuver flown by both controllers reaches its target and stays; CLI and figures."""

import json
import math

import pytest

import bbmpc
from bbmpc import maneuvers as mv
from bbmpc.cli import main
from bbmpc.experiments.common import make_controller
from bbmpc.metrics import lap_metrics, record_arrival_metrics
from bbmpc.presets import PAPER_SET, default_vehicle
from bbmpc.sim import SimConfig, Simulator

VEH = default_vehicle()
SIM = SimConfig()


@pytest.mark.parametrize("name", PAPER_SET + ("corners",))
@pytest.mark.parametrize("controller", ["pid", "bangbang", "bangbang-comp"])
def test_reaches_target_and_stays(name, controller):
    m = mv.get(name)
    rec = Simulator(VEH, SIM).fly(make_controller(controller, VEH, SIM), m)
    met = record_arrival_metrics(rec, m.start, m.target.position)
    assert met.settled, met
    assert math.isfinite(met.arrival_time)
    assert abs(rec.command[:, 0]).max() <= VEH.max_pitch + 1e-12


@pytest.mark.parametrize("name", PAPER_SET)
def test_compensated_bang_bang_is_accurate_and_fast(name):
    """Measured behaviour of the compensated controller, kept as regression guards: PID-level
    accuracy (overshoot <= 5 cm, velocity error <= 0.2 m/s; measured <= 1.1 cm and 0.05 m/s) with
    arrival within 4 % of the refined-tuned PID (measured 0.0 % ... 3.4 % later: that PID is at
    its accuracy limit, itself near the minimum time here), while the uncompensated controller
    is earlier than the PID but overshoots."""
    m = mv.get(name)
    res = {}
    for c in ("pid", "bangbang", "bangbang-comp"):
        rec = Simulator(VEH, SIM).fly(make_controller(c, VEH, SIM), m)
        res[c] = record_arrival_metrics(rec, m.start, m.target.position)
    comp, pid, raw = res["bangbang-comp"], res["pid"], res["bangbang"]
    assert comp.overshoot <= 0.02 and comp.velocity_error <= 0.1
    assert comp.arrival_time <= 1.04 * pid.arrival_time
    assert raw.arrival_time < pid.arrival_time and raw.overshoot > 0.3
    # Compensation cuts overshoot and velocity error at least 3x.
    assert comp.overshoot * 3 <= raw.overshoot and comp.velocity_error * 3 <= raw.velocity_error


def test_circle_laps():
    m = mv.circle(laps=2)
    for c in ("pid", "bangbang-comp"):
        rec = Simulator(VEH, SIM).fly(make_controller(c, VEH, SIM), m)
        lm = lap_metrics(rec, [w.position for w in m.waypoints], m.lap_length)
        assert len(lm.lap_times) == 2, c
        assert max(lm.min_distances) < 0.7


def test_user_maneuver_from_toml(tmp_path):
    f = tmp_path / "hop.toml"
    f.write_text(
        'name = "hop"\nstart = [0, 0, 1]\nduration = 4\n[[waypoint]]\nposition = [3, 1, 1]\nspeed = 0\n'
    )
    m = mv.load(f)
    assert m.name == "hop" and m.target.position == (3.0, 1.0, 1.0)
    ctrl = bbmpc.Controller(VEH, transition=bbmpc.RateLimitedTransition(6.0, 0.04))
    rec = Simulator(VEH, SIM).fly(ctrl, m)
    assert record_arrival_metrics(rec, m.start, m.target.position).settled
    bad = tmp_path / "bad.toml"
    bad.write_text("start = [0, 0]\n[[waypoint]]\nposition = [1, 1, 1]\n")
    with pytest.raises(ValueError, match="start"):
        mv.load(bad)


def test_cli_compare_writes_figures(tmp_path, capsys):
    assert main(["compare", "--out", str(tmp_path), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "forward-sideways" in out and "Circle" in out
    pngs = sorted(tmp_path.glob("*.png"))
    assert len(pngs) == 10
    assert all(p.stat().st_size > 5000 for p in pngs)


def test_compare_set_changes_both_bang_bang_controllers_only(capsys):
    """`bbmpc compare --set NAME=VALUE` flies both bang-bang controllers with the change (here
    the vertical planned with the move: forward-up's 1.75 m climb costs the horizontal its
    climbing lift, so it arrives later, as accurately), the PID as before; a bad option is a
    usage error naming it, and the independent simulators refuse it."""

    def table(*extra: str) -> dict:
        assert main(["compare", "--no-plots", "--quiet", "--json", *extra]) == 0
        rows = json.loads(capsys.readouterr().out)["table3"]
        return {(r["maneuver"], r["controller"]): r for r in rows}

    plain, planned = table(), table("--set", "plan_vertical=True")
    assert planned[("forward-up", "pid")] == plain[("forward-up", "pid")]
    up = planned[("forward-up", "bangbang-comp")]
    assert up["arrival_time"] > plain[("forward-up", "bangbang-comp")]["arrival_time"]
    assert up["overshoot"] < 0.05 and up["final_error"] < 0.01
    assert main(["compare", "--no-plots", "--quiet", "--set", "plan_vertically=True"]) == 2
    assert "plan_vertically" in capsys.readouterr().err
    assert main(["compare", "--sim", "rotorpy", "--set", "plan_vertical=True"]) == 2
    assert "own simulator" in capsys.readouterr().err


def test_cli_fly_json_and_errors(tmp_path, capsys):
    assert main(["fly", "sideways", "--controller", "pid", "--json", "--save", str(tmp_path / "r.npz")]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["settled"] and (tmp_path / "r.npz").stat().st_size > 0
    assert main(["fly", "nowhere"]) == 2
    assert "unknown maneuver" in capsys.readouterr().err


def test_cli_transition_none_and_model_differ(capsys):
    import json

    from bbmpc.cli import main

    def fly(*extra: str) -> dict:
        assert main(["fly", "forward", "--json", *extra]) == 0
        return json.loads(capsys.readouterr().out)

    none = fly("--transition", "none")
    model = fly("--transition", "model")
    # Uncompensated braking starts late: it overshoots by decimetres, compensated by millimetres.
    assert none["overshoot"] > 0.2 and model["overshoot"] < 0.02
    # Either bang-bang name takes the spec; bangbang defaults to none, bangbang-comp to model.
    plain = fly("--controller", "bangbang")
    plain_model = fly("--controller", "bangbang", "--transition", "model")
    default = fly()
    for k in ("arrival_time", "overshoot", "velocity_error"):
        assert plain[k] == none[k] and plain_model[k] == model[k] == default[k]
    assert main(["fly", "forward", "--controller", "pid", "--transition", "model"]) == 2
    assert "bang-bang controllers only" in capsys.readouterr().err
