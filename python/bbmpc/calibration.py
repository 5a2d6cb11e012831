"""Transition losses from flight records, and the paper's regression fitted to them (§6.2).

For every accelerate → brake switch in a record (phase 0 → 1), along the critical axis of the
heading frame and in the direction of motion:

* ``v_i``: speed at the switch [m/s]; ``dTheta``: size of the commanded tilt step [rad];
* ``dt``: time until the actual tilt is within 5 % of the step from the new command [s]
  (measured from the attitude, as one reads it off a step response);
* ``dy``, ``dv``: distance flown and speed change over ``dt`` [m, m/s].

These are the quantities the controller shifts the braking phase by (paper Fig. 7). The fit
is the paper's Eq. 6, ``Δ = ξ0 + ξΔΘ·ΔΘ + ξvi·v_i`` by least squares, one set each for forward
(pitch toward +x), backward and sideways (roll) moves.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .record import FlightRecord

SETS = ("forward", "backward", "sideways")
QUANTITIES = ("dt", "dy", "dv")


@dataclass
class TransitionSample:
    set: str
    """forward, backward or sideways."""
    v_i: float
    d_theta: float
    dt: float
    dy: float
    dv: float


def measure_transitions(rec: FlightRecord, settle_fraction: float = 0.05) -> list[TransitionSample]:
    """All accelerate → brake transitions of a flight record (see the module docs)."""
    if not 0 < settle_fraction < 1:
        raise ValueError("settle_fraction must be in (0, 1)")
    out = []
    phase = np.asarray(rec.phase)
    switches = np.flatnonzero((phase[1:] == 1) & (phase[:-1] == 0)) + 1
    for i in switches:
        # The command of tick i is the first braking one; the state at tick i is the switch state.
        dcmd = rec.command[i, :2] - rec.command[i - 1, :2]
        axis = int(np.argmax(np.abs(dcmd)))  # 0 pitch (x), 1 roll (y)
        step = float(dcmd[axis])
        if step == 0:
            continue
        direction = -math.copysign(1.0, step)  # braking tilts against the motion
        yaw = float(rec.attitude[i, 2])
        c, s = math.cos(yaw), math.sin(yaw)
        rot = np.array([[c, s], [-s, c]])
        ph = rec.position[:, :2] @ rot.T
        vh = rec.velocity[:, :2] @ rot.T
        actual = rec.attitude[:, 1] if axis == 0 else rec.attitude[:, 0]
        target = rec.command[i, axis]
        settled = np.flatnonzero(np.abs(actual[i:] - target) <= settle_fraction * abs(step))
        if settled.size == 0:
            continue
        j = i + int(settled[0])
        out.append(
            TransitionSample(
                set=("sideways" if axis == 1 else ("forward" if direction > 0 else "backward")),
                v_i=float(vh[i, axis] * direction),
                d_theta=abs(step),
                dt=float(rec.time[j] - rec.time[i]),
                dy=float((ph[j, axis] - ph[i, axis]) * direction),
                dv=float((vh[j, axis] - vh[i, axis]) * direction),
            )
        )
    return out


@dataclass
class FitQuality:
    r2: dict[str, float] = field(default_factory=dict)
    rms: dict[str, float] = field(default_factory=dict)
    n: int = 0


def fit_regression(
    samples: Iterable[TransitionSample],
) -> tuple[dict[str, list[list[float]]], dict[str, FitQuality]]:
    """Least-squares Eq. 6 per set. Returns ``{set: [[ξ0, ξΔΘ, ξvi] for dt, dy, dv]}`` and the
    fit quality (R², residual RMS, sample count) per set. When ΔΘ does not vary within a set
    its coefficient is 0 and ξ0 absorbs it."""
    by_set: dict[str, list[TransitionSample]] = {s: [] for s in SETS}
    for smp in samples:
        by_set[smp.set].append(smp)
    coeffs: dict[str, list[list[float]]] = {}
    quality: dict[str, FitQuality] = {}
    for name, ss in by_set.items():
        if len(ss) < 2:
            raise ValueError(f"need at least 2 {name} transitions to fit, got {len(ss)}")
        v = np.array([s.v_i for s in ss])
        th = np.array([s.d_theta for s in ss])
        use_theta = np.ptp(th) > 1e-6 and len(ss) >= 3
        cols = [np.ones_like(v), th, v] if use_theta else [np.ones_like(v), v]
        a = np.column_stack(cols)
        rows = []
        q = FitQuality(n=len(ss))
        for qty in QUANTITIES:
            y = np.array([getattr(s, qty) for s in ss])
            x, *_ = np.linalg.lstsq(a, y, rcond=None)
            resid = y - a @ x
            ss_tot = float(((y - y.mean()) ** 2).sum())
            q.r2[qty] = 1.0 - float((resid**2).sum()) / ss_tot if ss_tot > 0 else 1.0
            q.rms[qty] = float(np.sqrt((resid**2).mean()))
            rows.append(
                [float(x[0]), float(x[1]), float(x[2])] if use_theta else [float(x[0]), 0.0, float(x[1])]
            )
        coeffs[name] = rows
        quality[name] = q
    return coeffs, quality


def calibration_maneuvers(distances: Sequence[float] = (1.0, 2.0, 3.0, 4.5, 6.0)) -> list[Any]:
    """Forward, backward and sideways moves of several lengths at 1.5 m altitude."""
    from .maneuvers import point_to_point

    out = []
    for d in distances:
        out.append(point_to_point(f"cal-fwd-{d}", (0, 0, 1.5), (d, 0, 1.5), duration=4.0))
        out.append(point_to_point(f"cal-bwd-{d}", (0, 0, 1.5), (-d, 0, 1.5), duration=4.0))
        out.append(point_to_point(f"cal-side-{d}", (0, 0, 1.5), (0, d, 1.5), duration=4.0))
        out.append(point_to_point(f"cal-side-neg-{d}", (0, 0, 1.5), (0, -d, 1.5), duration=4.0))
    return out
