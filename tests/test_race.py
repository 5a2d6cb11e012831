"""Racing (issue 16): tracks, gate crossings, scoring, the look-ahead from Python, the
periodic minimum-time lap and ``bbmpc race``."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import bbmpc
from bbmpc import race as rc
from bbmpc import tracks
from bbmpc.cli import main
from bbmpc.experiments import race
from bbmpc.pid import PidController, PidGains
from bbmpc.presets import default_vehicle

V = default_vehicle()


def test_built_in_tracks():
    for name in tracks.TRACKS:
        t = tracks.get(name)
        assert len(t.gates) >= 8
        assert np.allclose(np.linalg.norm(t.normals, axis=1), 1.0)
        assert t.length() > 10
        assert t.sequence(3)[0] == t.sequence(3)[-1] == 0 and len(t.sequence(3)) == 3 * len(t.gates) + 1
    z = tracks.get("gates").positions[:, 2]
    assert z.max() - z.min() >= 1.0, "the gate track changes height"
    # The circle's gates are passed counter-clockwise along the tangent.
    c = tracks.get("circle")
    for g, n in zip(c.gates, c.normals):
        p = np.asarray(g.position)
        assert abs(n @ p) < 1e-9 and np.cross(p, n)[2] > 0


def test_user_track_from_toml(tmp_path):
    f = tmp_path / "hairpin.toml"
    f.write_text(
        "radius = 0.7\nstart = [0, 0, 1.5]\n[[gate]]\nposition = [3, 0, 1.5]\n"
        "[[gate]]\nposition = [3, 3, 2.0]\ndirection = [-1, 0, 0]\nradius = 0.4\n"
        "[[gate]]\nposition = [0, 2, 1.5]\n"
    )
    t = tracks.get(str(f))
    assert t.name == "hairpin" and len(t.gates) == 3
    assert t.gates[0].radius == 0.7 and t.gates[1].radius == 0.4
    assert np.allclose(t.normals[1], [-1, 0, 0]) and t.start_position == (0.0, 0.0, 1.5)
    for text, words in [
        ("[[gate]]\nposition = [1, 0, 0]\n", "at least 2 gates"),
        ("[[gate]]\nposition = [1, 0, 0]\n[[gate]]\nplace = [0, 0, 0]\n", "gate[1]: unknown keys"),
        ("[[gate]]\nposition = [1, 0, 0]\n[[gate]]\nposition = [1, 0, true]\n", "gate[1].position[2]"),
        ("[[gate]]\nposition = [1, 0, 0]\n[[gate]]\nposition = [1, 0, 0]\n", "same place"),
        ("[[gate]]\nposition = [1, 0, 0]\nradius = -1\n[[gate]]\nposition = [2, 0, 0]\n", "gate[0].radius"),
        (
            "[[gate]]\nposition = [1, 0, 0]\ndirection = [0, 0, 0]\n[[gate]]\nposition = [2, 0, 0]\n",
            "direction",
        ),
        ("laps = 3\n", "unknown keys"),
        ("[[gate]\n", "invalid TOML"),
    ]:
        f.write_text(text)
        with pytest.raises(ValueError, match=words.replace("[", r"\[").replace("]", r"\]")):
            tracks.load(f)
    with pytest.raises(ValueError, match="unknown track"):
        tracks.get("nürburgring")


def test_a_passing_direction_that_needs_a_loop_warns():
    # The hairpin above passes its gate across the legs: no warning.
    gates = [
        tracks.Gate((3, 0, 1.5), 0.5),
        tracks.Gate((3, 3, 2), 0.5, (-1, 0, 0)),
        tracks.Gate((0, 2, 1.5), 0.5),
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tracks.Track("hairpin", gates)
    # Arriving from x = 12.5 and leaving toward x = 7, a gate at x = 14 passed toward -x is only
    # crossed that way by flying past it and back (every controller missed it, counted right).
    gates = [
        tracks.Gate((12.5, 1.2, 2.8), 0.5),
        tracks.Gate((14, 4, 3), 0.5, (-1, 0, 0)),
        tracks.Gate((7, 5, 2), 0.5),
    ]
    with pytest.warns(UserWarning, match=r"gate\[1\]\.direction .*gate\[0\] is past it"):
        tracks.Track("turn", gates)


def test_a_crossing_counts_inside_the_disc_in_the_passing_direction():
    g = tracks.Gate((0.0, 0.0, 1.0), radius=0.5)
    n = np.array([1.0, 0.0, 0.0])
    assert tracks.crossing(g, n, np.array([-0.1, 0.2, 1.0]), np.array([0.1, 0.2, 1.0])) == pytest.approx(0.2)
    assert tracks.crossing(g, n, np.array([0.1, 0.2, 1.0]), np.array([-0.1, 0.2, 1.0])) is None  # backwards
    assert tracks.crossing(g, n, np.array([-0.1, 0.9, 1.0]), np.array([0.1, 0.9, 1.0])) == pytest.approx(0.9)
    assert tracks.crossing(g, n, np.array([-0.1, 9.0, 1.0]), np.array([0.1, 9.0, 1.0])) is None  # elsewhere


def _circle_path(radius: float, speed: float, duration: float = 20.0, rate: float = 500.0) -> SimpleNamespace:
    t = np.arange(0, duration, 1 / rate)
    a = speed / radius * t
    pos = np.column_stack([radius * np.cos(a), radius * np.sin(a), np.full_like(t, 1.5)])
    return SimpleNamespace(time=t, position=pos)


def test_score_of_a_known_path():
    track = tracks.get("circle")
    # A perfect circle through the gate centres: every gate, laps of 2πr/v.
    res = rc.score(_circle_path(2.5, 4.0), track, 2)  # type: ignore[arg-type]
    assert res.missed_gates == 0 and res.finished
    assert res.lap_times == pytest.approx([2 * math.pi * 2.5 / 4.0] * 2, abs=1e-3)
    # 0.7 m outside every gate: each crossing is a miss, the laps still count.
    wide = rc.score(_circle_path(3.2, 4.0), track, 2)  # type: ignore[arg-type]
    assert wide.missed_gates == 17 and wide.finished
    # Too slow to finish: no lap time.
    slow = rc.score(_circle_path(2.5, 0.5, duration=30.0), track, 2)  # type: ignore[arg-type]
    assert slow.lap_time is None and slow.as_dict(3.5)["ratio_to_min_time"] is None
    # Split times: gate to gate, equal on a circle flown evenly, summing to the lap (a gate
    # missed wide still has its plane's crossing); none for a lap not flown.
    n = len(track.gates)
    legs = res.splits(n, 1)
    assert len(legs) == n and sum(legs) == pytest.approx(res.lap_times[1], abs=1e-9)
    assert legs == pytest.approx([res.lap_times[1] / n] * n, abs=2e-3)
    assert res.splits(n, 2) == [] and slow.splits(n, 0) == [] and res.splits(0) == []
    assert sum(wide.splits(n, 0)) == pytest.approx(wide.lap_times[0], abs=1e-9)
    # Where each leg's last gate was crossed: on the circle through the centres, at them.
    ends = res.crossings(n, 1)
    assert [g.gate for g in ends] == [*range(1, n), 0]
    assert all(g.distance < 0.01 and abs(g.height) < 1e-9 for g in ends)
    assert all(g.distance == pytest.approx(0.7, abs=0.01) for g in wide.crossings(n, 0))
    assert res.crossings(n, 2) == [] and slow.crossings(n, 0) == []


def test_runner_arguments():
    track = tracks.get("circle")
    with pytest.raises(ValueError, match="passing_speed"):
        rc.GateRunner(PidController(V), track)
    for bad in [
        {"speed": -1.0},
        {"speed": "fast"},
        {"inside": 1.5},
        {"switch_distance": 0.0},
        {"next_speed": -2},
    ]:
        with pytest.raises(ValueError):
            rc.GateRunner(bbmpc.Controller(V), track, **bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="laps"):
        rc.GateRunner(bbmpc.Controller(V), track, laps=0)
    # The aim points lie inside the gates, toward the inside of the turn.
    aims = np.array(rc.aim_points(track, 0.5))
    assert np.allclose(np.linalg.norm(aims[:, :2], axis=1), 2.25)


def test_passing_speed_from_python():
    c = bbmpc.Controller(V)
    p, v = [0.0, 0.0, 1.5], [0.0, 0.0, 0.0]
    on = c.passing_speed(p, v, [3, 0, 1.5], [6, 0, 1.5])
    back = c.passing_speed(p, v, [3, 0, 1.5], [0, 0.5, 1.5])
    assert on["feasible"] and back["feasible"] and on["speed"] > back["speed"] + 2.0
    assert on["evaluations"] <= 33 and len(on["passing_velocity"]) == 2
    # Last tick's choice is kept unless another is clearly faster.
    again = c.passing_speed(p, v, [3, 0, 1.5], [0, 0.5, 1.5], previous=back["speed"])
    assert again["speed"] == back["speed"]
    for bad in [dict(radius=0.0), dict(next_speed=-1.0), dict(radius=math.nan)]:
        with pytest.raises(bbmpc.BbmpcError):
            c.passing_speed(p, v, [3, 0, 1.5], [6, 0, 1.5], **bad)
    with pytest.raises(bbmpc.BbmpcError, match="next_gate"):
        c.passing_speed(p, v, [3, 0, 1.5], [math.inf, 0, 1.5])
    with pytest.raises(bbmpc.BbmpcError, match="^gate"):
        c.passing_speed(p, v, [3, 0, math.nan], [6, 0, 1.5])
    with pytest.raises(bbmpc.BbmpcError, match="next_speed"):
        c.passing_speed(p, v, [3, 0, 1.5], [6, 0, 1.5], next_speed=-1.0)


def test_random_tracks_are_seeded_and_checked():
    a, b = tracks.get("random:7"), tracks.random_track(7)
    assert a.name == "random-7" and np.array_equal(a.positions, b.positions)
    assert not np.array_equal(a.positions, tracks.get("random:8").positions)
    assert 6 <= len(a.gates) <= 9 and np.all((a.positions[:, 2] >= 1.0) & (a.positions[:, 2] <= 2.5))
    legs = np.linalg.norm(np.diff(a.positions[:, :2], axis=0), axis=1)
    assert np.all((legs >= 2.0 - 1e-9) & (legs <= 4.0 + 1e-9))
    for bad in ["random:", "random:-1", "random:x1"]:
        with pytest.raises(ValueError, match="random track"):
            tracks.get(bad)
    with pytest.raises(ValueError, match="seed"):
        tracks.random_track(-3)


def test_turn_crossing_from_python():
    # 1 m before a gate at 3 m/s: turning now toward a next gate straight on passes its centre,
    # toward one 3 m aside it passes farther out, and more so the sharper the turn.
    c = bbmpc.Controller(V, transition=bbmpc.RateLimitedTransition(6.0, 0.06))
    p, v, gate, normal = (0.0, 0.0, 1.5), (3.0, 0.0, 0.0), (1.0, 0.0, 1.5), (1.0, 0.0, 0.0)
    straight = c.turn_crossing(p, v, gate, normal, (2.5, 0.0, 1.5), 2.0)
    aside = [c.turn_crossing(p, v, gate, normal, (2.5, side, 1.5), 2.0) for side in (1.0, 3.0)]
    assert straight is not None and straight < 1e-6
    assert aside[0] is not None and aside[1] is not None and 0.01 < aside[0] < aside[1] < 0.5
    # Past the gate's plane (or moving away from it) there is no crossing to predict.
    assert c.turn_crossing((1.2, 0.0, 1.5), v, gate, normal, (2.5, 3.0, 1.5), 2.0) is None
    assert c.turn_crossing(p, (-3.0, 0.0, 0.0), gate, normal, (-2.5, 0.0, 1.5), 2.0) is None
    # Bad input is named; the controller is unchanged by any of it.
    before = c.update(p, v, (5.0, 0.0, 1.5), 0.0, 0.0)
    c.reset()
    for kwargs, name in [
        (dict(normal=(1.0, 1.0, 0.0)), "normal"),
        (dict(next_speed=-1.0), "next_speed"),
        (dict(gate=(math.nan, 0.0, 1.5)), "gate"),
        (dict(next_gate=(2.5, math.inf, 1.5)), "next_gate"),
    ]:
        args = dict(gate=gate, normal=normal, next_gate=(2.5, 3.0, 1.5), next_speed=2.0) | kwargs
        with pytest.raises(bbmpc.BbmpcError, match=name):
            c.turn_crossing(p, v, **args)
    assert c.update(p, v, (5.0, 0.0, 1.5), 0.0, 0.0).pitch == before.pitch


def test_early_turns_that_would_cut_a_gate_are_not_made():
    # The look-ahead's early switch only when its model of the turn still passes the gate
    # (RACING_LINE's turn_share): without the check the slalom's sharp turns were cut (6 gates
    # missed in 3 laps); with it one miss is left (a leg whose critical axis is planned by its
    # error though the other axis gets there later).
    track = tracks.get(str(Path(__file__).parent.parent / "examples" / "tracks" / "slalom-climb.toml"))
    sim = race.own_sim()
    checked = race.fly(sim, "bangbang", track, 3)
    line = race.RACING_LINE
    try:
        race.RACING_LINE = {k: v for k, v in line.items() if k != "turn_share"}
        unchecked = race.fly(sim, "bangbang", track, 3)
    finally:
        race.RACING_LINE = line
    assert checked.finished and unchecked.finished
    assert checked.missed_gates <= 1 < 4 <= unchecked.missed_gates
    for bad in [dict(turn_share=0.0), dict(turn_share=1.5), dict(turn_share=0.8, switch_distance=None)]:
        with pytest.raises(ValueError, match="turn_share"):
            rc.GateRunner(bbmpc.Controller(V), track, **({"switch_distance": 1.0} | bad))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="turn_share"):
        rc.GateRunner(PidController(V, PidGains()), track, speed=2.0, switch_distance=1.0, turn_share=0.8)


def test_min_time_lap_is_periodic_and_through_the_gates():
    pytest.importorskip("casadi")
    from bbmpc import reference

    track = tracks.get("circle")
    lap = reference.min_time_lap(V, track.positions, track.radii, track.normals, intervals=12)
    assert 3.0 < lap.duration < 4.2
    assert np.allclose(lap.position[0], lap.position[-1], atol=1e-6)
    assert np.allclose(lap.velocity[0], lap.velocity[-1], atol=1e-6)
    legs = np.cumsum([0.0, *lap.meta["legs"]])
    for g, t in zip(track.gates, legs[:-1]):
        i = int(np.argmin(np.abs(lap.time - t)))
        assert np.linalg.norm(lap.position[i] - g.position) <= g.radius + 1e-6


def test_min_time_lap_with_the_altitude_held_keeps_each_leg_between_its_gates():
    pytest.importorskip("casadi")
    from bbmpc import reference

    for name in ("circle", "gates"):
        track = tracks.get(name)
        args = (V, track.positions, track.radii, track.normals)
        free = reference.min_time_lap(*args, intervals=12)
        held = reference.min_time_lap(*args, intervals=12, hold_altitude=True)
        # Less freedom: never faster (the solver's tolerance aside).
        assert held.duration >= free.duration - 1e-6
        z = np.asarray(track.positions)[:, 2]
        legs = np.cumsum([0.0, *held.meta["legs"]])
        for j in range(len(z)):
            lo, hi = sorted((z[j], z[(j + 1) % len(z)]))
            on_leg = (held.time >= legs[j] - 1e-9) & (held.time <= legs[j + 1] + 1e-9)
            assert np.all(held.position[on_leg, 2] >= lo - 1e-6)
            assert np.all(held.position[on_leg, 2] <= hi + 1e-6)
    # A flat track: the held lap flies at the track's altitude (the free one dips for speed).
    flat = tracks.get("circle")
    held = reference.min_time_lap(
        V, flat.positions, flat.radii, flat.normals, intervals=12, hold_altitude=True
    )
    assert np.ptp(held.position[:, 2]) < 1e-6
    with pytest.raises(ValueError, match="altitude_band"):
        reference.min_time_lap(V, flat.positions, flat.radii, altitude_band=-1.0)


PID = race.PidTuning(PidGains(kp_pos=3.0, kp_vel=9.0), 1.4, math.nan, 0)


def test_own_race_look_ahead_beats_greedy_and_passes_every_gate():
    res = race.run(tracks.get("circle"), 3, "own", tuning=PID)
    bb, greedy, pid = (res.results[k] for k in ("bangbang", "bangbang-greedy", "pid"))
    assert bb.finished and bb.missed_gates == 0
    assert bb.lap_time is not None and greedy.lap_time is not None
    assert bb.lap_time < 0.93 * greedy.lap_time
    assert pid.finished
    if res.min_lap_time is not None:
        assert bb.lap_time <= 1.25 * res.min_lap_time
    j = res.as_json()
    assert set(j) == {"track", "laps", "controllers"} and j["laps"] == 3 and j["track"] == "circle"
    assert set(j["controllers"]) >= {"bangbang", "bangbang-greedy", "pid"}
    if res.min_lap_time is not None:
        held = j["controllers"]["min-time-held"]
        assert res.min_lap_time <= held["lap_time"] <= bb.lap_time
        assert held["ratio_to_min_time"] >= 1.0 - 1e-6
    for d in j["controllers"].values():
        assert set(d) == {"lap_time", "missed_gates", "ratio_to_min_time"}


def test_tune_pid_refines_around_the_grid_optimum():
    # A smooth bowl with its minimum between grid points: the refinement finds it.
    def fly(g: PidGains, switch: float) -> rc.RaceResult:
        t = 4 + (g.kp_pos - 2.6) ** 2 + 0.1 * (g.kp_vel - 7.3) ** 2 + (switch - 1.1) ** 2
        return rc.RaceResult("pid", 1, [], [t])

    out = race.tune_pid(
        fly, {"kp_pos": (1.0, 2.0, 3.0, 4.0), "kp_vel": (3.0, 6.0, 9.0), "switch_distance": (0.5, 1.0, 1.5)}
    )
    assert abs(out.gains.kp_pos - 2.6) < 0.12 and abs(out.gains.kp_vel - 7.3) < 0.6
    assert abs(out.switch_distance - 1.1) < 0.1 and not out.grid_edges


def test_cli_race_json_and_errors(tmp_path, capsys):
    plot = tmp_path / "race.png"
    args = ["race", "--track", "gates", "--laps", "1", "--pid-gains", "3", "9", "1.4", "--quiet"]
    assert main([*args, "--json", "--plot", str(plot)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["track"] == "gates" and d["laps"] == 1
    assert d["controllers"]["bangbang"]["missed_gates"] == 0
    assert plot.stat().st_size > 10_000
    # --splits: one split per gate of the (only, here) lap for each controller that flew it.
    assert main([*args, "--splits"]) == 0
    text = capsys.readouterr().out
    assert "split times of lap 1" in text and "7 -> 0" in text
    assert main([*args, "--splits", "--json"]) == 0
    bb = json.loads(capsys.readouterr().out)["controllers"]["bangbang"]
    assert len(bb["splits"]) == 8 and all(x > 0 for x in bb["splits"])
    assert [c["gate"] for c in bb["crossings"]] == [*range(1, 8), 0]
    for c in bb["crossings"]:
        assert 0 <= c["distance"] <= 0.5 and abs(c["height"]) <= c["distance"] + 1e-9
    assert main(["race", "--track", str(tmp_path / "none.toml")]) == 2
    assert "cannot read" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main(["race", "--laps", "0"])
    assert e.value.code == 2


@pytest.mark.parametrize("kind", ["bangbang", "bangbang-greedy", "pid"])
def test_native_gate_runner_flies_exactly_as_the_python_one(kind):
    # The own simulator flies a runner around a native controller natively (issue 24); the
    # Python runner (called back every tick) is its reference: the same switches, speeds and
    # path, bit for bit.
    track, sim = tracks.get("figure-eight"), race.own_sim()
    flown = {}
    for native in (True, False):
        r = race.runner(kind, track, 1, sim.bangbang(), sim.pid(PidGains()), None)
        if not native:
            r.native_race = lambda: None  # type: ignore[method-assign]
        rec = sim.fly(r, race._maneuver(track, 1))
        flown[native] = (r.switch_ticks, r.speeds, np.asarray(rec.position), r.finished)
    assert flown[True][0] == flown[False][0] and len(flown[True][0]) == len(track.gates) + 1
    assert flown[True][1] == flown[False][1]
    assert np.array_equal(flown[True][2], flown[False][2])
    assert flown[True][3] and flown[False][3]


def test_native_gate_runner_refuses_a_bad_race():
    track, sim = tracks.get("circle"), race.own_sim()
    r = race.runner("pid", track, 1, sim.bangbang(), sim.pid(PidGains()), None)
    spec, inner = r.native_race()
    spec["sequence"] = [0, 99]
    from bbmpc._bbmpc import _fly

    with pytest.raises(bbmpc.BbmpcError, match="race: sequence: gate index out of range"):
        _fly({}, (0, 0, 1), [(1, 0, 1, 0)], 0.1, inner, 10, 512.0, 0.0, (0, 0, 0), (0.0, 0.0), 1, spec)
