"""The ``bbmpc`` command. Degrees appear only here; the API is SI and radians.

bbmpc compare               fly the paper's maneuver set + circle, print Table 3, write plots
bbmpc fly forward           fly one maneuver (a name or a .toml file) with one controller
bbmpc plan 4.5              print the bang-bang plan of one move
bbmpc tune-pid              sweep the PID gains (how the PID defaults were chosen)
bbmpc table1                Table 1 against minimum-snap and CasADi minimum-time references
bbmpc calibrate             fly a calibration set and fit the paper's transition regression
bbmpc compensation          Table 3 for each transition-compensation mode
bbmpc sweep-compensation    Fig. 8: velocity error against the amount of compensation
bbmpc campaign              Monte Carlo campaign under faults (parallel; --replay SEED)
bbmpc offmodel              off-model suite: wind, drag/mass/attitude/latency mismatch, noise
bbmpc directions            moves in every direction: settle time against a settle-tuned PID
bbmpc identify REC.npz      fit mass, drag, disturbance and a second-order attitude loop

The studies live in ``bbmpc.experiments``; this module only parses, calls and prints.
"""

from __future__ import annotations

import argparse
import ast
import csv
import json
import math
import re
import signal
import sys
import time
from collections.abc import Iterable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from . import maneuvers as mv
from ._bbmpc import BbmpcError, plan_axis
from .experiments.common import CONTROLLERS, TRANSITION_SPECS, Row, make_controller, relative_to
from .inputs import bounded, writable
from .metrics import record_arrival_metrics
from .presets import PAPER_SET, default_vehicle
from .sim import MAX_DURATION, SimConfig, Simulator

Column = tuple[str, str, str]
"""(key, header, format spec) of a printed table column."""

TABLE3_COLUMNS: list[Column] = [
    ("maneuver", "maneuver", "<17"),
    ("controller", "controller", "<28"),
    ("n", "n", ">2"),
    ("arrival_time", "arrival[s]", ">10.3f"),
    ("overshoot", "overshoot[m]", ">12.3f"),
    ("velocity_error", "vel.err[m/s]", ">12.3f"),
    ("final_error", "final[m]", ">9.3f"),
    ("settled", "settled", ">7"),
    ("settle_time", "settle[s]", ">9.3f"),
    ("settle_time_horizontal", "settle xy[s]", ">12.3f"),
]


EXECUTORS = ("process", "thread", "dask", "ray")
"""``bbmpc.experiments.campaign.EXECUTORS``, here so that the CLI starts without importing it."""


def _finite_or_none(x: Any) -> Any:
    """JSON has no NaN: non-finite floats become null."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _finite_or_none(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite_or_none(v) for v in x]
    return x


def to_json(data: Any) -> str:
    return json.dumps(_finite_or_none(data), indent=1, default=str)


def emit(rows: Sequence[Any], fmt: str = "text", columns: Sequence[Column] | None = None) -> None:
    """Prints rows (dicts or objects with ``as_dict``) as an aligned table, JSON or CSV."""
    dicts = [r.as_dict() if hasattr(r, "as_dict") else dict(r) for r in rows]
    if fmt == "json":
        print(to_json(dicts))
        return
    if fmt == "csv":
        w = csv.DictWriter(sys.stdout, fieldnames=list(dicts[0]) if dicts else [])
        w.writeheader()
        w.writerows(dicts)
        return
    cols = list(columns) if columns else [(k, k, ">12") for k in (dicts[0] if dicts else {})]

    def width(spec: str) -> str:
        """The alignment and width of a column's spec, without its precision and type."""
        return re.sub(r"(\.\d+)?f$", "", spec)

    def cell(v: Any, spec: str) -> str:
        if isinstance(v, bool):
            return format("yes" if v else "NO", width(spec))
        if isinstance(v, float) and not spec.endswith("f"):
            return format(f"{v:.4g}", spec)
        return format(v, spec)

    print(" ".join(format(h, width(spec)) for _, h, spec in cols))
    for d in dicts:
        print(" ".join(cell(d.get(k, ""), spec) for k, _, spec in cols))


def _progress(items: Iterable[Any], enable: bool, total: int | None = None, desc: str = "") -> Any:
    if not enable:
        return items
    from tqdm import tqdm

    return tqdm(items, total=total, file=sys.stderr, leave=False, desc=desc)


def _sim_parent() -> OneLineErrors:
    p = OneLineErrors(add_help=False)
    g = p.add_argument_group("vehicle and simulator")
    g.add_argument(
        "--tilt-deg",
        type=bounded(float, 0.5, 89.5, "deg"),
        default=30.0,
        help="tilt limit [deg] (default 30)",
    )
    g.add_argument(
        "--rate", type=bounded(float, 1, 10000, "Hz"), default=512.0, help="control rate [Hz] (default 512)"
    )
    g.add_argument(
        "--tau",
        type=bounded(float, 0, 2, "s"),
        default=0.04,
        help="attitude time constant [s] (default 0.04)",
    )
    g.add_argument(
        "--att-rate-deg",
        type=bounded(float, 0, 1e6, "deg/s"),
        default=math.degrees(6.0),
        help="attitude rate limit [deg/s] (default 343.8 = 6 rad/s)",
    )
    g.add_argument(
        "--latency-ms",
        type=bounded(float, 0, 1000, "ms"),
        default=0.0,
        help="command latency [ms] (default 0)",
    )
    g.add_argument(
        "--pos-noise", type=bounded(float, 0, 10, "m"), default=0.0, help="position noise std [m] (default 0)"
    )
    g.add_argument(
        "--vel-noise",
        type=bounded(float, 0, 10, "m/s"),
        default=0.0,
        help="velocity noise std [m/s] (default 0)",
    )
    g.add_argument(
        "--transition",
        default=None,
        help=f"compensation of the bang-bang controllers: {TRANSITION_SPECS} "
        "(default: none for bangbang, model — the simulator's attitude model — for bangbang-comp)",
    )
    g.add_argument(
        "--estimation",
        action="store_true",
        help="bang-bang controllers fly adaptive: estimate wind, drag and hover thrust in flight "
        "and brake through a target crossed too fast (experiments.common.ADAPTIVE; default off)",
    )
    g.add_argument(
        "--wind",
        type=bounded(float, -100, 100, "m/s"),
        nargs=2,
        default=(0.0, 0.0),
        metavar=("X", "Y"),
        help="constant horizontal wind of the simulated plant [m/s] (default 0 0)",
    )
    return p


def _output_parent() -> OneLineErrors:
    p = OneLineErrors(add_help=False)
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _sim_config(a: argparse.Namespace) -> SimConfig:
    return SimConfig(
        control_rate=a.rate,
        attitude_time_constant=a.tau,
        attitude_rate_limit=math.radians(a.att_rate_deg),
        latency=a.latency_ms / 1000.0,
        position_noise=a.pos_noise,
        velocity_noise=a.vel_noise,
        wind=(float(a.wind[0]), float(a.wind[1]), 0.0),
    )


