"""Figures (matplotlib, written to files): Fig. A.1-A.4, 6/12, 10 and 11 of the paper."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .record import FlightRecord  # noqa: E402

COLORS = {
    "pid": "tab:red",
    "bangbang": "tab:blue",
    "bangbang-comp": "tab:green",
    "bangbang-online": "tab:purple",
    "bangbang-2nd": "tab:olive",
    "bangbang-adaptive": "tab:orange",
    "se3-minsnap": "tab:gray",
}
"""One colour per controller name across every figure."""


def _save(fig: Any, path: str | os.PathLike[str]) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p


def maneuver_figure(name: str, records: dict[str, FlightRecord], path: str | os.PathLike[str]) -> Path:
    """Trajectory and attitude commands against time per controller (like Fig. A.1-A.4)."""
    fig, ax = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    for c, rec in records.items():
        col = COLORS.get(c)
        ax[0].plot(rec.time, rec.position[:, 0], color=col, label=f"{c} x")
        ax[0].plot(rec.time, rec.position[:, 1], color=col, ls="--", label=f"{c} y")
        ax[1].plot(rec.time, np.degrees(rec.command[:, 0]), color=col, label=c)
        ax[2].plot(rec.time, np.degrees(rec.command[:, 1]), color=col, label=c)
    t = next(iter(records.values())).target[-1]
    ax[0].axhline(t[0], color="k", lw=0.5)
    ax[0].axhline(t[1], color="k", lw=0.5, ls="--")
    ax[0].set_ylabel("position [m]")
    ax[1].set_ylabel("pitch cmd [deg]")
    ax[2].set_ylabel("roll cmd [deg]")
    ax[2].set_xlabel("time [s]")
    ax[0].legend(fontsize=7, ncol=3)
    ax[0].set_title(f"{name} maneuver")
    fig.tight_layout()
    return _save(fig, path)


def comparison_figure(rows: list[Any], path: str | os.PathLike[str]) -> Path:
    """Bar charts of arrival time, overshoot and velocity error (Table 3 as a picture)."""
    mans = list(dict.fromkeys(r.maneuver for r in rows))
    ctrls = list(dict.fromkeys(r.controller for r in rows))
    fig, ax = plt.subplots(1, 3, figsize=(13, 4))
    w = 0.8 / len(ctrls)
    for j, c in enumerate(ctrls):
        vals = {r.maneuver: r for r in rows if r.controller == c}
        x = np.arange(len(mans)) + j * w
        for k, (attr, label) in enumerate(
            (
                ("arrival_time", "arrival [s]"),
                ("overshoot", "overshoot [m]"),
                ("velocity_error", "velocity error [m/s]"),
            )
        ):
            ax[k].bar(x, [getattr(vals[m], attr) for m in mans], w, color=COLORS.get(c), label=c)
            ax[k].set_title(label)
    for a in ax:
        a.set_xticks(np.arange(len(mans)) + 0.4 - w / 2)
        a.set_xticklabels(mans, rotation=30, ha="right", fontsize=8)
    # Above the axes: inside, the legend covered the bars.
    fig.legend(*ax[0].get_legend_handles_labels(), loc="upper center", ncol=len(ctrls), fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    return _save(fig, path)


def circle_topview(
    records: dict[str, FlightRecord], waypoints: np.ndarray, path: str | os.PathLike[str]
) -> Path:
    """Top view of the waypoint flight (Fig. 10)."""
    fig, ax = plt.subplots(figsize=(6, 6))
    for c, rec in records.items():
        ax.plot(rec.position[:, 0], rec.position[:, 1], color=COLORS.get(c), label=c, lw=1)
    ax.scatter(waypoints[:, 0], waypoints[:, 1], color="k", zorder=3, s=20, label="waypoints")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=8)
    ax.set_title("consecutive waypoints (top view)")
    fig.tight_layout()
    return _save(fig, path)


def lap_figure(results: list[dict[str, Any]], path: str | os.PathLike[str]) -> Path:
    """Lap time and minimum waypoint distance per controller (Fig. 11)."""
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.8))
    names = [r["controller"] for r in results]
    bars = ax[0].bar(names, [r["mean_lap_time"] for r in results], color=[COLORS.get(n) for n in names])
    # A controller that did not finish every lap in the window says so on its bar.
    ax[0].bar_label(
        bars, [f"{r['laps']} of {r.get('laps_flown', r['laps'])} laps" for r in results], fontsize=8
    )
    ax[0].set_ylabel("mean lap time [s]")
    ax[0].margins(y=0.15)
    ax[1].bar(names, [r["mean_min_distance"] for r in results], color=[COLORS.get(n) for n in names])
    ax[1].set_ylabel("mean min. waypoint distance [m]")
    fig.suptitle("circle: lap time and closest approach to the waypoints")
    fig.tight_layout()
    return _save(fig, path)


def eta_figure(records: dict[str, FlightRecord], path: str | os.PathLike[str]) -> Path:
    """ETA corrected for elapsed time, t + ETA(t) (Fig. 6 / 12): constant for perfect predictions."""
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for c, rec in records.items():
        ok = np.isfinite(rec.eta) & (rec.phase >= 0) & (rec.phase < 2)
        if ok.any():
            ax.plot(rec.time[ok], rec.time[ok] + rec.eta[ok], color=COLORS.get(c), label=c)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("t + ETA [s]")
    ax.set_title("predicted arrival t + ETA(t) (flat = the prediction holds)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def sweep_figure(rows: list[dict[str, float]], path: str | os.PathLike[str]) -> Path:
    """Velocity error at the target against the amount of compensation (like Fig. 8)."""
    fig, ax = plt.subplots(figsize=(6.5, 3.5))
    f = [r["factor"] for r in rows]
    ax.plot(f, [r["velocity_error"] for r in rows], "o-", label="velocity error at target [m/s]")
    ax.plot(f, [r["overshoot"] for r in rows], "s-", label="overshoot [m]")
    ax.plot(f, [r["stop_short"] for r in rows], "^-", label="stopped short [m]")
    ax.axvline(1.0, color="k", lw=0.5)
    ax.set_xlabel("compensation (× model-based losses, incl. forced braking time)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def table1_figure(data: dict[str, Any], path: str | os.PathLike[str]) -> Path:
    """Trajectories of the Table 1 maneuvers (like Fig. 5): x(t) for straight, top view for corners."""
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
    ref_colors = {"min-snap": "tab:purple", "min-time (simplified)": "tab:orange", "min-time (full)": "k"}
    st = data["straight"]
    for c, rec in st["records"].items():
        ax[0].plot(rec.time, rec.position[:, 0], color=COLORS.get(c), label=c)
    for tr in st["references"]:
        ax[0].plot(
            tr.time,
            tr.position[:, 0],
            color=ref_colors.get(tr.name.replace(" ", " ")),
            ls="--",
            label=tr.name,
        )
    ax[0].set_xlabel("time [s]")
    ax[0].set_ylabel("x [m]")
    ax[0].set_title("straight")
    ax[0].legend(fontsize=7)
    co = data["corners"]
    for c, rec in co["records"].items():
        ax[1].plot(rec.position[:, 0], rec.position[:, 1], color=COLORS.get(c), label=c)
    for tr in co["references"]:
        ax[1].plot(
            tr.position[:, 0], tr.position[:, 1], color=ref_colors.get(tr.name), ls="--", label=tr.name
        )
    ax[1].set_aspect("equal")
    ax[1].set_xlabel("x [m]")
    ax[1].set_ylabel("y [m]")
    ax[1].set_title("corners (top view)")
    ax[1].legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, path)


def campaign_figure(res: Any, path: str | os.PathLike[str]) -> Path:
    """Distributions of the arrival ratio and overshoot of a Monte Carlo campaign."""
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.5))
    ar = np.array([f["arrival_ratio"] for f in res.flights if np.isfinite(f["arrival_ratio"])])
    ov = np.array([f["overshoot"] for f in res.flights if np.isfinite(f["overshoot"])])
    # Up to the 99th percentile: a few very short moves have ratios of 40+ and would squeeze
    # the rest into one bin.
    top = float(np.percentile(ar, 99)) if ar.size else 1.0
    ax[0].hist(ar[ar <= top], bins=50, color="tab:green")
    ax[0].set_xlabel(f"arrival time / analytic optimum ({int((ar > top).sum())} flights beyond {top:.1f})")
    ax[0].set_ylabel("flights")
    ax[1].hist(ov, bins=50, color="tab:blue")
    ax[1].set_xlabel("overshoot [m]")
    ax[1].set_ylabel("flights")
    fig.suptitle(f"{res.n} flights, success {100 * res.success_rate:.1f} %")
    fig.tight_layout()
    return _save(fig, path)


def race_figure(race: Any, path: str | os.PathLike[str], lap: int = 1) -> Path:
    """A race (:class:`bbmpc.experiments.race.Race`): top view of lap `lap` (0-based; the
    last one if fewer) of each controller beside the minimum-time lap, and the speed along
    the track."""
    from .experiments.race import lap_slice, speed_along
    from .tracks import gate_lines

    track = race.track
    colors = {**COLORS, "bangbang-greedy": "tab:cyan", "min-time": "k"}
    fig, ax = plt.subplots(1, 2, figsize=(12, 5.2))
    for a, b in gate_lines(track):
        ax[0].plot([a[0], b[0]], [a[1], b[1]], color="0.3", lw=3, solid_capstyle="butt")
    for i, g in enumerate(track.gates):
        ax[0].annotate(
            str(i), (g.position[0], g.position[1]), textcoords="offset points", xytext=(6, 6), fontsize=8
        )
    for name, r in race.results.items():
        if r.record is None or not r.lap_times:
            continue
        rows = lap_slice(r, len(track.gates), min(lap, len(r.lap_times) - 1))
        p = np.asarray(r.record.position)[rows]
        label = f"{name} ({r.lap_times[min(lap, len(r.lap_times) - 1)]:.2f} s, {r.missed_gates} missed)"
        ax[0].plot(p[:, 0], p[:, 1], color=colors.get(name), lw=1.2, label=label)
        s, v = speed_along(r.record, rows)
        ax[1].plot(s, v, color=colors.get(name), lw=1.2, label=name)
    for mt, name, style in (
        (race.min_time, "min-time", "--"),
        (getattr(race, "min_time_held", None), "min-time, altitude held", ":"),
    ):
        if mt is None:
            continue
        ax[0].plot(
            mt.position[:, 0],
            mt.position[:, 1],
            color="k",
            ls=style,
            lw=1,
            label=f"{name} ({mt.duration:.2f} s)",
        )
        d = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(mt.position, axis=0), axis=1))])
        ax[1].plot(d, np.linalg.norm(mt.velocity, axis=1), color="k", ls=style, lw=1, label=name)
    ax[0].set_aspect("equal")
    ax[0].set_xlabel("x [m]")
    ax[0].set_ylabel("y [m]")
    ax[0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(0, -0.12), ncol=2)
    ax[0].set_title(f"{track.name}: top view of lap {lap + 1} (gates as bars)")
    ax[1].set_xlabel("distance along the lap [m]")
    ax[1].set_ylabel("speed [m/s]")
    ax[1].set_title("speed along the track")
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)
