"""Issue 14's reproductions at the Python edge: each bad argument is a BbmpcError (a
ValueError) whose message names the argument, or a correct result — never an accepted
configuration that fails on every tick, a silent truncation, an OverflowError or a crash."""

from __future__ import annotations

import math

import numpy as np
import pytest

import bbmpc

V = bbmpc.Vehicle(0.42, 0.56, 0.5236)


@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda: bbmpc.Controller(V, tolerance=1e308), "tolerance"),
        (lambda: bbmpc.Controller(V, tolerance=math.nan), "tolerance"),
        (lambda: bbmpc.Controller(V, tolerance=-1), "tolerance"),
        (lambda: bbmpc.Controller(V, transition=bbmpc.RateLimitedTransition(6, 1e308)), "time_constant"),
        (lambda: bbmpc.Vehicle(0.42, 0.56, 1e-300), "max_pitch"),
        (lambda: bbmpc.Vehicle(1e308, 1e-308, 0.5), "mass"),
        (lambda: bbmpc.Vehicle(1000.0, 1e-5, 0.5), "drag_coefficient"),  # drag rate 1e-8 1/s
        (lambda: bbmpc.plan_axis(0, 0, 1, 0, V, max_iterations=0), "max_iterations"),
        (lambda: bbmpc.Controller(V, latency=5), "latency"),
        (lambda: bbmpc.Controller(V, dt=10), "dt"),
        (lambda: bbmpc.Controller(V, max_thrust=1e-9), "max_thrust"),
        (lambda: bbmpc.RateLimitedTransition(6, 0.04).losses(math.nan, 1, V), "tilt"),
        (lambda: bbmpc.Controller(V, max_iterations=10**6, tolerance=1e-300), "tolerance"),
        (lambda: bbmpc.Controller(V, max_iterations=10**6), "max_iterations"),
        (lambda: bbmpc.Controller(V, max_iterations=-1), "max_iterations"),
        (lambda: bbmpc.Controller(V, max_iterations=3.0), "max_iterations"),
        (lambda: bbmpc.Vehicle(10**400, 0.56, 0.5), "mass"),
        (lambda: bbmpc.Vehicle(True, 0.56, 0.5), "mass"),
        (lambda: bbmpc.Vehicle(0.42 + 1j, 0.56, 0.5), "mass"),
        (lambda: bbmpc.Vehicle(np.complex128(0.42), 0.56, 0.5), "mass"),
        (lambda: bbmpc.Vehicle("0.42", 0.56, 0.5), "mass"),
        (lambda: bbmpc.Controller(V, estimation=1.0), "estimation"),
        (lambda: bbmpc.Controller(V).update([0, 0, 1j], [0, 0, 0], [1, 0, 0]), "position[2]"),
        (lambda: bbmpc.Controller(V).update(np.zeros(3, complex), [0, 0, 0], [1, 0, 0]), "position[0]"),
        (lambda: bbmpc.Controller(V).update([0, 0], [0, 0, 0], [1, 0, 0]), "position"),
        (lambda: bbmpc.Controller(V).update([0] * 3, [0] * 3, [1, 0, 0], target_speed=True), "target_speed"),
    ],
)
def test_bad_arguments_are_errors_naming_them(make, name):
    with pytest.raises(bbmpc.BbmpcError) as e:
        make()
    assert str(e.value).startswith(name), str(e.value)


def test_extreme_but_valid_inputs_give_finite_results():
    # An ETA of 1e308 s needs (almost) no effort: a finite, tiny tilt, not NaN.
    tilt = bbmpc.min_effort_tilt(1, 0, 1e308, V)
    assert math.isfinite(tilt) and abs(tilt) < 1e-5
    # The losses at a valid tilt are finite.
    assert all(math.isfinite(x) for x in bbmpc.RateLimitedTransition(6, 0.04).losses(0.5, 2.0, V))
    # numpy reals are numbers; numpy ints are counts.
    c = bbmpc.Controller(V, tolerance=np.float64(1e-4), max_iterations=np.int64(32))
    cmd = c.update(np.array([0.0, 0.0, 1.5]), np.zeros(3), (2.0, 0.0, 1.5))
    assert cmd.phase == "accelerate"