def cmd_compare_rotorpy(a: argparse.Namespace) -> int:
    from .experiments import rotorpy as rc

    t0 = time.perf_counter()
    wind = (float(a.wind[0]), float(a.wind[1]), 0.0)
    rows, recs, idn = rc.fly_set(
        a.vehicle, a.tilt_deg, rate=a.rotorpy_rate, progress=lambda j: _progress(j, not a.quiet), wind=wind
    )
    circle = rc.fly_circle(a.vehicle, a.tilt_deg, rate=a.rotorpy_rate, wind=wind) if a.circle else []
    earlier = rc.summary(rows)
    if a.json:
        print(
            to_json(
                {
                    "identified": vars(idn),
                    "table3": [r.as_dict() for r in rows],
                    "earlier_than_pid": earlier,
                    "circle": circle,
                }
            )
        )
    else:
        print(
            f"RotorPy ({a.vehicle}); identified: mass {idn.mass:.4f} kg, "
            f"Cd {idn.drag_coefficient:.4f} N s/m, attitude {idn.max_rate:.2f} rad/s, "
            f"tau {idn.time_constant:.3f} s"
        )
        emit(rows, columns=TABLE3_COLUMNS)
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


def cmd_compare_crazyflow(a: argparse.Namespace) -> int:
    from . import crazyflow_sim as cs
    from .experiments import crazyflow as cc

    t0 = time.perf_counter()
    idn = cs.identified()
    rows, recs = cc.fly_set(
        a.tilt_deg, progress=lambda j: _progress(j, not a.quiet, desc="Crazyflow flights")
    )
    circle = cc.fly_circle(a.tilt_deg) if a.circle else []
    earlier = cc.summary(rows)
    optimum = {m: cc.optimum(m, a.tilt_deg) for m in PAPER_SET}
    ratios = {f"{r.maneuver}/{r.controller}": r.arrival_time / optimum[r.maneuver] for r in rows}
    if a.json:
        print(
            to_json(
                {
                    "identified": {"mass": idn.mass, "drag_rate": idn.drag_rate, **vars(idn.attitude)},
                    "table3": [r.as_dict() for r in rows],
                    "earlier_than_pid": earlier,
                    "arrival_over_optimum": ratios,
                    "circle": circle,
                }
            )
        )
    else:
        att = idn.attitude
        print(
            f"Crazyflow (cf21B_500, so_rpy_rotor_drag); identified: mass {idn.mass:.4f} kg, "
            f"drag rate {idn.drag_rate:.3f} 1/s, attitude wn {att.natural_frequency:.2f} rad/s, "
            f"zeta {att.damping:.3f}, {att.max_rate:.2f} rad/s, delay {att.delay * 1e3:.1f} ms, "
            f"static gain {att.static_gain:.3f}"
        )
        emit(rows, columns=TABLE3_COLUMNS)
        print("\nArrival relative to PID (positive = earlier), and over the instant-attitude optimum:")
        for k, v in earlier.items():
            print(f"  {k:<36} {100 * v:+6.1f} %   {ratios[k]:.3f}")
        for c in circle:
            print(
                f"circle {c['controller']:<18} laps={c['laps']} mean lap {c['mean_lap_time']:.3f} s, "
                f"mean min. distance {c['mean_min_distance']:.3f} m"
            )
        print(f"({time.perf_counter() - t0:.0f} s)")
    if not a.no_plots:
        from . import plots

        plots.comparison_figure(rows, Path(a.out) / "crazyflow-comparison.png")
    return 0


def _write_compare_figures(rows: list[Row], recs: Any, circle: Any, crecs: Any, out: Path) -> list[Path]:
    from . import plots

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
    return written


def cmd_compare(a: argparse.Namespace) -> int:
    changes = tuple(parse_setting(x) for x in a.set or ())
    if changes and a.sim != "bbmpc":
        raise ValueError("--set: the own simulator's comparison only (--sim bbmpc)")
    if a.sim == "rotorpy":
        return cmd_compare_rotorpy(a)
    if a.sim == "crazyflow":
        return cmd_compare_crazyflow(a)
    from .experiments.table3 import fly_circle, fly_point_to_point

    veh = default_vehicle(a.tilt_deg)
    sim = _sim_config(a)
    t0 = time.perf_counter()
    rows, recs = fly_point_to_point(
        veh,
        sim,
        PAPER_SET,
        seeds=a.seeds,
        transition=a.transition,
        progress=lambda j: _progress(j, not a.quiet, desc="flights"),
        estimation=a.estimation,
        changes=changes,
    )
    circle, crecs = fly_circle(veh, sim, transition=a.transition, estimation=a.estimation, changes=changes)
    elapsed = time.perf_counter() - t0
    speed = relative_to(rows)
    if a.json:
        print(to_json({"table3": [r.as_dict() for r in rows], "earlier_than_pid": speed, "circle": circle}))
    elif a.csv:
        emit(rows, "csv")
    else:
        print(
            f"Table 3 (default simulator: tau={sim.attitude_time_constant}s, "
            f"rate={sim.attitude_rate_limit:.2f} rad/s, {sim.control_rate:.0f} Hz; n = noise seeds)"
        )
        emit(rows, columns=TABLE3_COLUMNS)
        print("\nArrival relative to PID (positive = earlier):")
        for s in speed:
            print(f"  {s['maneuver']:<17} {s['controller']:<14} {100 * s['earlier_than_pid']:+6.1f} %")
        print("\nCircle (8 waypoints, r = 2.5 m, 2 m/s, 0.7 m threshold, 3 laps):")
        ref = next(c for c in circle if c["controller"] == "pid")["mean_lap_time"]
        for c in circle:
            print(
                f"  {c['controller']:<14} laps={c['laps']} mean lap {c['mean_lap_time']:.3f} s "
                f"({100 * (1 - c['mean_lap_time'] / ref):+.1f} % vs PID), "
                f"mean min. waypoint distance {c['mean_min_distance']:.3f} m"
            )
        print(f"\n({len(rows) * a.seeds + len(circle)} flights in {elapsed:.1f} s)")
    if not a.no_plots:
        written = _write_compare_figures(rows, recs, circle, crecs, Path(a.out))
        if not a.json and not a.csv:
            print(f"figures: {', '.join(str(p) for p in written)}")
    return 0


def cmd_fly(a: argparse.Namespace) -> int:
    veh = default_vehicle(a.tilt_deg)
    sim = replace(_sim_config(a), seed=a.seed)
    if a.controller == "pid" and a.transition is not None:
        raise ValueError("--transition applies to the bang-bang controllers only, not to pid")
    m = mv.load(a.maneuver) if a.maneuver.endswith(".toml") else mv.get(a.maneuver)
    ctrl = make_controller(a.controller, veh, sim, a.transition, a.estimation)
    t0 = time.perf_counter()
    rec = Simulator(veh, sim).fly(ctrl, m, duration=a.duration)
    el = time.perf_counter() - t0
    met = record_arrival_metrics(rec, m.start, m.target.position, m.target.speed)
    d = met.as_dict() | {"maneuver": m.name, "controller": a.controller, "wall_time_s": el}
    if a.json:
        print(to_json(d))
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
    plan = {
        "distance_m": a.distance,
        "speed_m_s": a.speed,
        "target_speed_m_s": a.target_speed,
        "tilt_limit_deg": a.tilt_deg,
        "switch_time_s": p.switch_time,
        "eta_s": p.eta,
        "accel_tilt_deg": math.degrees(p.accel_tilt),
        "brake_tilt_deg": math.degrees(p.brake_tilt),
        "status": p.status,
    }
    if a.json:
        print(to_json(plan))
        return 0
    print(f"vehicle: mass {veh.mass} kg, Cd {veh.drag_coefficient} N·s/m, tilt limit {a.tilt_deg:g} deg")
    print(
        f"move {a.distance} m from {a.speed} m/s to {a.target_speed} m/s: switch after "
        f"{p.switch_time:.4f} s, arrival in {p.eta:.4f} s, accelerate at {plan['accel_tilt_deg']:+.2f} deg, "
        f"brake at {plan['brake_tilt_deg']:+.2f} deg ({p.status})"
    )
    return 0


