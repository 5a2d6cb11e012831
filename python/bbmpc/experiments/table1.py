"""The paper's Table 1: the compensated bang-bang controller and the PID against
minimum-snap and CasADi minimum-time references, on the straight and the corners."""

from __future__ import annotations

from typing import Any

from .. import maneuvers as mv
from .. import reference as ref
from .._bbmpc import Vehicle
from ..metrics import arrival_metrics, record_arrival_metrics
from ..sim import SimConfig, Simulator
from .common import make_controller

ROWS = ("bangbang-comp", "pid", "min-snap", "min-time (simplified)", "min-time (full)")


def table1_data(vehicle: Vehicle, sim: SimConfig, intervals: int = 60) -> dict[str, Any]:
    """Per maneuver: flight times of every row (first arrival within 5 cm along track), the
    references' durations and solve times, the flown records and the reference trajectories."""
    out: dict[str, Any] = {}
    for name in ("straight", "corners"):
        m = mv.get(name)
        wps = [w.position for w in m.waypoints]
        row: dict[str, Any] = {}
        recs = {}
        for c in ("bangbang-comp", "pid"):
            rec = Simulator(vehicle, sim).fly(make_controller(c, vehicle, sim), m)
            recs[c] = rec
            row[c] = record_arrival_metrics(rec, m.start, m.target.position).arrival_time
        radius = m.threshold if len(wps) > 1 else 0.0
        snap = ref.min_snap(vehicle, m.start, wps, thrust_to_weight=sim.thrust_to_weight)
        simp = ref.min_time(
            vehicle, m.start, wps, model="simplified", intervals=intervals, pass_radius=radius
        )
        full = ref.min_time(
            vehicle,
            m.start,
            wps,
            model="full",
            intervals=intervals,
            pass_radius=radius,
            thrust_to_weight=sim.thrust_to_weight,
            attitude_rate=sim.attitude_rate_limit,
        )
        # Same arrival definition for every entry: first time within 5 cm along track.
        for label, tr in (("min-snap", snap), ("min-time (simplified)", simp), ("min-time (full)", full)):
            row[label] = arrival_metrics(
                tr.time, tr.position, tr.velocity, m.start, m.target.position
            ).arrival_time
            row[label + " duration"] = tr.duration
        row["solve_time_s"] = {
            "min-snap": snap.solve_time,
            "min-time (simplified)": simp.solve_time,
            "min-time (full)": full.solve_time,
        }
        out[name] = {"times": row, "records": recs, "references": [snap, simp, full]}
    return out


def ratios(data: dict[str, Any]) -> dict[str, Any]:
    """Per maneuver and row: the time and its ratios to the full and simplified minimum time."""
    js: dict[str, Any] = {}
    for name, d in data.items():
        t = d["times"]
        js[name] = {
            k: {
                "time": t[k],
                "ratio_to_min_time": t[k] / t["min-time (full)"],
                "ratio_to_simplified_min_time": t[k] / t["min-time (simplified)"],
            }
            for k in ROWS
        }
        js[name]["solve_time_s"] = t["solve_time_s"]
    return js