def test_a_failed_update_leaves_the_controller_as_it_was():
    c = bbmpc.Controller(V, estimation=True)
    c.update([0, 0, 1.5], [0, 0, 0], [2, 0, 1.5])
    before = (c.phase, c.estimates)
    with pytest.raises(bbmpc.BbmpcError):
        c.update([0, 0, math.nan], [0, 0, 0], [2, 0, 1.5])
    assert (c.phase, c.estimates) == before


def test_bench_update_is_bounded():
    c = bbmpc.Controller(V)
    for repeat in (2**40, 2**62):
        with pytest.raises(bbmpc.BbmpcError, match="repeat"):
            bbmpc._bbmpc._bench_update(c, np.zeros((1, 3)), np.zeros((1, 3)), [1, 0, 0], repeat=repeat)


def _cli(args, capsys):
    from bbmpc import cli

    try:
        rc = cli.main(args)
    except SystemExit as e:  # argparse's usage errors
        rc = e.code
    return rc, capsys.readouterr().err


@pytest.fixture
def files(tmp_path):
    (tmp_path / "flat.toml").write_text("start = [0, 0, 1.5]\nwaypoint = [1, 2, 3]\n")
    (tmp_path / "bool.toml").write_text(
        "start = [0, 0, 1.5]\n[[waypoint]]\nposition = [1, 0, 1.5]\nspeed = true\n"
    )
    (tmp_path / "list.json").write_text("[1, 2]")
    (tmp_path / "null.json").write_text("null")
    big = "9" * 400
    sets = ", ".join(
        f'"{s}": {{"dt": [{big}, 0, 0], "dy": [0, 0, 0], "dv": [0, 0, 0]}}'
        for s in ("forward", "backward", "sideways")
    )
    (tmp_path / "big.json").write_text("{" + sets + "}")
    return tmp_path


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["fly", "{d}/flat.toml"], "waypoint[0]"),
        (["fly", "{d}/bool.toml"], "speed: expected a number, got bool"),
        (["fly", "{d}"], "unknown maneuver"),
        (["fly", "{d}/none.toml"], "not found"),
        (["fly", "forward", "--rate", "0"], "--rate"),
        (["fly", "forward", "--duration", "1e9"], "--duration"),
        (["fly", "forward", "--duration", "1e5"], "--duration"),
        (["fly", "forward", "--save", "{d}/missing/x.npz"], "does not exist"),
        (["fly", "forward", "--plot", "{d}/missing/x.png"], "does not exist"),
        (["calibrate", "--out", "{d}/missing/x.toml"], "does not exist"),
        (["campaign", "-n", "5", "--csv", "{d}"], "is a directory"),
        (["fly", "forward", "--transition", "{d}/list.json"], "expected an object"),
        (["fly", "forward", "--transition", "{d}/null.json"], "expected an object"),
        (["fly", "forward", "--transition", "{d}/big.json"], "too large"),
        (["campaign", "-n", "100000000000"], "-n"),
        (["plan", "nan"], "distance"),
    ],
)
def test_cli_errors_are_one_line_with_status_2(args, says, files, capsys):
    rc, err = _cli([a.format(d=files) for a in args], capsys)
    assert rc == 2, err
    assert err.count("\n") == 1 and "error:" in err and says in err, err
    assert "Traceback" not in err


def test_cli_json_is_valid_json_when_there_is_no_arrival(capsys):
    import json

    from bbmpc import cli

    assert cli.main(["fly", "forward", "--json", "--duration", "0.5"]) == 0
    d = json.loads(capsys.readouterr().out)  # NaN would be invalid JSON
    assert d["arrival_time"] is None
