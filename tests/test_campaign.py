"""The Monte Carlo campaign: reproducible draws, a local process pool, replayable failures."""

from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from bbmpc.experiments import campaign


def test_draw_is_reproducible_and_in_range():
    a, b = campaign.draw(7), campaign.draw(7)
    assert a == b and campaign.draw(8) != a
    for seed in range(50):
        s = campaign.draw(seed)
        d = sum((x - y) ** 2 for x, y in zip(s.start[:2], s.target[:2])) ** 0.5
        assert 0.2 <= d <= 15.0
        assert 0.7 <= s.mass_scale <= 1.3 and 0.7 <= s.drag_scale <= 1.3
        assert 0 <= s.latency <= 0.03 and 1.3 <= s.thrust_to_weight <= 2.5
        assert sum(v * v for v in s.initial_velocity) ** 0.5 <= 5.0 + 1e-12


def test_campaign_on_a_process_pool():
    with ProcessPoolExecutor(max_workers=2) as ex:
        res = campaign.run(8, executor=ex, chunksize=2)
    assert res.n == 8 and [f["seed"] for f in res.flights] == list(range(8))
    assert res.crashes == 0
    assert all(f["max_tilt"] <= 0.5236 for f in res.flights)
    assert res.success_rate >= 0.75
    # A flight replays exactly from its seed.
    again = campaign.fly(res.flights[3]["seed"])
    assert again["final_error"] == pytest.approx(res.flights[3]["final_error"])
    with pytest.raises(ValueError, match="n must be"):
        campaign.run(0)


def test_estimation_fixes_a_gust_and_light_plant_failure():
    """Seed 151 (a ≥ 0.9 m/s gust on a plant 20–30 % lighter than the model) fails without
    estimation; with it the flight succeeds. Both report the stop's rest-target overshoot."""
    plain, adaptive = campaign.fly(151, estimation=False), campaign.fly(151)
    assert not plain["success"] and adaptive["success"]
    for f in (plain, adaptive):
        assert 0.0 <= f["rest_overshoot"] < 1.0


@pytest.mark.parametrize("seed", [2544, 5791])
def test_a_hardly_learnt_hover_error_does_not_trim_the_hold(seed):
    """Seeds 2544 and 5791 (a plant ~30 % heavier, velocity noise 0.03-0.05 m/s, gusts): the
    thrust-transient gate lets the vertical filter learn on 6-8 ticks only, and its hover
    error sits at its bound g/2 with σ ~1 m/s². Trimming the hold with it left the vehicle
    0.25-0.38 m above the target; the hold keeps its integral while σ > 0.3 m/s²."""
    f = campaign.fly(seed)
    assert f["success"] and f["final_error"] < 0.05


def test_a_fast_roll_fly_through_on_a_light_plant_flies():
    """Seed 7 (a 2.6 m/s fly-through, a plant 30 % lighter): planning the roll axis' braking at
    the pitch it will brake at once made its plan refuse the fly-through speed as above the
    terminal speed (a controller error, a crash row). Only stops plan that way now."""
    f = campaign.fly(7, estimation=True)
    assert not f["crash"] and f["error"] == "" and f["success"]


def test_the_rest_overshoot_bound_is_below_every_flown_stop():
    """The least possible overshoot from the switch to the rest waypoint is never above what
    the controller flew (the gust it leaves out is at most 1 m/s: 2 cm of slack), and a fast
    switch 0.7 m out cannot stop in time."""
    flights = [campaign.fly(s, estimation=True) for s in range(40)]
    stops = [f for f in flights if f["rest_overshoot"] == f["rest_overshoot"]]
    assert len(stops) >= 30
    for f in stops:
        assert 0.0 <= f["rest_overshoot_bound"] <= f["rest_overshoot"] + 0.02, f
    assert max(f["rest_overshoot_bound"] for f in stops) > 0.2


@pytest.mark.parametrize("executor", ["thread", "dask", "ray"])
def test_every_executor_writes_the_process_pools_csv(tmp_path, executor):
    """`bbmpc campaign --executor X` gives the same CSV as the default process pool (Dask on a
    LocalCluster; Ray on a local Ray where it is installed)."""
    if executor == "dask":
        pytest.importorskip("distributed")
    if executor == "ray":
        pytest.importorskip("ray")
    from bbmpc import cli

    ref, got = tmp_path / "process.csv", tmp_path / f"{executor}.csv"
    base = ["campaign", "-n", "20", "--seed", "140", "--workers", "2", "--json"]
    assert cli.main([*base, "--csv", str(ref)]) == 0
    assert cli.main([*base, "--executor", executor, "--csv", str(got)]) == 0
    assert got.read_text() == ref.read_text()
    assert len(ref.read_text().splitlines()) == 21


