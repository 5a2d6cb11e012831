"""Maneuvers: the paper's set and user-defined waypoint lists.

A maneuver is a start point (at rest) and waypoints, each with a desired speed [m/s] on
arrival. A waypoint with speed > 0 is flown through: the next one becomes active as soon as
the vehicle is within ``threshold`` [m] of it (paper §6.4 uses 2 m/s and 0.7 m). The last
waypoint is always the final target.

Paper set (Table 2; z up, metres): forward (−2,0,1.5)→(2.5,0,1.5); backward, its reverse;
sideways (0,−2,1.5)→(0,2,1.5); forward-sideways (−2,−2,1.5)→(2,1,1.5); forward-up
(−2,0,1)→(2.5,0,2.75); forward-down (−2,0,2.75)→(2.5,0,1).

Table 1 (§4): ``straight`` = forward; ``corners`` is defined here (the paper does not give its
path) as three legs of a 4 m square at 1.5 m altitude, (−2,−2)→(2,−2)→(2,2)→(−2,2), flying
through the two corners at 2 m/s within 0.7 m and stopping at the last.

Circle (§6.4): eight waypoints on a circle of radius 2.5 m around (0,0,1.5), 2 m/s at each,
0.7 m threshold, three laps, starting at rest on the circle.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import inputs

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


@dataclass(frozen=True)
class Waypoint:
    position: tuple[float, float, float]
    """World-frame position [m] (z up)."""
    speed: float = 0.0
    """Desired speed toward the waypoint on arrival [m/s]."""


def _vec3(name: str, v: Sequence[float]) -> tuple[float, float, float]:
    try:
        t = tuple(float(x) for x in v)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}: expected 3 numbers, got {v!r}") from e
    if len(t) != 3 or not all(math.isfinite(x) for x in t):
        raise ValueError(f"{name}: expected 3 finite numbers, got {v!r}")
    return (t[0], t[1], t[2])


@dataclass
class Maneuver:
    name: str
    start: tuple[float, float, float]
    waypoints: list[Waypoint]
    threshold: float = 0.7
    """Switching distance for fly-through waypoints [m]."""
    duration: float = 6.0
    """Default flight duration [s]."""
    laps: int = 1
    """How many times the waypoint list repeats (for lap metrics)."""
    lap_length: int = field(default=0)
    """Waypoints per lap (0 = all)."""

    def __post_init__(self) -> None:
        self.start = _vec3("start", self.start)
        if not self.waypoints:
            raise ValueError(f"maneuver {self.name!r} has no waypoints")
        for i, w in enumerate(self.waypoints):
            _vec3(f"waypoint[{i}].position", w.position)
            if not (math.isfinite(w.speed) and w.speed >= 0):
                raise ValueError(f"waypoint[{i}].speed must be >= 0, got {w.speed}")
        if not (math.isfinite(self.threshold) and self.threshold > 0):
            raise ValueError(f"threshold must be positive, got {self.threshold}")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"duration must be positive, got {self.duration}")

    @property
    def target(self) -> Waypoint:
        """The final waypoint."""
        return self.waypoints[-1]

    def advance(self, index: int, position: Sequence[float] | np.ndarray) -> tuple[int, bool]:
        """The active waypoint index after seeing `position`, and whether it changed."""
        w = self.waypoints[index]
        if index + 1 < len(self.waypoints) and w.speed > 0:
            d = math.dist(position, w.position)
            if d < self.threshold:
                return index + 1, True
        return index, False


def point_to_point(
    name: str, start: Sequence[float], target: Sequence[float], duration: float = 8.0
) -> Maneuver:
    return Maneuver(name, _vec3("start", start), [Waypoint(_vec3("target", target), 0.0)], duration=duration)


def paper_maneuvers() -> dict[str, Maneuver]:
    """Table 2: the six motion primitives, each starting and ending at rest."""
    return {
        "forward": point_to_point("forward", (-2, 0, 1.5), (2.5, 0, 1.5)),
        "backward": point_to_point("backward", (2.5, 0, 1.5), (-2, 0, 1.5)),
        "sideways": point_to_point("sideways", (0, -2, 1.5), (0, 2, 1.5)),
        "forward-sideways": point_to_point("forward-sideways", (-2, -2, 1.5), (2, 1, 1.5)),
        "forward-up": point_to_point("forward-up", (-2, 0, 1), (2.5, 0, 2.75)),
        "forward-down": point_to_point("forward-down", (-2, 0, 2.75), (2.5, 0, 1)),
    }


def corners(speed: float = 2.0, threshold: float = 0.7) -> Maneuver:
    """Table 1's cornered maneuver as defined in the module docs."""
    wps = [Waypoint((2, -2, 1.5), speed), Waypoint((2, 2, 1.5), speed), Waypoint((-2, 2, 1.5), 0.0)]
    return Maneuver("corners", (-2, -2, 1.5), wps, threshold=threshold, duration=10.0)


