"""The ``bbmpc`` command. Degrees appear only here; the API is SI and radians.

bbmpc compare            fly the paper's maneuver set + circle, print Table 3, write plots
bbmpc fly forward        fly one maneuver with one controller
bbmpc plan 4.5           print the bang-bang plan of one move
bbmpc tune-pid           sweep the PID gains (how the PID defaults were chosen)
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from . import maneuvers as mv
from ._bbmpc import BbmpcError, plan_axis
from .comparison import (
    PAPER_SET,
    default_vehicle,
    fly_circle,
    fly_point_to_point,
    format_table,
    make_controller,
    parse_transition,
    speedup_summary,
)
from .metrics import arrival_metrics, record_arrival_metrics
from .pid import PidController, PidGains
from .sim import SimConfig, Simulator


def _progress(items: list[Any], enable: bool) -> Any:
    if not enable:
        return items
    from tqdm import tqdm

    return tqdm(items, file=sys.stderr, leave=False)


def _sim_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--tilt-deg", type=float, default=30.0, help="tilt limit [deg] (default 30)")
    p.add_argument("--rate", type=float, default=512.0, help="control rate [Hz]")
    p.add_argument("--tau", type=float, default=0.04, help="attitude time constant [s]")
    p.add_argument(
        "--att-rate-deg", type=float, default=math.degrees(6.0), help="attitude rate limit [deg/s]"
    )
    p.add_argument("--latency-ms", type=float, default=0.0)
    p.add_argument("--pos-noise", type=float, default=0.0, help="position noise std [m]")
    p.add_argument("--vel-noise", type=float, default=0.0, help="velocity noise std [m/s]")
    p.add_argument(
        "--transition",
        default=None,
        help="compensation of bangbang-comp: model (default: the simulator's attitude model), "
        "bebop, rate:MAX_RATE:TAU, or a TOML/JSON coefficient file",
    )


def _sim_config(a: argparse.Namespace) -> SimConfig:
    return SimConfig(
        control_rate=a.rate,
        attitude_time_constant=a.tau,
        attitude_rate_limit=math.radians(a.att_rate_deg),
        latency=a.latency_ms / 1000.0,
        position_noise=a.pos_noise,
        velocity_noise=a.vel_noise,
    )


def cmd_compare_rotorpy(a: argparse.Namespace) -> int:
    from . import rotorpy_compare as rc

    t0 = time.perf_counter()
    rows, recs, idn = rc.fly_set(
        a.vehicle, a.tilt_deg, rate=a.rotorpy_rate, progress=lambda j: _progress(list(j), not a.quiet)
    )
    circle = rc.fly_circle(a.vehicle, a.tilt_deg, rate=a.rotorpy_rate) if a.circle else []
    earlier = rc.summary(rows)
    if a.json:
        print(
            json.dumps(
                {
                    "identified": vars(idn),
                    "table3": [r.as_dict() for r in rows],
                    "earlier_than_pid": earlier,
                    "circle": circle,
                },
                indent=1,
            )
        )
    else:
        print(
            f"RotorPy ({a.vehicle}); identified: mass {idn.mass:.4f} kg, "
            f"Cd {idn.drag_coefficient:.4f} N s/m, attitude {idn.max_rate:.2f} rad/s, "
            f"tau {idn.time_constant:.3f} s"
        )
        print(format_table(rows))
        print("\nArrival relative to PID (positive = earlier):")
        for k, v in earlier.items():
            print(f"  {k:<36} {100 * v:+6.1f} %")
        for c in circle:
            print(
                f"circle {c['controller']:<14} laps={c['laps']} mean lap {c['mean_lap_time']:.3f} s, "
                f"mean min. distance {c['mean_min_distance']:.3f} m"
            )
        print(f"({time.perf_counter() - t0:.0f} s)")
    if not a.no_plots:
        from . import plots

        out = Path(a.out)
        plots.comparison_figure(rows, out / "rotorpy-comparison.png")
        for m in PAPER_SET:
            plots.maneuver_figure(
                f"RotorPy {m}",
                {c: recs[(mm, c)] for (mm, c) in recs if mm == m},
                out / f"rotorpy-maneuver-{m}.png",
            )
    return 0


def cmd_compare(a: argparse.Namespace) -> int:
    if a.sim == "rotorpy":
        return cmd_compare_rotorpy(a)
    veh = default_vehicle(a.tilt_deg)
    sim = _sim_config(a)
    tr = parse_transition(a.transition)
    t0 = time.perf_counter()
    rows, recs = fly_point_to_point(
        veh, sim, PAPER_SET, seeds=a.seeds, transition=tr, progress=lambda j: _progress(list(j), not a.quiet)
    )
    circle, crecs = fly_circle(veh, sim, transition=tr)
    elapsed = time.perf_counter() - t0
    speed = speedup_summary(rows)
    if a.json:
        print(
            json.dumps(
                {"table3": [r.as_dict() for r in rows], "earlier_than_pid": speed, "circle": circle}, indent=1
            )
        )
    elif a.csv:
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=list(rows[0].as_dict()))
        w.writeheader()
        for r in rows:
            w.writerow(r.as_dict())
        print(buf.getvalue(), end="")
    else:
        print(
            f"Table 3 (default simulator: tau={sim.attitude_time_constant}s, "
            f"rate={sim.attitude_rate_limit:.2f} rad/s, {sim.control_rate:.0f} Hz; n = noise seeds)"
        )
        print(format_table(rows))
        print()
        print("Arrival relative to PID (positive = earlier):")
        for s in speed:
            print(f"  {s['maneuver']:<17} {s['controller']:<14} {100 * s['earlier_than_pid']:+6.1f} %")
        print()
        print("Circle (8 waypoints, r = 2.5 m, 2 m/s, 0.7 m threshold, 3 laps):")
        ref = next(c for c in circle if c["controller"] == "pid")["mean_lap_time"]
        for c in circle:
            print(
                f"  {c['controller']:<14} laps={c['laps']} mean lap {c['mean_lap_time']:.3f} s "
                f"({100 * (1 - c['mean_lap_time'] / ref):+.1f} % vs PID), "
                f"mean min. waypoint distance {c['mean_min_distance']:.3f} m"
            )
        print(f"\n({len(rows) * a.seeds + len(circle)} flights in {elapsed:.1f} s)")
    if not a.no_plots:
        from . import plots

        out = Path(a.out)
        written = [plots.comparison_figure(rows, out / "comparison.png")]
        for m in PAPER_SET:
            written.append(
                plots.maneuver_figure(
                    m, {c: recs[(m, c)] for (mm, c) in recs if mm == m}, out / f"maneuver-{m}.png"
                )
            )
        written.append(
            plots.eta_figure(
                {c: recs[("forward", c)] for (mm, c) in recs if mm == "forward"}, out / "eta-forward.png"
            )
        )
        wps = np.array([w.position for w in mv.circle().waypoints])
        written.append(plots.circle_topview(crecs, wps, out / "circle-topview.png"))
        written.append(plots.lap_figure(circle, out / "circle-laps.png"))
        if not a.json and not a.csv:
            print(f"figures: {', '.join(str(p) for p in written)}")
    return 0


def cmd_fly(a: argparse.Namespace) -> int:
    veh = default_vehicle(a.tilt_deg)
    sim = replace(_sim_config(a), seed=a.seed)
    m = mv.load(a.maneuver) if a.maneuver.endswith(".toml") else mv.get(a.maneuver)
    ctrl = make_controller(a.controller, veh, sim, parse_transition(a.transition))
    t0 = time.perf_counter()
    rec = Simulator(veh, sim).fly(ctrl, m, duration=a.duration)
    el = time.perf_counter() - t0
    met = record_arrival_metrics(rec, m.start, m.target.position, m.target.speed)
    d = met.as_dict() | {"maneuver": m.name, "controller": a.controller, "wall_time_s": el}
    if a.json:
        print(json.dumps(d))
    else:
        for k, v in d.items():
            print(f"{k:>15}: {v:.4f}" if isinstance(v, float) else f"{k:>15}: {v}")
    if a.save:
        rec.save(a.save)
    if a.plot:
        from . import plots

        plots.maneuver_figure(m.name, {a.controller: rec}, a.plot)
    return 0


def cmd_plan(a: argparse.Namespace) -> int:
    veh = default_vehicle(a.tilt_deg)
    p = plan_axis(0.0, a.speed, a.distance, a.target_speed, veh, tolerance=1e-9)
    print(f"vehicle: {veh}")
    print(f"move {a.distance} m from {a.speed} m/s to {a.target_speed} m/s: {p}")
    return 0


def cmd_tune_pid(a: argparse.Namespace) -> int:
    """Grid over (kp_pos, kp_vel): the fastest mean arrival with PID-level accuracy on every
    maneuver flown (overshoot <= 5 cm and velocity error <= 0.2 m/s). In this package's
    simulator it flies the six paper maneuvers; in RotorPy forward and sideways."""
    if a.sim == "rotorpy":
        from . import rotorpy_compare as rc
        from . import rotorpy_sim as rs

        veh, _ = rc.setup(a.vehicle, a.tilt_deg)
        names = ("forward", "sideways")
        grid = [(1.4, 3.5), (1.8, 5.0), (2.0, 5.0), (2.0, 6.0), (2.2, 6.0), (2.5, 8.0)]

        def fly_one(gains: PidGains, m: Any) -> Any:
            return rs.fly(
                PidController(veh, gains, dt=1 / a.rotorpy_rate),
                m,
                vehicle=a.vehicle,
                rate=a.rotorpy_rate,
                duration=5.0,
            )
    else:
        veh = default_vehicle(a.tilt_deg)
        sim = _sim_config(a)
        names = PAPER_SET
        grid = [
            (kp, kv) for kp in (1.5, 2.0, 2.25, 2.5, 2.75, 3.0, 3.5) for kv in (4.0, 5.0, 6.0, 7.0, 8.0, 10.0)
        ]

        def fly_one(gains: PidGains, m: Any) -> Any:
            return Simulator(veh, sim).fly(PidController(veh, gains, dt=1 / sim.control_rate), m)

    best: tuple[float, float, float] | None = None
    for kp, kv in grid:
        arr, over, verr = [], [], []
        for name in names:
            m = mv.get(name)
            met = record_arrival_metrics(
                fly_one(PidGains(kp_pos=kp, kp_vel=kv), m), m.start, m.target.position
            )
            arr.append(met.arrival_time)
            over.append(met.overshoot)
            verr.append(met.velocity_error)
        mean, worst, worst_v = float(np.mean(arr)), float(np.max(over)), float(np.max(verr))
        ok = worst <= 0.05 and worst_v <= 0.2 and np.isfinite(mean)
        print(
            f"kp_pos={kp:<4} kp_vel={kv:<5} mean arrival {mean:.3f} s, worst overshoot {worst:.3f} m, "
            f"worst velocity error {worst_v:.3f} m/s{'' if ok else '  (rejected)'}"
        )
        if ok and (best is None or mean < best[0]):
            best = (mean, kp, kv)
    if best:
        print(f"best: kp_pos={best[1]} kp_vel={best[2]} (mean arrival {best[0]:.3f} s)")
    return 0


def cmd_calibrate(a: argparse.Namespace) -> int:
    from .calibration import SETS
    from .compensation import calibrate
    from .transition_io import save_regression

    sim = _sim_config(a)
    base = default_vehicle(a.tilt_deg)

    def veh(tilt: float) -> Any:
        from ._bbmpc import Vehicle

        return Vehicle(base.mass, base.drag_coefficient, tilt, base.g)

    tilts = [float(x) for x in a.tilts_deg.split(",")]
    coeffs, quality, n = calibrate(veh, sim, tilts)
    save_regression(a.out, coeffs)
    if a.json:
        print(json.dumps({"coefficients": coeffs, "quality": quality, "transitions": n, "file": a.out}))
        return 0
    print(f"{n} transitions from the calibration set at tilt limits {tilts} deg; fit of Eq. 6:")
    for s in SETS:
        q = quality[s]
        print(f"  {s} (n={q['n']}):")
        for name, row in zip(("dt", "dy", "dv"), coeffs[s]):
            print(
                f"    {name} = {row[0]:+.5f} {row[1]:+.5f}*dTheta {row[2]:+.5f}*v_i   "
                f"R2={q['r2'][name]:.4f} rms={q['rms'][name]:.2e}"
            )
    print(f"written to {a.out}; use it with: bbmpc compare --transition {a.out}")
    return 0


def cmd_compensation(a: argparse.Namespace) -> int:
    from ._bbmpc import OnlineTransition, RateLimitedTransition, Vehicle
    from .compensation import calibrate, fly_modes
    from .transition import RegressionTransition

    sim = _sim_config(a)
    veh = default_vehicle(a.tilt_deg)
    coeffs, _, _ = calibrate(lambda t: Vehicle(veh.mass, veh.drag_coefficient, t, veh.g), sim)
    modes = {
        "pid": "pid",
        "none": None,
        "regression (fitted here)": RegressionTransition(
            coeffs["forward"], coeffs["backward"], coeffs["sideways"]
        ),
        f"online RLS (after {a.warmup} rounds)": OnlineTransition(a.online_duration),
        "model-based": RateLimitedTransition(sim.attitude_rate_limit, sim.attitude_time_constant),
    }
    rows = fly_modes(veh, sim, modes, seeds=a.seeds, online_warmup=a.warmup)
    if a.json:
        print(json.dumps(rows, indent=1))
        return 0
    print(
        f"{'mode':<28} {'maneuver':<17} {'n':>2} {'arrival[s]':>10} {'overshoot[m]':>12} {'vel.err[m/s]':>12}"
    )
    for r in rows:
        print(
            f"{r['mode']:<28} {r['maneuver']:<17} {r['n']:>2} {r['arrival_time']:>10.3f} "
            f"{r['overshoot']:>12.3f} {r['velocity_error']:>12.3f}"
        )
    return 0


def cmd_sweep(a: argparse.Namespace) -> int:
    from .compensation import sweep

    sim = _sim_config(a)
    veh = default_vehicle(a.tilt_deg)
    factors = np.linspace(0.0, a.max_factor, a.steps)
    rows = sweep(veh, sim, factors, a.maneuver)
    if a.json:
        print(json.dumps(rows))
    else:
        print(
            f"{'factor':>6} {'forced brake[s]':>15} {'vel.err[m/s]':>12} {'overshoot[m]':>12} "
            f"{'stop short[m]':>13}"
        )
        for r in rows:
            print(
                f"{r['factor']:>6.2f} {r['forced_braking_s']:>15.3f} {r['velocity_error']:>12.3f} "
                f"{r['overshoot']:>12.3f} {r['stop_short']:>13.3f}"
            )
    if a.plot:
        from . import plots

        plots.sweep_figure(rows, a.plot)
    return 0


def table1_data(a: argparse.Namespace) -> dict[str, Any]:
    from . import reference as ref

    veh = default_vehicle(a.tilt_deg)
    sim = _sim_config(a)
    out: dict[str, Any] = {}
    for name in ("straight", "corners"):
        m = mv.get(name)
        wps = [w.position for w in m.waypoints]
        row: dict[str, Any] = {}
        recs = {}
        for c in ("bangbang-comp", "pid"):
            rec = Simulator(veh, sim).fly(make_controller(c, veh, sim), m)
            recs[c] = rec
            row[c] = record_arrival_metrics(rec, m.start, m.target.position).arrival_time
        radius = m.threshold if len(wps) > 1 else 0.0
        snap = ref.min_snap(veh, m.start, wps, thrust_to_weight=sim.thrust_to_weight)
        simp = ref.min_time(veh, m.start, wps, model="simplified", intervals=a.intervals, pass_radius=radius)
        full = ref.min_time(
            veh,
            m.start,
            wps,
            model="full",
            intervals=a.intervals,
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


def cmd_table1(a: argparse.Namespace) -> int:
    data = table1_data(a)
    keys = ("bangbang-comp", "pid", "min-snap", "min-time (simplified)", "min-time (full)")
    if a.json:
        js = {}
        for name, d in data.items():
            t = d["times"]
            js[name] = {
                k: {
                    "time": t[k],
                    "ratio_to_min_time": t[k] / t["min-time (full)"],
                    "ratio_to_simplified_min_time": t[k] / t["min-time (simplified)"],
                }
                for k in keys
            }
            js[name]["solve_time_s"] = t["solve_time_s"]
        print(json.dumps(js, indent=1))
    else:
        print("Table 1 (flight times [s]; ratio to the full minimum time, and to the simplified one)")
        print(f"{'':<24}" + "".join(f"{n:>26}" for n in data))
        for k in keys:
            cells = ""
            for d in data.values():
                t = d["times"]
                full, simp = t[k] / t["min-time (full)"], t[k] / t["min-time (simplified)"]
                cells += f"{t[k]:>14.3f} ({full:.2f}, {simp:.2f})"
            print(f"{k:<24}{cells}")
        st = data["straight"]["times"]["solve_time_s"]
        print("solve times (straight): " + ", ".join(f"{k} {v:.2f} s" for k, v in st.items()))
    if a.plot:
        from . import plots

        plots.table1_figure(data, a.plot)
    return 0


def cmd_campaign(a: argparse.Namespace) -> int:
    from . import campaign

    if a.replay is not None:
        r = campaign.fly(a.replay)
        print(json.dumps(r | {"spec": vars(campaign.draw(a.replay))}, indent=1, default=str))
        return 0 if r["success"] else 1

    def bar(it: Any, total: int) -> Any:
        if a.quiet:
            return it
        from tqdm import tqdm

        return tqdm(it, total=total, file=sys.stderr, leave=False)

    t0 = time.perf_counter()
    res = campaign.run(a.n, base_seed=a.seed, progress=bar)
    el = time.perf_counter() - t0
    summary = {
        "flights": res.n,
        "success_rate": res.success_rate,
        "crashes_or_nonfinite": res.crashes,
        "arrival_ratio_p5_p50_p95": res.percentiles("arrival_ratio"),
        "overshoot_p5_p50_p95": res.percentiles("overshoot"),
        "failing_seeds": res.failing_seeds,
        "wall_time_s": el,
    }
    if a.json:
        print(json.dumps(summary))
    else:
        print(
            f"{res.n} flights in {el:.0f} s: success {100 * res.success_rate:.2f} %, "
            f"crashes/non-finite commands {res.crashes}"
        )
        ar, ov = summary["arrival_ratio_p5_p50_p95"], summary["overshoot_p5_p50_p95"]
        print(f"arrival / analytic optimum: p5 {ar[0]:.2f}, median {ar[1]:.2f}, p95 {ar[2]:.2f}")
        print(f"overshoot [m]: p5 {ov[0]:.3f}, median {ov[1]:.3f}, p95 {ov[2]:.3f}")
        fs = res.failing_seeds
        print(f"failing seeds ({len(fs)}): {fs[:50]}{' ...' if len(fs) > 50 else ''}")
        if fs:
            print(f"replay one with: bbmpc campaign --replay {fs[0]}")
    if a.plot:
        from . import plots

        plots.campaign_figure(res, a.plot)
    if a.csv:
        import csv as _csv

        with open(a.csv, "w", newline="") as f:
            w = _csv.DictWriter(f, fieldnames=list(res.flights[0]))
            w.writeheader()
            w.writerows(res.flights)
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="bbmpc", description="Bang-bang MPC for quadcopters")
    sub = ap.add_subparsers(dest="command", required=True)
    c = sub.add_parser("compare", help="fly the paper's maneuver set and the circle; Table 3 and figures")
    _sim_args(c)
    c.add_argument("--seeds", type=int, default=1, help="noise seeds per maneuver (n)")
    c.add_argument("--out", default="out", help="directory for figures (default out/)")
    c.add_argument("--no-plots", action="store_true")
    c.add_argument("--json", action="store_true")
    c.add_argument("--csv", action="store_true")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    c.add_argument(
        "--sim",
        choices=("bbmpc", "rotorpy"),
        default="bbmpc",
        help="simulator: this package's (default) or RotorPy (needs the [rotorpy] extra)",
    )
    c.add_argument("--vehicle", default="hummingbird", help="RotorPy vehicle (hummingbird, crazyflie)")
    c.add_argument("--rotorpy-rate", type=float, default=250.0, help="RotorPy control/step rate [Hz]")
    c.add_argument("--circle", action="store_true", help="RotorPy: also fly the circle (slow)")
    c.set_defaults(func=cmd_compare)
    f = sub.add_parser("fly", help="fly one maneuver (a name or a .toml file)")
    f.add_argument("maneuver")
    f.add_argument("--controller", default="bangbang-comp", choices=("pid", "bangbang", "bangbang-comp"))
    f.add_argument("--duration", type=float, default=None)
    f.add_argument("--seed", type=int, default=0)
    f.add_argument("--save", help="save the record (.npz or .csv)")
    f.add_argument("--plot", help="write a figure (.png)")
    f.add_argument("--json", action="store_true")
    _sim_args(f)
    f.set_defaults(func=cmd_fly)
    p = sub.add_parser("plan", help="print the bang-bang plan of one move")
    p.add_argument("distance", type=float)
    p.add_argument("--speed", type=float, default=0.0)
    p.add_argument("--target-speed", type=float, default=0.0)
    p.add_argument("--tilt-deg", type=float, default=30.0)
    p.set_defaults(func=cmd_plan)
    t = sub.add_parser("tune-pid", help="sweep the PID gains over the paper set")
    _sim_args(t)
    t.add_argument("--sim", choices=("bbmpc", "rotorpy"), default="bbmpc")
    t.add_argument("--vehicle", default="hummingbird")
    t.add_argument("--rotorpy-rate", type=float, default=250.0)
    t.set_defaults(func=cmd_tune_pid)
    mc = sub.add_parser("campaign", help="Monte Carlo campaign under faults (parallel)")
    mc.add_argument("-n", type=int, default=1000, help="number of flights")
    mc.add_argument("--seed", type=int, default=0, help="first seed")
    mc.add_argument("--replay", type=int, help="fly one seed and print its spec and result")
    mc.add_argument("--plot", help="distributions figure (.png)")
    mc.add_argument("--csv", help="per-flight results (.csv)")
    mc.add_argument("--json", action="store_true")
    mc.add_argument("--quiet", action="store_true")
    mc.set_defaults(func=cmd_campaign)
    t1 = sub.add_parser("table1", help="Table 1: bang-bang and PID against minimum snap and minimum time")
    _sim_args(t1)
    t1.add_argument("--intervals", type=int, default=60, help="shooting intervals per leg")
    t1.add_argument("--plot", help="write the trajectories figure (.png), like Fig. 5")
    t1.add_argument("--json", action="store_true")
    t1.set_defaults(func=cmd_table1)
    cal = sub.add_parser("calibrate", help="fly a calibration set, fit the transition regression, save it")
    _sim_args(cal)
    cal.add_argument("--out", default="transition.toml", help="coefficient file (.toml or .json)")
    cal.add_argument("--tilts-deg", default="25,30,35", help="tilt limits to calibrate at (comma-separated)")
    cal.add_argument("--json", action="store_true")
    cal.set_defaults(func=cmd_calibrate)
    comp = sub.add_parser("compensation", help="Table 3 for each transition-compensation mode")
    _sim_args(comp)
    comp.add_argument("--seeds", type=int, default=1)
    comp.add_argument(
        "--warmup", type=int, default=2, help="rounds of the set flown before the online mode counts"
    )
    comp.add_argument(
        "--online-duration", type=float, default=0.335, help="forced braking of the online mode [s]"
    )
    comp.add_argument("--json", action="store_true")
    comp.set_defaults(func=cmd_compensation)
    sw = sub.add_parser(
        "sweep-compensation", help="Fig. 8: velocity error against the amount of compensation"
    )
    _sim_args(sw)
    sw.add_argument("--maneuver", default="forward")
    sw.add_argument("--max-factor", type=float, default=2.0)
    sw.add_argument("--steps", type=int, default=11)
    sw.add_argument("--plot", help="write the figure (.png)")
    sw.add_argument("--json", action="store_true")
    sw.set_defaults(func=cmd_sweep)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    ap = build_parser()
    a = ap.parse_args(argv)
    if getattr(a, "seeds", 1) < 1:
        ap.error("--seeds must be >= 1")
    try:
        return int(a.func(a))
    except ImportError as e:
        print(f"bbmpc: error: {e}", file=sys.stderr)
        return 3
    except (BbmpcError, ValueError) as e:
        print(f"bbmpc: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