def test_chunks_keep_every_worker_busy():
    assert campaign.chunk_size(10000, 2) == campaign.MAX_CHUNK
    assert campaign.chunk_size(200, 2) == 4
    assert campaign.chunk_size(5, 8) == 1
    res = campaign.run(5, chunksize=2, workers=1)
    assert [f["seed"] for f in res.flights] == list(range(5))
    with pytest.raises(ValueError, match="executor"):
        with campaign.make_executor("cluster"):
            pass
    with pytest.raises(ValueError, match="scheduler"):
        with campaign.make_executor("process", scheduler="tcp://localhost:8786"):
            pass


def test_cli_executors_match_the_campaign():
    from bbmpc import cli

    assert cli.EXECUTORS == campaign.EXECUTORS


def _campaign(*args: str) -> list[str]:
    import sys

    return [sys.executable, "-m", "bbmpc.cli", "campaign", "--quiet", "--workers", "2", *args]


def _processes_mentioning(text: str) -> list[int]:
    """PIDs whose command line contains `text` (Linux /proc; forked pool workers share the
    parent's command line)."""
    from pathlib import Path

    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if text in (d / "cmdline").read_bytes().decode(errors="replace"):
                    pids.append(int(d.name))
            except OSError:
                pass
    return pids


def test_killed_campaign_resumes_to_the_uninterrupted_csv(tmp_path):
    """SIGTERM at a (seeded) random moment keeps every finished row; --resume completes the
    file to exactly the uninterrupted run's. Then a line cut off mid-row (as SIGKILL leaves
    it) is dropped and re-flown."""
    import random
    import signal
    import subprocess
    import time

    n = "300"
    full, part = tmp_path / "full.csv", tmp_path / "part.csv"
    subprocess.run(_campaign("-n", n, "--csv", str(full)), check=True, capture_output=True)
    at = random.Random(14).randrange(20, 250)
    proc = subprocess.Popen(_campaign("-n", n, "--csv", str(part)), stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if part.exists() and part.read_text().count("\n") > at:
            proc.send_signal(signal.SIGTERM)
            break
        time.sleep(0.005)
    _, err = proc.communicate(timeout=60)
    print("campaign exit status", proc.returncode)
    if proc.returncode == 130:  # interrupted (it may have finished first on a fast machine)
        assert "resume with: bbmpc campaign" in err and "--resume" in err
        kept = part.read_text().count("\n") - 1
        assert 0 < kept < 300
        assert not _processes_mentioning(str(part)), "a pool worker outlived the campaign"
    subprocess.run(_campaign("-n", n, "--csv", str(part), "--resume"), check=True, capture_output=True)
    assert part.read_text() == full.read_text()
    # A kill mid-write: the last line is cut off, and two rows are gone.
    lines = full.read_text().splitlines(keepends=True)
    part.write_text("".join(lines[:100]) + lines[100][:25])
    subprocess.run(_campaign("-n", n, "--csv", str(part), "--resume"), check=True, capture_output=True)
    assert part.read_text() == full.read_text()


def test_a_crashing_flight_is_a_row_not_a_broken_file(monkeypatch):
    def broken(seed, estimation=True):
        if seed == 3:
            raise RuntimeError("boom")
        return {"seed": seed, "success": True, "crash": False, "error": ""}

    monkeypatch.setattr(campaign, "fly", broken)
    rows = campaign.fly_chunk([2, 3, 4])
    assert [tuple(r) for r in rows] == [campaign.COLUMNS] * 3
    assert rows[1]["error"] == "RuntimeError: boom" and rows[1]["crash"] and not rows[1]["success"]


def test_output_paths_are_checked_before_the_first_flight(tmp_path, capsys):
    from bbmpc import cli

    for path in (tmp_path / "missing" / "x.csv", tmp_path):
        assert cli.main(["campaign", "-n", "5", "--quiet", "--csv", str(path)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("bbmpc: error:") and err.count("\n") == 1
    assert cli.main(["campaign", "-n", "5", "--quiet", "--plot", str(tmp_path / "no" / "x.png")]) == 2
    assert cli.main(["campaign", "-n", "5", "--quiet", "--resume"]) == 2


def test_the_native_stop_bound_equals_the_python_integration():
    # bbmpc_sim::StopBound replaced the Python loop kept in tests/oracle.py: the same bound on
    # campaign flights (latency, gusts, fly-throughs), to rounding.
    from oracle import rest_overshoot_bound_python

    from bbmpc.experiments import campaign as c

    checked = 0
    for seed in range(12):
        spec = c.draw(seed)
        veh = c.default_vehicle()
        sim = c.plant(spec, seed, veh)
        m = c.mv.Maneuver("bound", spec.start, [c.mv.Waypoint(spec.target, 0.0)], duration=4.0)
        ctrl = c.Controller(
            veh, transition=c.RateLimitedTransition(sim.attitude_rate_limit, sim.attitude_time_constant)
        )
        rec = c.Simulator(veh, sim).fly(ctrl, m, initial_velocity=spec.initial_velocity)
        target = np.asarray(spec.target)
        near = np.flatnonzero(np.linalg.norm(rec.position - target, axis=1) < 0.7)
        if near.size == 0:
            continue
        for i0 in (0, int(near[0]), int(near[0]) + 10):
            native = c.rest_overshoot_bound(rec, i0, target, spec, sim, veh)
            python = rest_overshoot_bound_python(rec, i0, target, spec, sim, veh)
            assert native == pytest.approx(python, abs=1e-9), (seed, i0)
            checked += native > 0
    assert checked > 5


def _numpy_row(rec, spec, m):
    """The campaign row's figures as numpy computed them before `_campaign_summary`."""
    from bbmpc.metrics import along_track, settle_time

    target = np.asarray(spec.target)
    offset = rec.position - target
    d = np.sqrt(np.einsum("ij,ij->i", offset, offset))
    last = rec.time >= rec.time[-1] - 1.0
    within = np.flatnonzero(d <= campaign.SUCCESS_RADIUS)
    along, length, _ = along_track(rec.position, spec.start, spec.target)
    rest = np.flatnonzero(rec.waypoint == len(m.waypoints) - 1)
    rest_overshoot, i0 = float("nan"), -1
    if rest.size:
        i0 = int(rest[0])
        approach = target[:2] - rec.position[i0, :2]
        norm = float(np.hypot(*approach))
        if norm > 1e-9:
            past = (rec.position[i0:, :2] - target[:2]) @ (approach / norm)
            rest_overshoot = max(0.0, float(past.max()))
    return (
        float(rec.time[within[0]]) if within.size else float("nan"),
        float(d[last].max()),
        float(d[-1]),
        float(np.abs(rec.command[:, :2]).max()),
        bool(np.isfinite(rec.command).all()),
        max(0.0, float(along.max() - length)),
        i0,
        rest_overshoot,
        settle_time(rec.time, rec.position, spec.target, campaign.SETTLE_RADIUS),
    )


@pytest.mark.parametrize("seed", [1, 7, 151, 1002])
def test_the_native_summary_equals_the_numpy_figures(seed):
    """`campaign.summary` (one native pass) gives the figures the numpy expressions gave:
    the times and the tick exactly, the distances to rounding."""
    import math

    from bbmpc import maneuvers as mv
    from bbmpc._bbmpc import Controller, RateLimitedTransition, _campaign_summary
    from bbmpc.experiments.common import ADAPTIVE
    from bbmpc.presets import default_vehicle
    from bbmpc.sim import Simulator

    spec, veh = campaign.draw(seed), default_vehicle()
    sim = campaign.plant(spec, seed, veh)
    wps = [mv.Waypoint(spec.target, spec.target_speed)] if spec.target_speed > 0 else []
    m = mv.Maneuver("c", spec.start, wps + [mv.Waypoint(spec.target, 0.0)], duration=6.0)
    loop = RateLimitedTransition(sim.attitude_rate_limit, sim.attitude_time_constant)
    ctrl = Controller(veh, transition=loop, **ADAPTIVE)
    rec = Simulator(veh, sim).fly(ctrl, m, initial_velocity=spec.initial_velocity)
    native = campaign.summary(rec, spec, m)
    expected = _numpy_row(rec, spec, m)
    for got, want in zip(native, expected):
        if isinstance(want, float) and math.isnan(want):
            assert math.isnan(got)
        else:
            assert got == pytest.approx(want, rel=1e-12, abs=1e-14)
    assert native[0] == expected[0] and native[6] == expected[6] and native[8] == expected[8]
    with pytest.raises(ValueError, match="C-contiguous"):
        _campaign_summary(
            time=rec.time,
            position=rec.position[::2],
            command=rec.command,
            waypoint=rec.waypoint,
            start=spec.start,
            target=spec.target,
            rest_waypoint=0,
            arrival_radius=0.15,
            settle_radius=0.05,
            window=1.0,
        )