def cmd_tune_pid(a: argparse.Namespace) -> int:
    """The fastest mean arrival with PID-level accuracy on every maneuver flown (overshoot
    ≤ 5 cm, velocity error ≤ 0.2 m/s): a coarse grid and a refinement around its optimum, over
    the six paper maneuvers in this package's simulator, over forward and sideways in RotorPy
    (each flight costs about a second there)."""
    from .experiments import tuning
    from .pid import PidController, PidGains

    if a.sim == "crazyflow":
        from . import crazyflow_sim as cs
        from .experiments import crazyflow as cc

        def fly_crazyflow(gains: PidGains, m: mv.Maneuver) -> Any:
            return cs.fly(cc.controller("pid", a.tilt_deg, gains), m, duration=5.0)

        best, points = tuning.tune(("forward", "sideways"), fly_crazyflow, cc.GRID)
    elif a.sim == "rotorpy":
        from . import rotorpy_sim as rs
        from .experiments import rotorpy as rc

        veh, _ = rc.setup(a.vehicle, a.tilt_deg)

        def fly_rotorpy(gains: PidGains, m: mv.Maneuver) -> Any:
            ctrl = PidController(veh, gains, dt=1 / a.rotorpy_rate)
            return rs.fly(ctrl, m, vehicle=a.vehicle, rate=a.rotorpy_rate, duration=5.0)

        best, points = tuning.tune(("forward", "sideways"), fly_rotorpy, tuning.ROTORPY_GRID)
    else:
        veh = default_vehicle(a.tilt_deg)
        sim = _sim_config(a)

        def fly_own(gains: PidGains, m: mv.Maneuver) -> Any:
            return Simulator(veh, sim).fly(PidController(veh, gains, dt=1 / sim.control_rate), m)

        best, points = tuning.tune(PAPER_SET, fly_own)
    if a.json:
        grid_json = [vars(p) | {"accepted": p.accepted} for p in points]
        print(to_json({"grid": grid_json, "best": vars(best) if best else None}))
        return 0
    for p in points:
        print(
            f"kp_pos={p.kp_pos:<6g} kp_vel={p.kp_vel:<6g} mean arrival {p.mean_arrival:.3f} s, "
            f"worst overshoot {p.worst_overshoot:.3f} m, "
            f"worst velocity error {p.worst_velocity_error:.3f} m/s{'' if p.accepted else '  (rejected)'}"
        )
    if best:
        print(f"best: kp_pos={best.kp_pos:g} kp_vel={best.kp_vel:g} (mean arrival {best.mean_arrival:.3f} s)")
    return 0


def cmd_calibrate(a: argparse.Namespace) -> int:
    from ._bbmpc import Vehicle
    from .calibration import SETS
    from .experiments.compensation import calibrate
    from .transition_io import save_regression

    sim = _sim_config(a)
    base = default_vehicle(a.tilt_deg)
    tilts = [float(x) for x in a.tilts_deg.split(",")]
    coeffs, quality, n = calibrate(
        lambda tilt: Vehicle(base.mass, base.drag_coefficient, tilt, base.g), sim, tilts
    )
    save_regression(a.out, coeffs)
    if a.json:
        print(to_json({"coefficients": coeffs, "quality": quality, "transitions": n, "file": a.out}))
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
    from .experiments.compensation import calibrate, fly_modes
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
    emit(rows, "json" if a.json else "text", TABLE3_COLUMNS[:6])
    return 0


def cmd_sweep(a: argparse.Namespace) -> int:
    from .experiments.compensation import sweep

    sim = _sim_config(a)
    veh = default_vehicle(a.tilt_deg)
    rows = sweep(veh, sim, list(np.linspace(0.0, a.max_factor, a.steps)), a.maneuver)
    emit(
        rows,
        "json" if a.json else "text",
        [
            ("factor", "factor", ">6.2f"),
            ("forced_braking_s", "forced brake[s]", ">15.3f"),
            ("velocity_error", "vel.err[m/s]", ">12.3f"),
            ("overshoot", "overshoot[m]", ">12.3f"),
            ("stop_short", "stop short[m]", ">13.3f"),
        ],
    )
    if a.plot:
        from . import plots

        plots.sweep_figure(rows, a.plot)
    return 0