def circle(
    radius: float = 2.5,
    n: int = 8,
    laps: int = 3,
    speed: float = 2.0,
    threshold: float = 0.7,
    altitude: float = 1.5,
) -> Maneuver:
    """§6.4's consecutive-waypoint flight: `n` waypoints per lap on a circle, `laps` laps."""
    if n < 3 or laps < 1 or radius <= 0:
        raise ValueError("circle needs n >= 3, laps >= 1 and radius > 0")
    pts = []
    for lap in range(laps):
        for i in range(1, n + 1):
            a = 2 * math.pi * i / n
            last = lap == laps - 1 and i == n
            pts.append(
                Waypoint((radius * math.cos(a), radius * math.sin(a), altitude), 0.0 if last else speed)
            )
    return Maneuver(
        "circle",
        (radius, 0.0, altitude),
        pts,
        threshold=threshold,
        duration=4.0 * laps + 4.0,
        laps=laps,
        lap_length=n,
    )


def all_maneuvers() -> dict[str, Maneuver]:
    m = paper_maneuvers()
    m["straight"] = point_to_point("straight", (-2, 0, 1.5), (2.5, 0, 1.5))
    m["corners"] = corners()
    m["circle"] = circle()
    return m


def get(name: str) -> Maneuver:
    m = all_maneuvers()
    if name not in m:
        raise ValueError(f"unknown maneuver {name!r}; known: {', '.join(m)}")
    return m[name]


def from_dict(d: dict[str, Any]) -> Maneuver:
    """Build a maneuver from a dict (the TOML layout); strict: tables where tables belong,
    numbers (not bools or strings) where numbers belong, no unknown keys."""
    d = inputs.table("maneuver", d)
    unknown = set(d) - {"name", "start", "waypoint", "threshold", "duration"}
    if unknown:
        raise ValueError(f"maneuver: unknown keys {sorted(unknown)}")
    if "start" not in d or "waypoint" not in d:
        raise ValueError("maneuver definition needs 'start' and at least one [[waypoint]]")
    raw = d["waypoint"]
    if not isinstance(raw, list) or not raw:
        raise ValueError("waypoint: expected [[waypoint]] tables, each with a position")
    wps = []
    for i, w in enumerate(raw):
        w = inputs.table(f"waypoint[{i}]", w)
        extra = set(w) - {"position", "speed"}
        if extra or "position" not in w:
            raise ValueError(f"waypoint[{i}]: expected keys position (and speed), got {sorted(w)}")
        wps.append(
            Waypoint(
                inputs.vec3(f"waypoint[{i}].position", w["position"]),
                inputs.number(f"waypoint[{i}].speed", w.get("speed", 0.0)),
            )
        )
    name = d.get("name", "custom")
    if not isinstance(name, str):
        raise ValueError("name: expected a string")
    return Maneuver(
        name=name,
        start=inputs.vec3("start", d["start"]),
        waypoints=wps,
        threshold=inputs.number("threshold", d.get("threshold", 0.7)),
        duration=inputs.number("duration", d.get("duration", 6.0)),
    )


def load(path: str | os.PathLike[str]) -> Maneuver:
    """Load a maneuver from TOML::

    name = "hop"
    start = [0, 0, 1.5]
    threshold = 0.7
    duration = 6
    [[waypoint]]
    position = [3, 0, 1.5]
    speed = 0
    """
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"maneuver file not found (or not a file): {p}")
    try:
        d = tomllib.loads(p.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{p}: invalid TOML: {e}") from e
    try:
        return from_dict(d)
    except ValueError as e:
        raise ValueError(f"{p}: {e}") from e
