"""Where a campaign flight's time goes: the native flight of `bbmpc campaign`'s drawn flights
with the native PID (the simulator's own cost: plant at its substeps, noise, latency, gust,
record), the compensated and the adaptive bang-bang controller, and the whole flight as the
campaign flies it (its row: the native summary, the stop bound and the Python around them), on
one core.

    python benches/campaign_cost.py [--flights N] [--repeats R] [--physics-dt H] [--json]

`--physics-dt` [s] flies the same flights with another physics step (the campaign's is
1/2048 s, four per 512 Hz tick): what a cheaper plant step could save, not a campaign setting.

Issue 24's campaign goal, 10,000 adaptive flights in ≤ 15 s on 2 cores, leaves 3 ms a flight
for all of it. Each figure is the best of `repeats` passes over the same `flights` seeds.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from collections.abc import Callable
from typing import Any

from bbmpc import Controller, RateLimitedTransition
from bbmpc import maneuvers as mv
from bbmpc.experiments import campaign
from bbmpc.experiments.common import ADAPTIVE
from bbmpc.pid import PidController
from bbmpc.presets import default_vehicle
from bbmpc.sim import SimConfig, Simulator


def setups(seeds: range) -> list[tuple[campaign.FlightSpec, SimConfig, mv.Maneuver]]:
    """The drawn flights as `campaign.fly` sets them up."""
    veh = default_vehicle()
    out = []
    for seed in seeds:
        spec = campaign.draw(seed)
        sim = campaign.plant(spec, seed, veh)
        dist = math.dist(spec.start, spec.target)
        wps = [mv.Waypoint(spec.target, spec.target_speed)] if spec.target_speed > 0 else []
        m = mv.Maneuver(
            "campaign", spec.start, wps + [mv.Waypoint(spec.target, 0.0)], duration=8.0 + dist / 2.5
        )
        out.append((spec, sim, m))
    return out


def native_flights(flights: list[Any], make: Callable[[SimConfig], Any], repeats: int) -> float:
    """Best total time [s] of flying `flights` natively with controllers from `make`."""
    veh = default_vehicle()
    best = math.inf
    for _ in range(repeats):
        total = 0.0
        for spec, sim, m in flights:
            ctrl = make(sim)
            t0 = time.perf_counter()
            try:
                Simulator(veh, sim).fly(ctrl, m, initial_velocity=spec.initial_velocity)
            except ValueError:
                pass  # a failed flight costs what it flew
            total += time.perf_counter() - t0
        best = min(best, total)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--flights", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--physics-dt", type=float, default=None)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    seeds = range(1000, 1000 + a.flights)
    flights = setups(seeds)
    if a.physics_dt is not None:
        flights = [(spec, dataclasses.replace(sim, physics_dt=a.physics_dt), m) for spec, sim, m in flights]
    veh = default_vehicle()
    ticks = sum(int(round(m.duration * s.control_rate)) for _, s, m in flights)

    def transition(s: SimConfig) -> RateLimitedTransition:
        return RateLimitedTransition(s.attitude_rate_limit, s.attitude_time_constant)

    rows = {
        "simulator with the native PID": native_flights(flights, lambda s: PidController(veh), a.repeats),
        "compensated bang-bang": native_flights(
            flights, lambda s: Controller(veh, transition=transition(s)), a.repeats
        ),
        "adaptive bang-bang (the campaign's)": native_flights(
            flights, lambda s: Controller(veh, transition=transition(s), **ADAPTIVE), a.repeats
        ),
    }
    if a.physics_dt is None:
        best = math.inf
        for _ in range(a.repeats):
            t0 = time.perf_counter()
            campaign.fly_chunk(list(seeds))
            best = min(best, time.perf_counter() - t0)
        rows["the campaign's whole flight (campaign.fly_chunk)"] = best
    per_flight = {k: v / a.flights * 1e3 for k, v in rows.items()}
    if a.json:
        out = {"flights": a.flights, "ticks_per_flight": ticks / a.flights, "ms_per_flight": per_flight}
        print(json.dumps(out))
        return
    n = ticks / a.flights
    step = f", physics step {a.physics_dt:g} s" if a.physics_dt is not None else ""
    print(f"{a.flights} campaign flights, {n:.0f} ticks a flight{step}, one core (best of {a.repeats})")
    for name, ms in per_flight.items():
        print(f"{name:50s} {ms:6.2f} ms a flight  {ms / n * 1e6:5.0f} ns a tick")
    print("issue 24's goal: 3 ms a flight for all of it (10,000 flights in 15 s on 2 cores)")


if __name__ == "__main__":
    main()