def cmd_table1(a: argparse.Namespace) -> int:
    from .experiments.table1 import ROWS, ratios, table1_data

    data = table1_data(default_vehicle(a.tilt_deg), _sim_config(a), a.intervals)
    if a.json:
        print(to_json(ratios(data)))
    else:
        print("Table 1 (flight times [s]; ratio to the full minimum time, and to the simplified one)")
        print(f"{'':<24}" + "".join(f"{n:>26}" for n in data))
        for k in ROWS:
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
    from .experiments import campaign

    if a.replay is not None:
        r = campaign.fly(a.replay, a.estimation)
        print(to_json(r | {"spec": vars(campaign.draw(a.replay))}))
        return 0 if r["success"] else 1
    # Every output path is checked before the first flight.
    for path in (a.csv, a.plot):
        if path:
            writable(path)
    if a.resume and not a.csv:
        raise ValueError("--resume continues a --csv file: give it")
    done: list[dict[str, Any]] = []
    if a.resume and Path(a.csv).exists():
        done = campaign.read_csv(a.csv)
        campaign.write_csv(a.csv, done)  # drops a line cut off by a kill
    have = {int(r["seed"]) for r in done}
    seeds = [s for s in range(a.seed, a.seed + a.n) if s not in have]
    csv_file = None
    if a.csv:
        csv_file = open(a.csv, "a" if done else "w", newline="")  # noqa: SIM115 — closed below
        writer = csv.DictWriter(csv_file, fieldnames=campaign.COLUMNS)
        if not done:
            writer.writeheader()

    def stream(rows: list[dict[str, Any]]) -> None:
        if csv_file is not None:
            writer.writerows(rows)
            csv_file.flush()  # a kill loses at most the chunk in flight

    t0 = time.perf_counter()
    try:
        with campaign.make_executor(a.executor, a.workers, a.scheduler) as ex:
            new = campaign.run(
                a.n,
                executor=ex,
                base_seed=a.seed,
                progress=lambda it, total: _progress(it, not a.quiet, total=total, desc="flights"),
                estimation=a.estimation,
                workers=a.workers,
                seeds=seeds,
                on_rows=stream,
            )
    except KeyboardInterrupt:
        if csv_file is not None:
            csv_file.close()
            kept = len(campaign.read_csv(a.csv))
            print(f"bbmpc: interrupted: {kept} of {a.n} flights are in {a.csv}", file=sys.stderr)
            print(f"resume with: bbmpc {' '.join(_resume_args())}", file=sys.stderr)
        else:
            print("bbmpc: interrupted (no --csv: nothing kept)", file=sys.stderr)
        return 130
    finally:
        if csv_file is not None and not csv_file.closed:
            csv_file.close()
    res = campaign.CampaignResult(sorted(done + new.flights, key=lambda r: int(r["seed"])))
    if a.csv:
        campaign.write_csv(a.csv, res.flights)  # in seed order, as an uninterrupted run
    el = time.perf_counter() - t0
    summary: dict[str, Any] = {
        "flights": res.n,
        "success_rate": res.success_rate,
        "crashes_or_nonfinite": res.crashes,
        "arrival_ratio_p5_p50_p95": res.percentiles("arrival_ratio"),
        "overshoot_p5_p50_p95": res.percentiles("overshoot"),
        "rest_overshoot_p5_p50_p95": res.percentiles("rest_overshoot"),
        "rest_overshoot_bound_p5_p50_p95": res.percentiles("rest_overshoot_bound"),
        "settle_time_p5_p50_p95": res.percentiles("settle_time"),
        "never_settled": int(sum(not math.isfinite(f["settle_time"]) for f in res.flights)),
        "failing_seeds": res.failing_seeds,
        "wall_time_s": el,
    }
    if a.json:
        print(to_json(summary))
    else:
        print(
            f"{res.n} flights in {el:.0f} s: success {100 * res.success_rate:.2f} %, "
            f"crashes/non-finite commands {res.crashes}"
        )
        ar, ov = summary["arrival_ratio_p5_p50_p95"], summary["overshoot_p5_p50_p95"]
        print(f"arrival / analytic optimum: p5 {ar[0]:.2f}, median {ar[1]:.2f}, p95 {ar[2]:.2f}")
        print(f"overshoot [m]: p5 {ov[0]:.3f}, median {ov[1]:.3f}, p95 {ov[2]:.3f}")
        ro, rb = summary["rest_overshoot_p5_p50_p95"], summary["rest_overshoot_bound_p5_p50_p95"]
        print(f"rest-target overshoot [m]: p5 {ro[0]:.3f}, median {ro[1]:.3f}, p95 {ro[2]:.3f}")
        print(
            f"  least possible from the switch to rest [m]: p5 {rb[0]:.3f}, median {rb[1]:.3f}, "
            f"p95 {rb[2]:.3f}"
        )
        st = summary["settle_time_p5_p50_p95"]
        print(
            f"settle time (within 5 cm for good) [s]: p5 {st[0]:.2f}, median {st[1]:.2f}, "
            f"p95 {st[2]:.2f}; never settled {summary['never_settled']}"
        )
        fs = res.failing_seeds
        print(f"failing seeds ({len(fs)}): {fs[:50]}{' ...' if len(fs) > 50 else ''}")
        if fs:
            print(f"replay one with: bbmpc campaign --replay {fs[0]}")
    if a.plot:
        from . import plots

        plots.campaign_figure(res, a.plot)
    return 0


def _resume_args() -> list[str]:
    """This command line with --resume (for the message after an interrupt)."""
    args = sys.argv[1:]
    return args if "--resume" in args else [*args, "--resume"]


def cmd_offmodel(a: argparse.Namespace) -> int:
    from .experiments import offmodel, tuning
    from .pid import PidController, PidGains

    origin = "given"
    if a.pid_gains:
        gains = PidGains(kp_pos=a.pid_gains[0], kp_vel=a.pid_gains[1])
    else:
        origin = "refined-tuned in the nominal simulator"
        # The PID at its accuracy limit in the nominal simulator: coarse grid, then refined.
        veh, sim = default_vehicle(), offmodel.NOMINAL

        def fly_pid(g: PidGains, m: mv.Maneuver) -> Any:
            return Simulator(veh, sim).fly(PidController(veh, g, dt=1 / sim.control_rate), m)

        opt, _ = tuning.tune(PAPER_SET, fly_pid)
        gains = PidGains(kp_pos=opt.kp_pos, kp_vel=opt.kp_vel)
    t0 = time.perf_counter()
    n = len(offmodel.CONTROLLERS) * a.n
    suite = offmodel.run(
        a.n,
        a.seed,
        pid_gains=gains,
        progress=lambda j: _progress(j, not a.quiet, total=n, desc="flights"),
        arrival_margin=a.arrival_margin,
        delay_limit=a.delay_limit,
    )
    summary = suite.summary()
    if a.json:
        print(to_json({"pid_gains": vars(gains), "summary": summary, "flights": suite.flights}))
        return 0
    print(
        f"{a.n} off-model flights per controller in {time.perf_counter() - t0:.0f} s "
        f"(PID kp_pos={gains.kp_pos:g}, kp_vel={gains.kp_vel:g}, {origin})"
    )
    emit(
        [{"controller": k, **v} for k, v in summary.items()],
        columns=[
            ("controller", "controller", "<18"),
            ("final_error_max", "final max[m]", ">12.3f"),
            ("final_error_over_5cm", ">5cm", ">5.0f"),
            ("overshoot_median", "overshoot p50[m]", ">16.3f"),
            ("overshoot_max", "max[m]", ">7.3f"),
            ("no_later_than_pid", "no later than PID", ">17.2f"),
            ("arrival_ratio_median", "arrival/PID p50", ">15.3f"),
            ("arrival_over_optimum_median", "arrival/optimum p50", ">19.3f"),
            ("settle_time_median", "settle p50[s]", ">13.3f"),
            ("never_settled", "unsettled", ">9.0f"),
            ("settle_ratio_median", "settle/PID p50", ">14.3f"),
        ],
    )
    return 0


DIRECTIONS_COLUMNS: list[Column] = [
    ("controller", "controller", "<18"),
    ("arrival_time_median", "arrival p50[s]", ">14.3f"),
    ("settle_time_median", "settle p50[s]", ">13.3f"),
    ("settle_time_max", "max[s]", ">7.3f"),
    ("never_settled", "unsettled", ">9.0f"),
    ("settle_time_horizontal_median", "settle xy p50[s]", ">16.3f"),
    ("overshoot_along_track_median", "overshoot p50[m]", ">16.3f"),
    ("overshoot_along_track_max", "max[m]", ">7.3f"),
    ("overshoot_beyond_max", "beyond max[m]", ">13.3f"),
    ("final_error_max", "final max[m]", ">12.3f"),
    ("arrival_ratio_median", "arrival/PID p50", ">15.3f"),
    ("arrival_ratio_mean", "mean", ">6.3f"),
    ("arrival_ratio_max", "max", ">6.3f"),
    ("arrival_optimum_ratio_median", "arrival/optimum p50", ">19.3f"),
    ("settle_ratio_median", "settle/PID p50", ">14.3f"),
    ("settle_ratio_max", "max", ">6.3f"),
    ("settle_optimum_ratio_median", "settle/optimum p50", ">18.3f"),
    ("settles_no_later", "settles no later", ">16.2f"),
    ("settles_xy_no_later", "(xy)", ">5.2f"),
    ("arrives_no_later", "arrives no later", ">16.2f"),
]

