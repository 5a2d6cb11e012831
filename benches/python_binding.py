"""What one control tick costs from Python, beside the core's own update, in one run.

    python benches/python_binding.py [--json] [--ticks N]

Replays the states of a simulated forward-sideways flight (accelerate, brake and hold ticks)
through ``Controller.update`` with the arguments a user passes: numpy rows, tuples, lists,
with and without the measured attitude; and through the core alone
(``bbmpc._bbmpc._bench_update``: the same controller and states, timed natively per update).
Two clocks: the mean per tick over whole passes (no clock read per call: on some virtual
machines one costs ~0.2 µs, more than a binding should), and the median per call (each timed,
the clock's cost included, as a Python user's profiler sees it; the core's likewise). The goal
of issue 24: numpy inputs ≤ 1.5 µs median and ≤ 3× the core in the same run, tuples no slower.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

import bbmpc
from bbmpc import maneuvers as mv
from bbmpc._bbmpc import _bench_update
from bbmpc.presets import default_vehicle
from bbmpc.sim import SimConfig, Simulator

TARGET = (4.0, 3.0, 1.5)


def flight_states(veh: bbmpc.Vehicle, ticks: int) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities (N, 3) of a forward-sideways flight, cycled to `ticks`."""
    m = mv.Maneuver("bench", (0.0, 0.0, 1.5), [mv.Waypoint(TARGET)], duration=3.0)
    rec = Simulator(veh, SimConfig()).fly(bbmpc.Controller(veh), m)
    idx = np.arange(ticks) % len(rec.time)
    return np.ascontiguousarray(rec.position[idx]), np.ascontiguousarray(rec.velocity[idx])


def per_tick_ns(
    make: Callable[[], Callable[..., Any]], args: Sequence[tuple[Any, ...]], repeat: int
) -> np.ndarray:
    """Nanoseconds of each call, the best of `repeat` passes per tick (a fresh controller each:
    one kept across passes would stay in its hold phase, and its ticks would be the cheap ones)."""
    best = np.full(len(args), np.inf)
    clock = time.perf_counter_ns
    for _ in range(repeat):
        update = make()
        t = np.empty(len(args))
        for i, a in enumerate(args):
            t0 = clock()
            update(*a)
            t[i] = clock() - t0
        best = np.minimum(best, t)
    return best


def per_pass_ns(
    make: Callable[[], Callable[..., Any]], args: Sequence[tuple[Any, ...]], repeat: int
) -> float:
    """Mean nanoseconds per call over a whole pass, the best of `repeat` (a fresh controller each)."""
    best = np.inf
    for _ in range(repeat):
        update = make()
        t0 = time.perf_counter_ns()
        for a in args:
            update(*a)
        best = min(best, (time.perf_counter_ns() - t0) / len(args))
    return float(best)


CORE = "core update (Rust, timed natively)"


def run(ticks: int = 1536, repeat: int = 5) -> dict[str, dict[str, float]]:
    veh = default_vehicle()
    pos, vel = flight_states(veh, ticks)
    target = np.array(TARGET)
    cases: dict[str, list[tuple[Any, ...]]] = {
        "numpy rows": [(p, v, target) for p, v in zip(pos, vel)],
        "tuples": [(tuple(p.tolist()), tuple(v.tolist()), TARGET) for p, v in zip(pos, vel)],
        "lists": [(p.tolist(), v.tolist(), list(TARGET)) for p, v in zip(pos, vel)],
        "numpy rows + attitude": [(p, v, target, 0.0, 0.0, (0.0, 0.0)) for p, v in zip(pos, vel)],
    }
    mean: dict[str, float] = {}
    calls: dict[str, np.ndarray] = {}
    mean[CORE] = float(
        _bench_update(bbmpc.Controller(veh), pos, vel, TARGET, repeat=repeat, per_pass=True).min()
    )
    calls[CORE] = _bench_update(bbmpc.Controller(veh), pos, vel, TARGET, repeat=repeat).min(axis=0)
    for name, args in cases.items():
        key = f"update from Python, {name}"
        mean[key] = per_pass_ns(lambda: bbmpc.Controller(veh).update, args, repeat)
        calls[key] = per_tick_ns(lambda: bbmpc.Controller(veh).update, args, repeat)
    empty = "empty Python call (the loop's own cost)"
    mean[empty] = per_pass_ns(lambda: lambda *a: None, cases["numpy rows"], repeat)
    calls[empty] = per_tick_ns(lambda: lambda *a: None, cases["numpy rows"], repeat)
    ref_mean, ref_median = mean[CORE], float(np.median(calls[CORE]))
    return {
        name: {
            "mean_us": mean[name] / 1e3,
            "mean_ratio_to_core": mean[name] / ref_mean,
            "median_us": float(np.median(calls[name])) / 1e3,
            "median_ratio_to_core": float(np.median(calls[name])) / ref_median,
        }
        for name in mean
    }


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--ticks", type=int, default=1536, help="ticks per pass (default 1536: 3 s at 512 Hz)")
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args(argv)
    res = run(a.ticks, a.repeat)
    if a.json:
        print(json.dumps(res, indent=2))
        return
    print(f"{'per tick':44s} {'mean/pass':>10s} {'× core':>7s} {'median/call':>12s} {'× core':>7s}")
    for name, r in res.items():
        print(
            f"{name:44s} {r['mean_us']:7.2f} µs {r['mean_ratio_to_core']:7.2f}"
            f" {r['median_us']:9.2f} µs {r['median_ratio_to_core']:7.2f}"
        )


if __name__ == "__main__":
    main()