DIRECTIONS_BOUND_COLUMNS: list[Column] = [
    ("arrival_bound_ratio_median", "arrival/bound p50", ">17.3f"),
    ("arrival_bound_ratio_min", "min", ">6.3f"),
]

DIRECTIONS_FLIGHT_COLUMNS: list[Column] = [
    ("seed", "seed", ">5"),
    ("controller", "controller", "<18"),
    ("direction_deg", "dir[deg]", ">8.1f"),
    ("distance", "dist[m]", ">7.2f"),
    ("climb", "dz[m]", ">6.2f"),
    ("wind", "wind[m/s]", ">9.2f"),
    ("arrival_time", "arrival[s]", ">10.3f"),
    ("settle_time", "settle[s]", ">9.3f"),
    ("settle_time_horizontal", "settle xy[s]", ">12.3f"),
    ("overshoot_along_track", "overshoot[m]", ">12.3f"),
    ("overshoot_beyond", "beyond[m]", ">9.3f"),
    ("final_error", "final[m]", ">8.3f"),
    ("settle_ratio", "settle/PID", ">10.3f"),
    ("settles_last", "last", ">9"),
]


def parse_setting(text: str) -> tuple[str, Any]:
    """``NAME=VALUE`` (VALUE a Python literal: a number, a tuple, True/False) as a pair."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip().isidentifier():
        raise ValueError(f"--set: expected NAME=VALUE, got {text!r}")
    try:
        parsed = ast.literal_eval(value.strip())
    except (ValueError, SyntaxError):
        raise ValueError(f"--set {name.strip()}: {value.strip()!r} is not a number, tuple or bool") from None
    return name.strip(), parsed


def offmodel_factors(text: str) -> tuple[str, ...]:
    """``--offmodel-only``'s comma-separated factors (``none``: no factor)."""
    from .experiments.offmodel import FACTORS

    names = tuple(x.strip() for x in text.split(",") if x.strip())
    if names == ("none",):
        return ()
    unknown = [x for x in names if x not in FACTORS]
    if unknown or not names:
        raise ValueError(
            f"--offmodel-only: expected 'none' or some of {','.join(FACTORS)} (comma-separated), got {text!r}"
        )
    return names


def off_model_text(setup: Any) -> str:
    from .experiments.offmodel import FACTORS

    if not setup.offmodel:
        return ""
    if set(setup.offmodel_factors) == set(FACTORS):
        return ", off-model plants"
    if not setup.offmodel_factors:
        return ", the nominal plant (no off-model factor drawn)"
    return f", off-model plants (only {', '.join(setup.offmodel_factors)} drawn)"


def cmd_directions(a: argparse.Namespace) -> int:
    from .experiments import directions as dr
    from .pid import PidGains

    changes = tuple(parse_setting(x) for x in a.set or ())
    factors = offmodel_factors(a.offmodel_only) if a.offmodel_only is not None else None
    if factors is not None and not a.offmodel:
        raise ValueError("--offmodel-only: chooses among the off-model factors; give --offmodel too")
    setup = dr.Setup(a.sim, a.loop or "first", a.offmodel, a.wind, a.wind_share, a.model, changes)
    if factors is not None:
        setup = replace(setup, offmodel_factors=factors)
    if a.thrust_lag:
        setup = replace(setup, thrust_lag=a.thrust_lag)
    setup.check()
    if a.pid_gains and a.tune_pid:
        raise ValueError("--pid-gains and --tune-pid: give one or the other")
    t0 = time.perf_counter()
    key = dr.sim_key(setup)
    if a.pid_gains:
        kp, kv, kz, kd = a.pid_gains
        gains, origin = PidGains(kp_pos=kp, kp_vel=kv, kp_z=kz, kd_z=kd), "given"
    elif a.tune_pid or key not in dr.PID_GAINS:
        gains, stages = dr.tune_pid(setup)
        origin = (
            f"refined now for settle time over {dr.TRAIN_MOVES[setup.sim]} training moves "
            f"({sum(len(p) for _, p in stages)} gain pairs, mean settle {stages[-1][0].mean_settle:.3f} s)"
        )
    else:
        gains, origin = dr.PID_GAINS[key], "refined for settle time (directions.PID_GAINS)"
    if a.record:
        text, path = a.record
        if not text.isdigit():
            raise ValueError(f"--record: SEED must be a whole number >= 0, got {text!r}")
        flights = dr.record(setup, int(text), path, gains)
        if a.json:
            print(to_json(flights))
        else:
            print(f"move {text}: the bang-bang flight in {path}, the PID's in {dr.pid_record_path(path)}")
            rows = [f | {"direction_deg": math.degrees(f["direction"])} for f in flights]
            emit(rows, columns=DIRECTIONS_FLIGHT_COLUMNS)
        return 0
    n = len(dr.CONTROLLERS) * a.n
    suite = dr.run(
        setup,
        a.n,
        a.seed,
        gains,
        workers=a.workers,
        progress=lambda j: _progress(j, not a.quiet, total=n, desc="flights"),
    )
    if a.bound:
        suite = dr.with_bounds(suite, progress=lambda j: _progress(j, not a.quiet, desc="bounds"))
    if a.json:
        print(to_json(suite.as_json()))
        return 0
    wind = f", wind {a.wind:g} m/s on {100 * a.wind_share:.0f} % of flights" if a.wind else ""
    where = f"own simulator, {setup.loop}-order loop" if setup.sim == "own" else setup.sim
    where = where.replace("coupled-order", "coupled")
    if setup.sim == "own":
        where += f", {setup.model} model"
    if setup.thrust_lag:
        where += f", thrust lag {setup.thrust_lag:g} s"
    if setup.changes:
        where += ", bang-bang with " + ", ".join(f"{k}={v!r}" for k, v in setup.changes)
    print(
        f"{a.n} moves per controller in {where}{off_model_text(setup)}{wind} "
        f"({time.perf_counter() - t0:.0f} s); PID kp_pos={gains.kp_pos:g}, kp_vel={gains.kp_vel:g}, "
        f"ki_vel={gains.ki_vel:g}, kp_z={gains.kp_z:g}, kd_z={gains.kd_z:g}, ki_z={gains.ki_z:g} ({origin})"
    )
    nan = float("nan")  # the PID is not compared with itself
    blank = {"settles_no_later": nan, "settles_xy_no_later": nan, "arrives_no_later": nan}
    summaries = suite.summary()
    summary = [{"controller": k, **blank, **v} for k, v in summaries.items()]
    emit(summary, columns=DIRECTIONS_COLUMNS + (DIRECTIONS_BOUND_COLUMNS if a.bound else []))
    for kind, row in summaries.items():
        if "later_by_along" in row:
            late = {part: int(row[f"later_by_{part}"]) for part in dr.PARTS}
            print(
                f"{kind}: {sum(late.values())} flights settle later than the PID; "
                f"what settled last there: along the move {late['along']}, across it {late['cross']}, "
                f"vertically {late['vertical']}"
            )
    if a.per_flight:
        print()
        rows = [f | {"direction_deg": math.degrees(f["direction"])} for f in suite.flights]
        bound = [("arrival_bound", "bound[s]", ">8.3f")] if a.bound else []
        emit(rows, columns=DIRECTIONS_FLIGHT_COLUMNS + bound)
    return 0


def cmd_identify(a: argparse.Namespace) -> int:
    from dataclasses import asdict

    from .identification import identify
    from .record import FlightRecord

    idn = identify(FlightRecord.load(a.record))
    d = asdict(idn) | {"drag_coefficient": idn.drag_coefficient}
    if a.json:
        print(to_json(d))
        return 0
    att = idn.attitude
    print(f"mass {idn.mass:.4f} kg, drag rate {idn.drag_rate:.4f} 1/s (Cd {idn.drag_coefficient:.4f} N s/m)")
    print(f"disturbance (heading frame) {idn.disturbance[0]:+.3f}, {idn.disturbance[1]:+.3f} m/s^2")
    print(
        f"attitude: natural frequency {att.natural_frequency:.2f} rad/s, damping {att.damping:.3f}, "
        f"rate limit {att.max_rate:.2f} rad/s (0 = not reached), delay {1000 * att.delay:.1f} ms, "
        f"static gain {att.static_gain:.3f}, rms {att.rms:.4f} rad"
    )
    print(
        "use: bbmpc.SecondOrderTransition("
        f"{att.natural_frequency:.3f}, {att.damping:.3f}, {att.max_rate:.3f}, {att.delay:.4f})"
    )
    return 0


def cmd_race(a: argparse.Namespace) -> int:
    from . import tracks
    from .experiments import race
    from .pid import PidGains

    track = tracks.get(a.track)
    if a.plot:
        writable(a.plot)
    t0 = time.perf_counter()
    tuning = None
    if a.pid_gains:
        kp, kv, switch = a.pid_gains
        tuning = race.PidTuning(PidGains(kp_pos=kp, kp_vel=kv), switch, float("nan"), 0)
    res = race.run(
        track,
        a.laps,
        a.sim,
        tuning=tuning,
        progress=lambda j: _progress(j, not a.quiet, desc="tuning the PID (flights)"),
    )
    n = len(track.gates)
    split_lap = min(1, a.laps - 1)  # the second lap: the first starts from rest
    splits = {name: r.splits(n, split_lap) for name, r in res.results.items()} if a.splits else {}
    ends = {name: r.crossings(n, split_lap) for name, r in res.results.items()} if a.splits else {}
    if a.json:
        out = res.as_json()
        for name, legs in splits.items():
            out["controllers"][name]["splits"] = legs
            out["controllers"][name]["crossings"] = [
                {"gate": g.gate, "distance": g.distance, "height": g.height} for g in ends[name]
            ]
        print(to_json(out))
    else:
        mt, held = res.min_lap_time, res.min_lap_time_held
        best = f"{mt:.3f} s" if mt else "n/a (needs CasADi: the [reference] extra)"
        if mt and held:
            best += f" ({held:.3f} s with the altitude held between the gates')"
        took = time.perf_counter() - t0
        print(
            f"{track.name}: {len(track.gates)} gates, {a.laps} laps in {a.sim} ({took:.0f} s); "
            f"minimum-time lap {best}"
        )
        if res.pid is not None and tuning is not None:
            print(
                f"PID given: kp_pos {tuning.gains.kp_pos:g}, kp_vel {tuning.gains.kp_vel:g}, "
                f"switch {switch:g} m"
            )
        elif res.pid is not None:
            p = res.pid
            edge = f"; optimum on the grid edge: {', '.join(p.grid_edges)}" if p.grid_edges else ""
            print(
                f"PID tuned for this track ({p.flights} flights, coarse grid and refinement): "
                f"kp_pos {p.gains.kp_pos:g}, kp_vel {p.gains.kp_vel:g}, switch {p.switch_distance:g} m{edge}"
            )
        rows = []
        for name, d in res.as_json()["controllers"].items():
            r = res.results.get(name)
            rows.append(
                {
                    "controller": name,
                    "lap": d["lap_time"] if d["lap_time"] is not None else float("nan"),
                    "laps": f"{len(r.lap_times)}/{a.laps}" if r else "-",
                    "missed": d["missed_gates"],
                    "ratio": d["ratio_to_min_time"] if d["ratio_to_min_time"] is not None else float("nan"),
                }
            )
        emit(
            rows,
            columns=[
                ("controller", "controller", "<16"),
                ("lap", "lap [s]", ">8.3f"),
                ("laps", "laps", ">5"),
                ("missed", "missed gates", ">13"),
                ("ratio", "lap/min-time", ">13.3f"),
            ],
        )
        if splits:
            print(
                f"split times of lap {split_lap + 1} [s], gate i to gate i+1, and where gate i+1 was "
                "crossed: distance from its centre and height above it [m]:"
            )
            names = list(splits)
            nan = float("nan")
            rows_legs: list[dict[str, Any]] = []
            for i in range(n):
                row: dict[str, Any] = {"leg": f"{i} -> {(i + 1) % n}"}
                for m in names:
                    legs, crossed = splits[m], ends[m]
                    row[m] = legs[i] if i < len(legs) else nan  # a lap not flown
                    row[f"{m} d"] = crossed[i].distance if i < len(crossed) else nan
                    row[f"{m} dz"] = crossed[i].height if i < len(crossed) else nan
                rows_legs.append(row)
            cols = [("leg", "leg", "<9")]
            for m in names:
                cols += [(m, m, ">16.3f"), (f"{m} d", "d", ">6.2f"), (f"{m} dz", "dz", ">6.2f")]
            emit(rows_legs, columns=cols)
    if a.plot:
        from . import plots

        plots.race_figure(res, a.plot)
    return 0


def build_parser() -> OneLineErrors:
    ap = OneLineErrors(
        prog="bbmpc",
        description="Bang-bang MPC for quadcopters",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=__doc__.split("\n\n")[1] if __doc__ else None,
    )
    from . import __version__

    ap.add_argument("--version", action="version", version=f"bbmpc {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    sim, out = _sim_parent(), _output_parent()
    rotorpy = OneLineErrors(add_help=False)
    r = rotorpy.add_argument_group("RotorPy")
    r.add_argument(
        "--sim",
        choices=("bbmpc", "rotorpy", "crazyflow"),
        default="bbmpc",
        help="simulator: this package's (default), RotorPy (the [rotorpy] extra) or Crazyflow "
        "(the [crazyflow] extra; Crazyflie cf21B_500 at 500 Hz)",
    )
    r.add_argument(
        "--vehicle", default="hummingbird", help="RotorPy vehicle: hummingbird (default), crazyflie"
    )
    r.add_argument(
        "--rotorpy-rate",
        type=bounded(float, 10, 10000, "Hz"),
        default=250.0,
        help="RotorPy control/step rate [Hz] (default 250)",
    )

    c = sub.add_parser(
        "compare", parents=[sim, out, rotorpy], help="fly the paper's maneuver set and the circle"
    )
    c.add_argument(
        "--seeds", type=bounded(int, 1, 1000), default=1, help="noise seeds per maneuver, n (default 1)"
    )
    c.add_argument("--out", default="out", help="directory for figures (default out/)")
    c.add_argument("--no-plots", action="store_true", help="write no figures")
    c.add_argument("--csv", action="store_true", help="print Table 3 as CSV")
    c.add_argument("--circle", action="store_true", help="RotorPy: also fly the circle (slow)")
    c.add_argument(
        "--set",
        action="append",
        metavar="NAME=VALUE",
        help="own simulator: change one option of both bang-bang controllers (a keyword of "
        "bbmpc.Controller, SI units and radians; a Python literal: --set plan_vertical=True); "
        "repeatable",
    )
    c.set_defaults(func=cmd_compare)

    f = sub.add_parser("fly", parents=[sim, out], help="fly one maneuver (a name or a .toml file)")
    f.add_argument("maneuver", help=f"a .toml file or one of: {', '.join(mv.all_maneuvers())}")
    f.add_argument(
        "--controller",
        default="bangbang-comp",
        choices=CONTROLLERS,
        help="pid, bang-bang uncompensated or compensated (default bangbang-comp)",
    )
    f.add_argument(
        "--duration",
        type=bounded(float, 1e-3, MAX_DURATION, "s"),
        default=None,
        help="flight time [s] (default: the maneuver's)",
    )
    f.add_argument("--seed", type=bounded(int, 0, 2**63 - 1), default=0, help="noise seed (default 0)")
    f.add_argument("--save", help="save the record (.npz or .csv)")
    f.add_argument("--plot", help="write a figure (.png)")
    f.set_defaults(func=cmd_fly)

    p = sub.add_parser(
        "plan", parents=[out], help="print the bang-bang plan of one move (degrees in and out)"
    )
    p.add_argument("distance", type=bounded(float, -1e5, 1e5, "m"), help="distance to the target [m]")
    p.add_argument(
        "--speed",
        type=bounded(float, -1e3, 1e3, "m/s"),
        default=0.0,
        help="initial speed toward the target [m/s] (default 0)",
    )
    p.add_argument(
        "--target-speed",
        type=bounded(float, 0, 1e3, "m/s"),
        default=0.0,
        help="speed at the target [m/s] (default 0)",
    )
    p.add_argument(
        "--tilt-deg",
        type=bounded(float, 0.5, 89.5, "deg"),
        default=30.0,
        help="tilt limit [deg] (default 30)",
    )
    p.set_defaults(func=cmd_plan)

    t = sub.add_parser(
        "tune-pid", parents=[sim, out, rotorpy], help="tune the PID: coarse grid and refinement"
    )
    t.set_defaults(func=cmd_tune_pid)

    mc = sub.add_parser("campaign", parents=[out], help="Monte Carlo campaign under faults (parallel)")
    mc.add_argument("-n", type=bounded(int, 1, 10**7), default=1000, help="number of flights (default 1000)")
    mc.add_argument("--seed", type=bounded(int, 0, 2**62), default=0, help="first seed (default 0)")
    mc.add_argument(
        "--replay", type=bounded(int, 0, 2**63 - 1), help="fly one seed and print its spec and result"
    )
    mc.add_argument("--plot", help="distributions figure (.png)")
    mc.add_argument(
        "--csv",
        help="per-flight results (.csv), streamed as flights finish, sorted by seed at the end",
    )
    mc.add_argument(
        "--resume",
        action="store_true",
        help="continue the --csv file of an interrupted campaign: skip the seeds it holds",
    )
    mc.add_argument(
        "--estimation",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="fly the adaptive controller: estimate wind, drag, hover thrust and the attitude "
        "delay, brake through a target crossed too fast (default on; --no-estimation: the "
        "model-based controller alone)",
    )
    mc.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="process",
        help="where to fly: local processes, threads, a Dask or a Ray cluster (default process)",
    )
    mc.add_argument(
        "--workers",
        type=bounded(int, 1, 1024),
        help="worker processes/threads (default: the cores here; local clusters too)",
    )
    mc.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="dask: scheduler address (tcp://HOST:8786); ray: cluster address (auto, ray://HOST:10001); "
        "default: a local cluster",
    )
    mc.set_defaults(func=cmd_campaign)

    om = sub.add_parser("offmodel", parents=[out], help="off-model suite: the adaptive controller vs the PID")
    om.add_argument("-n", type=bounded(int, 1, 10**5), default=50, help="flights per controller (default 50)")
    om.add_argument("--seed", type=bounded(int, 0, 2**62), default=0, help="first seed (default 0)")
    om.add_argument(
        "--pid-gains",
        type=bounded(float, 0, 1e4),
        nargs=2,
        metavar=("KP_POS", "KP_VEL"),
        help="PID gains (default: tuned by grid and refinement first, ~1 min)",
    )
    om.add_argument(
        "--arrival-margin",
        type=bounded(float, 0, 10, "m"),
        help="aim-short margin of the bang-bang controllers [m] (default the core's 0.03)",
    )
    om.add_argument(
        "--delay-limit",
        type=bounded(float, 0, 0.5, "s"),
        help="bound on the adaptive controller's learnt attitude delay [s]; 0: not learnt "
        "(default the core's 0.1)",
    )
    om.set_defaults(func=cmd_offmodel)

    dp = sub.add_parser(
        "directions",
        parents=[out],
        help="moves in every direction: the adaptive bang-bang controller vs a settle-tuned PID",
    )
    dp.add_argument(
        "--sim",
        choices=("own", "rotorpy", "crazyflow"),
        default="own",
        help="simulator: this package's (default), RotorPy or Crazyflow (their extras)",
    )
    dp.add_argument(
        "--loop",
        choices=("first", "second", "coupled"),
        help="own simulator's attitude loop: first-order (default), second-order (RotorPy-like), "
        "or coupled (the tilt turns as one rotation)",
    )
    dp.add_argument(
        "--offmodel",
        action="store_true",
        help="own simulator: draw each plant off the model (mass, drag, attitude loop, latency, "
        "wind, noise) as bbmpc offmodel does",
    )
    dp.add_argument(
        "--offmodel-only",
        metavar="FACTORS",
        help="with --offmodel: draw only these factors off the model, comma-separated, of "
        "wind,drag,mass,attitude,latency,noise (the others at the model's value; 'none': the "
        "nominal plant on the same moves)",
    )
    dp.add_argument(
        "--thrust-lag",
        type=float,
        default=0.0,
        metavar="TAU",
        help="own simulator: the plant's thrust lags its command by a first-order TAU [s], as "
        "rotors do (default 0: at once)",
    )
    dp.add_argument(
        "--model",
        choices=("identified", "exact", "plant"),
        default="identified",
        help="own simulator: the bang-bang controller's attitude model, identified from an "
        "open-loop record (default), the nominal loop's own law, or (with --offmodel) the drawn "
        "plant's loop: what knowing it is worth",
    )
    dp.add_argument("-n", type=bounded(int, 1, 10**5), default=50, help="moves (default 50)")
    dp.add_argument("--seed", type=bounded(int, 0, 2**62), default=0, help="first seed (default 0)")
    dp.add_argument(
        "--wind",
        type=bounded(float, 0, 20, "m/s"),
        default=0.0,
        help="wind speed [m/s] from a random direction per flight (own, rotorpy; default 0)",
    )
    dp.add_argument(
        "--wind-share",
        type=bounded(float, 0, 1),
        default=1.0,
        help="share of the flights in the wind, picked per seed (default 1: all)",
    )
    dp.add_argument(
        "--workers",
        type=bounded(int, 1, 1024),
        default=1,
        help="parallel flights: threads in the own simulator, processes otherwise (default 1)",
    )
    dp.add_argument(
        "--pid-gains",
        type=bounded(float, 0, 1e4),
        nargs=4,
        metavar=("KP_POS", "KP_VEL", "KP_Z", "KD_Z"),
        help="PID gains, horizontal and altitude (default: the settle-time refinement of the simulator)",
    )
    dp.add_argument(
        "--tune-pid",
        action="store_true",
        help="refine the PID for settle time now (own: ~10 s; Crazyflow ~25 min, RotorPy ~40 min)",
    )
    dp.add_argument("--per-flight", action="store_true", help="also print every flight")
    dp.add_argument(
        "--bound",
        action="store_true",
        help="also bound each arrival: the least any flight holding its altitude through the plant's "
        "attitude loop, going no further past the target, could take (CasADi, ~1 s a flight)",
    )
    dp.add_argument(
        "--record",
        nargs=2,
        metavar=("SEED", "PATH"),
        help="fly only move SEED and save both flights' records, every tick (PATH .csv or .npz "
        "for the bang-bang controller, PATH with -pid before its suffix for the PID)",
    )
    dp.add_argument(
        "--set",
        action="append",
        metavar="NAME=VALUE",
        help="change one option of the bang-bang controller's adaptive configuration (a keyword "
        "of bbmpc.Controller, SI units and radians; a Python literal: --set brake_reserve=0.08 "
        "--set altitude_gains=(12,7)); repeatable",
    )
    dp.set_defaults(func=cmd_directions)

    rp = sub.add_parser(
        "race", parents=[out], help="race through gates against the PID and the minimum-time lap"
    )
    rp.add_argument(
        "--track",
        default="circle",
        help="a built-in track (circle, figure-eight, gates), random:SEED (a seeded random track) "
        "or a .toml file (default circle)",
    )
    rp.add_argument("--laps", type=bounded(int, 1, 100), default=3, help="laps (default 3)")
    rp.add_argument(
        "--sim",
        choices=("own", "rotorpy", "crazyflow"),
        default="own",
        help="simulator: this package's (default), RotorPy or Crazyflow (their extras)",
    )
    rp.add_argument("--plot", metavar="PATH", help="write the top view and the speed along the track (PNG)")
    rp.add_argument(
        "--splits",
        action="store_true",
        help="also print each controller's split times of the second lap, gate to gate "
        "(JSON: a 'splits' list per controller)",
    )
    rp.add_argument(
        "--pid-gains",
        nargs=3,
        type=bounded(float, 0.01, 1000),
        metavar=("KP_POS", "KP_VEL", "SWITCH"),
        help="PID gains and switch distance [m] (default: tuned for the track first, by a coarse "
        "grid and a refinement)",
    )
    rp.set_defaults(func=cmd_race)

    idp = sub.add_parser("identify", parents=[out], help="identify the model from a saved flight record")
    idp.add_argument(
        "record", help="a record saved by `bbmpc fly --save` (.npz or .csv), or any log in that layout"
    )
    idp.set_defaults(func=cmd_identify)

    t1 = sub.add_parser("table1", parents=[sim, out], help="Table 1 against minimum snap and minimum time")
    t1.add_argument(
        "--intervals", type=bounded(int, 4, 1000), default=60, help="shooting intervals per leg (default 60)"
    )
    t1.add_argument("--plot", help="write the trajectories figure (.png), like Fig. 5")
    t1.set_defaults(func=cmd_table1)

    cal = sub.add_parser("calibrate", parents=[sim, out], help="fit the transition regression and save it")
    cal.add_argument(
        "--out", default="transition.toml", help="coefficient file, .toml or .json (default transition.toml)"
    )
    cal.add_argument(
        "--tilts-deg", default="25,30,35", help="tilt limits [deg], comma-separated (default 25,30,35)"
    )
    cal.set_defaults(func=cmd_calibrate)

    comp = sub.add_parser("compensation", parents=[sim, out], help="Table 3 for each compensation mode")
    comp.add_argument(
        "--seeds", type=bounded(int, 1, 1000), default=1, help="noise seeds per maneuver (default 1)"
    )
    comp.add_argument(
        "--warmup",
        type=bounded(int, 0, 100),
        default=2,
        help="rounds flown before the online mode counts (default 2)",
    )
    comp.add_argument(
        "--online-duration",
        type=bounded(float, 0, 2, "s"),
        default=0.335,
        help="forced braking of the online mode [s] (default 0.335)",
    )
    comp.set_defaults(func=cmd_compensation)

    sw = sub.add_parser(
        "sweep-compensation", parents=[sim, out], help="Fig. 8: velocity error vs compensation"
    )
    sw.add_argument("--maneuver", default="forward", help="maneuver name (default forward)")
    sw.add_argument(
        "--max-factor", type=bounded(float, 0, 100), default=2.0, help="largest loss scale factor (default 2)"
    )
    sw.add_argument(
        "--steps", type=bounded(int, 2, 1000), default=11, help="number of factors from 0 (default 11)"
    )
    sw.add_argument("--plot", help="write the figure (.png)")
    sw.set_defaults(func=cmd_sweep)
    return ap


class OneLineErrors(argparse.ArgumentParser):
    """Usage errors as one line on stderr and exit status 2, like every other error of the
    CLI (``--help`` still shows the usage); subcommands inherit it."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _check_outputs(a: argparse.Namespace) -> None:
    """Every file a command will write is checked before it flies anything: a one-line
    error now instead of a traceback (or lost work) at the end."""
    for name in ("save", "plot", "csv"):
        path = getattr(a, name, None)
        if isinstance(path, str):
            writable(path)
    out = getattr(a, "out", None)
    if isinstance(out, str):
        if a.func is cmd_compare:
            if not getattr(a, "no_plots", False):
                Path(out).mkdir(parents=True, exist_ok=True)  # figures go in this directory
        else:
            writable(out)


def _terminate(signum: int, frame: Any) -> None:
    """SIGTERM as Ctrl-C: commands stop the same way (a campaign keeps its rows)."""
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    ap = build_parser()
    a = ap.parse_args(argv)
    if getattr(a, "seeds", 1) < 1:
        ap.error("--seeds must be >= 1")
    if argv is None:  # the console script, not a call from Python
        signal.signal(signal.SIGTERM, _terminate)
    try:
        _check_outputs(a)
        return int(a.func(a))
    except KeyboardInterrupt:
        print("bbmpc: interrupted", file=sys.stderr)
        return 130
    except ImportError as e:
        print(f"bbmpc: error: {e}", file=sys.stderr)
        return 3
    except (BbmpcError, ValueError, OSError) as e:
        print(f"bbmpc: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
